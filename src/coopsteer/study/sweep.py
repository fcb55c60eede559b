"""Sweeps: the study repeated over values of one setting, and the effect on the paper's metrics.

``coopsteer sweep --set estimator.window_s=0.25,0.5,1,2 --out DIR`` runs one study folder per
value (``DIR/estimator.window_s=0.5/`` ...), each complete and resumable, and writes
``DIR/sweep.csv`` (every Table 2 row with the swept value, among them ``target_followed``, the
share of lane changes the assist's target followed) and one figure per paper metric against the
value.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from coopsteer.analysis import PAPER_METRICS  # noqa: E402
from coopsteer.config import ConfigError, Settings, settings_from_dict  # noqa: E402
from coopsteer.study.conduct import StudyPlan, run_study  # noqa: E402
from coopsteer.study.figures import CONDITION_COLORS, CONDITION_LABELS  # noqa: E402
from coopsteer.study.report import build_outputs  # noqa: E402


def parse_assignment(text: str) -> tuple[str, list]:
    """``"table.field=v1,v2"`` -> (``"table.field"``, [v1, v2]) with numbers as floats."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r} needs the form table.field=value1,value2,...")
    key, raw = text.split("=", 1)
    values = []
    for item in raw.split(","):
        item = item.strip()
        try:
            values.append(float(item))
        except ValueError:
            values.append(item)
    if not values or values == [""]:
        raise ConfigError(f"--set {text!r} has no values")
    return key.strip(), values


def _with(settings: Settings, key: str, value) -> Settings:
    """The settings with ``table.field`` set to ``value`` (for ``driver.<name>``: its mean), validated."""
    table, _, field = key.partition(".")
    data = settings.model_dump()
    if table not in data or field not in data[table]:
        raise ConfigError(f"--set: '{key}' is not a setting (use table.field or driver.<name>)")
    if table == "driver":
        data[table][field]["mean"] = value
    else:
        data[table][field] = value
    return settings_from_dict(data)


def run_sweep(
    out: str | Path,
    base: Settings,
    key: str,
    values: list,
    scenarios: tuple[str, ...],
    participants: int,
    seed: int,
    workers: int | None = None,
    scheduler: str | None = None,
) -> pd.DataFrame:
    """One study per value; returns (and writes) the combined table (trials on the study's runner)."""
    out = Path(out)
    plans = [(v, StudyPlan(_with(base, key, v), scenarios, participants, seed)) for v in values]
    rows = []
    for value, plan in plans:
        folder = out / f"{key}={value:g}" if isinstance(value, float) else out / f"{key}={value}"
        run_study(folder, plan, workers=workers, scheduler=scheduler)
        build_outputs(folder)
        table = pd.read_csv(folder / "table2.csv")
        table.insert(0, key, value)
        rows.append(table)
    combined = pd.concat(rows, ignore_index=True)
    combined.to_csv(out / "sweep.csv", index=False)
    plot_sweep(combined, key, out)
    return combined


def plot_sweep(table: pd.DataFrame, key: str, out: Path) -> None:
    """One figure per paper metric: mean +- SD against the swept value, a line per condition."""
    numeric = pd.api.types.is_numeric_dtype(table[key])
    for metric in PAPER_METRICS:
        rows = table[table["metric"] == metric]
        scenarios = sorted(rows["scenario"].unique())
        fig, axes = plt.subplots(1, len(scenarios), figsize=(4.5 * len(scenarios), 3.4), squeeze=False)
        for ax, scen in zip(axes[0], scenarios, strict=True):
            for cond, label in CONDITION_LABELS.items():
                r = rows[(rows["scenario"] == scen) & (rows["condition"] == cond)]
                x = r[key] if numeric else range(len(r))
                ax.errorbar(
                    x,
                    r["mean"],
                    yerr=r["sd"],
                    marker="o",
                    capsize=3,
                    label=label,
                    color=CONDITION_COLORS[cond],
                )
            ax.set_title(f"Scenario {scen}")
            ax.set_xlabel(key)
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel(f"{metric} [{rows['unit'].iloc[0]}]")
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / f"sweep_{metric}.png", dpi=110)
        plt.close(fig)
