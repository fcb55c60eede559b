"""Table 2 of the paper: mean and SD per scenario x condition x metric, and its Markdown layout."""

from __future__ import annotations

from importlib import resources

import pandas as pd

from coopsteer.config import CONDITIONS
from coopsteer.study.figures import CONDITION_LABELS

TABLE2_COLUMNS = ["scenario", "condition", "metric", "unit", "mean", "sd", "n"]
PAPER_LABELS = {
    "rms_e": "RMS(e) [m]",
    "rms_tau_c": "RMS(τ_c) [Nm]",
    "max_abs_tau_c": "max(|τ_c|) [Nm]",
    "srr": "SRR [1/s]",
    "max_abs_theta": "max|θ| [deg]",
}


def table2(per_trial: pd.DataFrame, metrics: list[str], units: dict[str, str]) -> pd.DataFrame:
    """Compute mean and sample SD (ddof = 1) over participants, in the columns of Table 2.

    Parameters
    ----------
    per_trial : pandas.DataFrame
        One row per trial (``metrics.csv``).
    metrics : list of str
        The metric columns to summarise.
    units : dict
        Unit of each metric.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`TABLE2_COLUMNS`, one row per scenario x condition x metric.
    """
    rows = []
    for (scen, cond), group in per_trial.groupby(["scenario", "condition"], sort=False):
        for m in metrics:
            values = group[m].dropna()
            rows.append(
                {
                    "scenario": scen,
                    "condition": cond,
                    "metric": m,
                    "unit": units.get(m, ""),
                    "mean": values.mean(),
                    "sd": values.std(ddof=1),
                    "n": int(values.size),
                }
            )
    out = pd.DataFrame(rows, columns=TABLE2_COLUMNS)
    order = {c: i for i, c in enumerate(CONDITIONS)}
    out["_c"] = out["condition"].map(order)
    out["_m"] = out["metric"].map({m: i for i, m in enumerate(metrics)})
    return out.sort_values(["scenario", "_m", "_c"]).drop(columns=["_c", "_m"]).reset_index(drop=True)


def paper_scenario_a() -> pd.DataFrame:
    """Read the published Scenario A values (the calibration target).

    Returns
    -------
    pandas.DataFrame
        Condition, metric, unit, mean and SD of the paper's Table 2, Scenario A.
    """
    with resources.files("coopsteer.study").joinpath("table2_scenario_A.csv").open() as f:
        return pd.read_csv(f)


def _cell(row) -> str:
    if row is None or pd.isna(row["mean"]):
        return "–"
    return f"{row['mean']:.3g}({row['sd']:.3g})"


def table2_markdown(table: pd.DataFrame, metrics: list[str]) -> str:
    """Lay out Table 2 as the paper does: metrics down, scenario x condition across, mean(SD).

    Parameters
    ----------
    table : pandas.DataFrame
        The output of :func:`table2`.
    metrics : list of str
        The metrics, in row order.

    Returns
    -------
    str
        The Markdown table.
    """
    scenarios = sorted(table["scenario"].unique())
    idx = table.set_index(["scenario", "condition", "metric"])
    head = "| | " + " | ".join(f"{s}: {CONDITION_LABELS[c]}" for s in scenarios for c in CONDITIONS) + " |"
    lines = [head, "|" + "---|" * (1 + len(scenarios) * len(CONDITIONS))]
    for m in metrics:
        cells = []
        for s in scenarios:
            for c in CONDITIONS:
                cells.append(_cell(idx.loc[(s, c, m)] if (s, c, m) in idx.index else None))
        unit = table.loc[table["metric"] == m, "unit"].iloc[0] if (table["metric"] == m).any() else ""
        lines.append(f"| {PAPER_LABELS.get(m, f'{m} [{unit}]')} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def comparison_a(table: pd.DataFrame) -> pd.DataFrame:
    """Set simulated Scenario A beside the paper's values, with the simulated-minus-paper difference.

    Parameters
    ----------
    table : pandas.DataFrame
        The output of :func:`table2`.

    Returns
    -------
    pandas.DataFrame
        One row per condition x metric of the paper's Scenario A.
    """
    paper = paper_scenario_a()
    sim = table[table["scenario"] == "A"][["condition", "metric", "mean", "sd"]]
    both = paper.merge(sim, on=["condition", "metric"], suffixes=("_paper", "_sim"))
    both["diff"] = both["mean_sim"] - both["mean_paper"]
    return both[["condition", "metric", "unit", "mean_paper", "sd_paper", "mean_sim", "sd_sim", "diff"]]
