"""Preview lane-keeping torque with a first-order lag, Eq. 11 (after Kondo's preview model).

    T * d(tau_das)/dt + tau_das = K(t) * e_p,      e_p = e - L * psi,   L = V * t_p

``e_p`` is the lateral error at the preview point (the paper's ``L*phi + e`` written with
the ISO heading sign). K acts inside the lag, so a change of K never steps the torque.
Discretised exactly for a zero-order-held input: tau[k+1] = a tau[k] + (1 - a) K e_p,
a = exp(-dt / T) (:func:`coopsteer.model.lag.decay_factor`), so the step response
equals K e_p (1 - exp(-t/T)) at every sample.
"""

from coopsteer._jit import jit


@jit
def preview_error(e, psi, preview_distance_m):
    """Lateral error at the preview point [m]: e - L * psi (small-angle preview, Eq. 11)."""
    return e - preview_distance_m * psi


@jit
def lkas_torque(tau_prev, gain, e_p, a):
    """One exact step of Eq. 11 [N*m]: a * tau_prev + (1 - a) * K * e_p."""
    return a * tau_prev + (1.0 - a) * gain * e_p


@jit
def limit(value, bound):
    """``value`` clipped to [-bound, bound]."""
    return min(max(value, -bound), bound)
