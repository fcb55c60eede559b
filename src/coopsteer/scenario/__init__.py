"""Scenarios as data: other vehicles, visibility and end conditions (Section 5.2 of the paper)."""

from coopsteer.scenario.traffic import Scenario, ScenarioError, load_scenario

__all__ = ["Scenario", "ScenarioError", "load_scenario"]
