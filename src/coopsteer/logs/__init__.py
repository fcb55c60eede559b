"""Logs in and out: foreign logs (MCAP, ROS bags, JOAN, CSV, Parquet) into our schema, ours out.

A mapping file (:mod:`.mapping`) says where each signal is; :func:`import_log` reads it with the
library made for the format (:mod:`.readers`), aligns the signals on one uniform time base
(:mod:`.align`) and names the columns as :mod:`coopsteer.sim.log` declares them.
:func:`export_log` writes our logs as MCAP, ROS 2 bag or CSV (:mod:`.writers`), and
:func:`replay` runs the estimator and an assist's decisions open loop on a recorded drive.
"""

from coopsteer.logs.importer import ImportedLog, import_log, read_any
from coopsteer.logs.mapping import Mapping, load_mapping
from coopsteer.logs.writers import export_log

__all__ = ["ImportedLog", "Mapping", "export_log", "import_log", "load_mapping", "read_any"]
