"""Static parameters and mutable state of one trial, as named NumPy records for the compiled step.

:func:`pack_params` turns the settings tree, one participant and a scenario into a single
record (``PARAMS_DTYPE``); :func:`initial_state` gives the state record at t = 0. The
compiled code reads fields by name (``p.k0``, ``s.theta``), never by position.
"""

from __future__ import annotations

import math

import numpy as np

from coopsteer.assist import CONDITION_CODES
from coopsteer.assist.gain import GAIN_FORMS
from coopsteer.assist.lkas import lag_factor
from coopsteer.config import Settings
from coopsteer.driver.neuromuscular import activation_factor
from coopsteer.driver.population import Participant
from coopsteer.driver.steering import ou_factors
from coopsteer.estimation.cooperative import window_length
from coopsteer.model.road import side_sign
from coopsteer.model.vehicle import GRAVITY_MPS2, understeer_gradient
from coopsteer.scenario.traffic import Scenario

#: Where the hand torque comes from: the virtual driver, a commanded hand torque (keyboard,
#: mouse), or a real wheel whose angle, rate and contact torque are measured.
VIRTUAL, HAND_TORQUE, MEASURED_WHEEL = 0, 1, 2

_INT_PARAMS = (
    "saturating",
    "n_lanes",
    "n_window",
    "condition",
    "literal",
    "log_every",
    "driver_every",
    "traffic_every",
    "max_steps",
    "hand_source",
    "d_delay_n",
)
_FLOAT_PARAMS = (
    "speed_mps",
    "inv_speed",
    "inv_mass",
    "inv_yaw_inertia",
    "aligning_gain",
    "mass_kg",
    "yaw_inertia",
    "lf_m",
    "lr_m",
    "cf",
    "cr",
    "fyf_max",
    "fyr_max",
    "steering_ratio",
    "trail_m",
    "feel_factor",
    "viscosity",
    "i_str",
    "b_str",
    "curvature_to_delta",
    "sat_gradient",
    "lane_width",
    "side",
    "gamma1_sq",
    "gamma2_sq",
    "tau_c_noise",
    "ydot_noise",
    "k0",
    "a",
    "b",
    "lag_a",
    "preview_distance",
    "delta_sq",
    "tlc_threshold",
    "max_torque",
    "dt",
    "driver_dt",
    "visibility",
    "settle_s",
    "d_act_a",
    "d_delay_s",
    "d_lead_s",
    "d_ff_gain",
    "d_preview_s",
    "d_gain",
    "d_tolerance_m",
    "d_integral_s",
    "d_wander_a",
    "d_wander_b",
    "d_noise_a",
    "d_noise_b",
    "d_k_arm",
    "d_lc_stiffening",
    "d_sat_comp",
    "d_i_arm",
    "d_b_arm",
    "d_lc_duration_s",
    "d_start_gap_m",
    "d_start_ttc_s",
    "d_return_gap_m",
    "d_ahead_clear_m",
)
PARAMS_DTYPE = np.dtype([(n, "i8") for n in _INT_PARAMS] + [(n, "f8") for n in _FLOAT_PARAMS])

_INT_STATE = (
    "k",
    "w_pos",
    "w_count",
    "status",
    "target_lane",
    "latched",
    "mode",
    "drv_lane",
    "tick",
    "next_tick",
    "next_traffic",
    "delay_pos",
    "collision",
    "n_collisions",
    "lane_changes",
    "done",
)
_FLOAT_STATE = (
    "t",
    "x",
    "y",
    "psi",
    "vy",
    "r",
    "ydot",
    "theta",
    "theta_dot",
    "theta_ddot",
    "tau_c",
    "tau_msl",
    "tau_das",
    "tau_v",
    "tau_motor",
    "f_yf",
    "w_c",
    "w_das",
    "w_msl",
    "K",
    "y_d",
    "e",
    "lc_t0",
    "lc_from",
    "lc_v0",
    "lc_to",
    "y_ref",
    "wander_raw",
    "wander",
    "noise_held",
    "noise_act",
    "cocontraction",
    "fb_int",
    "theta_cmd",
    "theta_act",
    "gap_ahead",
    "gap_beside",
    "drv_gap",
    "drv_closing",
    "ret_behind",
    "ret_ahead",
    "passed_t",
    "hand_tau",
    "meas_theta",
    "meas_theta_dot",
    "meas_tau_c",
)
STATE_DTYPE = np.dtype([(n, "i8") for n in _INT_STATE] + [(n, "f8") for n in _FLOAT_STATE])


def sat_gradient(settings: Settings) -> float:
    """Steady-state aligning torque felt at the wheel per wheel angle [N*m/rad].

    tau_v / theta = eta * trail * (m l_r / L) * V^2 / (L + K_us V^2) / G_s^2 on the linear model.
    """
    v = settings.vehicle
    k_us = understeer_gradient(v.mass_kg, v.lf_m, v.lr_m, v.cf_n_per_rad, v.cr_n_per_rad)
    per_delta = v.speed_mps**2 / (v.wheelbase_m + k_us * v.speed_mps**2)
    return v.feel_factor * v.trail_m * v.mass_kg * v.lr_m / v.wheelbase_m * per_delta / v.steering_ratio**2


def pack_params(
    settings: Settings,
    participant: Participant,
    scenario: Scenario,
    hand_source: int = VIRTUAL,
    duration_s: float | None = None,
) -> np.ndarray:
    """One params record (array of length 1) for the compiled step."""
    v, st, rd, es, asst, sim = (
        settings.vehicle,
        settings.steering,
        settings.road,
        settings.estimator,
        settings.assist,
        settings.sim,
    )
    k_us = understeer_gradient(v.mass_kg, v.lf_m, v.lr_m, v.cf_n_per_rad, v.cr_n_per_rad)
    driver_every = max(1, int(round(1.0 / (sim.driver_rate_hz * sim.dt_s))))
    traffic_every = max(1, int(round(1.0 / (sim.traffic_rate_hz * sim.dt_s))))
    driver_dt = driver_every * sim.dt_s
    duration = scenario.max_duration_s if duration_s is None else duration_s
    load_f = v.mass_kg * GRAVITY_MPS2 * v.lr_m / v.wheelbase_m
    pr = participant
    d_delay_n = max(0, int(round(pr.delay_s / driver_dt)))
    wander_a, wander_b = ou_factors(pr.wander_tau_s, math.sqrt(2.0) * pr.wander_m, driver_dt)
    noise_a, noise_b = ou_factors(pr.motor_noise_tau_s, pr.motor_noise_nm, driver_dt)
    values = dict(
        saturating=int(v.tyre == "saturating"),
        n_lanes=rd.n_lanes,
        n_window=window_length(es.window_s, sim.dt_s),
        condition=CONDITION_CODES[asst.condition],
        literal=GAIN_FORMS[asst.gain_form],
        log_every=sim.log_every,
        driver_every=driver_every,
        traffic_every=traffic_every,
        max_steps=int(math.ceil(duration / sim.dt_s)),
        hand_source=hand_source,
        d_delay_n=d_delay_n,
        speed_mps=v.speed_mps,
        inv_speed=1.0 / v.speed_mps,
        inv_mass=1.0 / v.mass_kg,
        inv_yaw_inertia=1.0 / v.yaw_inertia_kgm2,
        aligning_gain=v.trail_m * v.feel_factor / v.steering_ratio,
        mass_kg=v.mass_kg,
        yaw_inertia=v.yaw_inertia_kgm2,
        lf_m=v.lf_m,
        lr_m=v.lr_m,
        cf=v.cf_n_per_rad,
        cr=v.cr_n_per_rad,
        fyf_max=v.friction_coefficient * load_f,
        fyr_max=v.friction_coefficient * (v.mass_kg * GRAVITY_MPS2 - load_f),
        steering_ratio=v.steering_ratio,
        trail_m=v.trail_m,
        feel_factor=v.feel_factor,
        viscosity=v.viscosity_nms_per_rad,
        i_str=st.wheel_inertia_kgm2,
        b_str=st.wheel_damping_nms_per_rad,
        curvature_to_delta=v.wheelbase_m + k_us * v.speed_mps**2,
        sat_gradient=sat_gradient(settings),
        lane_width=rd.lane_width_m,
        side=side_sign(rd.traffic_side),
        gamma1_sq=es.gamma1_sq,
        gamma2_sq=es.gamma2_sq,
        tau_c_noise=es.tau_c_noise_nm,
        ydot_noise=es.ydot_noise_mps,
        k0=asst.k0_nm_per_m,
        a=asst.a,
        b=asst.b,
        lag_a=lag_factor(sim.dt_s, asst.lag_s),
        preview_distance=v.speed_mps * asst.preview_time_s,
        delta_sq=asst.delta_sq,
        tlc_threshold=asst.tlc_threshold_s,
        max_torque=asst.max_torque_nm,
        dt=sim.dt_s,
        driver_dt=driver_dt,
        visibility=scenario.visibility_m,
        settle_s=scenario.settle_s,
        d_preview_s=pr.preview_s,
        d_gain=pr.steer_gain,
        d_tolerance_m=pr.tolerance_m,
        d_integral_s=pr.integral_s,
        d_wander_a=wander_a,
        d_wander_b=wander_b,
        d_noise_a=noise_a,
        d_noise_b=noise_b,
        d_delay_s=d_delay_n * driver_dt,
        d_lead_s=pr.delay_s + pr.activation_s,
        d_ff_gain=pr.ff_gain,
        d_act_a=activation_factor(pr.activation_s, sim.dt_s),
        d_k_arm=pr.k_arm_nm_per_rad,
        d_lc_stiffening=pr.lc_stiffening,
        d_sat_comp=pr.sat_comp,
        d_i_arm=pr.arm_inertia_kgm2,
        d_b_arm=pr.arm_damping_nms_per_rad,
        d_lc_duration_s=pr.lc_duration_s,
        d_start_gap_m=pr.start_gap_m,
        d_start_ttc_s=pr.start_ttc_s,
        d_return_gap_m=pr.return_gap_m,
        d_ahead_clear_m=pr.ahead_clear_m,
    )
    rec = np.zeros(1, dtype=PARAMS_DTYPE)
    for name, value in values.items():
        rec[0][name] = value
    return rec


def initial_state(params: np.ndarray | None = None) -> np.ndarray:
    """The state record at t = 0: centred in the travel lane, wheel straight, nothing felt yet.

    With the trial's ``params``, the gain is the assist's own from the first logged row (K0; 0
    for no assist) rather than 0 until the first step.
    """
    s = np.zeros(1, dtype=STATE_DTYPE)
    if params is not None and params[0]["condition"] != CONDITION_CODES["none"]:
        s[0]["K"] = params[0]["k0"]
    for name in (
        "tau_motor",
        "gap_ahead",
        "gap_beside",
        "drv_gap",
        "passed_t",
        "meas_theta",
        "meas_theta_dot",
        "meas_tau_c",
    ):
        s[0][name] = np.nan
    for name in ("ret_behind", "ret_ahead"):
        s[0][name] = np.inf
    s[0]["status"] = 1
    return s
