"""Running the virtual user study: every trial of the design, resumable and reproducible.

A study folder holds ``manifest.json`` (settings, seed, participants, version), one log per
trial in ``logs/`` (written atomically, so an interrupted trial leaves nothing behind), and
the outputs of :func:`coopsteer.study.report.build_outputs`. Started again with the same
settings, a study skips the trials whose logs are already there; with other settings it
refuses, so nothing written is mixed up or lost.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from coopsteer import __version__
from coopsteer.config import ConfigError, Settings, check_seed
from coopsteer.driver.population import Participant, sample
from coopsteer.scenario.traffic import load_scenario
from coopsteer.sim.log import read_parquet
from coopsteer.sim.run import Trial, run_trial
from coopsteer.study.design import TrialSpec, design

MANIFEST = "manifest.json"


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
        }


def _comparable(manifest: dict) -> dict:
    return {k: v for k, v in manifest.items() if k not in ("version", "design", "status")}


def read_manifest(folder: Path) -> dict | None:
    """The manifest of a study or session folder, or None if it has none (ConfigError if unreadable)."""
    path = folder / MANIFEST
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        raise ConfigError(f"{path} is not valid JSON; use another --out folder or remove it") from None


def refuse_other(out: Path, name: str, manifest: dict, what: str) -> None:
    """ConfigError if ``out`` is a file, or ``out/name`` holds another ``what`` than ``manifest``
    (versions aside), so that a folder is resumed or rewritten only with what it already holds."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out} is a file; give a folder for --out")
    path = out / name
    if not path.is_file():
        return
    try:
        old = json.loads(path.read_text())
    except json.JSONDecodeError:
        raise ConfigError(f"{path} is not valid JSON; use another --out folder or remove it") from None
    if {k: v for k, v in old.items() if k != "version"} != {
        k: v for k, v in manifest.items() if k != "version"
    }:
        raise ConfigError(f"{out} holds {what} with other settings; use another --out folder")


def prepare_folder(out: Path, plan: StudyPlan) -> dict:
    """Create ``out`` or check that it holds this same study; return the manifest."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "logs").mkdir(exist_ok=True)
    manifest = plan.manifest()
    old = read_manifest(out)
    if old is not None:
        if _comparable(old) != _comparable(manifest):
            raise ConfigError(
                f"{out} holds a study with other settings, seed or participants; "
                "use another --out folder (or remove it) to run this one"
            )
    return manifest


def _done(path: Path) -> bool:
    if not path.exists():
        return False
    try:
        read_parquet(path)
    except Exception:  # noqa: BLE001 - an unreadable log is simply redone
        return False
    return True


def run_spec(plan: StudyPlan, spec: TrialSpec, participants: list[Participant], out: Path) -> Path:
    """Simulate one trial of the design and write its log atomically."""
    scenario = load_scenario(spec.scenario)
    trial = Trial(
        plan.settings.with_condition(spec.condition),
        participants[spec.participant_index],
        scenario,
        plan.seed,
    )
    result = run_trial(trial)
    result.meta.update(position=spec.position)
    return result.save(out / "logs" / spec.log_name)


def run_study(
    out: str | Path, plan: StudyPlan, progress: bool = True, workers: int = 1, scheduler: str | None = None
) -> dict:
    """Run every trial not yet in ``out``; write the manifest; return a summary.

    ``workers > 1`` runs trials in that many local processes, and ``scheduler`` (an address
    such as ``tcp://host:8786``) on an existing dask.distributed cluster; either way each
    trial writes its own log atomically, so the result is the same as a serial run.
    """
    out = Path(out)
    manifest = prepare_folder(out, plan)
    participants = plan.participants()
    specs = design(plan.scenarios, [p.id for p in participants], plan.seed)
    manifest["design"] = [spec.__dict__ | {"log": spec.log_name} for spec in specs]
    (out / MANIFEST).write_text(json.dumps(manifest, indent=1))
    todo = [s for s in specs if not _done(out / "logs" / s.log_name)]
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

    if scheduler:
        client = Client(scheduler)
        cluster = None
    else:
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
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
