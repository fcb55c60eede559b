"""Within-subject design (Section 5.2): every participant drives every condition, in an order
randomised per participant from the study seed, in each scenario."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coopsteer.config import CONDITIONS


def condition_order(participant: str, scenario: str, seed: int) -> tuple[str, ...]:
    """The participant's seeded random order of the three conditions in one scenario."""
    words = [ord(c) for c in f"order|{participant}|{scenario}"]
    rng = np.random.default_rng([seed, *words])
    return tuple(CONDITIONS[i] for i in rng.permutation(len(CONDITIONS)))


def log_name(scenario: str, participant: str, condition: str) -> str:
    """File name of one trial's log inside a study folder's ``logs/``."""
    return f"{scenario}-{participant}-{condition}.parquet"


@dataclass(frozen=True)
class TrialSpec:
    """One cell of the design: who drives what, where, and in which position of their order."""

    scenario: str
    participant_index: int
    participant: str
    condition: str
    position: int

    @property
    def log_name(self) -> str:
        return log_name(self.scenario, self.participant, self.condition)


def design(scenarios: tuple[str, ...], participants: list[str], seed: int) -> list[TrialSpec]:
    """Every trial of the study, in driving order (scenario, participant, position)."""
    out = []
    for scenario in scenarios:
        for i, pid in enumerate(participants):
            for pos, cond in enumerate(condition_order(pid, scenario, seed)):
                out.append(TrialSpec(scenario, i, pid, cond, pos))
    return out
