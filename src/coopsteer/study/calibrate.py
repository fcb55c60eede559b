"""Calibration of the virtual driver population on Scenario A (and only on Scenario A).

The method, documented in ``docs/calibration.md`` and run by ``coopsteer calibrate``:
simulate Scenario A in all three conditions for ``n`` participants of a candidate population,
score the logs with the study's own metrics, and compare the mean and SD of each of the
paper's five metrics with the published values (``table2_scenario_A.csv``). The loss is

    sum over condition x metric of ((mean_sim - mean_paper) / sd_paper)^2
    + 0.5 * the same for the SDs
    + 20 * the share of gain-tuned lane changes the assist did not follow.

The last term encodes what the paper reports in words: with the gain-tuned assist, the
target lane switched in every lane change (Section 6.1, Section 7). A Nelder-Mead search
over the chosen parameters (population means ``driver.<name>``, or the simulator's
``vehicle.feel_factor``) minimises it. Scenario B is never looked at.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from coopsteer.analysis import METRIC_UNITS, PAPER_METRICS, metrics
from coopsteer.config import CONDITIONS, Settings
from coopsteer.driver.population import sample
from coopsteer.scenario import load_scenario
from coopsteer.sim.run import Trial, run_trial
from coopsteer.study.table import paper_scenario_a, table2

MISSED_SWITCH_WEIGHT = 20.0


def simulate_a(settings: Settings, n: int, seed: int) -> tuple[pd.DataFrame, float]:
    """Per-trial metrics of Scenario A, all conditions, for ``n`` participants; and the mean share of
    gain-tuned lane changes the target followed (``target_followed``; 1 for a trial without any)."""
    scenario = load_scenario("A")
    rows = []
    for person in sample(n, seed, settings.driver):
        for cond in CONDITIONS:
            result = run_trial(Trial(settings.with_condition(cond), person, scenario, seed))
            row = metrics(result.to_pandas())
            row.insert(0, "scenario", "A")
            row.insert(1, "participant", person.id)
            row.insert(2, "condition", cond)
            rows.append(row)
    per_trial = pd.concat(rows, ignore_index=True)
    followed = per_trial.loc[per_trial["condition"] == "gain_tuned", "target_followed"]
    return per_trial, float(followed.fillna(1.0).mean())


def loss(
    table: pd.DataFrame, followed: float = 1.0, paper: pd.DataFrame | None = None, sd_weight: float = 0.5
) -> float:
    """Distance of a simulated Scenario A table from the paper's (see the module docstring)."""
    paper = paper_scenario_a() if paper is None else paper
    both = paper.merge(table[table["scenario"] == "A"], on=["condition", "metric"], suffixes=("_p", "_s"))
    z_mean = (both["mean_s"] - both["mean_p"]) / both["sd_p"]
    z_sd = (both["sd_s"] - both["sd_p"]) / both["sd_p"]
    return float(
        np.nansum(z_mean**2) + sd_weight * np.nansum(z_sd**2) + MISSED_SWITCH_WEIGHT * (1 - followed)
    )


def current_value(settings: Settings, name: str) -> float:
    """The value a calibration parameter has now: ``driver.<p>`` (its mean) or ``<table>.<field>``."""
    table, field = name.split(".", 1)
    node = getattr(getattr(settings, table), field)
    return float(node.mean if table == "driver" else node)


def with_values(settings: Settings, values: dict[str, float]) -> Settings:
    """Settings with calibration parameters replaced (driver means are clipped into their bounds)."""
    clipped = {}
    for name, value in values.items():
        table, field = name.split(".", 1)
        d = getattr(settings, table).model_dump().get(field) if table == "driver" else None
        clipped[name] = float(np.clip(value, d["low"], d["high"])) if d else float(value)
    return settings.with_values(clipped)


def evaluate(settings: Settings, n: int = 10, seed: int = 1) -> tuple[float, pd.DataFrame, float]:
    """Loss, Table 2 (Scenario A, paper metrics) and followed-switch share of the settings."""
    per_trial, followed = simulate_a(settings, n, seed)
    table = table2(per_trial, list(PAPER_METRICS), METRIC_UNITS)
    return loss(table, followed), table, followed


def calibrate(
    settings: Settings, names: list[str], n: int = 10, seed: int = 1, max_evals: int = 80, log=None
):
    """Nelder-Mead over the parameters ``names``; returns (best values, loss, table, followed)."""
    from scipy.optimize import minimize

    start = np.array([current_value(settings, k) for k in names])
    scale = np.where(start != 0, np.abs(start), 1.0)

    def objective(x):
        values = dict(zip(names, x * scale, strict=True))
        value = evaluate(with_values(settings, values), n, seed)[0]
        if log is not None:
            log(values, value)
        return value

    res = minimize(
        objective,
        np.ones_like(start),
        method="Nelder-Mead",
        options={"maxfev": max_evals, "xatol": 1e-3, "fatol": 1e-2},
    )
    best = dict(zip(names, res.x * scale, strict=True))
    final, table, followed = evaluate(with_values(settings, best), n, seed)
    return best, final, table, followed
