"""Sanity checks on a log that warn where a value is possible but implausible.

A log that passes :func:`~coopsteer.analysis.metrics.metrics` can still be scored wrongly: time in
milliseconds, a wheel angle in degrees, a road described with the wrong traffic side or lane width.
:func:`sanity_warnings` names each such sign in one line, so the user can fix the log or the
options (``--traffic-side``, ``--lane-width``, ``--time-unit``) before trusting the numbers.
The thresholds are in ``docs/metrics.md``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: A sample step longer than this [s] looks like a time column in milliseconds.
LONGEST_STEP_S = 0.5
#: A wheel angle beyond this [rad] (one full turn) is implausible for lane keeping.
LARGEST_THETA_RAD = 2 * np.pi
#: A lateral position more than this many lane widths from the travel-lane centre is off the road.
OFF_ROAD_LANES = 2.5
#: A lane change shorter than this [s] is implausible (a person takes 3-7 s).
SHORTEST_LANE_CHANGE_S = 1.0
#: A lane change longer than this [s] is implausible; often the time is not in seconds.
LONGEST_LANE_CHANGE_S = 30.0


def sanity_warnings(frame: pd.DataFrame, scores: pd.Series, lane_width_m: float) -> list[str]:
    """One line per implausible sign in a scored log (empty when it looks right).

    Parameters
    ----------
    frame : pandas.DataFrame
        The log (columns of :data:`coopsteer.sim.log.COLUMNS`, SI units).
    scores : pandas.Series
        Its row of :func:`~coopsteer.analysis.metrics.metrics`.
    lane_width_m : float
        The lane width the log was scored with [m].

    Returns
    -------
    list of str
        Warnings, each naming the value, why it is implausible and what to check.
    """
    out = []
    t = frame["t"].to_numpy(dtype=float)
    step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    if step > LONGEST_STEP_S:
        out.append(f"the sample step is {step:.4g} s; if t is in milliseconds, pass --time-unit ms")
    theta = np.abs(frame["theta"].to_numpy(dtype=float))
    if theta.size and np.nanmax(theta) > LARGEST_THETA_RAD:
        out.append(
            f"the wheel angle reaches {np.degrees(np.nanmax(theta)):.0f} deg (more than a full turn); "
            "theta must be in radians"
        )
    y = np.abs(frame["y"].to_numpy(dtype=float))
    if y.size and np.nanmax(y) > OFF_ROAD_LANES * lane_width_m:
        out.append(
            f"|y| reaches {np.nanmax(y):.3g} m, {OFF_ROAD_LANES} lanes from the travel-lane centre; "
            "y must be in metres from the travel-lane centre (check --lane-width)"
        )
    out += _lane_change_warnings(scores)
    return out


def _lane_change_warnings(scores: pd.Series) -> list[str]:
    n = scores.get("n_lane_changes")
    if n is not None and np.isfinite(n) and n == 0:
        return [
            "no lane change found; if the vehicle changed lanes, check --traffic-side "
            "(left: overtaking lane at y = -lane width) and --lane-width"
        ]
    duration = scores.get("lc_duration")
    if duration is None or not np.isfinite(duration):
        return []
    if duration > LONGEST_LANE_CHANGE_S:
        return [f"lane changes last {duration:.4g} s on average; is t in seconds? (--time-unit ms)"]
    if duration < SHORTEST_LANE_CHANGE_S:
        return [f"lane changes last {duration:.3g} s on average, faster than a person steers; check t"]
    return []
