"""Steering wheel and the driver's arm sharing one angle, Eqs. 1-2 of the paper.

The driver grasps the wheel firmly, so wheel and arm move together:

    (I_str + I_dr) * theta_dd + (b_str + b_dr) * theta_d = tau_msl + tau_das + tau_v     (Eqs. 1 + 2)
    tau_c = tau_msl - I_dr * theta_dd - b_dr * theta_d                                    (Eq. 2)

With no hands on the wheel, tau_msl = 0 and I_dr = b_dr = 0, so tau_c = 0.
"""

from coopsteer._jit import jit


@jit
def wheel_acceleration(theta_dot, tau_msl, tau_das, tau_v, i_str, i_dr, b_str, b_dr):
    """Angular acceleration of wheel + arm [rad/s^2] from Eqs. 1-2 summed.

    Torques in N*m, inertias in kg*m^2, damping in N*m*s/rad, ``theta_dot`` in rad/s.
    """
    return (tau_msl + tau_das + tau_v - (b_str + b_dr) * theta_dot) / (i_str + i_dr)


@jit
def contact_torque(tau_msl, theta_ddot, theta_dot, i_dr, b_dr):
    """Torque between hand and wheel [N*m], Eq. 2: what a torque sensor in the wheel measures."""
    return tau_msl - i_dr * theta_ddot - b_dr * theta_dot


@jit
def integrate_wheel(theta, theta_dot, theta_ddot, dt):
    """Semi-implicit Euler step of the wheel angle [rad] and rate [rad/s] over ``dt`` [s]."""
    theta_dot_new = theta_dot + dt * theta_ddot
    return theta + dt * theta_dot_new, theta_dot_new
