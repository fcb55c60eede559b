"""The environments' compiled call: N participants, one decision period each, through the one step.

:func:`run_periods` writes each environment's action into its ``external`` assist
(:func:`coopsteer.assist.external.command`), advances it by ``n_steps`` closed-loop steps
(:func:`coopsteer.sim.step.step`, the only step), adds up the reward's parts and fills the
observation (:func:`coopsteer.assist.external.observe`). Each environment's arrays sit in padded
stacks (``traffic[i, :n_traffic[i]]``, ...), so one call serves any number of them.

The reward's parts (each in [0, 1], a penalty; the reward is minus their weighted sum, see
``docs/gym.md``), per plant step and averaged over the period unless said otherwise:

* ``lane``: ((y - y_ref) / (w/2))^2, capped at 1, while the driver keeps its lane — the vehicle
  off the driver's own place in the lane y_ref (0 during the driver's lane changes, which
  ``intent`` covers);
* ``conflict``: max(0, -tau_das ydot) / (T_max * 0.5 m/s), capped at 1, when the driver does
  positive pseudo-work (tau_c ydot > 0) — the assist's negative pseudo-work against the driver;
* ``intent``: max(0, -tau_das e_l) / (T_max * w/2), capped at 1, e_l = y(driver's lane) - y — the
  assist pushing away from the lane the driver has chosen;
* ``torque_rate``: ((tau_das(end) - tau_das(start)) / period / 20 N*m/s)^2, capped at 1 (per period);
* ``jerk``: ((a_y(end) - a_y(start)) / period / 5 m/s^3)^2, a_y = V r, capped at 1 (per period).
"""

from coopsteer._jit import borrowed, jit
from coopsteer.assist.external import command, observe
from coopsteer.codes import Maneuver
from coopsteer.model.road import lane_center
from coopsteer.sim.step import step

LANE, CONFLICT, INTENT, TORQUE_RATE, JERK = 0, 1, 2, 3, 4
TERMS = ("lane", "conflict", "intent", "torque_rate", "jerk")
#: How an episode goes on or ends (``ends``).
RUNNING, SCENARIO_END, COLLISION, DEPARTURE, TIME_LIMIT = 0, 1, 2, 3, 4
CONFLICT_SPEED_MPS = 0.5
RATE_SCALE_NM_PER_S = 20.0
JERK_SCALE_MPS3 = 5.0


@jit
def capped_square(x):
    """min(x^2, 1)."""
    return min(x * x, 1.0)


@jit
def add_step_terms(s, p, terms):
    """Add this step's lane, conflict and intent penalties (each in [0, 1]) to ``terms``."""
    half = 0.5 * p.road.lane_width_m
    y, ydot, tau, t_max = s.vehicle.y, s.vehicle.ydot, s.assist.tau_das, p.assist.max_torque_nm
    if s.driver.mode == Maneuver.KEEP:
        terms[LANE] += capped_square((y - s.driver.y_ref) / half)
    if s.wheel.tau_c * ydot > 0.0:
        terms[CONFLICT] += min(max(0.0, -tau * ydot) / (t_max * CONFLICT_SPEED_MPS), 1.0)
    e_lane = lane_center(s.driver.lane, p.road.lane_width_m, p.road.side) - y
    terms[INTENT] += min(max(0.0, -tau * e_lane) / (t_max * half), 1.0)


@jit
def off_road(y, pr):
    """True when the CG at ``y`` [m] is beyond an outer edge line of the road."""
    a = lane_center(0, pr.lane_width_m, pr.side)
    b = lane_center(pr.n_lanes - 1, pr.lane_width_m, pr.side)
    half = 0.5 * pr.lane_width_m
    return y < min(a, b) - half or y > max(a, b) + half


@jit
def end_of(s, p):
    """How the episode stands after a step: running, or why it ended (RUNNING ... TIME_LIMIT)."""
    if s.traffic.n_collisions > 0:
        return COLLISION
    if off_road(s.vehicle.y, p.road):
        return DEPARTURE
    if s.traffic.done:
        return SCENARIO_END
    if s.run.k >= p.run.max_steps:
        return TIME_LIMIT
    return RUNNING


@jit
def period(s, p, traffic, rings, delay, noise, sensor, n_steps, terms):
    """Up to ``n_steps`` steps (fewer if the episode ends); fills ``terms``, returns (end, steps)."""
    for j in range(terms.shape[0]):
        terms[j] = 0.0
    tau0, ay0 = s.assist.tau_das, p.vehicle.speed_mps * s.vehicle.r
    done, end = 0, RUNNING
    while done < n_steps and end == RUNNING:
        step(s, p, traffic, rings, delay, noise, sensor)
        add_step_terms(s, p, terms)
        done += 1
        end = end_of(s, p)
    for j in range(TORQUE_RATE):
        terms[j] /= max(done, 1)
    duration = max(done, 1) * p.run.dt_s
    terms[TORQUE_RATE] = capped_square((s.assist.tau_das - tau0) / duration / RATE_SCALE_NM_PER_S)
    terms[JERK] = capped_square((p.vehicle.speed_mps * s.vehicle.r - ay0) / duration / JERK_SCALE_MPS3)
    return end, done


@jit
def run_periods(
    states,
    params,
    traffic,
    n_traffic,
    rings,
    delay,
    n_delay,
    noise,
    sensor,
    n_sensor,
    actions,
    n_steps,
    obs,
    terms,
    ends,
):
    """One decision period of every running environment (``ends[i] == RUNNING``); returns the steps run.

    ``actions`` (N x 2) go to each environment's ``external`` assist; ``obs`` (N x N_OBS),
    ``terms`` (N x 5) and ``ends`` (N) are written.
    """
    total = 0
    for i in range(states.shape[0]):
        if ends[i] != RUNNING:
            continue
        s, p = states[i], params[i]
        command(actions[i, 0], actions[i, 1], p.road.n_lanes, p.assist.external, s.assist.external)
        ends[i], done = period(
            s,
            p,
            borrowed(traffic[i, : n_traffic[i]]),
            borrowed(rings[i]),
            borrowed(delay[i, : n_delay[i]]),
            borrowed(noise[i]),
            borrowed(sensor[i, : n_sensor[i]]),
            n_steps,
            terms[i],
        )
        observe(s.assist.m, obs[i])
        total += done
    return total


@jit
def observe_all(states, obs):
    """The observation of every environment (after a reset)."""
    for i in range(states.shape[0]):
        observe(states[i].assist.m, obs[i])
