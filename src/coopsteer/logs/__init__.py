"""Logs in and out: foreign logs (MCAP, ROS bags, JOAN, CSV, Parquet) into our schema, ours out.

A mapping file (:mod:`.mapping`) says where each signal is; :func:`import_log` reads it with the
library made for the format (:mod:`.readers`), aligns the signals on one uniform time base
(:mod:`.align`) and names the columns as :mod:`coopsteer.sim.log` declares them.
:func:`export_log` writes our logs as MCAP, ROS 2 bag or CSV (:mod:`.writers`), and
:func:`replay` runs the estimator and an assist's decisions open loop on a recorded drive.
The names are imported on first use, so registering the commands loads no heavy library.
"""

from importlib import import_module

#: public name -> the module that defines it
_LAZY = {
    "ImportedLog": "coopsteer.logs.importer",
    "import_log": "coopsteer.logs.importer",
    "read_any": "coopsteer.logs.importer",
    "Mapping": "coopsteer.logs.mapping",
    "load_mapping": "coopsteer.logs.mapping",
    "export_log": "coopsteer.logs.writers",
    "replay": "coopsteer.logs.replay",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    """Import a public name's module when the name is first used."""
    if name not in _LAZY:
        raise AttributeError(f"module 'coopsteer.logs' has no attribute {name!r}")
    value = getattr(import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
