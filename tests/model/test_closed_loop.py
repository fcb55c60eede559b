"""Smoke test of the closed loop: one short trial of Scenario A through ``run_trial``."""

import numpy as np
import pytest

from coopsteer.config import Settings
from coopsteer.driver.population import sample
from coopsteer.scenario import load_scenario
from coopsteer.sim.run import Trial, run_trial

DURATION_S = 3.0


def run(seed: int, condition: str = "none"):
    trial = Trial(
        Settings().with_condition(condition),
        sample(1, 0)[0],
        load_scenario("A"),
        seed=seed,
        duration_s=DURATION_S,
    )
    return run_trial(trial)


def logs_identical(a: np.ndarray, b: np.ndarray) -> bool:
    """Structured logs equal field by field, NaN equal to NaN, and bit for bit."""
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    for name in a.dtype.names:
        nan_ok = a.dtype[name].kind == "f"
        if not np.array_equal(a[name], b[name], equal_nan=nan_ok):
            return False
    return a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def none_trial():
    return run(7)


def test_runs_for_the_requested_duration(none_trial):
    log = none_trial.log
    assert none_trial.meta["steps"] == int(round(DURATION_S / Settings().sim.dt_s))
    assert log["t"][0] == 0.0
    assert log["t"][-1] == pytest.approx(DURATION_S)
    assert np.all(np.diff(log["t"]) > 0)
    for name in ("x", "y", "ydot", "psi", "theta", "tau_c", "tau_msl", "w_c", "w_das", "w_msl", "e"):
        assert np.all(np.isfinite(log[name])), name


def test_no_system_means_no_assist_torque(none_trial):
    log = none_trial.log
    assert np.all(log["tau_das"] == 0.0)
    assert np.all(log["K"] == 0.0)
    assert np.all(log["w_das"] == 0.0)
    # the estimator still runs and is logged
    assert np.all(np.isin(log["state"], [1, 2, 3, 4]))
    assert np.any(log["w_c"] != 0.0)


def test_the_car_stays_near_the_travel_lane(none_trial):
    log = none_trial.log
    assert np.max(np.abs(log["y"])) < 1.0
    assert np.all(np.diff(log["x"]) > 0)


def test_same_seed_gives_a_bit_identical_log(none_trial):
    again = run(7)
    assert logs_identical(none_trial.log, again.log)


def test_another_seed_gives_another_log(none_trial):
    other = run(8)
    assert not logs_identical(none_trial.log, other.log)
