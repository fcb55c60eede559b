"""The virtual participant: population draws, the lane-change plan, wander and satisficing."""

import math

import numpy as np
import pytest

from coopsteer.config import DriverPopulationConfig, settings_from_dict
from coopsteer.driver.population import PARAMETERS, sample
from coopsteer.driver.steering import ou_factors, ou_step, satisficed, smooth_wander
from coopsteer.driver.tactical import blend, may_return, reference_at, wants_to_overtake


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

    with pytest.raises(ConfigError, match="lc_duration_s"):
        settings_from_dict({"driver": {"lc_duration_s": {"mean": 9.0, "sd": 1.0, "low": 3.0, "high": 7.0}}})


def test_without_hands_gives_no_muscle_and_no_arm():
    p = sample(1, 1)[0].without_hands()
    assert p.k_arm_nm_per_rad == p.arm_inertia_kgm2 == p.arm_damping_nms_per_rad == p.steer_gain == 0.0


def test_lane_change_plan_starts_from_the_perceived_state_and_rests_at_the_lane():
    y0, v0, y1, T = 0.4, 0.3, -3.0, 4.0
    pos, vel, acc = reference_at(10.0, 10.0, y0, v0, y1, T)
    assert (pos, vel, acc) == pytest.approx((y0, v0, 0.0))
    pos, vel, acc = reference_at(14.0 - 1e-9, 10.0, y0, v0, y1, T)
    assert (pos, vel, acc) == pytest.approx((y1, 0.0, 0.0), abs=1e-6)
    assert reference_at(20.0, 10.0, y0, v0, y1, T) == (y1, 0.0, 0.0)
    # velocity is the derivative of position
    h = 1e-6
    p_plus, _, _ = reference_at(11.5 + h, 10.0, y0, v0, y1, T)
    p_minus, _, _ = reference_at(11.5 - h, 10.0, y0, v0, y1, T)
    assert (p_plus - p_minus) / (2 * h) == pytest.approx(reference_at(11.5, 10.0, y0, v0, y1, T)[1], rel=1e-6)
    # from rest, the classic minimum-jerk peak speed 1.875 D / T at mid-change
    assert reference_at(2.0, 0.0, 0.0, 0.0, -3.0, 4.0)[1] == pytest.approx(-1.875 * 3.0 / 4.0)
    assert blend(0.0, 0.0, 4.0) == 0.0 and blend(9.0, 0.0, 4.0) == 1.0
    assert blend(2.0, 0.0, 4.0) == pytest.approx(0.5)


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
