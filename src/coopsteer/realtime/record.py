"""The real-time layer's only reads of the simulation's records (``trial.params``, ``trial.state``).

The closed-loop step keeps its parameters and state in structured NumPy records; the real-time
loop, the views and the live dashboard need only a few of their fields. Every such read is here,
so that a change of the records' field names touches this one module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from coopsteer.codes import HandSource


@dataclass(frozen=True)
class TrialConstants:
    """The fixed numbers of a trial that the real-time loop and the views need (SI units)."""

    dt_s: float
    log_every: int
    max_steps: int
    lane_width_m: float
    side: float  # +1 traffic keeps left (the paper), -1 right
    n_lanes: int
    speed_mps: float
    visibility_m: float


def trial_constants(trial) -> TrialConstants:
    """The :class:`TrialConstants` of ``trial`` (read from its parameter record)."""
    p = trial.params[0]
    return TrialConstants(
        dt_s=float(p["dt"]),
        log_every=int(p["log_every"]),
        max_steps=int(p["max_steps"]),
        lane_width_m=float(p["lane_width"]),
        side=float(p["side"]),
        n_lanes=int(p["n_lanes"]),
        speed_mps=float(p["speed_mps"]),
        visibility_m=float(p["visibility"]),
    )


def step_arrays(trial) -> tuple:
    """The arrays :func:`coopsteer.sim.run.advance` takes, in its order (after ``state``)."""
    return trial.params, trial.traffic, trial.rings, trial.delay, trial.noise, trial.sensor


def motor_request(s) -> float:
    """The motor torque the step asks for: assist plus the vehicle's feel, ``tau_das + tau_v`` [N*m]."""
    return s["tau_das"] + s["tau_v"]


def set_motor(s, tau_nm: float) -> None:
    """Store the limited motor command in the state (it is logged as ``tau_motor``)."""
    s["tau_motor"] = tau_nm


def sim_time(s) -> float:
    """Simulated time of the state [s]."""
    return float(s["t"])


def lateral_m(s) -> float:
    """Lateral position of the CG [m] (ISO 8855: left positive)."""
    return float(s["y"])


def is_done(s) -> bool:
    """The step's own end test: every vehicle passed and the car home for ``settle_s``."""
    return bool(s["done"])


def prepare_for(s, hand_source: int, theta0: float = 0.0) -> None:
    """Initial state for a drive whose hand torque comes from ``hand_source``.

    A person's own reference path is unknown (``y_ref`` NaN); a real wheel starts where it is and its
    muscle torque is unknown (``tau_msl``, ``w_msl`` NaN).
    """
    if hand_source != HandSource.VIRTUAL:
        s["y_ref"] = math.nan
    if hand_source == HandSource.MEASURED_WHEEL:
        s["theta"] = theta0
        s["meas_theta"], s["meas_theta_dot"], s["meas_tau_c"] = theta0, 0.0, 0.0
        s["tau_msl"] = s["w_msl"] = math.nan


def drive_summary(s, hand_source: int) -> dict:
    """What the end state says about a drive (stored beside its log)."""
    out = {
        "completed": bool(s["done"]),
        "duration_s": float(s["t"]),
        "steps": int(s["k"]),
        "collisions": int(s["n_collisions"]),
    }
    if hand_source == HandSource.VIRTUAL:
        out["driver_lane_changes"] = int(s["lane_changes"])
    return out


#: The signals of :func:`live_sample` (the experimenter's traces and overlay).
LIVE_SIGNALS = ("t", "tau_c", "tau_das", "theta", "y", "status", "K", "w_c", "w_das", "target_lane")


def live_sample(s) -> dict:
    """The live signals of a state record as floats (``status`` and ``target_lane`` as ints)."""
    out = {name: float(s[name]) for name in LIVE_SIGNALS}
    out["status"], out["target_lane"] = int(out["status"]), int(out["target_lane"])
    out["hand_tau"] = float(s["hand_tau"])
    out["x"], out["psi"] = float(s["x"]), float(s["psi"])
    return out
