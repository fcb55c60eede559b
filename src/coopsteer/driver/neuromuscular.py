"""Neuromuscular layer: activation lag, arm stiffness about the desired angle, motor noise.

After the arm models of Pick & Cole (2008) and Abbink & Mulder (2009), reduced to one DOF:
the commanded angle passes an activation lag ``activation_s`` (about 0.1 s); the muscle
torque is a learned feed-forward that holds the wheel against the aligning torque the
driver expects (internal model, ``sat_comp`` x the steady aligning-torque gradient), plus
a stiffness ``k_arm`` about the desired angle, plus band-limited motor noise. The arm's
inertia and damping (I_dr, b_dr) are part of the plant, Eq. 2. Because the stiffness is
finite, the assist torque moves the wheel and a resisting driver produces State II.
"""

import math

from coopsteer._jit import jit


@jit
def activation(theta_act, theta_cmd, activation_s, dt):
    """Exact first-order lag step of the activated desired angle [rad]."""
    return theta_cmd + (theta_act - theta_cmd) * math.exp(-dt / activation_s)


@jit
def muscle_torque(theta_act, theta, sat_gradient, sat_comp, k_arm, noise):
    """Muscle torque tau_msl [N*m]: feed-forward + stiffness about ``theta_act`` + noise."""
    return sat_comp * sat_gradient * theta_act + k_arm * (theta_act - theta) + noise
