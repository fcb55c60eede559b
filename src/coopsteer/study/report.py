"""The study's outputs from its logs: metrics.csv, table2.csv/.md, stats.csv, figures, report.html.

:func:`build_outputs` reads only the folder (manifest and logs), so it serves the virtual
study and real people's drives (``coopsteer drive``) alike.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import pandas as pd

from coopsteer.analysis import METRIC_UNITS, PAPER_METRICS, metrics, repeated_measures, segment
from coopsteer.sim.log import read_parquet
from coopsteer.study.claims import check_claims
from coopsteer.study.figures import bar_chart, lane_change_courses
from coopsteer.study.lane_changes import lane_change_table
from coopsteer.study.robustness import write_robustness
from coopsteer.study.table import comparison_a, paper_scenario_a, table2, table2_markdown

FIGURES = {  # figure number -> (metric, axis label)
    7: ("rms_e", "RMS(e) [m]"),
    8: ("rms_tau_c", "RMS(τ_c) [N·m]"),
    9: ("max_abs_tau_c", "max|τ_c| [N·m]"),
    10: ("srr", "SRR [1/s]"),
    11: ("max_abs_theta", "max|θ| [deg]"),
}


def score_logs(folder: Path) -> tuple[pd.DataFrame, dict[tuple, pd.DataFrame]]:
    """Score every log in ``folder/logs``: one metrics row per log.

    Parameters
    ----------
    folder : Path
        A study or session folder.

    Returns
    -------
    tuple of (pandas.DataFrame, dict)
        The rows, and the logs keyed by (scenario, participant, condition).
    """
    rows, logs = [], {}
    for path in sorted((folder / "logs").glob("*.parquet")):
        frame, meta = read_parquet(path)
        road = meta.get("settings", {}).get("road", {})
        row = metrics(
            frame, lane_width_m=road.get("lane_width_m", 3.0), traffic_side=road.get("traffic_side", "left")
        )
        key = (meta.get("scenario"), meta.get("participant"), meta.get("condition"))
        row.insert(0, "scenario", key[0])
        row.insert(1, "participant", key[1])
        row.insert(2, "condition", key[2])
        row.insert(3, "position", meta.get("position"))
        row["completed"] = meta.get("completed")
        row["collision_samples"] = meta.get("collisions")
        row["log"] = f"logs/{path.name}"
        rows.append(row)
        logs[key] = frame
    if not rows:
        raise FileNotFoundError(f"{folder / 'logs'} holds no trial logs; run the study or drive first")
    return pd.concat(rows, ignore_index=True), logs


def study_rows(folder: Path) -> tuple[pd.DataFrame, dict[tuple, pd.DataFrame]]:
    """Read the per-trial rows and the logs the figures show.

    A virtual study's rows are its ``metrics.parquet`` (scored in memory while it ran); only the
    logs of the first participants per scenario, where kept, are read for Figs. 5-6. A folder
    without it (a session of real drives) is scored from its logs (:func:`score_logs`).

    Parameters
    ----------
    folder : Path
        A study or session folder.

    Returns
    -------
    tuple of (pandas.DataFrame, dict)
        The rows (as ``metrics.csv``) and the shown logs by (scenario, participant, condition).
    """
    path = folder / "metrics.parquet"
    if not path.exists():
        return score_logs(folder)
    per_trial = pd.read_parquet(path)
    logs = {}
    for scen, group in per_trial.groupby("scenario", sort=True):
        shown = sorted(group.loc[group["log"] != "", "participant"].unique())[:2]
        for row in group[group["participant"].isin(shown)].itertuples():
            logs[(scen, row.participant, row.condition)] = read_parquet(folder / row.log)[0]
    return per_trial, logs


def first_crossing(frame: pd.DataFrame, road: dict) -> float | None:
    """Find the time of the CG's marker crossing in the trial's first lane change.

    Parameters
    ----------
    frame : pandas.DataFrame
        One trial's log.
    road : dict
        The ``road`` settings (lane width, traffic side).

    Returns
    -------
    float or None
        The crossing time [s] (the segmentation's), or None without a lane change.
    """
    seg = segment(
        frame, lane_width_m=road.get("lane_width_m", 3.0), traffic_side=road.get("traffic_side", "left")
    )
    return seg.lane_changes[0].t_cross if seg.lane_changes else None


def time_course_figures(logs: dict, figdir: Path, road: dict) -> list[Path]:
    """Draw Figs. 5 (Scenario A) and 6 (Scenario B): two participants, every condition.

    Parameters
    ----------
    logs : dict
        Logs keyed by (scenario, participant, condition).
    figdir : Path
        Folder of the figures.
    road : dict
        The ``road`` settings.

    Returns
    -------
    list of Path
        The figures written.
    """
    out = []
    for fig_no, scen in ((5, "A"), (6, "B")):
        people = sorted({k[1] for k in logs if k[0] == scen})[:2]
        for person in people:
            trials = {
                c: logs[(scen, person, c)] for c in ("none", "gain_tuned", "tlc") if (scen, person, c) in logs
            }
            cross = {c: first_crossing(f, road) for c, f in trials.items()}
            path = figdir / f"fig{fig_no}_{scen}_{person}.png"
            lane_change_courses(
                trials, cross, f"Fig. {fig_no}: Scenario {scen}, {person}, first lane change", path
            )
            out.append(path)
    return out


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    img = f'<img src="data:image/png;base64,{data}" alt="{path.name}">'
    return f"<figure>{img}<figcaption>{path.name}</figcaption></figure>"


def _table_html(frame: pd.DataFrame) -> str:
    return frame.to_html(index=False, float_format=lambda v: f"{v:.4g}", border=0, classes="t")


def write_report(
    folder: Path,
    manifest: dict,
    per_trial: pd.DataFrame,
    table: pd.DataFrame,
    stats: pd.DataFrame,
    figures: list[Path],
    sections: list[str] = (),
) -> Path:
    """Write a self-contained HTML report: tables, figures inline, settings and version.

    Parameters
    ----------
    folder : Path
        The study folder.
    manifest : dict
        Its manifest.
    per_trial : pandas.DataFrame
        One row per trial.
    table : pandas.DataFrame
        Table 2.
    stats : pandas.DataFrame
        The repeated-measures statistics.
    figures : list of Path
        The figures to embed.
    sections : list of str
        Further HTML sections.

    Returns
    -------
    Path
        ``report.html``.
    """
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>coopsteer study report</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
        "table.t{border-collapse:collapse;font-size:12px}table.t td,table.t th{padding:2px 6px;"
        "border-bottom:1px solid #ddd}img{max-width:100%}figure{margin:1em 0}</style></head><body>",
        "<h1>coopsteer: virtual user study</h1>",
        f"<p>Version {html.escape(str(manifest.get('version')))}, seed {manifest.get('seed')}, "
        f"{manifest.get('n_participants', '?')} participants per scenario, scenarios "
        f"{', '.join(manifest.get('scenarios', []))}. Scenario A is the calibration target (the paper's "
        "values beside ours); Scenario B is simulated only — its measured values are held out.</p>",
        "<h2>Table 2 (simulated)</h2>",
        _table_html(table[table["metric"].isin(PAPER_METRICS)]),
        "<h2>Scenario A: simulated beside the paper</h2>",
    ]
    if (table["scenario"] == "A").any():
        parts.append(_table_html(comparison_a(table)))
    parts += [
        *sections,
        "<h2>Repeated-measures statistics</h2>",
        _table_html(stats),
        "<h2>Figures</h2>",
        *[_img(p) for p in figures],
        "<h2>Further metrics</h2>",
        _table_html(table[~table["metric"].isin(PAPER_METRICS)]),
        "<h2>Every trial</h2>",
        _table_html(per_trial),
        "<h2>Settings</h2><pre>",
        html.escape(json.dumps(manifest.get("settings", {}), indent=1)),
        "</pre></body></html>",
    ]
    path = folder / "report.html"
    path.write_text("\n".join(parts))
    return path


def build_outputs(folder: str | Path) -> Path:
    """Write all outputs of a study or session folder: metrics, Table 2, statistics, figures, report.

    Parameters
    ----------
    folder : str or Path
        The folder (its ``metrics.parquet``, else its logs, are scored).

    Returns
    -------
    Path
        The report's path.
    """
    folder = Path(folder)
    manifest_path = folder / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
    per_trial, logs = study_rows(folder)
    per_trial.to_csv(folder / "metrics.csv", index=False)
    extra = [m for m in METRIC_UNITS if m not in PAPER_METRICS and m in per_trial.columns]
    metric_list = list(PAPER_METRICS) + extra
    table = table2(per_trial, metric_list, METRIC_UNITS)
    table.to_csv(folder / "table2.csv", index=False)
    (folder / "table2.md").write_text(table2_markdown(table, list(PAPER_METRICS)))
    stats = repeated_measures(per_trial, list(PAPER_METRICS))
    stats.to_csv(folder / "stats.csv", index=False)
    figdir = folder / "figures"
    figdir.mkdir(exist_ok=True)
    figures = time_course_figures(logs, figdir, manifest.get("settings", {}).get("road", {}))
    paper = paper_scenario_a()
    for no, (metric, label) in FIGURES.items():
        path = figdir / f"fig{no}_{metric}.png"
        bar_chart(table, metric, label, f"Fig. {no}: {label}, mean ± SD", path, paper)
        figures.append(path)
    return write_report(folder, manifest, per_trial, table, stats, figures, findings(folder, per_trial))


def findings(folder: Path, per_trial: pd.DataFrame) -> list[str]:
    """Write the report's sections on the lane changes: robustness and the paper's claims.

    They read the trials' logs, so they cover the trials whose logs the study kept (``--logs``).

    Parameters
    ----------
    folder : Path
        The study folder.
    per_trial : pandas.DataFrame
        One row per trial, with its ``log``.

    Returns
    -------
    list of str
        HTML sections.
    """
    if "log" in per_trial.columns:
        per_trial = per_trial[per_trial["log"].fillna("") != ""]
    if per_trial.empty:
        return [
            "<h2>Robustness and the paper's findings</h2><p>Not shown: they read the trials' logs, "
            "and this study kept none (<code>--logs none</code>).</p>"
        ]
    events = lane_change_table(folder, per_trial)
    followed, drivers, figure = write_robustness(folder, events)
    parts = ["<h2>Robustness: lane changes the assist followed</h2>", _table_html(followed), _img(figure)]
    parts += ["<h3>Per driver</h3>", _table_html(drivers)]
    if (per_trial["scenario"] == "A").any():
        claims = check_claims(folder, events)
        parts += ["<h2>The paper's Scenario A findings</h2>", _table_html(claims.drop(columns="rule"))]
    return parts
