"""Small synthetic study folders: a manifest, metrics.csv with chosen condition means, and one log per
trial whose lane changes carry a chosen status sequence and target-switch time."""

import json

import numpy as np
import pandas as pd

from coopsteer.config import CONDITIONS
from coopsteer.sim.log import NAMES, write_parquet
from tests.analysis.analysis_synth import lane_change_log

CHANGES = ((10.0, 5.0, -3.0), (25.0, 5.0, 3.0))  # to the overtaking lane and back; crossings at 12.5, 27.5 s
GOOD = ((0.0, 1), (0.5, 2), (2.5, 4), (3.2, 3), (4.0, 1))  # (time from the start, state): I-II-IV-III-I
COUNTER = ((0.0, 2), (1.5, 1), (2.5, 3), (3.2, 4), (4.0, 1))  # II-I-III-IV-I
PAPER_LIKE = {
    "rms_e": (0.345, 0.216, 0.114),
    "rms_tau_c": (0.56, 0.55, 0.52),
    "max_abs_tau_c": (1.4, 1.5, 1.5),
}
BASE = {"srr": (1.0, 0.9, 0.95), "max_abs_theta": (10.4, 11.3, 12.1), "tau_das_peak_rate": (0.0, 3.0, 8.0)}


def _log(states, switch_after_cross_s: float | None) -> pd.DataFrame:
    """Two lane changes with the status runs ``states``; the target switches ``switch_after_cross_s``
    after each marker crossing, or never (``None``)."""
    frame = lane_change_log(changes=CHANGES)
    t = frame["t"].to_numpy()
    state = np.ones(t.size, dtype=np.int8)
    y_d = np.zeros(t.size)
    for t0, T, dy in CHANGES:
        for start, value in states:
            state[t >= t0 + start] = value
        if switch_after_cross_s is not None:
            y_d[t >= t0 + T / 2 + switch_after_cross_s] = -3.0 if dy < 0 else 0.0
    frame["state"] = state
    frame["y_d"] = y_d
    frame["tau_das"] = 0.0
    for name in NAMES:  # every schema column, so the report's figures can draw the log
        if name not in frame:
            frame[name] = 0.0
    return frame


def make_study(folder, metrics: dict, states=GOOD, switch=None, n=6, seed=3):
    """A study folder: manifest, metrics.csv with ``metrics`` per condition plus noise, one log per trial."""
    switch = switch or {"gain_tuned": -1.0, "tlc": -1.0}
    rng = np.random.default_rng(seed)
    (folder / "logs").mkdir(parents=True)
    (folder / "manifest.json").write_text(json.dumps({"seed": seed, "settings": {"road": {}}}))
    rows = []
    for i in range(n):
        person = f"P{i + 1:02d}"
        level = rng.normal(1.0, 0.15)
        for c, cond in enumerate(CONDITIONS):
            log = f"logs/A-{person}-{cond}.parquet"
            offset = switch.get(cond)
            meta = {"settings": {"road": {}}, "scenario": "A", "participant": person, "condition": cond}
            write_parquet(_log(states, offset), folder / log, meta)
            values = {m: v[c] * level * rng.normal(1.0, 0.05) for m, v in metrics.items()}
            rows.append({"scenario": "A", "participant": person, "condition": cond, "log": log, **values})
    pd.DataFrame(rows).to_csv(folder / "metrics.csv", index=False)
    return folder
