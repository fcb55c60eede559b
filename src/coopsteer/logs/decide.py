"""The assist's decisions on recorded signals, sample by sample: the one place replay calls the assist.

Every call into :mod:`coopsteer.estimation` and :mod:`coopsteer.assist` that the replay makes is
in :func:`decide`, with plain floats and arrays, so a change of those functions' signatures is
fixed here alone. The order per sample is the closed loop's (``sim/step.py``): pseudo-work of
the torque the assist is applying (its previous command) -> Table 1 -> gain (Eq. 12) and target
lane (Eqs. 13-14 or Eq. 15) -> the new command (Eq. 11, exact lag, saturated).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from coopsteer._jit import jit
from coopsteer.assist.gain import gain_value
from coopsteer.assist.lane_change import intent_switch
from coopsteer.assist.lkas import limit, lkas_torque, preview_error
from coopsteer.assist.tlc import approaching_marker, tlc_switch
from coopsteer.codes import Condition
from coopsteer.estimation.cooperative import classify, pseudo_power, window_push
from coopsteer.model.road import lane_center, lane_of


@jit
def decide(cond, w_c, ydot, y, psi, n_window, thresholds, gains, lane_geom, out, states):
    """Run the assist open loop over one segment; fills ``states`` (int8, Table 1) and ``out``.

    ``out`` rows: w_das, K, target lane centre y_d, tau_das, tlc.

    ``w_c`` is the contact torque's pseudo-work [N*m^2/s] (Eq. 6, from the recorded torque),
    ``ydot`` [m/s], ``y`` [m], ``psi`` [rad]; ``n_window`` the samples of Delta T.
    ``thresholds`` = (gamma1_sq, gamma2_sq, delta_sq, tlc_threshold_s); ``gains`` = (K0, a, b,
    literal, lag factor exp(-dt/T), preview distance L [m], torque limit [N*m]);
    ``lane_geom`` = (lane width [m], side sign, number of lanes).
    """
    g1, g2, delta_sq, tlc_thr = thresholds[0], thresholds[1], thresholds[2], thresholds[3]
    k0, a, b, literal, lag_a, preview_m, max_tau = (
        gains[0],
        gains[1],
        gains[2],
        gains[3] > 0.5,
        gains[4],
        gains[5],
        gains[6],
    )
    width, side, n_lanes = lane_geom[0], lane_geom[1], int(lane_geom[2])
    rings = np.zeros((1, n_window + 1))
    sample = np.zeros(1)
    pos, count = 0, 0
    lane = lane_of(y[0], width, side, n_lanes)
    latched = False
    tau = 0.0
    for k in range(y.shape[0]):
        sample[0] = pseudo_power(tau, ydot[k])
        pos, count = window_push(rings, pos, count, sample)
        w_das = rings[0, n_window] / count
        state = classify(w_c[k], w_das, g1, g2)
        tlc, beyond = approaching_marker(y[k], ydot[k], width, side, n_lanes)
        if cond == Condition.NONE:
            lane = lane_of(y[k], width, side, n_lanes)
            gain = 0.0
        elif cond == Condition.GAIN_TUNED:
            gain = gain_value(w_das, state, k0, a, b, literal)
            lane, latched = intent_switch(lane, latched, state, gain, k0, delta_sq, ydot[k], side, n_lanes)
        else:
            gain = k0
            lane = tlc_switch(lane, tlc, beyond, tlc_thr)
        if cond != Condition.NONE:
            e_p = preview_error(lane_center(lane, width, side) - y[k], psi[k], preview_m)
            tau = limit(lkas_torque(tau, gain, e_p, lag_a), max_tau)
        states[k] = state
        out[0, k] = w_das
        out[1, k] = gain
        out[2, k] = lane_center(lane, width, side)
        out[3, k] = tau
        out[4, k] = tlc


@numba.njit(nogil=True, error_model="numpy")
def decide_design(update, m, p, s, signals, w_c, n_window, thresholds, lane_geom, out, states):
    """Any design's ``update(m, p, s)`` open loop over one segment; fills ``out`` as :func:`decide`.

    ``m``, ``p``, ``s`` are the measurement record and the design's own records (1-element
    arrays); ``signals`` rows: t, y, ydot, psi, theta, theta_dot, yaw rate, tau_c, speed;
    ``thresholds`` = (gamma1_sq, gamma2_sq, torque limit [N*m]). Not cached on disk: it is
    compiled for each design it is given.
    """
    me = m[0]
    g1, g2, max_tau = thresholds[0], thresholds[1], thresholds[2]
    width, side, n_lanes = lane_geom[0], lane_geom[1], int(lane_geom[2])
    rings = np.zeros((1, n_window + 1))
    sample = np.zeros(1)
    pos, count = 0, 0
    n = signals.shape[1]
    dt = (signals[0, n - 1] - signals[0, 0]) / max(n - 1, 1)
    target = lane_of(signals[1, 0], width, side, n_lanes)
    tau = 0.0
    for k in range(n):
        sample[0] = pseudo_power(tau, signals[2, k])
        pos, count = window_push(rings, pos, count, sample)
        w_das = rings[0, n_window] / count
        me.t, me.dt_s = signals[0, k], dt
        me.y, me.ydot, me.psi, me.theta = signals[1, k], signals[2, k], signals[3, k], signals[4, k]
        me.theta_dot, me.yaw_rate, me.tau_c, me.speed_mps = (
            signals[5, k],
            signals[6, k],
            signals[7, k],
            signals[8, k],
        )
        me.lane_width_m, me.side, me.n_lanes = width, side, n_lanes
        me.lane = lane_of(me.y, width, side, n_lanes)
        me.target_lane, me.tau_das, me.w_c, me.w_das = target, tau, w_c[k], w_das
        me.status = classify(w_c[k], w_das, g1, g2)
        cmd, gain, target, _ = update(me, p[0], s[0])
        tau = limit(cmd, max_tau) if math.isfinite(cmd) else 0.0
        states[k] = me.status
        out[0, k] = w_das
        out[1, k] = gain
        out[2, k] = lane_center(target, width, side)
        out[3, k] = tau
        out[4, k] = approaching_marker(me.y, me.ydot, width, side, n_lanes)[0]
