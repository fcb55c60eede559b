"""Running the virtual user study: every trial of the design, resumable and reproducible.

A study folder holds ``manifest.json`` (settings, seed, participants, version),
``metrics.parquet`` (one row of metrics per finished trial, scored from the trial's arrays in
memory and rewritten atomically as trials finish, so an interrupted study loses at most the
last second of work), the logs the ``logs`` policy keeps in ``logs/`` (each written
atomically), and the outputs of :func:`coopsteer.study.report.build_outputs`. Started again
with the same settings, a study skips the trials whose rows are already there (and whose log,
where the policy keeps one, exists); with other settings it refuses, so nothing written is
mixed up or lost. :func:`extend_plan` grows a finished study by more participants.

The trials run on :mod:`coopsteer.study.runner` (this process, local worker processes or a
dask.distributed cluster); the rows are the same in every case.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import pandas as pd

from coopsteer import __version__
from coopsteer.config import CONDITIONS, ConfigError, Settings, check_seed, settings_from_dict
from coopsteer.driver.population import Participant, sample
from coopsteer.scenario.traffic import Scenario, load_scenario
from coopsteer.study.design import TrialSpec, design
from coopsteer.study.runner import Runner, TrialJob, track

MANIFEST = "manifest.json"
METRICS = "metrics.parquet"

#: What ``logs`` keeps: every trial's log, those of the participants in Figs. 5-6, or none.
LOG_POLICIES = ("all", "first", "none")

#: Participants per scenario whose trials Figs. 5-6 show (the first ones of the population).
SHOWN_PARTICIPANTS = 2

#: Studies up to this many trials keep every log by default; larger ones keep the ``first``.
ALL_LOGS_UP_TO = 60

#: Seconds between two rewrites of ``metrics.parquet`` while trials finish.
SAVE_EVERY_S = 1.0


@dataclass(frozen=True)
class StudyPlan:
    """What a study is: settings, scenarios, participant count and seed."""

    settings: Settings
    scenarios: tuple[str, ...] = ("A", "B")
    n_participants: int = 5
    seed: int = 2015

    def __post_init__(self) -> None:
        """Check the plan before anything is written: seed, participant count, every scenario."""
        check_seed(self.seed)
        if self.n_participants < 1:
            raise ConfigError(f"a study needs at least one participant, not {self.n_participants}")
        if not self.scenarios:
            raise ConfigError("a study needs at least one scenario")
        for name in self.scenarios:
            load_scenario(name)

    @cached_property
    def people(self) -> tuple[Participant, ...]:
        return tuple(sample(self.n_participants, self.seed, self.settings.driver))

    def participants(self) -> list[Participant]:
        return list(self.people)

    def specs(self) -> list[TrialSpec]:
        """Every trial of the design, in driving order."""
        return design(self.scenarios, [p.id for p in self.people], self.seed)

    def manifest(self) -> dict:
        return {
            "version": __version__,
            "seed": self.seed,
            "scenarios": list(self.scenarios),
            "n_participants": self.n_participants,
            "settings": self.settings.model_dump(mode="json"),
            "participants": [p.as_dict() for p in self.people],
        }


def default_logs(n_trials: int) -> str:
    """The ``logs`` policy when none is given: ``all`` up to :data:`ALL_LOGS_UP_TO` trials, else ``first``."""
    return "all" if n_trials <= ALL_LOGS_UP_TO else "first"


def check_logs(logs: str | None, n_trials: int) -> str:
    """The ``logs`` policy to use (``None``: :func:`default_logs`); ConfigError if it is none of them."""
    logs = logs or default_logs(n_trials)
    if logs not in LOG_POLICIES:
        raise ConfigError(f"--logs {logs!r} is not a policy; use one of {', '.join(LOG_POLICIES)}")
    return logs


def _comparable(manifest: dict) -> dict:
    return {k: v for k, v in manifest.items() if k not in ("version", "design", "status", "logs")}


def read_manifest(folder: Path) -> dict | None:
    """The manifest of a study or session folder, or None if it has none (ConfigError if unreadable)."""
    path = folder / MANIFEST
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        raise ConfigError(f"{path} is not valid JSON; use another --out folder or remove it") from None


def check_folder(out: Path, plan: StudyPlan, extending: bool = False) -> dict | None:
    """Refuse ``out`` unless it is new or holds this study (or, ``extending``, its first participants).

    Writes nothing. Returns the old manifest, or None for a new folder.
    """
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} is a file, not a folder; give a folder for the study")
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
    """Check ``out`` (:func:`check_folder`), create it with its ``logs/``; return the new manifest."""
    check_folder(out, plan, extending)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    return plan.manifest()


def extend_plan(out: str | Path, more: int) -> StudyPlan:
    """The plan of the study in ``out`` with ``more`` participants added (the first ones unchanged)."""
    out = Path(out)
    if more < 1:
        raise ConfigError(f"--add-participants {more} must be 1 or more")
    old = read_manifest(out)
    if old is None:
        raise ConfigError(f"{out} holds no study to extend; run `coopsteer study --out {out}` first")
    try:
        settings = settings_from_dict(old["settings"])
        return StudyPlan(settings, tuple(old["scenarios"]), int(old["n_participants"]) + more, old["seed"])
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{out / MANIFEST} lacks {exc}; it is not a study manifest") from None


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as JSON to a temporary file beside ``path``, then rename it (atomic)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str))
    os.replace(tmp, path)


def trial_key(scenario: str, participant: str, condition: str) -> str:
    """The key of one trial's row, which also orders the rows (as the log file names sort)."""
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
        # at most every SAVE_EVERY_S, and rarely enough that rewriting takes < 5 % of the time
        if time.monotonic() - self.saved_at >= max(SAVE_EVERY_S, 20 * self.save_s):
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

    @cached_property
    def scenarios(self) -> dict[str, Scenario]:
        return {name: load_scenario(name) for name in self.plan.scenarios}

    @cached_property
    def settings(self) -> dict[str, Settings]:
        return {c: self.plan.settings.with_condition(c) for c in CONDITIONS}

    def key(self, spec: TrialSpec) -> str:
        return trial_key(self.scenarios[spec.scenario].name, spec.participant, spec.condition)

    def keeps_log(self, spec: TrialSpec) -> bool:
        return self.logs == "all" or (self.logs == "first" and spec.participant_index < SHOWN_PARTICIPANTS)

    def done(self, spec: TrialSpec, store: MetricsStore) -> bool:
        row = store.rows.get(self.key(spec))
        if row is None:
            return False
        return not self.keeps_log(spec) or (self.out / "logs" / spec.log_name).exists()

    def job(self, spec: TrialSpec) -> TrialJob:
        scenario = self.scenarios[spec.scenario]
        labels = {
            "scenario": scenario.name,
            "participant": spec.participant,
            "condition": spec.condition,
            "position": spec.position,
        }
        log = str(self.out / "logs" / spec.log_name) if self.keeps_log(spec) else None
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
) -> dict:
    """Run every trial not yet in ``out``; write the manifest and ``metrics.parquet``; return a summary.

    ``workers``, ``scheduler`` and ``chunk`` choose where the trials run
    (:func:`coopsteer.study.runner.run_trials`); ``logs`` is one of :data:`LOG_POLICIES`
    (default: the policy the folder's study ran with, else :func:`default_logs`).
    ``extending`` accepts a folder holding the first participants of this plan (see
    :func:`extend_plan`). The folder is checked and the runner started (or its scheduler
    reached) before anything is written.
    """
    out = Path(out)
    specs = plan.specs()
    old = check_folder(out, plan, extending)
    logs = check_logs(logs or (old or {}).get("logs"), len(specs))
    cells = _Design(plan, out, logs)
    store = MetricsStore.load(out)
    todo = [s for s in specs if not cells.done(s, store)]
    with Runner(len(todo), workers, scheduler) as runner:
        manifest = prepare_folder(out, plan, extending)
        manifest["logs"] = logs
        manifest["design"] = [spec.__dict__ | {"log": spec.log_name} for spec in specs]
        write_json(out / MANIFEST, manifest)
        try:
            _simulate(runner, cells, todo, store, len(specs), progress, chunk)
        finally:
            if store.unsaved:
                store.save()
    return {"trials": len(specs), "simulated": len(todo), "skipped": len(specs) - len(todo)}


def _simulate(runner, cells: _Design, todo, store: MetricsStore, total: int, progress: bool, chunk) -> None:
    """Run ``todo`` on ``runner`` and stream each row into ``store``, with a progress bar and ETA."""
    jobs = [cells.job(spec) for spec in todo]

    def label(item) -> str:
        spec = todo[item[0]]
        return f"{spec.scenario} {spec.participant} {spec.condition}"

    rows = track(runner.map(jobs, chunk), total, total - len(todo), label, progress)
    for i, row in rows:
        store.add({**row, "log": f"logs/{todo[i].log_name}" if jobs[i].log_path else ""})


#: Steps simulated and scored per second by one worker (``benchmarks/bench_study.py``, rounded down).
STEPS_PER_S = 5.0e6

#: Bytes of a kept log per logged row (zstd, byte-stream-split floats: 4.1 MB for 45,076 rows).
LOG_BYTES_PER_ROW = 92

#: A study estimated above either of these needs ``--yes`` (or an answer at the prompt).
CONFIRM_ABOVE_S = 1800.0
CONFIRM_ABOVE_BYTES = 20e9

#: Gap [m] past the last slower vehicle at which a scenario ends (the step's PASSED_MARGIN_M).
_PASSED_M = 10.0


def expected_duration_s(scenario: Scenario, speed_kph: float) -> float:
    """Simulated time [s] a scenario lasts: passing its farthest slower vehicle, then ``settle_s``.

    Each vehicle at ``x_m`` driving at ``v`` is passed ``_PASSED_M`` behind after
    ``(x_m + _PASSED_M) / (V - v)``; a scenario whose vehicles are never passed lasts
    ``max_duration_s``. (Within 5 % of the simulated A and B.)
    """
    speed = speed_kph / 3.6
    times = [(v.x_m + _PASSED_M) / (speed - v.speed_kph / 3.6) for v in scenario.vehicle]
    if any(v.speed_kph / 3.6 >= speed for v in scenario.vehicle if v.beside_host is None):
        return scenario.max_duration_s
    return min(scenario.max_duration_s, max([0.0, *(t for t in times if t > 0)]) + scenario.settle_s)


@dataclass(frozen=True)
class Estimate:
    """What a study will cost: trials, steps, wall time [s] and disk for its logs [bytes]."""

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
    """The cost of running the whole of ``plan`` with ``workers`` workers and the ``logs`` policy.

    Arithmetic only (no participant is drawn), so it is instant for any study size.
    """
    n, k = plan.n_participants, len(CONDITIONS)
    logs = check_logs(logs, n * k * len(plan.scenarios))
    kept = {"all": n, "first": min(n, SHOWN_PARTICIPANTS), "none": 0}[logs]
    sim = plan.settings.sim
    steps = rows = 0
    for name in plan.scenarios:
        per_trial = expected_duration_s(load_scenario(name), plan.settings.vehicle.speed_kph) / sim.dt_s
        steps += int(per_trial) * n * k
        rows += int(per_trial / sim.log_every) * kept * k
    trials = n * k * len(plan.scenarios)
    return Estimate(trials, steps, steps / (STEPS_PER_S * max(1, workers)), rows * LOG_BYTES_PER_ROW)
