"""Scenarios as data: other vehicles, visibility and end conditions (SPEC.md §7)."""

from coopsteer.scenario.traffic import Scenario, ScenarioError, load_scenario

__all__ = ["Scenario", "ScenarioError", "load_scenario"]
