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


def test_a_batch_refuses_a_trial_twice_and_no_threads():
    trials = batch()
    with pytest.raises(ValueError, match="more than once"):
        run_batch([trials[0], trials[0]])
    with pytest.raises(ValueError, match="threads = 0"):
        run_batch(trials, threads=0)
