"""A batch of trials: on several threads, each result as if run alone."""

import pytest

from coopsteer.config import Settings
from coopsteer.driver.population import sample
from coopsteer.scenario import load_scenario
from coopsteer.sim.run import Trial, run_batch, run_trial


def batch(seed=5):
    scenario = load_scenario("B")
    return [
        Trial(Settings().with_condition(cond), person, scenario, seed, duration_s=15.0)
        for person in sample(3, seed)
        for cond in ("none", "gain_tuned", "tlc")
    ]


def test_a_threaded_batch_gives_each_trial_its_own_log():
    alone = [run_trial(t).log.tobytes() for t in batch()]
    threaded = run_batch(batch(), threads=2)
    assert [r.log.tobytes() for r in threaded] == alone
    assert len(set(alone)) == len(alone)  # the trials differ, so a mix-up would show


def test_a_trial_runs_again_with_identical_results_even_twice_in_one_batch():
    trials = batch()
    first = run_trial(trials[4]).log.tobytes()
    assert run_trial(trials[4]).log.tobytes() == first
    twice = run_batch([trials[4], trials[4]], threads=2)
    assert [r.log.tobytes() for r in twice] == [first, first]


def test_a_batch_refuses_no_threads():
    trials = batch()
    with pytest.raises(ValueError, match="threads = 0"):
        run_batch(trials, threads=0)
