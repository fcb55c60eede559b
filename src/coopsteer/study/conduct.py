"""Running the virtual user study: every trial of the design, resumable and reproducible.

A study folder holds ``manifest.json`` (settings, seed, participants, version), one log per
trial in ``logs/`` (written atomically, so an interrupted trial leaves nothing behind), and
the outputs of :func:`coopsteer.study.report.build_outputs`. Started again with the same
settings, a study skips the trials whose logs are already there; with other settings it
refuses, so nothing written is mixed up or lost.
"""

from __future__ import annotations

import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from coopsteer import __version__
from coopsteer.codes import CONDITIONS, condition_error, is_condition
from coopsteer.config import ConfigError, Settings, check_seed
from coopsteer.driver.population import Participant, sample
from coopsteer.results import (
    LOGS,
    MANIFEST,
    check_folder,
    provenance,
    read_manifest,
    same_study,
    write_json_atomic,
)
from coopsteer.scenario.traffic import Scenario, load_scenario
from coopsteer.sim.log import read_parquet
from coopsteer.sim.run import Trial, TrialResult, run_trial
from coopsteer.study.design import TrialSpec, design, log_name

_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def check_scenario(settings: Settings, scenario: Scenario, source: str) -> None:
    """Refuse a scenario a study cannot use with these settings (ConfigError naming the fix).

    Its name must be usable in file names and tables, and a road of one lane cannot hold a
    scenario whose slower vehicles ahead in the travel lane must be overtaken.

    Parameters
    ----------
    settings : Settings
        The study's settings (road and speed).
    scenario : Scenario
        The scenario.
    source : str
        What the user gave (a name or a path), for the message.
    """
    if not _SAFE_NAME.match(scenario.name):
        raise ConfigError(
            f"scenario {source}: name {scenario.name!r} must be letters, digits, '_', '.' or '-' "
            '(it names the log files and the tables); set name = "..." in the file'
        )
    host_mps = settings.vehicle.speed_mps
    blocking = [v.id for v in scenario.vehicle if v.lane == 0 and v.x_m > 0 and v.speed_kph / 3.6 < host_mps]
    if settings.road.n_lanes < 2 and blocking:
        raise ConfigError(
            f"road.n_lanes = 1 leaves no lane to overtake the slower vehicles of scenario "
            f"'{scenario.name}' ({', '.join(blocking[:3])}...); use road.n_lanes = 2 or more"
        )


def check_conditions(conditions: tuple[str, ...]) -> None:
    """Refuse an empty list, an unknown condition or one given twice.

    Parameters
    ----------
    conditions : tuple of str
        Built-in keys or user assists ``file.py:function``.

    Raises
    ------
    ConfigError
        Naming the condition at fault and the fix; also when two user assists share a log name.
    """
    if not conditions:
        raise ConfigError("--conditions is empty; give one or more, e.g. none,gain_tuned,tlc")
    for c in conditions:
        if not is_condition(c):
            raise ConfigError(condition_error(c, "--conditions:"))
    twice = sorted({c for c in conditions if conditions.count(c) > 1})
    if twice:
        raise ConfigError(f"--conditions gives {twice[0]} twice; give each condition once")
    names = [log_name("", "", c) for c in conditions]
    clash = sorted({c for c, n in zip(conditions, names, strict=True) if names.count(n) > 1})
    if clash:
        raise ConfigError(f"--conditions: {' and '.join(clash)} share a log name; rename one function")


@dataclass(frozen=True)
class StudyPlan:
    """What a study is: settings, scenarios, participant count, seed and the conditions compared."""

    settings: Settings
    scenarios: tuple[str, ...] = ("A", "B")
    n_participants: int = 5
    seed: int = 2015
    conditions: tuple[str, ...] = CONDITIONS

    def __post_init__(self) -> None:
        """Check the plan before anything is written: seed, participant count, every scenario."""
        check_seed(self.seed)
        if self.n_participants < 1:
            raise ConfigError(f"a study needs at least one participant, not {self.n_participants}")
        if not self.scenarios:
            raise ConfigError("a study needs at least one scenario")
        check_conditions(self.conditions)
        seen: dict[str, str] = {}
        for source in self.scenarios:
            scenario = load_scenario(source)
            check_scenario(self.settings, scenario, source)
            if source in seen.values():
                raise ConfigError(f"scenario {source} is given twice in --scenarios; give each scenario once")
            if scenario.name in seen:
                raise ConfigError(
                    f"scenarios {seen[scenario.name]} and {source} are both named '{scenario.name}'; "
                    'give each scenario once, and a copied scenario file its own name = "..."'
                )
            seen[scenario.name] = source

    def scenario_names(self) -> tuple[str, ...]:
        """The scenarios' own names (a file's ``name``), in the order given."""
        return tuple(load_scenario(s).name for s in self.scenarios)

    def participants(self) -> list[Participant]:
        return sample(self.n_participants, self.seed, self.settings.driver)

    def manifest(self) -> dict:
        return {
            "version": __version__,
            "seed": self.seed,
            "scenarios": list(self.scenarios),
            "n_participants": self.n_participants,
            "settings": self.settings.model_dump(mode="json"),
            "participants": [p.as_dict() for p in self.participants()],
        } | ({} if self.conditions == CONDITIONS else {"conditions": list(self.conditions)})


def prepare_folder(out: Path, plan: StudyPlan) -> dict:
    """Check that ``out`` is new or holds this same study, and make its ``logs/``.

    Parameters
    ----------
    out : Path
        The study folder.
    plan : StudyPlan
        The study.

    Returns
    -------
    dict
        The study's manifest; :class:`ConfigError` if ``out`` holds another study.
    """
    old = read_manifest(out)
    manifest = plan.manifest()
    if old is not None and not same_study(old, manifest):
        raise ConfigError(
            f"{out} holds a study with other settings, seed or participants; "
            "use another --out folder (or remove it) to run this one"
        )
    (out / LOGS).mkdir(parents=True, exist_ok=True)
    return manifest


def simulate_one(
    settings: Settings, scenario: str | Path, condition: str, participant: int, seed: int
) -> TrialResult:
    """Simulate one trial: participant number ``participant`` (1-based) of the population of ``seed``.

    Parameters
    ----------
    settings : Settings
        The settings; ``condition`` replaces their ``assist.condition``.
    scenario : str or Path
        ``"A"``, ``"B"`` or a scenario file.
    condition : str
        ``"none"``, ``"gain_tuned"`` or ``"tlc"``.
    participant : int
        Which participant of the sampled population drives, from 1.
    seed : int
        Seed of the population and of the trial's noise.

    Returns
    -------
    TrialResult
        The log and its metadata (``.save()``, ``.plot()``, ``.to_pandas()``).
    """
    if isinstance(participant, bool) or not isinstance(participant, int) or participant < 1:
        raise ConfigError(f"participant {participant!r} must be a whole number 1 or more")
    settings = settings.with_condition(condition)
    scen = load_scenario(scenario)
    check_scenario(settings, scen, str(scenario))
    person = sample(participant, check_seed(seed), settings.driver)[participant - 1]
    return run_trial(Trial(settings, person, scen, seed))


def _done(path: Path) -> bool:
    if not path.exists():
        return False
    try:
        read_parquet(path)
    except Exception:  # noqa: BLE001 - an unreadable log is simply redone
        return False
    return True


def run_spec(plan: StudyPlan, spec: TrialSpec, participants: list[Participant], out: Path) -> Path:
    """Simulate one trial of the design and write its log atomically.

    Parameters
    ----------
    plan : StudyPlan
        The study.
    spec : TrialSpec
        The trial.
    participants : list of Participant
        The study's sampled participants.
    out : Path
        The study folder.

    Returns
    -------
    Path
        The log written.
    """
    scenario = load_scenario(plan.scenarios[plan.scenario_names().index(spec.scenario)])
    trial = Trial(
        plan.settings.with_condition(spec.condition),
        participants[spec.participant_index],
        scenario,
        plan.seed,
    )
    result = run_trial(trial)
    result.meta.update(position=spec.position)
    return result.save(out / LOGS / spec.log_name)


def run_study(
    out: str | Path, plan: StudyPlan, progress: bool = True, workers: int = 1, scheduler: str | None = None
) -> dict:
    """Run every trial not yet in ``out`` and write the manifest.

    ``workers > 1`` runs trials in that many local processes, and ``scheduler`` (an address
    such as ``tcp://host:8786``) on an existing dask.distributed cluster; either way each
    trial writes its own log atomically, so the result is the same as a serial run.

    Parameters
    ----------
    out : str or Path
        The study folder (new, or holding this study).
    plan : StudyPlan
        The study.
    progress : bool
        Show a progress bar.
    workers : int
        Local worker processes.
    scheduler : str, optional
        Address of a dask.distributed scheduler.

    Returns
    -------
    dict
        ``trials``, ``simulated`` (now) and ``skipped`` (already done).
    """
    out = check_folder(out)
    manifest = prepare_folder(out, plan)
    participants = plan.participants()
    specs = design(plan.scenario_names(), [p.id for p in participants], plan.seed, plan.conditions)
    manifest["design"] = [spec.__dict__ | {"log": spec.log_name} for spec in specs]
    manifest["provenance"] = provenance()
    write_json_atomic(out / MANIFEST, manifest)
    todo = [s for s in specs if not _done(out / LOGS / s.log_name)]
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, disable=not progress, transient=True) as bar:
        task = bar.add_task("simulating trials", total=len(specs), completed=len(specs) - len(todo))
        if workers > 1 or scheduler:
            _run_distributed(plan, todo, participants, out, workers, scheduler, lambda: bar.advance(task))
        else:
            for spec in todo:
                bar.update(task, description=f"{spec.scenario} {spec.participant} {spec.condition}")
                run_spec(plan, spec, participants, out)
                bar.advance(task)
    return {"trials": len(specs), "simulated": len(todo), "skipped": len(specs) - len(todo)}


def _run_distributed(plan, todo, participants, out, workers, scheduler, advance) -> None:
    """Submit the trials to a dask.distributed cluster (local processes unless ``scheduler``)."""
    from dask.distributed import Client, LocalCluster, as_completed

    scratch = tempfile.TemporaryDirectory(prefix="coopsteer-dask-")  # removed after, unlike dask's own
    if scheduler:
        client = Client(scheduler)
        cluster = None
    else:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,
            local_directory=scratch.name,
        )
        client = Client(cluster)
    try:
        futures = [client.submit(run_spec, plan, spec, participants, out, pure=False) for spec in todo]
        for future in as_completed(futures):
            future.result()
            advance()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        scratch.cleanup()


def conduct_study(
    out: str | Path, plan: StudyPlan, workers: int = 1, scheduler: str | None = None, progress: bool = True
) -> dict:
    """Run the study into ``out`` and write its outputs (``coopsteer study``); the summary and report path.

    Parameters
    ----------
    out : str or Path
        The study folder: new, or holding this same study (then only missing trials run).
    plan : StudyPlan
        Settings, scenarios, participants and seed.
    workers : int
        Local worker processes (1: this process).
    scheduler : str, optional
        Address of a dask.distributed scheduler to run the trials on.
    progress : bool
        Show a progress bar.

    Returns
    -------
    dict
        ``trials``, ``simulated``, ``skipped`` and ``report`` (the report's path).
    """
    from coopsteer.study.report import build_outputs

    summary = run_study(out, plan, progress=progress, workers=workers, scheduler=scheduler)
    return summary | {"report": build_outputs(out)}
