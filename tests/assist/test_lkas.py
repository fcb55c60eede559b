"""Preview lane-keeping torque with a first-order lag, Eq. 11, discretised exactly (zero-order hold)."""

import math

import numpy as np
import pytest

from coopsteer.assist.lkas import limit, lkas_torque, preview_error
from coopsteer.model.lag import decay_factor as lag_factor

T = 0.15


def test_lag_factor_is_exp():
    assert lag_factor(1e-3, T) == pytest.approx(math.exp(-1e-3 / T), rel=1e-15)
    assert 0.0 < lag_factor(0.05, T) < 1.0


@pytest.mark.parametrize("dt", [1e-4, 1e-3, 1e-2, 0.05])
@pytest.mark.parametrize(("k", "e_p"), [(0.5, 1.0), (0.5, -3.0), (2.0, 0.25)])
def test_step_response_is_exact(dt, k, e_p):
    a = lag_factor(dt, T)
    n = int(round(1.5 / dt))
    tau = 0.0
    t = np.arange(1, n + 1) * dt
    got = np.empty(n)
    for i in range(n):
        tau = lkas_torque(tau, k, e_p, a)
        got[i] = tau
    np.testing.assert_allclose(got, k * e_p * (1.0 - np.exp(-t / T)), rtol=0, atol=1e-9)


@pytest.mark.parametrize("dt", [1e-3, 0.05])
def test_response_from_a_nonzero_start(dt):
    a = lag_factor(dt, T)
    tau0, target = 1.2, -0.4
    tau = tau0
    for i in range(1, 40):
        tau = lkas_torque(tau, 1.0, target, a)
        assert tau == pytest.approx(target + (tau0 - target) * math.exp(-i * dt / T), abs=1e-12)


@pytest.mark.parametrize("dt", [1e-3, 1e-2])
def test_a_change_of_gain_never_steps_the_torque(dt):
    """K acts inside the lag: a jump of K moves tau_das by at most (1 - a) |dK e| per step."""
    a = lag_factor(dt, T)
    e_p = 1.3
    k_old, k_new = 0.5, 0.05
    tau = k_old * e_p  # settled at the old gain
    bound = (1.0 - a) * abs((k_new - k_old) * e_p)
    steps = []
    for _ in range(int(round(1.0 / dt))):
        new = lkas_torque(tau, k_new, e_p, a)
        steps.append(abs(new - tau))
        tau = new
    assert max(steps) <= bound * (1 + 1e-12)
    assert steps[0] == pytest.approx(bound, rel=1e-9)
    # far smaller than the jump an un-lagged K * e would make
    assert max(steps) < 0.1 * abs((k_new - k_old) * e_p)
    # and it does get there
    assert tau == pytest.approx(k_new * e_p, abs=1e-2 * abs(k_old * e_p))


def test_gain_switching_every_step_stays_within_the_bound():
    rng = np.random.default_rng(11)
    dt = 1e-3
    a = lag_factor(dt, T)
    e_p = -0.8
    k = 0.5
    tau = k * e_p
    for _ in range(2000):
        k_next = float(np.clip(k + rng.normal(0, 0.1), 0.0, 0.5))
        new = lkas_torque(tau, k_next, e_p, a)
        # tau is always between old and new K*e; each step moves it at most (1-a) of the way
        assert abs(new - tau) <= (1 - a) * abs(k_next * e_p - tau) * (1 + 1e-12) + 1e-15
        tau, k = new, k_next


def test_preview_error():
    # heading left (psi > 0) towards a target on the left (e > 0) shrinks the error at the preview point
    assert preview_error(1.0, 0.01, 21.67) == pytest.approx(1.0 - 0.2167)
    assert preview_error(0.0, -0.02, 20.0) == pytest.approx(0.4)
    assert preview_error(-0.5, 0.0, 20.0) == -0.5


def test_limit():
    assert limit(5.0, 3.0) == 3.0
    assert limit(-5.0, 3.0) == -3.0
    assert limit(1.5, 3.0) == 1.5
