"""Shared fixtures of the plant tests: the vehicle's own parameter record, as the compiled code sees it."""

import numpy as np
import pytest

from coopsteer.config import Settings, VehicleConfig
from coopsteer.model.vehicle import PARAMS_DTYPE, vehicle_params
from coopsteer.records import fill


def make_params(settings: Settings | None = None):
    """The vehicle record ``p.vehicle`` (``numpy.void``) for ``settings``: no participant, no scenario."""
    rec = np.zeros(1, dtype=PARAMS_DTYPE)
    fill(rec[0], vehicle_params((settings or Settings()).vehicle))
    return rec[0]


@pytest.fixture(scope="session")
def params():
    return make_params()


@pytest.fixture(scope="session")
def saturating_params():
    return make_params(Settings(vehicle=VehicleConfig(tyre="saturating")))
