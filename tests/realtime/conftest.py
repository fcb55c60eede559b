"""Shared set-up of the real-time tests: SDL without a display, short trials, patient supervision.

Every test runs without hardware or a display (SDL's dummy drivers, python-can's virtual bus)
and drives for a second or two at most. The stall limit is raised to 250 ms so that a busy
test machine cannot fail a test by being slow; the tests that inject a stall set their own.
Nothing here asserts on timing.
"""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import pytest  # noqa: E402

from coopsteer.config import Settings  # noqa: E402
from coopsteer.driver.population import sample  # noqa: E402
from coopsteer.realtime.config import rig_from_dict  # noqa: E402
from coopsteer.scenario.traffic import load_scenario  # noqa: E402
from coopsteer.sim.params import VIRTUAL  # noqa: E402
from coopsteer.sim.run import Trial  # noqa: E402


@pytest.fixture
def rig():
    """Rig settings for tests: default devices and safety, a patient watchdog."""
    return rig_from_dict({"loop": {"stall_limit_ms": 250.0}})


@pytest.fixture
def make_trial():
    """A short trial of Scenario A for a given hand source and duration."""

    def make(hand_source: int = VIRTUAL, duration_s: float = 1.0, condition: str = "gain_tuned", seed: int = 7):
        return Trial(Settings().with_condition(condition), sample(1, seed)[0], load_scenario("A"), seed,
                     hand_source=hand_source, duration_s=duration_s)

    return make
