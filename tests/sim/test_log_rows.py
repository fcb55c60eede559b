"""Every column of every written log row comes from the step (the log buffer starts uninitialised)."""

import numpy as np

from coopsteer.config import Settings
from coopsteer.driver.population import sample
from coopsteer.scenario import load_scenario
from coopsteer.sim.log import LOG_DTYPE
from coopsteer.sim.run import Trial, simulate


def test_write_row_fills_every_field_of_the_log():
    trial = Trial(Settings(), sample(1, 4)[0], load_scenario("A"), 4, duration_s=3.0)
    log = np.empty(400, dtype=LOG_DTYPE)
    log.view(np.uint8)[:] = 0xAB  # what an uninitialised buffer could hold
    n = simulate(*trial.context().begin().arrays, log)
    assert n == 301
    for name in LOG_DTYPE.names:
        column = np.ascontiguousarray(log[name][:n])
        raw = column.view(np.uint8).reshape(n, -1)
        assert not (raw == 0xAB).all(axis=1).any(), f"{name} is not written for some rows"
