"""The one closed-loop step, in the order of Fig. 1 of the paper.

traffic and the driver's perception at t -> driver muscle torque -> cooperative-status
update -> assist gain, target lane, assist torque -> steering wheel and arm integrate ->
vehicle integrates. Offline runs, batches, sweeps and the real-time loop all call
:func:`step`; only the clock and the source of the hand torque differ (``p.hand_source``).

``s`` is the state record and ``p`` the params record of :mod:`coopsteer.sim.params`;
``traffic`` the other vehicles (:data:`coopsteer.scenario.traffic.TRAFFIC_DTYPE`);
``rings`` (3 x N) the pseudo-work windows of tau_c, tau_das, tau_msl; ``delay`` the driver's
perception delay line; ``noise`` standard normals at the driver rate (wander, motor);
``sensor`` standard normals at the step rate for measurement noise (or an empty array).
"""

import math

from coopsteer._jit import jit, jit_inline
from coopsteer.assist import CONDITION_CODES
from coopsteer.assist.gain import gain_value
from coopsteer.assist.lane_change import intent_switch
from coopsteer.assist.lkas import limit, lkas_torque, preview_error
from coopsteer.assist.tlc import approaching_marker, tlc_switch
from coopsteer.driver.neuromuscular import activation, arm_stiffness, muscle_torque
from coopsteer.driver.steering import (
    compensatory_angle,
    feedforward_angle,
    integrate_error,
    ou_step,
    satisficed,
    smooth_wander,
)
from coopsteer.driver.tactical import CHANGE, KEEP, blend, may_return, reference_at, wants_to_overtake
from coopsteer.estimation.cooperative import classify, pseudo_power, window_push
from coopsteer.model.road import lane_center, lane_of
from coopsteer.model.steering import contact_torque, integrate_wheel, wheel_acceleration
from coopsteer.model.vehicle import aligning_torque, integrate_vehicle, tyre_forces
from coopsteer.scenario.traffic import HOST_LENGTH_M, VEHICLE_WIDTH_M, vehicle_x
from coopsteer.sim.params import HAND_TORQUE, MEASURED_WHEEL, VIRTUAL

NONE, GAIN_TUNED, TLC = (CONDITION_CODES[c] for c in ("none", "gain_tuned", "tlc"))
PASSED_MARGIN_M = 10.0


@jit
def perceive_traffic(s, p, traffic):
    """Gaps to the other vehicles at time t, collisions, and whether the scenario is done.

    Done (``s.done = 1``): every vehicle is more than ``PASSED_MARGIN_M`` behind, and the host has
    been home — back in the travel lane — for ``p.settle_s``.
    """
    host_lane = lane_of(s.y, p.lane_width, p.side, p.n_lanes)
    back_lane = s.drv_lane - 1
    s.gap_ahead = math.nan
    s.gap_beside = math.nan
    s.drv_gap = math.nan
    s.drv_closing = 0.0
    s.ret_behind = math.inf
    s.ret_ahead = math.inf
    s.collision = 0
    last_dx = -math.inf
    for i in range(traffic.shape[0]):
        ov = traffic[i]
        dx = vehicle_x(traffic, i, s.t, s.x) - s.x
        last_dx = max(last_dx, dx)
        if abs(dx) >= p.visibility:  # out of sight: neither seen nor touching
            continue
        if abs(s.y - lane_center(ov.lane, p.lane_width, p.side)) < VEHICLE_WIDTH_M and abs(dx) < 0.5 * (
            HOST_LENGTH_M + ov.length
        ):
            s.collision = 1
        if ov.lane == host_lane and dx > 0.0 and not dx >= s.gap_ahead:
            s.gap_ahead = dx
        if abs(ov.lane - host_lane) == 1 and not abs(dx) >= abs(s.gap_beside):
            s.gap_beside = dx
        if ov.lane == s.drv_lane and dx > 0.0 and not dx >= s.drv_gap:
            s.drv_gap = dx
            s.drv_closing = p.speed_mps - ov.speed
        if ov.lane == back_lane:
            if dx <= 0.0:
                s.ret_behind = min(s.ret_behind, -dx)
            else:
                s.ret_ahead = min(s.ret_ahead, dx)
    s.n_collisions += s.collision
    # home: the virtual driver has finished its manoeuvres; a person's vehicle is in the travel lane
    home = (s.mode == KEEP and s.drv_lane == 0) if p.hand_source == VIRTUAL else host_lane == 0
    if home and last_dx < -PASSED_MARGIN_M:
        if s.passed_t != s.passed_t:
            s.passed_t = s.t
        if s.t - s.passed_t >= p.settle_s:
            s.done = 1
    else:
        s.passed_t = math.nan


@jit
def start_lane_change(s, p, to_lane, y_seen, ydot_seen):
    """Begin a minimum-jerk lane change from the perceived state to the centre of ``to_lane``."""
    s.mode = CHANGE
    s.lc_t0 = s.t
    s.lc_from = y_seen
    s.lc_v0 = ydot_seen
    s.lc_to = lane_center(to_lane, p.lane_width, p.side)
    s.drv_lane = to_lane
    s.lane_changes += 1


@jit
def driver_decide(s, p, delay, noise):
    """Tactical and operational layers at the driver rate: perception, lane choice, commanded angle."""
    # perception delay line of (y, ydot) at the driver rate
    n = delay.shape[0]
    delay[s.delay_pos, 0] = s.y
    delay[s.delay_pos, 1] = s.ydot
    old = (s.delay_pos + 1) % n if s.tick >= n - 1 else 0
    s.delay_pos = (s.delay_pos + 1) % n
    y_seen, ydot_seen = delay[old, 0], delay[old, 1]
    # tactical layer
    if s.mode == KEEP:
        if s.drv_lane + 1 < p.n_lanes and wants_to_overtake(
            s.drv_gap, s.drv_closing, p.d_start_gap_m, p.d_start_ttc_s
        ):
            start_lane_change(s, p, s.drv_lane + 1, y_seen, ydot_seen)
        elif s.drv_lane > 0 and may_return(s.ret_behind, s.ret_ahead, p.d_return_gap_m, p.d_ahead_clear_m):
            start_lane_change(s, p, s.drv_lane - 1, y_seen, ydot_seen)
    elif s.t >= s.lc_t0 + p.d_lc_duration_s:
        s.mode = KEEP
    # operational layer: the plan where the perceived (delayed) vehicle should be, and ahead
    accel_ahead = 0.0
    if s.mode == CHANGE:
        s.y_ref, _, _ = reference_at(s.t, s.lc_t0, s.lc_from, s.lc_v0, s.lc_to, p.d_lc_duration_s)
        _, _, accel_ahead = reference_at(
            s.t + p.d_lead_s, s.lc_t0, s.lc_from, s.lc_v0, s.lc_to, p.d_lc_duration_s
        )
        y_then, v_then, _ = reference_at(
            s.t - p.d_delay_s, s.lc_t0, s.lc_from, s.lc_v0, s.lc_to, p.d_lc_duration_s
        )
        wander_share = blend(s.t - p.d_delay_s, s.lc_t0, p.d_lc_duration_s)
    else:
        s.y_ref = lane_center(s.drv_lane, p.lane_width, p.side)
        y_then, v_then, wander_share = s.y_ref, 0.0, 1.0
    j = min(s.tick, noise.shape[0] - 1)
    s.wander_raw, s.wander = smooth_wander(s.wander_raw, s.wander, p.d_wander_a, p.d_wander_b, noise[j, 0])
    s.noise_held = ou_step(s.noise_held, p.d_noise_a, p.d_noise_b, noise[j, 1])
    tolerance = p.d_tolerance_m * (1.0 - s.cocontraction)
    y_aim = y_then + wander_share * s.wander
    e_prev = satisficed(y_aim + v_then * p.d_preview_s - (y_seen + ydot_seen * p.d_preview_s), tolerance)
    s.fb_int = integrate_error(
        s.fb_int, satisficed(y_aim - y_seen, tolerance), p.d_integral_s, p.driver_dt, p.lane_width
    )
    s.theta_cmd = p.d_ff_gain * feedforward_angle(accel_ahead, p) + compensatory_angle(
        e_prev, s.fb_int, p.d_gain, p.d_preview_s, p
    )
    s.tick += 1


@jit
def hand_torque(s, p):
    """Driver muscle torque [N*m] this step (neuromuscular layer, or the commanded hand torque)."""
    if p.hand_source == HAND_TORQUE:
        return s.hand_tau
    if p.hand_source == MEASURED_WHEEL:
        return math.nan
    s.theta_act = activation(s.theta_act, s.theta_cmd, p.d_act_a)
    s.noise_act = activation(s.noise_act, s.noise_held, p.d_act_a)
    s.cocontraction = activation(s.cocontraction, 1.0 if s.mode == CHANGE else 0.0, p.d_act_a)
    k_arm = arm_stiffness(p.d_k_arm, p.d_lc_stiffening, s.cocontraction)
    return muscle_torque(s.theta_act, s.theta, p.sat_gradient, p.d_sat_comp, k_arm, s.noise_act)


@jit
def update_status(s, p, rings, sensor):
    """Pseudo-work (Eqs. 6-8) of the measured torques and Table 1, once per step."""
    tau_c, ydot = s.tau_c, s.ydot
    if sensor.shape[0] > 0:
        k = min(s.k, sensor.shape[0] - 1)
        tau_c += p.tau_c_noise * sensor[k, 0]
        ydot += p.ydot_noise * sensor[k, 1]
    msl_known = s.tau_msl == s.tau_msl
    p_msl = pseudo_power(s.tau_msl, ydot) if msl_known else 0.0
    s.w_pos, s.w_count = window_push(
        rings, s.w_pos, s.w_count, (pseudo_power(tau_c, ydot), pseudo_power(s.tau_das, ydot), p_msl)
    )
    n = rings.shape[1] - 1
    inv = 1.0 / s.w_count
    s.w_c = rings[0, n] * inv
    s.w_das = rings[1, n] * inv
    s.w_msl = rings[2, n] * inv if msl_known else math.nan
    s.status = classify(s.w_c, s.w_das, p.gamma1_sq, p.gamma2_sq)
    return ydot


@jit
def assist_update(s, p, ydot_measured):
    """Gain (Eq. 12), target lane (Eqs. 13-15) and assist torque (Eq. 11) for this step."""
    if p.condition == NONE:
        s.target_lane = lane_of(s.y, p.lane_width, p.side, p.n_lanes)
        s.K = 0.0
        s.tau_das = 0.0
    elif p.condition == GAIN_TUNED:
        s.K = gain_value(s.w_das, s.status, p.k0, p.a, p.b, p.literal)
        s.target_lane, s.latched = intent_switch(
            s.target_lane, s.latched, s.status, s.K, p.k0, p.delta_sq, ydot_measured, p.side, p.n_lanes
        )
    else:
        s.K = p.k0
        tlc, beyond = approaching_marker(s.y, s.ydot, p.lane_width, p.side, p.n_lanes)
        s.target_lane = tlc_switch(s.target_lane, tlc, beyond, p.tlc_threshold)
    s.y_d = lane_center(s.target_lane, p.lane_width, p.side)
    s.e = s.y_d - s.y
    if p.condition != NONE:
        e_p = preview_error(s.e, s.psi, p.preview_distance)
        s.tau_das = limit(lkas_torque(s.tau_das, s.K, e_p, p.lag_a), p.max_torque)


@jit
def integrate_wheel_arm(s, p):
    """Eqs. 1-2: wheel and arm accelerate under all torques; the sensor sees tau_c."""
    s.tau_v = aligning_torque(s.f_yf, s.theta_dot, p)
    if p.hand_source == MEASURED_WHEEL:
        s.theta_ddot = (s.meas_theta_dot - s.theta_dot) / p.dt
        s.theta, s.theta_dot, s.tau_c = s.meas_theta, s.meas_theta_dot, s.meas_tau_c
        return
    i_dr = p.d_i_arm if p.hand_source == VIRTUAL else 0.0
    b_dr = p.d_b_arm if p.hand_source == VIRTUAL else 0.0
    s.theta_ddot = wheel_acceleration(
        s.theta_dot, s.tau_msl, s.tau_das, s.tau_v, p.i_str, i_dr, p.b_str, b_dr
    )
    s.tau_c = contact_torque(s.tau_msl, s.theta_ddot, s.theta_dot, i_dr, b_dr)
    s.theta, s.theta_dot = integrate_wheel(s.theta, s.theta_dot, s.theta_ddot, p.dt)


@jit
def integrate_vehicle_state(s, p):
    """Single-track vehicle over one step from the road-wheel angle theta / G_s."""
    f_yf, f_yr = tyre_forces(s.vy, s.r, s.theta / p.steering_ratio, p)
    s.f_yf = f_yf
    s.x, s.y, s.psi, s.vy, s.r, s.ydot = integrate_vehicle(s.x, s.y, s.psi, s.vy, s.r, f_yf, f_yr, p, p.dt)


@jit_inline
def step(s, p, traffic, rings, delay, noise, sensor):
    """Advance the closed loop by one step ``p.dt`` (Fig. 1 of the paper)."""
    # counters instead of an integer division per step
    if s.k == s.next_traffic:  # traffic perception at its own (lower) rate
        s.next_traffic += p.traffic_every
        perceive_traffic(s, p, traffic)
    if s.k == s.next_tick:  # the driver's decisions and steering command
        s.next_tick += p.driver_every
        if p.hand_source == VIRTUAL:
            driver_decide(s, p, delay, noise)
    s.tau_msl = hand_torque(s, p)
    ydot_measured = update_status(s, p, rings, sensor)
    assist_update(s, p, ydot_measured)
    integrate_wheel_arm(s, p)
    integrate_vehicle_state(s, p)
    s.k += 1
    s.t = s.k * p.dt
