"""Within-subject design (Section 5.2): every participant drives every condition in each scenario.

The paper's three conditions come in an order randomised per participant from the study seed, as
in the paper. Any other set of conditions (``coopsteer study --conditions ...``) comes in a
balanced order: participant ``i`` drives row ``i`` (modulo the rows) of a Williams Latin square
(Williams 1949), in which each condition is once in every position and — for an even number of
conditions, or over the doubled square of an odd number — each ordered pair of neighbours occurs
equally often, balancing first-order carry-over effects.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coopsteer.codes import is_policy
from coopsteer.config import CONDITIONS


def williams_square(n: int) -> list[tuple[int, ...]]:
    """The rows of a Williams Latin square of ``n`` conditions (indices 0..n-1).

    Row 0 is 0, 1, n-1, 2, n-2, ...; row r adds r (mod n). For odd ``n`` the mirrored rows are
    appended (2n rows), since one square of odd order cannot balance the neighbours.
    """
    if n < 1:
        raise ValueError(f"a Williams square needs at least one condition, not {n}")
    first, low, high = [0], 1, n - 1
    while len(first) < n:
        first.append(low)
        low += 1
        if len(first) < n:
            first.append(high)
            high -= 1
    rows = [tuple((c + r) % n for c in first) for r in range(n)]
    return rows + [row[::-1] for row in rows] if n % 2 else rows


def condition_order(
    participant: str, scenario: str, seed: int, conditions: tuple[str, ...] = CONDITIONS, index: int = 0
) -> tuple[str, ...]:
    """The order in which participant number ``index`` (0-based, id ``participant``) drives.

    The paper's three conditions: a seeded random order per participant and scenario. Any other
    set: row ``index`` of the Williams square of ``conditions`` (:func:`williams_square`).
    """
    if tuple(conditions) == CONDITIONS:
        words = [ord(c) for c in f"order|{participant}|{scenario}"]
        rng = np.random.default_rng([seed, *words])
        return tuple(CONDITIONS[i] for i in rng.permutation(len(CONDITIONS)))
    rows = williams_square(len(conditions))
    return tuple(conditions[i] for i in rows[index % len(rows)])


def log_name(scenario: str, participant: str, condition: str) -> str:
    """File name of one trial's log inside a study folder's ``logs/``.

    A user assist ``path/to/file.py:name`` is named ``user_name`` (its function's name), a learned
    policy ``policy:path/to/name.npz`` ``policy_name``.
    """
    if is_policy(condition):
        condition = "policy_" + Path(condition).stem
    elif ":" in condition:
        condition = "user_" + condition.rsplit(":", 1)[-1]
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


def design(
    scenarios: tuple[str, ...], participants: list[str], seed: int, conditions: tuple[str, ...] = CONDITIONS
) -> list[TrialSpec]:
    """Every trial of the study, in driving order (scenario, participant, position)."""
    out = []
    for scenario in scenarios:
        for i, pid in enumerate(participants):
            for pos, cond in enumerate(condition_order(pid, scenario, seed, conditions, i)):
                out.append(TrialSpec(scenario, i, pid, cond, pos))
    return out
