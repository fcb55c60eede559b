"""The real-time loop's reads of the simulation's records (a run context's ``params`` and ``state``).

The closed-loop step keeps its parameters and state in nested structured NumPy records; the
real-time loop and the live dashboard need only a few of their fields. Those reads are here, so
that a change of the records' field names touches this module (and, beyond it, only the devices'
``sense`` writes and the driver's view, which draws from the records directly).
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


def trial_constants(ctx) -> TrialConstants:
    """The :class:`TrialConstants` of a run's context (read from its parameter record)."""
    p = ctx.params[0]
    run, road = p["run"], p["road"]
    return TrialConstants(
        dt_s=float(run["dt_s"]),
        log_every=int(run["log_every"]),
        max_steps=int(run["max_steps"]),
        lane_width_m=float(road["lane_width_m"]),
        side=float(road["side"]),
        n_lanes=int(road["n_lanes"]),
        speed_mps=float(p["vehicle"]["speed_mps"]),
        visibility_m=float(p["scenario"]["visibility_m"]),
    )


def start_context(trial, hand_source: int, theta0: float = 0.0):
    """A fresh context of ``trial`` for a drive whose hand torque comes from ``hand_source``,
    complete at t = 0.

    A person's own lateral reference is unknown (``y_ref`` NaN); a real wheel starts where it is
    (``theta0`` [rad]) and its muscle torque is unknown (``tau_msl``, ``w_msl`` NaN).
    """
    ctx = trial.context()
    s = ctx.state[0]
    if hand_source != HandSource.VIRTUAL:
        s["driver"]["y_ref"] = math.nan
    if hand_source == HandSource.MEASURED_WHEEL:
        s["wheel"]["theta"] = theta0
        s["hand"]["theta"], s["hand"]["theta_dot"], s["hand"]["tau_c"] = theta0, 0.0, 0.0
        s["wheel"]["tau_msl"] = s["estimator"]["w_msl"] = math.nan
    return ctx.begin()


def motor_request(s) -> float:
    """The motor torque the step asks for: assist plus the vehicle's feel, ``tau_das + tau_v`` [N*m]."""
    return s["assist"]["tau_das"] + s["wheel"]["tau_v"]


def set_motor(s, tau_nm: float) -> None:
    """Store the limited motor command in the state (it is logged as ``tau_motor``)."""
    s["hand"]["tau_motor"] = tau_nm


def sim_time(s) -> float:
    """Simulated time of the state [s]."""
    return float(s["run"]["t"])


def lateral_m(s) -> float:
    """Lateral position of the CG [m] (ISO 8855: left positive)."""
    return float(s["vehicle"]["y"])


def is_done(s) -> bool:
    """The step's own end test: every vehicle passed and the car home for ``settle_s``."""
    return bool(s["traffic"]["done"])


def drive_summary(s, hand_source: int) -> dict:
    """What the end state says about a drive (stored beside its log)."""
    out = {
        "completed": bool(s["traffic"]["done"]),
        "duration_s": float(s["run"]["t"]),
        "steps": int(s["run"]["k"]),
        "collisions": int(s["traffic"]["n_collisions"]),
    }
    if hand_source == HandSource.VIRTUAL:
        out["driver_lane_changes"] = int(s["driver"]["lane_changes"])
    return out


#: The live signals of :func:`live_sample` (the experimenter's traces and overlay): name -> (part, field).
LIVE_SIGNALS = {
    "t": ("run", "t"),
    "tau_c": ("wheel", "tau_c"),
    "tau_das": ("assist", "tau_das"),
    "theta": ("wheel", "theta"),
    "y": ("vehicle", "y"),
    "status": ("estimator", "status"),
    "K": ("assist", "K"),
    "w_c": ("estimator", "w_c"),
    "w_das": ("estimator", "w_das"),
    "target_lane": ("assist", "target_lane"),
    "hand_tau": ("hand", "tau"),
}


def live_sample(s) -> dict:
    """The live signals of a state record as floats (``status`` and ``target_lane`` as ints)."""
    out = {name: float(s[part][field]) for name, (part, field) in LIVE_SIGNALS.items()}
    out["status"], out["target_lane"] = int(out["status"]), int(out["target_lane"])
    return out
