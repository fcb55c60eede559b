"""Shared fixtures of the plant tests: a params record as the compiled step sees it."""

import pytest

from coopsteer.config import Settings, VehicleConfig
from coopsteer.driver.population import sample
from coopsteer.scenario import load_scenario
from coopsteer.sim.params import pack_params


def make_params(settings: Settings | None = None):
    """One params record (``numpy.void``) for ``settings``, the default participant and Scenario A."""
    return pack_params(settings or Settings(), sample(1, 0)[0], load_scenario("A"))[0]


@pytest.fixture(scope="session")
def params():
    return make_params()


@pytest.fixture(scope="session")
def saturating_params():
    return make_params(Settings(vehicle=VehicleConfig(tyre="saturating")))
