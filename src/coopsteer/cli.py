"""The ``coopsteer`` command line: thin Typer commands over the library.

Every command turns a known kind of bad input into one line on stderr and exit code 2.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from coopsteer.config import CONDITIONS, Settings, load_config
from coopsteer.errors import UserError, reports_errors

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Haptic shared control of steering based on cooperative status (JHRI 2015).",
)


def settings_from(path: Path | None) -> Settings:
    return load_config(path) if path is not None else Settings()


ConfigOpt = Annotated[Path | None, typer.Option("--config", "-c", help="settings TOML file")]


@app.command()
@reports_errors
def run(
    scenario: Annotated[str, typer.Option(help="A, B or the path to a scenario .toml file")] = "A",
    condition: Annotated[str, typer.Option(help="none, gain_tuned or tlc")] = "gain_tuned",
    participant: Annotated[
        int, typer.Option(help="participant number, 1-based, of the default population")
    ] = 1,
    seed: Annotated[int, typer.Option(help="seed of the population and of the trial's noise")] = 2015,
    out: Annotated[Path, typer.Option(help="Parquet log to write")] = Path("run.parquet"),
    plot: Annotated[Path | None, typer.Option(help="PNG of the Fig. 5-style time course")] = None,
    config: ConfigOpt = None,
):
    """Simulate one trial and write its log (and optionally its figure)."""
    from rich.console import Console

    from coopsteer.driver.population import sample
    from coopsteer.scenario import load_scenario
    from coopsteer.sim.run import Trial, run_trial

    if condition not in CONDITIONS:
        raise UserError(f"--condition {condition!r} is not a condition; use one of {', '.join(CONDITIONS)}")
    if participant < 1:
        raise UserError(f"--participant {participant} must be 1 or more")
    settings = settings_from(config).with_condition(condition)
    scen = load_scenario(scenario)
    person = sample(participant, seed, settings.driver)[participant - 1]
    console = Console(stderr=True)
    with console.status("compiling and simulating (the first run compiles, later ones are cached)"):
        result = run_trial(Trial(settings, person, scen, seed))
    result.save(out)
    if plot is not None:
        result.plot(plot)
    m = result.meta
    console.print(
        f"{scen.name} {person.id} {condition}: {m['duration_s']:.1f} s, {m['lane_changes']} lane "
        f"changes, {m['collisions']} collision samples, completed={m['completed']} -> {out}"
    )


@app.command()
@reports_errors
def study(
    out: Annotated[Path, typer.Option(help="study folder to write (resumed if it holds this study)")] = Path(
        "results"
    ),
    participants: Annotated[int, typer.Option(help="participants per scenario")] = 5,
    seed: Annotated[int, typer.Option(help="the one seed of the whole study")] = 2015,
    scenarios: Annotated[str, typer.Option(help="comma-separated scenario names or files")] = "A,B",
    workers: Annotated[int, typer.Option(help="local worker processes (dask.distributed)")] = 1,
    scheduler: Annotated[str | None, typer.Option(help="address of a dask.distributed scheduler")] = None,
    config: ConfigOpt = None,
):
    """Run the virtual user study and write its folder: logs, metrics, Table 2, figures, report."""
    from coopsteer.study.conduct import StudyPlan, run_study
    from coopsteer.study.report import build_outputs

    if participants < 1:
        raise UserError(f"--participants {participants} must be 1 or more")
    if workers < 1:
        raise UserError(f"--workers {workers} must be 1 or more")
    names = tuple(s.strip() for s in scenarios.split(",") if s.strip())
    if not names:
        raise UserError("--scenarios is empty; give e.g. A,B")
    plan = StudyPlan(settings_from(config), names, participants, seed)
    summary = run_study(out, plan, workers=workers, scheduler=scheduler)
    report = build_outputs(out)
    typer.echo(
        f"{summary['trials']} trials ({summary['simulated']} simulated, {summary['skipped']} already "
        f"done). Report: {report.resolve()}"
    )


@app.command()
@reports_errors
def metrics(
    logs: Annotated[list[Path], typer.Argument(help="trial logs (Parquet or CSV in the log schema)")],
    out: Annotated[Path | None, typer.Option(help="CSV to write; printed when omitted")] = None,
):
    """Segment and score your own logs with the paper's metrics (one row per log)."""
    import pandas as pd

    from coopsteer.analysis import metrics as score
    from coopsteer.sim.log import read_log

    rows = []
    for path in logs:
        frame, meta = read_log(path)
        road = meta.get("settings", {}).get("road", {})
        row = score(
            frame, lane_width_m=road.get("lane_width_m", 3.0), traffic_side=road.get("traffic_side", "left")
        )
        row.insert(0, "log", str(path))
        rows.append(row)
    table = pd.concat(rows, ignore_index=True)
    if out is None:
        typer.echo(table.to_string(index=False))
    else:
        table.to_csv(out, index=False)
        typer.echo(f"wrote {out}")


@app.command()
@reports_errors
def sweep(
    set_: Annotated[str, typer.Option("--set", help="table.field=v1,v2,... (or driver.<parameter>=...)")],
    out: Annotated[Path, typer.Option(help="folder for one study per value and sweep.csv")] = Path("sweep"),
    participants: Annotated[int, typer.Option(help="participants per scenario")] = 5,
    seed: Annotated[int, typer.Option(help="the one seed of every study in the sweep")] = 2015,
    scenarios: Annotated[str, typer.Option(help="comma-separated scenario names or files")] = "A,B",
    workers: Annotated[int, typer.Option(help="local worker processes (dask.distributed)")] = 1,
    config: ConfigOpt = None,
):
    """Repeat the study over values of one setting; see the effect on the paper's metrics."""
    from coopsteer.study.sweep import parse_assignment, run_sweep

    if participants < 1 or workers < 1:
        raise UserError("--participants and --workers must be 1 or more")
    key, values = parse_assignment(set_)
    names = tuple(s.strip() for s in scenarios.split(",") if s.strip())
    table = run_sweep(out, settings_from(config), key, values, names, participants, seed, workers)
    typer.echo(f"{len(values)} studies, {len(table)} rows -> {(out / 'sweep.csv').resolve()}")


@app.command()
@reports_errors
def calibrate(
    out: Annotated[
        Path, typer.Option(help="calibration folder (resumed if it holds this calibration)")
    ] = Path("calibration"),
    participants: Annotated[
        int, typer.Option(help="virtual participants per evaluation (>= 100 advised)")
    ] = 100,
    seed: Annotated[int, typer.Option(help="seed of the calibration population and of the search")] = 1,
    budget: Annotated[int, typer.Option(help="Optuna evaluations to add to the folder's search")] = 20,
    param: Annotated[
        list[str] | None,
        typer.Option(help="a parameter to fit: driver.<name> (mean), driver.<name>.sd or <table>.<field>"),
    ] = None,
    span: Annotated[
        float, typer.Option(help="search range: this share either side of the current value")
    ] = 0.3,
    workers: Annotated[int, typer.Option(help="local worker processes of the study runner")] = 1,
    score: Annotated[bool, typer.Option("--score", help="only score the settings (no search)")] = False,
    config: ConfigOpt = None,
):
    """Fit the driver population to the paper's Scenario A (means, SDs, stated findings) with Optuna."""
    from coopsteer.study import calibrate as cal

    if workers < 1:
        raise UserError(f"--workers {workers} must be 1 or more")
    settings = settings_from(config)
    if score:
        if param:
            raise UserError("--param names parameters to search; drop it with --score, or drop --score")
        cal.CalibrationPlan(settings, (), participants, seed, span)
        result = cal.evaluate(settings, participants, seed, out / "score", workers)
    else:
        plan = cal.CalibrationPlan(settings, tuple(param or cal.CALIBRATED), participants, seed, span)
        study = cal.calibrate(out, plan, budget, workers)
        best = study.best_trial
        typer.echo(
            f"best of {len(study.trials)} evaluations (#{best.number}): "
            + ", ".join(f"{k} = {v:.4g}" for k, v in best.params.items())
        )
        result = cal.score_folder(out / "candidates" / f"{best.number:04d}", seed)
    typer.echo(cal.comparison(result).round(3).to_string(index=False))
    typer.echo(", ".join(f"{k} {v:.3g}" for k, v in result.terms.items()) + f"; loss {result.loss:.3g}")
    typer.echo(f"-> {out.resolve()}")


@app.command()
@reports_errors
def claims(folder: Annotated[Path, typer.Argument(help="a study folder (coopsteer study --out DIR)")]):
    """Check the paper's stated Scenario A findings on a study folder; write DIR/claims.csv."""
    from coopsteer.study.claims import check_claims, claims_text

    typer.echo(claims_text(check_claims(folder)))
    typer.echo(f"-> {(folder / 'claims.csv').resolve()}")


@app.command()
@reports_errors
def population(
    out: Annotated[Path, typer.Option(help="folder for participants.csv, manifest.json and figures")],
    participants: Annotated[int, typer.Option(help="participants to draw")] = 5,
    seed: Annotated[
        int, typer.Option(help="seed of the draw (a study with this seed draws the same)")
    ] = 2015,
    config: ConfigOpt = None,
):
    """Draw the virtual participants and write who drove: their parameters and figures."""
    from coopsteer.study.participants import write_population

    table = write_population(out, settings_from(config), participants, seed)
    typer.echo(f"{len(table)} participants -> {(out / 'participants.csv').resolve()}")


def _register_realtime() -> None:
    try:
        from coopsteer.realtime.commands import drive, wheel_app
    except ImportError:
        return
    app.command()(reports_errors(drive))
    app.add_typer(wheel_app, name="wheel", help="force-feedback wheel tools")


_register_realtime()


def main() -> None:  # pragma: no cover - console entry
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
