"""The exact discretisation of a first-order lag, shared by every lag of the closed loop.

A lag T dx/dt + x = u with u held over a step dt steps exactly as x[k+1] = a x[k] + (1 - a) u,
a = exp(-dt / T): the assist's torque lag (Eq. 11), the driver's activation lag, the lane
wander and motor noise processes.
"""

import math


def decay_factor(dt_s: float, tau_s: float) -> float:
    """The step factor a = exp(-dt / T) of a first-order lag of time constant ``tau_s`` [s]."""
    return math.exp(-dt_s / tau_s)
