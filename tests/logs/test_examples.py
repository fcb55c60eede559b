"""examples/: the script makes the committed example logs, each under 1 MB, readable without a mapping.

The committed files are compared by layout (columns, rows, a lane change), not by value: a change
to the driver model changes the simulated values, and the files are regenerated with the script.
"""

import importlib.util
from pathlib import Path

import pandas as pd

from coopsteer.logs import import_log

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def load_script():
    spec = importlib.util.spec_from_file_location("make_example_logs", EXAMPLES / "make_example_logs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def size(path: Path) -> int:
    return sum(p.stat().st_size for p in ([path] if path.is_file() else path.rglob("*")))


def test_the_script_makes_the_committed_example_logs(tmp_path):
    made = load_script().make(tmp_path)
    for path in made:
        assert size(path) < 1_000_000, path
        committed = EXAMPLES / "data" / path.name
        assert committed.exists(), f"{committed} missing: run examples/make_example_logs.py"
        fresh, stored = import_log(path), import_log(committed)
        assert list(fresh.frame.columns) == list(stored.frame.columns)
        assert len(fresh.frame) == len(stored.frame)
        pd.testing.assert_series_equal(fresh.frame["t"], stored.frame["t"])
        assert stored.meta["condition"] == "gain_tuned"
        assert stored.frame["y_d"].nunique() == 2  # the example holds a lane change
