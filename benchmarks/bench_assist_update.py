"""The cost of each built-in design's update alone: ns per call in a compiled loop, outside the step.

Run by hand: ``.venv/bin/python benchmarks/bench_assist_update.py``. Each design's ``update`` runs
two million times on one measurement record whose lateral position and contact torque change
every call; best of five, in ns per update. The closed loop overlaps much of this with the rest
of the step (``bench_assists.py`` measures that).
"""

from __future__ import annotations

import time

import numba
import numpy as np

from coopsteer.assist.library import DESIGNS
from coopsteer.assist.measured import MEASURED_DTYPE
from coopsteer.config import Settings

CALLS = 2_000_000


def records(design, speed_mps: float = 16.7, dt_s: float = 0.001):
    """The design's params (from the default settings) and a zero state, as arrays of one."""
    p = np.zeros(1, design.PARAMS_DTYPE)
    for key, value in design.params(Settings().assist, speed_mps, dt_s).items():
        p[0][key] = value
    return p, np.zeros(1, design.STATE_DTYPE)


def timed_loop(update):
    """A compiled loop of ``n`` calls of ``update``, returning the sum of the torques."""

    @numba.njit
    def loop(m, p, s, n):
        total = 0.0
        for i in range(n):
            m[0].y, m[0].tau_c = 0.001 * (i % 100), 0.01 * (i % 37)
            total += update(m[0], p[0], s[0])[0]
        return total

    return loop


def main() -> None:
    m = np.zeros(1, MEASURED_DTYPE)
    m[0]["dt_s"], m[0]["speed_mps"], m[0]["lane_width_m"], m[0]["side"], m[0]["n_lanes"] = (
        0.001,
        16.7,
        3.0,
        -1,
        2,
    )
    for condition, design in DESIGNS.items():
        p, s = records(design)
        loop = timed_loop(design.update)
        loop(m, p, s, 10)  # compile
        best = np.inf
        for _ in range(5):
            t0 = time.perf_counter()
            loop(m, p, s, CALLS)
            best = min(best, time.perf_counter() - t0)
        print(f"{condition.key:12s} {best / CALLS * 1e9:5.1f} ns per update")


if __name__ == "__main__":
    main()
