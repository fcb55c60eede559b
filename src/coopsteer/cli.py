"""The ``coopsteer`` command line: thin Typer commands over the library.

Every command turns a known kind of bad input into one line on stderr and exit code 2.
"""

from __future__ import annotations

import sys
import warnings
from contextlib import contextmanager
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
WorkersOpt = Annotated[
    int | None,
    typer.Option(help="local worker processes (default: one per core above 48 trials, capped at the cores)"),
]
SchedulerOpt = Annotated[str | None, typer.Option(help="address of a dask.distributed scheduler")]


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
    ctx: typer.Context,
    out: Annotated[Path, typer.Option(help="study folder to write (resumed if it holds this study)")] = Path(
        "results"
    ),
    participants: Annotated[int, typer.Option(help="participants per scenario")] = 5,
    seed: Annotated[int, typer.Option(help="the one seed of the whole study")] = 2015,
    scenarios: Annotated[str, typer.Option(help="comma-separated scenario names or files")] = "A,B",
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    logs: Annotated[
        str | None,
        typer.Option(help="logs to keep: all, first (Figs. 5-6 only) or none; default all up to 60 trials"),
    ] = None,
    yes: Annotated[bool, typer.Option("--yes", help="run a large study without asking")] = False,
    add_participants: Annotated[
        int | None, typer.Option(help="extend the study in --out by this many participants")
    ] = None,
    config: ConfigOpt = None,
):
    """Run the virtual user study and write its folder: logs, metrics, Table 2, figures, report."""
    from coopsteer.study.conduct import StudyPlan, extend_plan, run_study
    from coopsteer.study.report import build_outputs

    if add_participants is not None:
        given = [n for n in ("participants", "seed", "scenarios", "config") if _given(ctx, n)]
        if given:
            raise UserError(
                f"--add-participants reads the study's settings from {out}; leave out --{given[0]}"
            )
        plan = extend_plan(out, add_participants)
    else:
        if participants < 1:
            raise UserError(f"--participants {participants} must be 1 or more")
        names = tuple(s.strip() for s in scenarios.split(",") if s.strip())
        if not names:
            raise UserError("--scenarios is empty; give e.g. A,B")
        plan = StudyPlan(settings_from(config), names, participants, seed)
    with _one_line_warnings():
        workers = _confirm_cost(plan, logs, workers, scheduler, yes)
        summary = run_study(
            out, plan, workers=workers, scheduler=scheduler, logs=logs, extending=add_participants is not None
        )
    report = build_outputs(out)
    typer.echo(
        f"{summary['trials']} trials ({summary['simulated']} simulated, {summary['skipped']} already "
        f"done). Report: {report.resolve()}"
    )


@contextmanager
def _one_line_warnings():
    """Warnings (a capped worker count, ...) as one ``coopsteer:`` line each on stderr."""
    with warnings.catch_warnings():
        warnings.showwarning = lambda message, *args, **kwargs: typer.echo(f"coopsteer: {message}", err=True)
        yield


def _given(ctx: typer.Context, name: str) -> bool:
    """Whether option ``name`` was given (on the command line or in the environment), not defaulted."""
    source = ctx.get_parameter_source(name)
    return source is not None and source.name != "DEFAULT"


def _confirm_cost(plan, logs, workers, scheduler, yes) -> int | None:
    """Bound the work: cap the workers at the cores, print the estimate, ask above the threshold."""
    from coopsteer.study.conduct import estimate
    from coopsteer.study.runner import IN_PROCESS_UP_TO, resolve_workers

    n_trials = plan.n_participants * 3 * len(plan.scenarios)
    n_workers = resolve_workers(n_trials, workers, scheduler)
    cost = estimate(plan, logs, max(1, n_workers))
    if cost.large and not yes and not sys.stdin.isatty():
        raise UserError(f"this study is large ({cost}); add --yes to run it, or use fewer --participants")
    if n_trials > IN_PROCESS_UP_TO:
        typer.echo(f"{cost} on {scheduler or f'{n_workers} worker(s)'}", err=True)
    if cost.large and not yes and not typer.confirm("run it?", err=True):
        raise typer.Exit(1)
    return None if scheduler else n_workers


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
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    config: ConfigOpt = None,
):
    """Repeat the study over values of one setting; see the effect on the paper's metrics."""
    from coopsteer.study.sweep import parse_assignment, run_sweep

    if participants < 1:
        raise UserError("--participants must be 1 or more")
    key, values = parse_assignment(set_)
    names = tuple(s.strip() for s in scenarios.split(",") if s.strip())
    with _one_line_warnings():
        table = run_sweep(
            out, settings_from(config), key, values, names, participants, seed, workers, scheduler
        )
    typer.echo(f"{len(values)} studies, {len(table)} rows -> {(out / 'sweep.csv').resolve()}")


@app.command()
@reports_errors
def sensitivity(
    param: Annotated[
        list[str], typer.Option(help="a setting and its range, table.field=low:high; repeatable")
    ],
    samples: Annotated[
        int, typer.Option(help="Sobol' base samples N (a power of two); N*(D+2) points")
    ] = 1024,
    participants: Annotated[int, typer.Option(help="participants at every point")] = 5,
    scenarios: Annotated[str, typer.Option(help="comma-separated scenario names or files")] = "A",
    seed: Annotated[int, typer.Option(help="seed of the points and the participants")] = 2015,
    out: Annotated[Path, typer.Option(help="folder for points.parquet, sensitivity.csv and .png")] = Path(
        "sensitivity"
    ),
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    config: ConfigOpt = None,
):
    """Sobol' sensitivity (first order and total, with CIs) of the paper's metrics to settings."""
    from coopsteer.study.sensitivity import parse_range, run_sensitivity

    ranges = [parse_range(p) for p in param]
    names = tuple(s.strip() for s in scenarios.split(",") if s.strip())
    with _one_line_warnings():
        table = run_sensitivity(
            out,
            settings_from(config),
            ranges,
            samples,
            participants,
            names,
            seed,
            workers=workers,
            scheduler=scheduler,
        )
    top = table.dropna().sort_values("ST", ascending=False).head(5)
    typer.echo(top.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    typer.echo(f"{len(table)} indices -> {(out / 'sensitivity.csv').resolve()}")


@app.command()
@reports_errors
def power(
    n: Annotated[
        str, typer.Option("--n", help="participant counts to assess, e.g. 5,10,15,20")
    ] = "5,10,15,20",
    studies: Annotated[int, typer.Option(help="simulated experiments per count")] = 1000,
    pool: Annotated[
        int | None, typer.Option(help="virtual participants to draw from (default 4 x max n)")
    ] = None,
    alpha: Annotated[float, typer.Option(help="significance level, after Holm's correction")] = 0.05,
    scenarios: Annotated[str, typer.Option(help="comma-separated scenario names or files")] = "A,B",
    seed: Annotated[int, typer.Option(help="seed of the pool and of the draws")] = 2015,
    out: Annotated[Path, typer.Option(help="folder for the pool study, power.csv and power.png")] = Path(
        "power"
    ),
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    config: ConfigOpt = None,
):
    """Simulation-based power of the paper's comparisons for each participant count."""
    from coopsteer.study.power import parse_counts, run_power

    counts = parse_counts(n)
    names = tuple(s.strip() for s in scenarios.split(",") if s.strip())
    with _one_line_warnings():
        table = run_power(
            out,
            settings_from(config),
            names,
            counts,
            pool,
            studies,
            seed,
            alpha,
            workers=workers,
            scheduler=scheduler,
        )
    wide = table[table["test"] == "paired_t"].pivot_table(
        index=["scenario", "metric", "comparison"], columns="n", values="power"
    )
    typer.echo(wide.to_string(float_format=lambda v: f"{v:.2f}"))
    typer.echo(f"power (paired t, Holm) -> {(out / 'power.csv').resolve()}")


CALIBRATED = ("driver.lc_duration_s", "driver.motor_noise_nm", "driver.wander_m", "vehicle.feel_factor")


@app.command()
@reports_errors
def calibrate(
    participants: Annotated[int, typer.Option(help="virtual participants per evaluation")] = 10,
    seed: Annotated[int, typer.Option(help="seed of the calibration population")] = 1,
    evals: Annotated[int, typer.Option(help="Nelder-Mead evaluations; 0 only scores the settings")] = 0,
    param: Annotated[
        list[str] | None,
        typer.Option(help="a parameter to fit: driver.<name> (its mean) or <table>.<field>; repeatable"),
    ] = None,
    config: ConfigOpt = None,
):
    """Score (and optionally fit) the driver population against the paper's Scenario A values."""
    from coopsteer.study.calibrate import calibrate as fit
    from coopsteer.study.calibrate import current_value, evaluate

    if participants < 1:
        raise UserError(f"--participants {participants} must be 1 or more")
    if evals < 0:
        raise UserError(f"--evals {evals} must be 0 (score only) or more")
    settings = settings_from(config)
    names = list(param or CALIBRATED)
    for name in names:
        try:
            current_value(settings, name)
        except (AttributeError, ValueError):
            raise UserError(
                f"--param {name!r} is not a setting; use driver.<parameter> or e.g. vehicle.feel_factor"
            ) from None
    if evals > 0:
        best, value, table, followed = fit(settings, names, participants, seed, evals)
        typer.echo("fitted: " + ", ".join(f"{k} = {v:.4g}" for k, v in best.items()))
    else:
        value, table, followed = evaluate(settings, participants, seed)
    pivot = table.pivot(index="metric", columns="condition", values="mean")
    typer.echo(pivot.round(3).to_string())
    typer.echo(f"loss {value:.2f}; gain-tuned lane changes followed by the target switch: {followed:.1%}")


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
