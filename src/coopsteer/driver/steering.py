"""Operational layer: a preview steering model with delay and satisficing lane wander.

Kondo's (1958) first-order preview model, as Eq. 11 of the paper uses for the assist:
the driver aims at a point ``t_p`` ahead and commands the steering-wheel angle that puts
the vehicle there on a circular arc,

    theta_cmd = g * G_s * (L + K_us V^2) * 2 * e_prev / (V t_p)^2,
    e_prev = y_aim - (y + ydot * t_p),

from perception delayed by ``delay_s`` (about 0.2 s, Salvucci & Gray 2004; Saleh, Mars &
Sentouh's LAMIH model uses comparable values). The aim ``y_aim`` is the driver's reference
plus a slowly wandering offset: a second-order Gauss-Markov process (an Ornstein-Uhlenbeck
process passed through a first-order lag of the same time constant ``wander_tau_s``, so the
path is smooth) of standard deviation ``wander_m``, the satisficing tolerance within which a
person does not bother to correct (Boer 1999, "satisficing" lane keeping). The operational
layer runs at the driver's update rate (100 Hz); the neuromuscular layer at the step rate.
"""

import math

from coopsteer._jit import jit


@jit
def ou_step(value, tau_s, sigma, dt, normal):
    """Exact step of an Ornstein-Uhlenbeck process with stationary std ``sigma``."""
    a = math.exp(-dt / tau_s)
    return a * value + sigma * math.sqrt(1.0 - a * a) * normal


@jit
def preview_angle(y_aim, y, ydot, preview_s, gain, p):
    """Commanded steering-wheel angle [rad] of Kondo's preview model (see module docstring)."""
    reach = p.speed_mps * preview_s
    e_prev = y_aim - (y + ydot * preview_s)
    return gain * p.steering_ratio * p.curvature_to_delta * 2.0 * e_prev / (reach * reach)


@jit
def smooth_wander(raw, wander, tau_s, sigma, dt, normal):
    """One step of the second-order Gauss-Markov lane wander; returns ``(raw, wander)`` [m].

    ``raw`` is an OU process of std sqrt(2) sigma; ``wander`` its exact first-order lag with
    the same time constant, whose stationary std is then ``sigma``.
    """
    raw = ou_step(raw, tau_s, math.sqrt(2.0) * sigma, dt, normal)
    return raw, raw + (wander - raw) * math.exp(-dt / tau_s)
