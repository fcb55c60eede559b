"""The paper's figures: Fig. 5/6-style time courses and Figs. 7-11 bar charts (mean +- SD)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from coopsteer.sim.plot import PANELS, status_axis  # noqa: E402

CONDITION_LABELS = {"none": "No system", "gain_tuned": "Gain-tuned", "tlc": "TLC"}
CONDITION_COLORS = {"none": "#777777", "gain_tuned": "#1f77b4", "tlc": "#d62728"}


def lane_change_courses(
    trials: dict[str, pd.DataFrame],
    t_cross: dict[str, float],
    title: str,
    path,
    window_s: tuple[float, float] = (-8.0, 10.0),
):
    """Figs. 5-6: one participant's lane change in every condition, t = 0 at the marker crossing.

    ``trials`` maps condition -> log; ``t_cross`` condition -> crossing time [s]. Lateral
    position for all conditions; target, status, gain and torques for the assisted ones.
    """
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(6, 11), sharex=True)
    for cond, frame in trials.items():
        t0 = t_cross.get(cond)
        if t0 is None:
            continue
        m = (frame["t"] >= t0 + window_s[0]) & (frame["t"] <= t0 + window_s[1])
        f = frame[m]
        t = f["t"] - t0
        for ax, (col, _) in zip(axes, PANELS, strict=True):
            if cond == "none" and col not in ("y", "tau_c"):
                continue
            if col == "state" and cond != "gain_tuned":
                continue
            style = dict(color=CONDITION_COLORS[cond], lw=1.0, label=CONDITION_LABELS[cond])
            if col == "state":
                ax.step(t, f[col], where="post", **style)
            else:
                ax.plot(t, f[col], **style)
    for ax, (col, label) in zip(axes, PANELS, strict=True):
        ax.set_ylabel(label, fontsize=8)
        ax.axvline(0, color="k", lw=0.5, ls=":")
        ax.grid(alpha=0.3)
        if col == "state":
            status_axis(ax)
    axes[0].legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("time from marker crossing [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def bar_chart(
    table: pd.DataFrame, metric: str, ylabel: str, title: str, path, paper: pd.DataFrame | None = None
):
    """Figs. 7-11: mean with SD error bars per condition, scenarios side by side.

    ``table`` has columns ``scenario, condition, metric, mean, sd``; ``paper`` the same for
    the published values (drawn as hatched bars beside the simulated ones).
    """
    rows = table[table["metric"] == metric]
    scenarios = sorted(rows["scenario"].unique())
    fig, axes = plt.subplots(
        1, len(scenarios), figsize=(4.2 * len(scenarios), 3.6), sharey=True, squeeze=False
    )
    for ax, scen in zip(axes[0], scenarios, strict=True):
        conds = [c for c in CONDITION_LABELS if c in set(rows["condition"])]
        x = np.arange(len(conds))
        sim = rows[rows["scenario"] == scen].set_index("condition").reindex(conds)
        has_paper = (
            paper is not None and not paper[(paper["scenario"] == scen) & (paper["metric"] == metric)].empty
        )
        width = 0.38 if has_paper else 0.6
        offset = -width / 2 if has_paper else 0.0
        ax.bar(
            x + offset,
            sim["mean"],
            width,
            yerr=sim["sd"],
            capsize=4,
            color=[CONDITION_COLORS[c] for c in conds],
            label="simulated",
        )
        if has_paper:
            pap = paper[(paper["scenario"] == scen) & (paper["metric"] == metric)].set_index("condition")
            pap = pap.reindex(conds)
            ax.bar(
                x + width / 2,
                pap["mean"],
                width,
                yerr=pap["sd"],
                capsize=4,
                color="white",
                edgecolor=[CONDITION_COLORS[c] for c in conds],
                hatch="//",
                label="paper",
            )
            ax.legend(fontsize=7)
        ax.set_xticks(x, [CONDITION_LABELS[c] for c in conds])
        ax.set_title(f"Scenario {scen}")
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel(ylabel)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
