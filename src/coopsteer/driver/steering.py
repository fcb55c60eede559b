"""Operational layer: anticipatory and compensatory steering, lane wander, satisficing.

Two channels, in the spirit of the two-point model (Salvucci & Gray 2004) and the LAMIH model
(Saleh, Mars & Sentouh): an anticipatory (feed-forward) channel steers the curvature of the
driver's own planned path, and a compensatory channel is Kondo's (1958) first-order preview
law, as Eq. 11 of the paper uses for the assist — aim at a point ``t_p`` ahead and command the
angle that puts the vehicle there on a circular arc:

    theta_cmd = G_s (L + K_us V^2) [ f a_ref(t + lead) / V^2  +  g 2 (e_prev + I) / (V t_p)^2 ],
    e_prev = S((y_aim + v_ref t_p) - (y + ydot t_p)),    dI/dt = S(y_aim - y) / T_i.

``lead`` = delay + activation (the driver anticipates its own lags); ``y`` and ``ydot`` are
perceived with a delay ``delay_s`` (about 0.2 s) and the plan is taken at t - delay so that it
lines up with them; ``T_i`` is ``integral_s`` (the k_I term of the two-point model: it lets a
person overcome a persistent opposing torque). The aim is the plan plus lane wander, a
second-order Gauss-Markov offset (an Ornstein-Uhlenbeck process through a lag of the same time
constant ``wander_tau_s``, so the path is smooth) of standard deviation ``wander_m``. ``S`` is
the satisficing dead zone (Boer 1999; Summala 2007, :func:`satisficed`) of half-width
``tolerance_m``: within it the assist, not the driver, centres the car; in an active lane change
the band closes (scaled by 1 - the co-contraction level of the neuromuscular layer). This layer
runs at the driver's update rate (100 Hz); the neuromuscular layer at the step rate.
"""

import math

from coopsteer._jit import jit
from coopsteer.model.lag import decay_factor


@jit
def ou_step(value, a, b, normal):
    """Exact step of an Ornstein-Uhlenbeck process: a * value + b * normal (see :func:`ou_factors`)."""
    return a * value + b * normal


def ou_factors(tau_s: float, sigma: float, dt: float) -> tuple[float, float]:
    """Step factors ``(a, b)`` of an OU process of time constant ``tau_s`` [s] and stationary std
    ``sigma`` sampled every ``dt`` [s]: a = exp(-dt / tau), b = sigma sqrt(1 - a^2). Computed once
    per trial, not per step."""
    a = decay_factor(dt, tau_s)
    return a, sigma * math.sqrt(1.0 - a * a)


@jit
def satisficed(error, tolerance):
    """The part of a preview error [m] a satisficing driver corrects: e - tol * tanh(e / tol).

    A soft dead zone: errors well inside the tolerance are hardly corrected (slope 0 at 0),
    errors well beyond it fully (slope 1), with no step in between.
    """
    if tolerance <= 0.0:
        return error
    return error - tolerance * math.tanh(error / tolerance)


@jit
def compensatory_angle(e_prev, integral, p):
    """Compensatory channel [rad wheel angle]: Kondo's preview law with integral action.

    ``e_prev`` is the (satisficed) preview error [m], ``integral`` the accumulated lateral
    error [m] (the k_I term of Salvucci & Gray's two-point model); ``p`` (``p.driver``) holds
    the participant's gain on Kondo's circular-arc law theta = G_s (L + K_us V^2) 2 e / (V t_p)^2
    as ``steer_angle_gain`` = g G_s (L + K_us V^2) and the preview reach ``reach_m`` = V t_p.
    """
    return p.steer_angle_gain * 2.0 * (e_prev + integral) / (p.reach_m * p.reach_m)


@jit
def boundary_tolerance(tolerance, y, ydot, center, half_width, boundary_tlc_s):
    """Satisficing band [m] that closes near the lane boundary (Godthelp 1986): drivers correct
    when the time to line crossing of the lane they keep falls, not at a fixed error.

    ``tolerance * min(1, TLC / boundary_tlc_s)``, with TLC [s] the perceived time for the CG to
    reach the boundary ``center +- half_width`` it moves towards (``inf`` when not moving).
    """
    if ydot == 0.0:
        return tolerance
    edge = center + half_width if ydot > 0.0 else center - half_width
    tlc = max(0.0, (edge - y) / ydot)
    return tolerance * min(1.0, tlc / boundary_tlc_s)


@jit
def integrate_error(integral, error, integral_s, dt, bound):
    """Integral of the lateral error [m]: integral + dt * error / T_i, clipped to +-bound (anti-windup)."""
    return min(max(integral + dt * error / integral_s, -bound), bound)


@jit
def feedforward_angle(accel_ref, p):
    """Anticipatory channel [rad wheel angle]: the angle giving lateral acceleration ``accel_ref``.

    On the steady single-track model delta = (L + K_us V^2) a / V^2, and theta = G_s delta;
    ``p`` (``p.driver``) holds the driver's model of the car, ``angle_per_curvature_rad_m`` =
    G_s (L + K_us V^2) and ``speed_sq`` = V^2.
    """
    return p.angle_per_curvature_rad_m * accel_ref / p.speed_sq


@jit
def smooth_wander(raw, wander, a, b, normal):
    """One step of the second-order Gauss-Markov lane wander; returns ``(raw, wander)`` [m].

    ``raw`` is an OU process of std sqrt(2) sigma (factors ``a, b`` from
    ``ou_factors(tau, sqrt(2) sigma, dt)``); ``wander`` its exact first-order lag with the same
    time constant, whose stationary std is then ``sigma``.
    """
    raw = ou_step(raw, a, b, normal)
    return raw, raw + (wander - raw) * a
