"""Tactical layer: keep the travel lane, overtake a slower vehicle ahead, return when clear.

A rule-based overtaking model of the kind used in microscopic traffic simulation (gap
acceptance after Gipps 1986 / Toledo 2007), with the participant's own thresholds:

* in the travel lane, start a lane change to the overtaking lane when a visible vehicle
  ahead (CG gap < visibility, 80 m) is closer than ``start_gap_m`` or reached within
  ``start_ttc_s`` at the current closing speed;
* in the overtaking lane, return when the travel lane is free from ``return_gap_m`` behind
  the host's CG to ``ahead_clear_m`` ahead of it (the overtaken vehicles are far enough
  behind and nothing is beside), so the host never cuts in;
* a lane change is a minimum-jerk reference (Flash & Hogan 1985) of ``lc_duration_s``.
"""

from coopsteer._jit import jit

KEEP, CHANGE = 0, 1


@jit
def min_jerk(s):
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on s in [0, 1] (clipped outside)."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


@jit
def min_jerk_rates(s):
    """First and second derivatives of :func:`min_jerk` with respect to s (0 outside [0, 1])."""
    if s <= 0.0 or s >= 1.0:
        return 0.0, 0.0
    return 30.0 * s * s * (1.0 - s) * (1.0 - s), 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)


@jit
def reference_at(t, t0, y_from, y_to, duration_s):
    """The driver's lateral reference at time ``t`` of a lane change begun at ``t0``.

    Returns position [m], velocity [m/s] and acceleration [m/s^2] of the minimum-jerk path.
    """
    span = y_to - y_from
    s = (t - t0) / duration_s
    d1, d2 = min_jerk_rates(s)
    return y_from + span * min_jerk(s), span * d1 / duration_s, span * d2 / (duration_s * duration_s)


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
