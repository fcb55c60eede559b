"""Calibration of the virtual driver population on Scenario A (and only on Scenario A).

The method, documented in ``docs/calibration.md``: simulate Scenario A in all three conditions
for ``n`` participants of a candidate population, score the logs with the study's own
metrics, and compare the mean and SD of each of the paper's five metrics with the published
values (``table2_scenario_A.csv``). The loss is the sum over condition x metric of the
squared differences of means, each divided by the paper's SD, plus the same for the SDs
at half weight. A Nelder-Mead search over the means of chosen population parameters
minimises it. Scenario B is never looked at.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from coopsteer.analysis import METRIC_UNITS, PAPER_METRICS, metrics
from coopsteer.config import CONDITIONS, DriverPopulationConfig, Settings
from coopsteer.driver.population import sample
from coopsteer.scenario import load_scenario
from coopsteer.sim.run import Trial, run_trial
from coopsteer.study.table import paper_scenario_a, table2


def simulate_a(settings: Settings, n: int, seed: int) -> pd.DataFrame:
    """Per-trial metrics of Scenario A, all conditions, for ``n`` participants."""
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
    return pd.concat(rows, ignore_index=True)


def loss(table: pd.DataFrame, paper: pd.DataFrame | None = None, sd_weight: float = 0.5) -> float:
    """Distance of a simulated Scenario A table from the paper's (see the module docstring)."""
    paper = paper_scenario_a() if paper is None else paper
    both = paper.merge(table[table["scenario"] == "A"], on=["condition", "metric"], suffixes=("_p", "_s"))
    z_mean = (both["mean_s"] - both["mean_p"]) / both["sd_p"]
    z_sd = (both["sd_s"] - both["sd_p"]) / both["sd_p"]
    return float(np.nansum(z_mean**2) + sd_weight * np.nansum(z_sd**2))


def with_means(population: DriverPopulationConfig, means: dict[str, float]) -> DriverPopulationConfig:
    """The population with the means of some parameters replaced (clipped into their bounds)."""
    update = {}
    for name, mean in means.items():
        d = getattr(population, name)
        update[name] = d.model_copy(update={"mean": float(np.clip(mean, d.low, d.high))})
    return population.model_copy(update=update)


def evaluate(settings: Settings, n: int = 10, seed: int = 1) -> tuple[float, pd.DataFrame]:
    """Loss and Table 2 (Scenario A, paper metrics) of the settings' population."""
    table = table2(simulate_a(settings, n, seed), list(PAPER_METRICS), METRIC_UNITS)
    return loss(table), table


def calibrate(settings: Settings, names: list[str], n: int = 10, seed: int = 1, max_evals: int = 60):
    """Nelder-Mead over the population means ``names``; returns (best means, loss, table)."""
    from scipy.optimize import minimize

    start = np.array([getattr(settings.driver, k).mean for k in names])
    scale = np.where(start != 0, np.abs(start), 1.0)

    def objective(x):
        population = with_means(settings.driver, dict(zip(names, x * scale, strict=True)))
        return evaluate(settings.model_copy(update={"driver": population}), n, seed)[0]

    res = minimize(objective, start / scale, method="Nelder-Mead",
                   options={"maxfev": max_evals, "xatol": 1e-2, "fatol": 1e-2, "initial_simplex": None})
    best = dict(zip(names, res.x * scale, strict=True))
    population = with_means(settings.driver, best)
    final, table = evaluate(settings.model_copy(update={"driver": population}), n, seed)
    return best, final, table
