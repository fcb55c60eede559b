"""The virtual participant: population draws, the closed-loop lane change, wander and satisficing."""

import math

import numpy as np
import pytest

from coopsteer.config import DriverPopulationConfig, settings_from_dict
from coopsteer.driver.population import PARAMETERS, sample
from coopsteer.driver.steering import ease, ou_factors, ou_step, satisficed, smooth_wander, wanted_speed
from coopsteer.driver.tactical import SETTLED_M, SETTLED_MPS, may_return, settled, wants_to_overtake


def test_a_participant_is_the_same_whatever_the_population_size():
    assert sample(3, 11)[2] == sample(9, 11)[2]
    assert sample(3, 11)[0] != sample(3, 12)[0]


def test_independent_draws_respect_bounds_and_are_independent_between_parameters():
    pop = DriverPopulationConfig(copula="independent")
    people = sample(400, 5, pop)
    z = []
    for name in PARAMETERS:
        d = getattr(pop, name)
        values = np.array([getattr(p, name) for p in people])
        assert values.min() >= d.low and values.max() <= d.high, name
        if d.sd == 0:
            assert (values == d.mean).all(), name
        else:
            z.append((values - d.mean) / d.sd)
    corr = np.corrcoef(np.array(z))
    np.fill_diagonal(corr, 0.0)
    assert np.abs(corr).max() < 0.2  # 400 draws: chance correlations stay near 0.05


def test_population_settings_are_validated():
    from coopsteer.config import ConfigError

    with pytest.raises(ConfigError, match="lc_speed_mps"):
        settings_from_dict({"driver": {"lc_speed_mps": {"mean": 9.0, "sd": 1.0, "low": 0.5, "high": 2.5}}})


def test_without_hands_gives_no_muscle_and_no_arm():
    p = sample(1, 1)[0].without_hands()
    assert p.k_arm_nm_per_rad == p.arm_inertia_kgm2 == p.arm_damping_nms_per_rad == p.steer_gain == 0.0


def test_the_wanted_lateral_speed_reaches_the_aim_within_the_preview_but_no_faster_than_the_cap():
    assert wanted_speed(0.3, 0.0, 1.2, 1.3) == pytest.approx(0.25)  # lane keeping: Kondo's aim
    assert wanted_speed(-3.0, 0.0, 1.2, 1.3) == -1.3  # a lane change: the cap binds
    assert wanted_speed(-3.0, -2.9, 1.2, 1.3) == pytest.approx(-0.1 / 1.2)  # arriving: it eases off
    assert wanted_speed(-3.0, 0.0, 1.2, 0.0) == 0.0


def test_easing_into_a_lane_change_is_two_equal_lags_from_zero():
    dt, tau, cap = 0.01, 0.5, 1.3
    factor = math.exp(-dt / tau)
    first = value = 0.0
    out = []
    for _ in range(400):
        first, value = ease(first, value, cap, factor)
        out.append(value)
    out = np.array(out)
    t = dt * np.arange(1, out.size + 1)
    # the step response of two equal lags, cap (1 - (1 + t/tau) exp(-t/tau)), to within a step
    assert out == pytest.approx(cap * (1.0 - (1.0 + t / tau) * np.exp(-t / tau)), abs=cap * dt / tau)
    accel = np.diff(out) / dt
    assert accel[0] < 0.15 * accel.max()  # starts without a jump in lateral acceleration (to a step)
    assert t[np.argmax(accel)] == pytest.approx(tau, abs=2 * dt)  # which peaks after ease_s


def test_a_lane_change_ends_when_the_driver_sees_itself_settled():
    assert settled(-3.0, 0.0, -3.0)
    assert not settled(-3.0 + 1.01 * SETTLED_M, 0.0, -3.0)
    assert not settled(-3.0, 1.01 * SETTLED_MPS, -3.0)


def test_satisficing_dead_zone():
    assert satisficed(0.0, 0.3) == 0.0
    assert abs(satisficed(0.05, 0.3)) < 0.001  # hardly corrected inside the band
    assert satisficed(2.0, 0.3) == pytest.approx(2.0 - 0.3, abs=1e-6)  # fully beyond it, less the band
    assert satisficed(-2.0, 0.3) == -satisficed(2.0, 0.3)
    assert satisficed(0.7, 0.0) == 0.7


def test_lane_wander_has_the_stated_standard_deviation():
    rng = np.random.default_rng(0)
    dt, tau, sigma = 0.01, 4.0, 0.25
    a, b = ou_factors(tau, math.sqrt(2.0) * sigma, dt)
    raw = wander = 0.0
    out = np.empty(400_000)
    for i, n in enumerate(rng.standard_normal(out.size)):
        raw, wander = smooth_wander(raw, wander, a, b, n)
        out[i] = wander
    assert out[20_000:].std() == pytest.approx(sigma, rel=0.15)
    assert np.abs(np.diff(out)).max() < 0.01  # smooth: a second-order process, no jumps
    a1, b1 = ou_factors(0.15, 0.2, dt)
    assert ou_step(1.0, a1, b1, 0.0) == pytest.approx(math.exp(-dt / 0.15))


def test_overtaking_and_return_rules():
    assert wants_to_overtake(30.0, 2.0, 45.0, 7.0)
    assert wants_to_overtake(70.0, 12.0, 45.0, 7.0)  # reached in under 7 s
    assert not wants_to_overtake(70.0, 2.0, 45.0, 7.0)
    assert not wants_to_overtake(math.nan, 5.0, 45.0, 7.0)  # nothing in sight
    assert may_return(25.0, math.inf, 20.0, 60.0)
    assert not may_return(15.0, math.inf, 20.0, 60.0)  # overtaken car still too close behind
    assert not may_return(25.0, 40.0, 20.0, 60.0)  # another one ahead in the travel lane


def test_satisficing_band_closes_as_the_time_to_line_crossing_falls():
    from coopsteer.driver.steering import boundary_tolerance

    # lane centre 0, boundaries at +-1.5 m; 0.5 m from the left boundary
    assert boundary_tolerance(0.3, 1.0, 0.0, 0.0, 1.5, 2.0) == 0.3  # not moving: no hurry
    assert boundary_tolerance(0.3, 1.0, 0.1, 0.0, 1.5, 2.0) == 0.3  # TLC 5 s
    assert boundary_tolerance(0.3, 1.0, 0.5, 0.0, 1.5, 2.0) == pytest.approx(0.15)  # TLC 1 s
    assert boundary_tolerance(0.3, 1.0, -0.5, 0.0, 1.5, 2.0) == 0.3  # moving away: TLC 5 s
    assert boundary_tolerance(0.3, 1.6, 0.5, 0.0, 1.5, 2.0) == 0.0  # already over it


def test_arm_conflict_and_signal_dependent_noise():
    from coopsteer.driver.neuromuscular import conflict_target, motor_noise

    assert conflict_target(0.1, 0.1, 0.05) == 0.0
    assert conflict_target(0.1, 0.075, 0.05) == pytest.approx(0.5)
    assert conflict_target(0.0, 0.5, 0.05) == 1.0
    assert motor_noise(0.2, 0.0, 0.3) == 0.2
    assert motor_noise(0.2, -2.0, 0.5) == pytest.approx(0.4)  # grows with |tau|, either sign


def _lane_changes_of(participant, condition="none"):
    """Times [s] from each lane-change start to the marker crossing, peak |ydot| [m/s] and peak
    |tau_c| [N*m] in the lane changes of a Scenario A trial."""
    from coopsteer.config import Settings
    from coopsteer.scenario import load_scenario
    from coopsteer.sim.run import Trial, run_trial

    trial = Trial(Settings().with_condition(condition), participant, load_scenario("A"), 7)
    log = run_trial(trial).log
    change = (log["maneuver"] == 1).astype(int)
    starts = np.flatnonzero(np.diff(change) == 1) + 1
    side = np.sign(log["y"] + 1.5)  # the marker between the travel lane (0 m) and the next (-3 m)
    crossings = np.flatnonzero(np.diff(side) != 0) + 1
    to_cross = [log["t"][crossings[crossings > i][0]] - log["t"][i] for i in starts]
    return np.array(to_cross), np.abs(log["ydot"]).max(), np.abs(log["tau_c"][change == 1]).max()


def test_lane_changes_emerge_from_the_drivers_briskness_not_from_a_planned_duration():
    from dataclasses import replace

    base = sample(1, 4)[0]
    calm, _, _ = _lane_changes_of(replace(base, lc_speed_mps=0.9))
    brisk, peak, _ = _lane_changes_of(replace(base, lc_speed_mps=1.8))
    assert len(calm) == len(brisk) >= 2
    assert np.median(brisk) < 0.85 * np.median(calm)  # a brisker driver reaches the line sooner
    assert 1.0 < peak < 2.2  # and its lateral speed follows its cap (overshoot is bounded)


def test_a_driver_pushes_harder_when_the_assist_holds_the_car_back():
    from dataclasses import replace

    person = replace(sample(1, 4)[0], lc_speed_mps=1.3)
    alone, _, torque_alone = _lane_changes_of(person, "none")
    # TLC holds the car in its lane until the line is near: the closed-loop driver answers with torque
    held, _, torque_held = _lane_changes_of(person, "tlc")
    assert torque_held > 1.1 * torque_alone
    assert np.median(held) < 1.5 * np.median(alone)  # and still reaches the line
