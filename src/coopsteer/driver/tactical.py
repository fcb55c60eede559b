"""Tactical layer: keep the travel lane, overtake a slower vehicle ahead, return when clear.

A rule-based overtaking model of the kind used in microscopic traffic simulation (gap
acceptance after Gipps 1986 / Toledo 2007), with the participant's own thresholds:

* in the travel lane, start a lane change to the overtaking lane when a visible vehicle
  ahead (CG gap < visibility, 80 m) is closer than ``start_gap_m`` or reached within
  ``start_ttc_s`` at the current closing speed;
* in the overtaking lane, return when the travel lane is free from ``return_gap_m`` behind
  the host's CG to ``ahead_clear_m`` ahead of it (the overtaken vehicles are far enough
  behind and nothing is beside), so the host never cuts in;
* a lane change is a minimum-jerk reference (Flash & Hogan 1985) of ``lc_duration_s`` from
  the perceived position and lateral velocity to rest at the new lane's centre.
"""

from coopsteer._jit import jit


@jit
def blend(t, t0, duration_s):
    """Minimum-jerk blend 10 s^3 - 15 s^4 + 6 s^5 of s = (t - t0) / duration, clipped to [0, 1].

    Fades the driver's lane wander out of the old lane and into the new one during a change:
    the plan starts at the perceived position, which holds the old wander already.
    """
    x = min(max((t - t0) / duration_s, 0.0), 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


@jit
def reference_at(t, t0, y0, v0, y1, duration_s):
    """The driver's lane-change reference at time ``t``: position [m], velocity [m/s], acceleration [m/s^2].

    The minimum-jerk quintic (Flash & Hogan 1985) from the perceived state at the start
    (position ``y0``, lateral velocity ``v0``, no acceleration) at ``t0`` to rest at ``y1``
    after ``duration_s``. Before ``t0`` it extrapolates the start state; after the end it rests.
    """
    tau = t - t0
    if tau <= 0.0:
        return y0 + v0 * tau, v0, 0.0
    if tau >= duration_s:
        return y1, 0.0, 0.0
    big_t = duration_s
    h = y1 - y0
    a3 = (10.0 * h - 6.0 * v0 * big_t) / big_t**3
    a4 = (-15.0 * h + 8.0 * v0 * big_t) / big_t**4
    a5 = (6.0 * h - 3.0 * v0 * big_t) / big_t**5
    pos = y0 + tau * (v0 + tau * tau * (a3 + tau * (a4 + tau * a5)))
    vel = v0 + tau * tau * (3.0 * a3 + tau * (4.0 * a4 + 5.0 * a5 * tau))
    acc = tau * (6.0 * a3 + tau * (12.0 * a4 + 20.0 * a5 * tau))
    return pos, vel, acc


@jit
def wants_to_overtake(gap_ahead_m, closing_mps, start_gap_m, start_ttc_s):
    """True when a vehicle ahead is close enough, by distance or time-to-reach, to overtake."""
    if gap_ahead_m != gap_ahead_m:  # NaN: nothing visible ahead
        return False
    if gap_ahead_m < start_gap_m:
        return True
    return closing_mps > 0.0 and gap_ahead_m / closing_mps < start_ttc_s


@jit
def may_return(nearest_behind_m, nearest_ahead_m, return_gap_m, ahead_clear_m):
    """True when the travel lane is free from ``return_gap_m`` behind to ``ahead_clear_m`` ahead.

    Arguments are the distances [m] to the nearest travel-lane vehicle behind and ahead of
    the host's CG (``inf`` when there is none within sight).
    """
    return nearest_behind_m > return_gap_m and nearest_ahead_m > ahead_clear_m
