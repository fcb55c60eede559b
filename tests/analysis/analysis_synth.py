"""Synthetic trial logs with known lane changes, for the analysis tests.

A lane change is a quintic y(t) (zero lateral velocity and acceleration at both ends), from ``t0`` over
``T`` seconds by ``dy`` metres. The wheel angle is proportional to the lateral acceleration (the kinematic
steady-state relation of a vehicle at constant speed), scaled so that its peak is ``theta_max_deg``; so the
steering starts exactly at ``t0`` and is settled again exactly at ``t0 + T``. Between the ends θ̇ changes
sign exactly twice (at s = 1/2 ∓ √3/6 of the manoeuvre).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: Peak of the normalised quintic acceleration 60 s - 180 s^2 + 120 s^3 on [0, 1] (at s = 1/2 - sqrt(3)/6).
_PEAK = 10.0 * np.sqrt(3.0) / 3.0


def quintic(t: np.ndarray, t0: float, T: float, dy: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position [m], velocity [m/s] and acceleration [m/s^2] of a quintic lane change."""
    s = np.clip((t - t0) / T, 0.0, 1.0)
    inside = (t > t0) & (t < t0 + T)
    y = dy * (10 * s**3 - 15 * s**4 + 6 * s**5)
    yd = np.where(inside, dy / T * (30 * s**2 - 60 * s**3 + 30 * s**4), 0.0)
    ydd = np.where(inside, dy / T**2 * (60 * s - 180 * s**2 + 120 * s**3), 0.0)
    return y, yd, ydd


def lane_change_log(
    dt: float = 0.01,
    duration_s: float = 40.0,
    changes=((10.0, 5.0, -3.0), (25.0, 5.0, 3.0)),
    theta_max_deg: float = 10.0,
    y0: float = 0.0,
) -> pd.DataFrame:
    """A log with the given quintic lane changes ``(t0, T, dy)``; other columns are zero / neutral."""
    t = np.arange(int(round(duration_s / dt))) * dt
    y = np.full_like(t, y0)
    yd = np.zeros_like(t)
    theta = np.zeros_like(t)
    for t0, T, dy in changes:
        a, b, c = quintic(t, t0, T, dy)
        y += a
        yd += b
        theta += c * T**2 / (abs(dy) * _PEAK) * np.deg2rad(theta_max_deg)
    return pd.DataFrame(
        {
            "t": t,
            "y": y,
            "ydot": yd,
            "theta": theta,
            "theta_dot": np.gradient(theta, dt),
            "tau_c": np.zeros_like(t),
        }
    )


def mirrored(frame: pd.DataFrame) -> pd.DataFrame:
    """The same trial driven on the mirrored road (right-hand traffic): every lateral quantity negated."""
    out = frame.copy()
    for name in ("y", "ydot", "theta", "theta_dot", "tau_c", "tau_das", "y_d"):
        if name in out.columns:
            out[name] = -out[name]
    return out
