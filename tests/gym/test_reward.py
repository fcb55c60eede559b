"""Each part of the reward responds as docs/gym.md says, is bounded, and surviving earns nothing."""

from __future__ import annotations

import numpy as np
import pytest

from coopsteer.codes import Maneuver
from coopsteer.gym import SharedSteeringEnv, loop
from coopsteer.gym.env import WEIGHT, WEIGHTS
from coopsteer.model.road import lane_center
from coopsteer.sim.run import records


@pytest.fixture(scope="module")
def env():
    e = SharedSteeringEnv(scenario="lane_change")
    e.reset(seed=11)
    return e


def step_terms(env, **fields):
    """The per-step parts for a copy of the env's state with ``fields`` (``"vehicle.y": 1.0``) set."""
    s, p = env.slots.states.copy(), env.slots.params
    for path, value in fields.items():
        part, name = path.split(".")
        s[0][part][name] = value
    terms = np.zeros(len(loop.TERMS))
    st, pa = records(s, p)
    loop.add_step_terms(st[0], pa[0], terms)
    return dict(zip(loop.TERMS, terms, strict=True))


def test_lane_is_the_squared_offset_from_the_drivers_place_in_half_lanes_while_keeping_the_lane(env):
    half = 0.5 * env.slots.params[0]["road"]["lane_width_m"]
    quiet = {"assist.tau_das": 0.0, "driver.y_ref": 0.2, "driver.mode": Maneuver.KEEP}
    assert step_terms(env, **quiet, **{"vehicle.y": 0.2})["lane"] == 0.0
    assert step_terms(env, **quiet, **{"vehicle.y": 0.2 + 0.5 * half})["lane"] == pytest.approx(0.25)
    assert step_terms(env, **quiet, **{"vehicle.y": 0.2 - 3 * half})["lane"] == 1.0
    changing = {**quiet, "driver.mode": Maneuver.CHANGE, "vehicle.y": 0.2 - 3 * half}
    assert step_terms(env, **changing)["lane"] == 0.0  # a lane change is the intent part's


def test_conflict_is_the_assists_negative_pseudo_power_while_the_driver_leads(env):
    base = {"driver.lane": 0, "vehicle.y": 0.0, "wheel.tau_c": 1.0, "vehicle.ydot": 0.25}
    # T_max 3 N*m, scale 0.5 m/s: 1.5 N*m against 0.25 m/s is 0.375 / 1.5 = 0.25
    assert step_terms(env, **base, **{"assist.tau_das": -1.5})["conflict"] == pytest.approx(0.25)
    assert step_terms(env, **base, **{"assist.tau_das": 1.5})["conflict"] == 0.0  # helping
    led = {**base, "wheel.tau_c": -1.0}  # the driver resists the motion: not the driver's lead
    assert step_terms(env, **led, **{"assist.tau_das": -1.5})["conflict"] == 0.0
    assert step_terms(env, **{**base, "vehicle.ydot": 5.0, "assist.tau_das": -3.0})["conflict"] == 1.0


def test_intent_is_pushing_away_from_the_drivers_chosen_lane(env):
    p = env.slots.params[0]["road"]
    w, side = p["lane_width_m"], p["side"]
    towards = np.sign(lane_center(1, w, side))
    base = {"driver.lane": 1, "vehicle.y": 0.0, "vehicle.ydot": 0.0}
    assert step_terms(env, **base, **{"assist.tau_das": 0.6 * towards})["intent"] == 0.0
    # 0.6 N*m away, one lane width (3.5 m) from the chosen lane: 0.6 * 3.5 / (3 * 1.75) = 0.4
    away = step_terms(env, **base, **{"assist.tau_das": -0.6 * towards})["intent"]
    assert away == pytest.approx(0.6 * w / (3.0 * 0.5 * w))
    keep = step_terms(env, **{**base, "driver.lane": 0}, **{"assist.tau_das": -0.6 * towards})
    assert keep["intent"] == 0.0  # at the chosen lane's centre there is nothing to push away from


def test_torque_rate_penalises_a_step_in_torque_and_not_a_held_one():
    env = SharedSteeringEnv(scenario="lane_change")
    env.reset(seed=2)
    _, _, _, _, jump = env.step(np.array([1.0]))
    _, _, _, _, held = env.step(np.array([1.0]))
    assert jump["reward_torque_rate"] == -WEIGHTS["torque_rate"]  # 3 N*m in 10 ms: capped at 1
    assert held["reward_torque_rate"] == 0.0


def test_jerk_penalises_the_lateral_jerk_a_torque_step_gives():
    env = SharedSteeringEnv(scenario="lane_change")
    env.reset(seed=2)
    _, _, _, _, calm = env.step(np.zeros(1))
    jerks = []
    for a in (1.0, -1.0) * 15:  # weaving at full torque
        jerks.append(env.step(np.array([a]))[4]["reward_jerk"])
    assert calm["reward_jerk"] > -1e-4 and min(jerks) < 100 * min(calm["reward_jerk"], -1e-9)


def test_weaving_earns_less_than_no_assist_and_nothing_earns_more_than_zero():
    def total(actions):
        env = SharedSteeringEnv(scenario="lane_change", max_episode_s=3.0)
        env.reset(seed=9)
        rewards = [env.step(np.array([a]))[1] for a in actions]
        return np.array(rewards)

    still = total(np.zeros(300))
    weave = total(np.where(np.arange(300) // 25 % 2 == 0, 1.0, -1.0))
    assert np.all(still <= 0.0) and np.all(weave <= 0.0) and np.all(weave >= -WEIGHT.sum())
    assert weave.sum() < 2 * still.sum()


def test_a_crash_costs_the_worst_reward_of_every_remaining_period():
    env = SharedSteeringEnv()
    terms = np.full((3, len(loop.TERMS)), 0.5)
    ends = np.array([loop.RUNNING, loop.COLLISION, loop.DEPARTURE])
    r = env.episodes.reward(terms, ends, np.array([10.0, 10.0, 4.0]))
    assert r[0] == pytest.approx(-0.5 * WEIGHT.sum())
    assert r[1] == pytest.approx(-0.5 * WEIGHT.sum() - 10 * WEIGHT.sum())
    assert r[2] == pytest.approx(-0.5 * WEIGHT.sum() - 4 * WEIGHT.sum())
    assert env.episodes.reward(np.zeros((1, 5)), np.zeros(1, int), np.ones(1))[0] == 0.0


def test_the_info_parts_add_up_to_the_reward():
    env = SharedSteeringEnv(scenario="lane_change")
    env.reset(seed=3)
    for a in np.linspace(-1, 1, 50):
        _, r, _, _, info = env.step(np.array([a]))
        assert sum(info[f"reward_{t}"] for t in loop.TERMS) == pytest.approx(r)
