"""Running the virtual user study: every trial of the design, resumable and reproducible.

A study folder holds ``manifest.json`` (settings, seed, participants, version),
``metrics.parquet`` (one row of metrics per finished trial, scored from the trial's arrays in
memory and rewritten atomically as trials finish, so an interrupted study loses at most the
last seconds of work), the logs the ``logs`` policy keeps in ``logs/`` (each written
atomically), and the outputs of :func:`coopsteer.study.report.build_outputs`. Started again
with the same settings, a study skips the trials whose rows are already there (and whose log,
where the policy keeps one, exists); with other settings it refuses, so nothing written is
mixed up or lost. :func:`extend_plan` grows a finished study by more participants.

The trials run on :mod:`coopsteer.study.runner` (this process, local worker processes or a
dask.distributed cluster); the rows are the same in every case.
"""

from __future__ import annotations

import os
import re
import time
from contextlib import nullcontext
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import pandas as pd

from coopsteer import __version__
from coopsteer.codes import condition_error, is_condition
from coopsteer.config import CONDITIONS, ConfigError, Settings, check_seed, settings_from_dict
from coopsteer.driver.population import Participant, sample
from coopsteer.results import (
    LOGS,
    MANIFEST,
    RUN_KEYS,
    check_folder,
    provenance,
    read_manifest,
    write_json_atomic,
)
from coopsteer.scenario.traffic import Scenario, load_scenario
from coopsteer.sim.run import Trial, TrialResult, run_trial
from coopsteer.study.design import TrialSpec, design, log_name
from coopsteer.study.runner import Runner, TrialJob, track

METRICS = "metrics.parquet"

#: What ``logs`` keeps: every trial's log, those of the participants in Figs. 5-6, or none.
LOG_POLICIES = ("all", "first", "none")

#: Participants per scenario whose trials Figs. 5-6 show (the first ones of the population).
SHOWN_PARTICIPANTS = 2

#: Studies up to this many trials keep every log by default; larger ones keep the ``first``.
ALL_LOGS_UP_TO = 60

#: Seconds between two rewrites of ``metrics.parquet`` while trials finish.
SAVE_EVERY_S = 1.0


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
    from coopsteer.assist.policy import check_condition as check_policy

    for c in conditions:
        if not is_condition(c):
            raise ConfigError(condition_error(c, "--conditions:"))
        check_policy(c)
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
        return tuple(self.loaded)

    @cached_property
    def loaded(self) -> dict[str, Scenario]:
        """The scenarios by their own names, loaded once."""
        return {s.name: s for s in map(load_scenario, self.scenarios)}

    @cached_property
    def people(self) -> tuple[Participant, ...]:
        """The participants, drawn once."""
        return tuple(sample(self.n_participants, self.seed, self.settings.driver))

    def participants(self) -> list[Participant]:
        """The participants (participant *i* is the same for every study size)."""
        return list(self.people)

    def specs(self) -> list[TrialSpec]:
        """Every trial of the design, in driving order."""
        return design(self.scenario_names(), [p.id for p in self.people], self.seed, self.conditions)

    def manifest(self) -> dict:
        """The study's description as its manifest holds it."""
        return {
            "version": __version__,
            "seed": self.seed,
            "scenarios": list(self.scenarios),
            "n_participants": self.n_participants,
            "settings": self.settings.model_dump(mode="json"),
            "participants": [p.as_dict() for p in self.people],
        } | ({} if self.conditions == CONDITIONS else {"conditions": list(self.conditions)})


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


def default_logs(n_trials: int) -> str:
    """Choose the ``logs`` policy when none is given.

    Parameters
    ----------
    n_trials : int
        Trials in the study.

    Returns
    -------
    str
        ``"all"`` up to :data:`ALL_LOGS_UP_TO` trials, else ``"first"``.
    """
    return "all" if n_trials <= ALL_LOGS_UP_TO else "first"


def check_logs(logs: str | None, n_trials: int) -> str:
    """Check a ``logs`` policy (ConfigError if it is none of :data:`LOG_POLICIES`).

    Parameters
    ----------
    logs : str or None
        The policy asked for; None for :func:`default_logs`.
    n_trials : int
        Trials in the study.

    Returns
    -------
    str
        The policy to use.
    """
    logs = logs or default_logs(n_trials)
    if logs not in LOG_POLICIES:
        raise ConfigError(f"--logs {logs!r} is not a policy; use one of {', '.join(LOG_POLICIES)}")
    return logs


def _comparable(manifest: dict) -> dict:
    return {k: v for k, v in manifest.items() if k not in (*RUN_KEYS, "logs")}


def check_study(out: Path, plan: StudyPlan, extending: bool = False) -> dict | None:
    """Refuse ``out`` unless it is new or holds this study; nothing is written.

    Parameters
    ----------
    out : Path
        The study folder.
    plan : StudyPlan
        The study.
    extending : bool
        Accept a folder holding the study of this plan's first participants
        (:func:`extend_plan`).

    Returns
    -------
    dict or None
        The folder's manifest, or None for a new folder; ConfigError for another study.
    """
    old = read_manifest(out)
    if old is None:
        if extending:
            raise ConfigError(f"{out} holds no study to extend; run `coopsteer study --out {out}` first")
        return None
    new = _comparable(plan.manifest())
    if extending:
        new["participants"] = new["participants"][: len(old.get("participants", []))]
        new["n_participants"] = old.get("n_participants")
    if _comparable(old) != new:
        raise ConfigError(
            f"{out} holds a study with other settings, seed or participants; "
            "use another --out folder (or remove it) to run this one"
        )
    return old


def prepare_folder(out: Path, plan: StudyPlan, extending: bool = False) -> dict:
    """Check ``out`` (:func:`check_study`) and make its ``logs/``.

    Parameters
    ----------
    out : Path
        The study folder.
    plan : StudyPlan
        The study.
    extending : bool
        See :func:`check_study`.

    Returns
    -------
    dict
        The study's manifest.
    """
    check_study(out, plan, extending)
    (out / LOGS).mkdir(parents=True, exist_ok=True)
    return plan.manifest()


def extend_plan(out: str | Path, more: int) -> StudyPlan:
    """Plan the study in ``out`` with ``more`` participants added (the first ones unchanged).

    Parameters
    ----------
    out : str or Path
        A study folder.
    more : int
        Participants to add, 1 or more.

    Returns
    -------
    StudyPlan
        The study's settings, scenarios and seed with ``n_participants + more`` participants.
    """
    out = Path(out)
    if more < 1:
        raise ConfigError(f"--add-participants {more} must be 1 or more")
    old = read_manifest(out)
    if old is None:
        raise ConfigError(f"{out} holds no study to extend; run `coopsteer study --out {out}` first")
    try:
        settings = settings_from_dict(old["settings"])
        conditions = tuple(old.get("conditions", CONDITIONS))
        n = int(old["n_participants"]) + more
        return StudyPlan(settings, tuple(old["scenarios"]), n, old["seed"], conditions)
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{out / MANIFEST} lacks {exc}; it is not a study manifest") from None


def trial_key(scenario: str, participant: str, condition: str) -> str:
    """Key one trial's row; the keys order the rows as the log file names sort.

    Parameters
    ----------
    scenario, participant, condition : str
        The trial's scenario name, participant id and condition.

    Returns
    -------
    str
        ``scenario-participant-condition``.
    """
    return f"{scenario}-{participant}-{condition}"


@dataclass
class MetricsStore:
    """Rows of metrics in a Parquet file, rewritten atomically at most every :data:`SAVE_EVERY_S`.

    A row's key is its ``keys`` columns joined by ``-`` (for a study: scenario, participant,
    condition, which sorts as the log file names do).
    """

    path: Path
    keys: tuple[str, ...] = ("scenario", "participant", "condition")
    rows: dict[str, dict] = field(default_factory=dict)
    saved_at: float = 0.0
    unsaved: bool = False
    save_s: float = 0.0

    @classmethod
    def load(cls, folder: Path, name: str = METRICS, keys: tuple[str, ...] | None = None) -> MetricsStore:
        """The rows already in ``folder / name`` (none if it is missing or unreadable)."""
        store = cls(folder / name) if keys is None else cls(folder / name, keys)
        try:
            frame = pd.read_parquet(store.path)
        except (OSError, ValueError):
            return store
        for row in frame.to_dict("records"):
            store.rows[store.key(row)] = row
        return store

    def key(self, row: dict) -> str:
        return "-".join(str(row[k]) for k in self.keys)

    def add(self, row: dict) -> None:
        self.rows[self.key(row)] = row
        self.unsaved = True
        # at most every SAVE_EVERY_S, and rarely enough that rewriting takes < 1 % of the time
        # (it runs in the process that also schedules the workers)
        if time.monotonic() - self.saved_at >= max(SAVE_EVERY_S, 100 * self.save_s):
            self.save()

    def frame(self) -> pd.DataFrame:
        """The rows in key order (the order of the log file names)."""
        return pd.DataFrame([self.rows[k] for k in sorted(self.rows)])

    def save(self) -> None:
        """Write the rows to a temporary file beside ``metrics.parquet``, then rename it."""
        if not self.rows:
            return
        start = time.monotonic()
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        self.frame().to_parquet(tmp, index=False)
        os.replace(tmp, self.path)
        self.saved_at, self.unsaved = time.monotonic(), False
        self.save_s = self.saved_at - start


@dataclass(frozen=True)
class _Design:
    """The plan's trials with what a job needs: loaded scenarios and settings per condition."""

    plan: StudyPlan
    out: Path
    logs: str

    @property
    def scenarios(self) -> dict[str, Scenario]:
        return self.plan.loaded

    @cached_property
    def settings(self) -> dict[str, Settings]:
        return {c: self.plan.settings.with_condition(c) for c in self.plan.conditions}

    def key(self, spec: TrialSpec) -> str:
        return trial_key(spec.scenario, spec.participant, spec.condition)

    def keeps_log(self, spec: TrialSpec) -> bool:
        return self.logs == "all" or (self.logs == "first" and spec.participant_index < SHOWN_PARTICIPANTS)

    def done(self, spec: TrialSpec, store: MetricsStore) -> bool:
        row = store.rows.get(self.key(spec))
        if row is None:
            return False
        return not self.keeps_log(spec) or (self.out / LOGS / spec.log_name).exists()

    def job(self, spec: TrialSpec) -> TrialJob:
        scenario = self.scenarios[spec.scenario]
        labels = {
            "scenario": scenario.name,
            "participant": spec.participant,
            "condition": spec.condition,
            "position": spec.position,
        }
        log = str(self.out / LOGS / spec.log_name) if self.keeps_log(spec) else None
        return TrialJob(
            self.settings[spec.condition],
            self.plan.people[spec.participant_index],
            scenario,
            self.plan.seed,
            labels,
            log,
        )


def run_study(
    out: str | Path,
    plan: StudyPlan,
    progress: bool = True,
    workers: int | None = None,
    scheduler: str | None = None,
    logs: str | None = None,
    chunk: int | None = None,
    extending: bool = False,
    on_row=None,
) -> dict:
    """Run every trial not yet in ``out``; write the manifest and ``metrics.parquet``.

    The folder is checked and the runner started (or its scheduler reached) before anything
    is written; the rows stream into ``metrics.parquet`` as trials finish.

    Parameters
    ----------
    out : str or Path
        The study folder (new, or holding this study).
    plan : StudyPlan
        The study.
    progress : bool
        Show a progress bar with ETA.
    workers : int, optional
        Local worker processes (:func:`coopsteer.study.runner.run_trials`; default by size).
    scheduler : str, optional
        Address of a dask.distributed scheduler.
    logs : str, optional
        One of :data:`LOG_POLICIES`; default the policy the folder's study ran with, else
        :func:`default_logs`.
    chunk : int, optional
        Trials per task (default :func:`coopsteer.study.runner.default_chunk`).
    extending : bool
        Accept a folder holding this plan's first participants (:func:`extend_plan`).
    on_row : callable, optional
        Called with each new row as it is stored (e.g. to draw a figure while the trials run).

    Returns
    -------
    dict
        ``trials``, ``simulated`` (now) and ``skipped`` (already done).
    """
    out = check_folder(out)
    specs = plan.specs()
    old = check_study(out, plan, extending)
    logs = check_logs(logs or (old or {}).get("logs"), len(specs))
    cells = _Design(plan, out, logs)
    store = MetricsStore.load(out)
    todo = running_order([s for s in specs if not cells.done(s, store)], plan)
    # a study with nothing left to run starts no local workers (a scheduler is still reached)
    with Runner(len(todo), workers if todo else 1, scheduler) as runner:
        manifest = prepare_folder(out, plan, extending)
        manifest["logs"] = logs
        manifest["design"] = [spec.__dict__ | {"log": spec.log_name} for spec in specs]
        manifest["provenance"] = provenance()
        write_json_atomic(out / MANIFEST, manifest)
        try:
            _simulate(runner, cells, todo, store, len(specs), progress, chunk, on_row)
        finally:
            if store.unsaved:
                store.save()
    return {"trials": len(specs), "simulated": len(todo), "skipped": len(specs) - len(todo)}


def running_order(todo: list[TrialSpec], plan: StudyPlan) -> list[TrialSpec]:
    """Order the trials as they are run; the rows do not depend on it.

    The trials of the participants Figs. 5-6 show come first, so that their figures are drawn
    while the rest run; then the longest scenarios (:func:`expected_duration_s`), so that the
    workers finish together instead of one running a long trial alone at the end.

    Parameters
    ----------
    todo : list of TrialSpec
        The trials left to run.
    plan : StudyPlan
        Their study (its scenarios and speed).

    Returns
    -------
    list of TrialSpec
        The same trials, in running order.
    """
    speed = plan.settings.vehicle.speed_kph
    length = {name: expected_duration_s(scen, speed) for name, scen in plan.loaded.items()}

    def place(spec: TrialSpec) -> tuple[int, float]:
        if spec.participant_index < SHOWN_PARTICIPANTS:
            return 0, 0.0
        return 1, -length[spec.scenario]

    return sorted(todo, key=place)


def _simulate(
    runner, cells: _Design, todo, store: MetricsStore, total: int, progress: bool, chunk, on_row
) -> None:
    """Run ``todo`` on ``runner`` and stream each row into ``store`` (and to ``on_row``), with a
    progress bar and ETA; the trials of the participants Figs. 5-6 show run first."""
    jobs = [cells.job(spec) for spec in todo]

    def label(item) -> str:
        spec = todo[item[0]]
        return f"{spec.scenario} {spec.participant} {spec.condition}"

    rows = track(runner.map(jobs, chunk), total, total - len(todo), label, progress)
    for i, row in rows:
        store.add({**row, "log": f"logs/{todo[i].log_name}" if jobs[i].log_path else ""})
        if on_row is not None:
            on_row(store.rows[store.key(row)])


#: Steps simulated and scored per second by one worker (``benchmarks/bench_study.py``, rounded down).
STEPS_PER_S = 5.0e6

#: Bytes of a kept log per logged row (zstd, byte-stream-split floats: 4.1 MB for 45,076 rows).
LOG_BYTES_PER_ROW = 92

#: A study estimated above either of these needs ``--yes`` (or an answer at the prompt).
CONFIRM_ABOVE_S = 1800.0
CONFIRM_ABOVE_BYTES = 20e9


def expected_duration_s(scenario: Scenario, speed_kph: float) -> float:
    """Estimate the simulated time a scenario lasts: passing its farthest slower vehicle, then settling.

    Each vehicle at ``x_m`` driving at ``v`` is passed ``passed_margin_m`` behind after
    ``(x_m + passed_margin_m) / (V - v)``; a scenario whose vehicles are never passed lasts
    ``max_duration_s``. (Within 5 % of the simulated A and B.)

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    speed_kph : float
        The host's speed V [km/h].

    Returns
    -------
    float
        Duration [s], ``settle_s`` included.
    """
    speed = speed_kph / 3.6
    margin = scenario.passed_margin_m
    times = [(v.x_m + margin) / (speed - v.speed_kph / 3.6) for v in scenario.vehicle]
    if any(v.speed_kph / 3.6 >= speed for v in scenario.vehicle if v.beside_host is None):
        return scenario.max_duration_s
    return min(scenario.max_duration_s, max([0.0, *(t for t in times if t > 0)]) + scenario.settle_s)


@dataclass(frozen=True)
class Estimate:
    """Say what a study will cost: trials, steps, wall time [s] and disk for its logs [bytes]."""

    trials: int
    steps: int
    seconds: float
    log_bytes: float

    @property
    def large(self) -> bool:
        return self.seconds > CONFIRM_ABOVE_S or self.log_bytes > CONFIRM_ABOVE_BYTES

    def __str__(self) -> str:
        minutes = self.seconds / 60
        when = f"{self.seconds:.0f} s" if minutes < 2 else f"{minutes:.0f} min"
        when = when if minutes < 120 else f"{minutes / 60:.1f} h"
        return (
            f"{self.trials:,} trials, {self.steps / 1e9:.2f} billion steps: about {when} "
            f"and {_size(self.log_bytes)} of logs"
        )


def _size(n_bytes: float) -> str:
    return f"{n_bytes / 1e9:.1f} GB" if n_bytes >= 1e9 else f"{n_bytes / 1e6:.0f} MB"


def estimate(plan: StudyPlan, logs: str | None = None, workers: int = 1) -> Estimate:
    """Estimate the cost of running the whole of ``plan``; arithmetic only, instant for any size.

    Parameters
    ----------
    plan : StudyPlan
        The study.
    logs : str, optional
        The logs policy (:func:`check_logs`).
    workers : int
        Workers running the trials.

    Returns
    -------
    Estimate
        Trials, steps, wall time [s] and disk for the logs [bytes].
    """
    n, k = plan.n_participants, len(plan.conditions)
    logs = check_logs(logs, n * k * len(plan.scenarios))
    kept = {"all": n, "first": min(n, SHOWN_PARTICIPANTS), "none": 0}[logs]
    sim = plan.settings.sim
    steps = rows = 0
    for scenario in plan.loaded.values():
        per_trial = expected_duration_s(scenario, plan.settings.vehicle.speed_kph) / sim.dt_s
        steps += int(per_trial) * n * k
        rows += int(per_trial / sim.log_every) * kept * k
    trials = n * k * len(plan.scenarios)
    return Estimate(trials, steps, steps / (STEPS_PER_S * max(1, workers)), rows * LOG_BYTES_PER_ROW)


def conduct_study(
    out: str | Path,
    plan: StudyPlan,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    logs: str | None = None,
    extending: bool = False,
    drawing=None,
) -> dict:
    """Run the study into ``out`` and write its outputs (``coopsteer study``).

    Parameters
    ----------
    out : str or Path
        The study folder: new, or holding this same study (then only missing trials run).
    plan : StudyPlan
        Settings, scenarios, participants and seed.
    workers : int, optional
        Local worker processes (default: one per core above 48 trials, else this process).
    scheduler : str, optional
        Address of a dask.distributed scheduler to run the trials on.
    progress : bool
        Show a progress bar.
    logs : str, optional
        Which logs to keep (:data:`LOG_POLICIES`).
    extending : bool
        Grow the study in ``out`` to ``plan`` (see :func:`extend_plan`).
    drawing : Drawing, optional
        Where the figures are drawn (:class:`coopsteer.study.figures.Drawing`; default: two
        processes forked now, before any worker or thread starts, which import matplotlib while
        the trials run and draw the figures beside the rest of the outputs).

    Returns
    -------
    dict
        ``trials``, ``simulated``, ``skipped`` and ``report`` (the report's path).
    """
    from coopsteer.study.figures import Drawing
    from coopsteer.study.report import build_outputs, early_time_courses

    with nullcontext(drawing) if drawing is not None else Drawing() as drawing:
        shown = {p.id for p in plan.people[:SHOWN_PARTICIPANTS]}
        road = {"settings": {"road": plan.settings.road.model_dump(mode="json")}}
        courses = early_time_courses(Path(out), shown, list(plan.conditions), road, drawing)
        options = {"workers": workers, "scheduler": scheduler, "logs": logs, "extending": extending}
        summary = run_study(out, plan, progress=progress, on_row=courses, **options)
        return summary | {"report": build_outputs(out, drawing)}
