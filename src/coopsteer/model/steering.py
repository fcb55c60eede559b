"""Steering wheel and the driver's arm sharing one angle, Eqs. 1-2 of the paper.

The driver grasps the wheel firmly, so wheel and arm move together:

    (I_str + I_dr) * theta_dd + (b_str + b_dr) * theta_d = tau_msl + tau_das + tau_v     (Eqs. 1 + 2)
    tau_c = tau_msl - I_dr * theta_dd - b_dr * theta_d                                    (Eq. 2)

With no hands on the wheel, tau_msl = 0 and I_dr = b_dr = 0, so tau_c = 0.
"""

from coopsteer._jit import jit
from coopsteer.records import record_dtype

#: The wheel's parameter record ``p.wheel``.
PARAMS = (
    ("inertia_kgm2", "f8", "kg*m^2", "I_str: steering wheel and column inertia"),
    ("damping_nms_per_rad", "f8", "N*m*s/rad", "b_str: steering wheel damping"),
)
#: The wheel's state record ``s.wheel``: its angle and the torques that acted on it over the
#: last step — what sensors on the wheel read at this instant.
STATE = (
    ("theta", "f8", "rad", "steering-wheel angle, positive steers left"),
    ("theta_dot", "f8", "rad/s", "steering-wheel angular velocity"),
    ("theta_ddot", "f8", "rad/s^2", "angular acceleration over the last step"),
    ("tau_c", "f8", "N*m", "contact torque between hand and wheel (Eq. 2) over the last step"),
    ("tau_msl", "f8", "N*m", "driver muscle torque over the last step (NaN when not known)"),
    ("tau_das", "f8", "N*m", "assist motor torque over the last step"),
    ("tau_v", "f8", "N*m", "torque from the vehicle over the last step"),
)
PARAMS_DTYPE = record_dtype(PARAMS)
STATE_DTYPE = record_dtype(STATE)


def wheel_params(st) -> dict[str, float]:
    """The values of ``p.wheel`` from the steering settings (``coopsteer.config.SteeringConfig``)."""
    return dict(inertia_kgm2=st.wheel_inertia_kgm2, damping_nms_per_rad=st.wheel_damping_nms_per_rad)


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


@jit
def advance_wheel(s, p, tau_msl, tau_das, tau_v, i_dr, b_dr, dt):
    """Eqs. 1-2 over one step ``dt`` [s] for the wheel state ``s`` (``s.wheel``, params ``p.wheel``).

    The torques [N*m] act over the step; the arm adds inertia ``i_dr`` [kg*m^2] and damping
    ``b_dr`` [N*m*s/rad] (both 0 with no hands). Records them, the acceleration and the contact
    torque a sensor sees, then integrates the angle and rate.
    """
    s.tau_msl, s.tau_das, s.tau_v = tau_msl, tau_das, tau_v
    s.theta_ddot = wheel_acceleration(
        s.theta_dot, tau_msl, tau_das, tau_v, p.inertia_kgm2, i_dr, p.damping_nms_per_rad, b_dr
    )
    s.tau_c = contact_torque(tau_msl, s.theta_ddot, s.theta_dot, i_dr, b_dr)
    s.theta, s.theta_dot = integrate_wheel(s.theta, s.theta_dot, s.theta_ddot, dt)
