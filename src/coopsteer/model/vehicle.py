"""Linear single-track (bicycle) vehicle at constant speed, with self-aligning torque.

Body-frame lateral velocity ``vy`` [m/s] and yaw rate ``r`` [rad/s]:

    m (vy_dot + V r) = F_yf + F_yr
    I_z r_dot        = l_f F_yf - l_r F_yr
    alpha_f = delta - (vy + l_f r) / V,   alpha_r = -(vy - l_r r) / V,   F = C * alpha

Road frame (ISO 8855, y to the left): x_dot = V cos psi - vy sin psi, y_dot = V sin psi + vy cos psi.
The torque the vehicle puts on the wheel (SPEC.md §3) is
``tau_v = -trail * F_yf / G_s * eta_feel - b_v * theta_dot``.
The optional saturating tyre limits each axle force to mu * (its static load) with a tanh,
keeping the linear slope at small slip angles.
"""

import math

from coopsteer._jit import jit

GRAVITY_MPS2 = 9.81


@jit
def axle_force(stiffness, alpha, saturating, f_max):
    """Lateral axle force [N] at slip angle ``alpha`` [rad]; linear, or tanh-saturating at ``f_max``."""
    if saturating:
        return f_max * math.tanh(stiffness * alpha / f_max)
    return stiffness * alpha


@jit
def tyre_forces(vy, r, delta, p):
    """Front and rear axle lateral forces [N] for road-wheel angle ``delta`` [rad].

    ``p`` holds ``inv_speed`` (1 / V), ``lf_m, lr_m, cf, cr, saturating, fyf_max, fyr_max``.
    """
    alpha_f = delta - (vy + p.lf_m * r) * p.inv_speed
    alpha_r = -(vy - p.lr_m * r) * p.inv_speed
    return (
        axle_force(p.cf, alpha_f, p.saturating, p.fyf_max),
        axle_force(p.cr, alpha_r, p.saturating, p.fyr_max),
    )


@jit
def aligning_torque(f_yf, theta_dot, p):
    """Torque from the vehicle on the steering wheel [N*m], tau_v of Eq. 1.

    Aligning moment ``trail * F_yf`` brought through the steering ratio, scaled by the
    steering-feel factor (``p.aligning_gain`` = trail * eta / G_s, computed once per trial), plus
    simulator viscosity ``b_v * theta_dot``.
    """
    return -p.aligning_gain * f_yf - p.viscosity * theta_dot


@jit
def lateral_velocity(psi, vy, speed_mps):
    """Road-frame lateral velocity of the CG [m/s]: V sin psi + vy cos psi."""
    return speed_mps * math.sin(psi) + vy * math.cos(psi)


@jit
def integrate_vehicle(x, y, psi, vy, r, f_yf, f_yr, p, dt):
    """Semi-implicit Euler step of the single-track model over ``dt`` [s].

    Returns the new ``(x, y, psi, vy, r, ydot)``, ``ydot`` the new road-frame lateral velocity;
    velocities are updated first and the new ones move the pose, which keeps the steady state
    of the continuous model exactly.
    """
    v = p.speed_mps
    vy_new = vy + dt * ((f_yf + f_yr) * p.inv_mass - v * r)
    r_new = r + dt * (p.lf_m * f_yf - p.lr_m * f_yr) * p.inv_yaw_inertia
    psi_new = psi + dt * r_new
    c, s = math.cos(psi_new), math.sin(psi_new)
    ydot = v * s + vy_new * c
    return x + dt * (v * c - vy_new * s), y + dt * ydot, psi_new, vy_new, r_new, ydot


def understeer_gradient(mass_kg, lf_m, lr_m, cf, cr):
    """Understeer gradient K_us [rad/(m/s^2)] = m/L * (l_r/C_f - l_f/C_r)."""
    return mass_kg / (lf_m + lr_m) * (lr_m / cf - lf_m / cr)


def steady_yaw_rate_gain(speed_mps, mass_kg, lf_m, lr_m, cf, cr):
    """Closed-form steady-state yaw-rate gain r/delta [1/s] = V / (L + K_us V^2)."""
    k_us = understeer_gradient(mass_kg, lf_m, lr_m, cf, cr)
    return speed_mps / (lf_m + lr_m + k_us * speed_mps**2)
