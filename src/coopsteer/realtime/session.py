"""The session protocol of the paper (Section 5.2, Experimental procedure), at the real wheel.

``coopsteer drive --participant P03 --scenario A``:

1. a familiarisation drive on the empty road (no other vehicles, no assist), as the paper's
   participants "drove the test course several times without any OVs" (``familiarisation_s``;
   0 skips it);
2. for each condition in the participant's counterbalanced order
   (:func:`coopsteer.study.design.condition_order`): practice drives of the same scenario until
   the participant has made ``practice_lane_changes`` lane changes (the paper: at least 10), at
   most ``max_practice_drives``; then one measured drive;
3. a pause screen before every drive (Space starts it, Esc ends the session, N ends a
   practice drive early).

The folder has the layout of ``coopsteer study``: ``manifest.json`` (settings, seed, version,
participant, order, device, every drive so far), ``logs/<log_name(scenario, participant,
condition)>`` for the measured drives, ``practice/`` for familiarisation and practice drives,
``aborted/`` for measured drives that ended in a fault (kept, never overwritten),
``timing.json`` (the loop's timing). Without ``--participant`` a single "free" drive of one
condition is run into the same layout.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from coopsteer import __version__
from coopsteer.codes import HandSource
from coopsteer.config import ConfigError, Settings
from coopsteer.driver.population import Participant, sample
from coopsteer.realtime.clock import summarise
from coopsteer.realtime.config import RigConfig
from coopsteer.realtime.devices.base import Device
from coopsteer.realtime.logger import STREAM_SUFFIX, recover
from coopsteer.realtime.loop import NEXT, DriveResult, run_drive
from coopsteer.realtime.safety import INTERRUPTED, STOP_KEY, WINDOW_CLOSED, Fault
from coopsteer.results import MANIFEST, provenance, read_manifest, write_json_atomic
from coopsteer.scenario.traffic import Scenario
from coopsteer.sim.log import read_parquet
from coopsteer.sim.run import Trial
from coopsteer.study.design import condition_order, log_name

TIMING = "timing.json"
STREAMS = ".streams"
FREE = "free"
_PARTICIPANT = re.compile(r"^P(\d{2,4})$")


def participant_index(pid: str) -> int:
    """0-based index of a participant id ``P01``, ``P02``, ...; :class:`ConfigError` otherwise."""
    m = _PARTICIPANT.match(pid)
    if not m or int(m.group(1)) < 1:
        raise ConfigError(f"participant '{pid}' is not an id like P01, P02, ...; pass --participant P03")
    return int(m.group(1)) - 1


@dataclass
class SessionPlan:
    """Who drives what, with which settings and device."""

    settings: Settings
    rig: RigConfig
    scenario: Scenario
    device: str
    participant: str | None = None
    seed: int = 2015
    condition: str = "gain_tuned"
    duration_s: float | None = None
    headless: bool = False

    @property
    def free(self) -> bool:
        return self.participant is None

    @property
    def pid(self) -> str:
        return self.participant or FREE

    def participant_params(self) -> Participant:
        """The virtual participant's parameters (they drive only with the virtual device)."""
        index = 0 if self.free else participant_index(self.participant)
        p = sample(index + 1, self.seed, self.settings.driver)[index]
        return p if not self.free else replace(p, id=FREE)

    def order(self) -> tuple[str, ...]:
        if self.free:
            return (self.condition,)
        return condition_order(self.participant, self.scenario.name, self.seed)

    def manifest(self) -> dict:
        order = self.order()
        person = self.device != "virtual"
        return {
            "version": __version__,
            "provenance": provenance(),
            "kind": "realtime-free-drive" if self.free else "realtime-session",
            "seed": self.seed,
            "scenarios": [self.scenario.name],
            "n_participants": 1,
            "participant": self.pid,
            "order": list(order),
            "device": self.device,
            "person": person,
            "settings": self.settings.model_dump(mode="json"),
            "rig": self.rig.model_dump(mode="json"),
            "scenario_def": self.scenario.model_dump(mode="json"),
            "participants": [{"id": self.pid} if person else self.participant_params().as_dict()],
            "design": [
                {
                    "scenario": self.scenario.name,
                    "participant_index": 0,
                    "participant": self.pid,
                    "condition": c,
                    "position": i,
                    "log": log_name(self.scenario.name, self.pid, c),
                }
                for i, c in enumerate(order)
            ],
        }


def _comparable(manifest: dict) -> dict:
    return {
        k: manifest.get(k)
        for k in ("kind", "seed", "scenarios", "participant", "order", "device", "settings", "scenario_def")
    }


def measured_done(path: Path) -> bool:
    """Whether a measured log exists, is readable and ended without a fault."""
    if not path.exists():
        return False
    try:
        _, meta = read_parquet(path)
    except Exception:  # noqa: BLE001 - an unreadable log is not done
        return False
    return meta.get("fault") is None


def prepare_folder(out: Path, plan: SessionPlan, resume: bool) -> dict:
    """Check that ``out`` is new, or holds this same session and ``resume`` is set; return the manifest.

    Nothing is written here; a refusal leaves the folder as it was.
    """
    manifest = plan.manifest()
    old = read_manifest(out)
    if old is not None:
        if _comparable(old) != _comparable(manifest):
            raise ConfigError(
                f"{out} holds another session (participant {old.get('participant')}, device "
                f"{old.get('device')}; or other settings, seed or scenario); use another --out folder"
            )
        if not resume:
            done = [d["log"] for d in manifest["design"] if measured_done(out / "logs" / d["log"])]
            raise ConfigError(
                f"{out} already holds this session ({len(done)} of {len(manifest['design'])} "
                "measured drives done); pass --resume to continue it, or use another --out folder"
            )
        manifest["drives"] = old.get("drives", [])
    else:
        for d in manifest["design"]:
            if (out / "logs" / d["log"]).exists():
                raise ConfigError(
                    f"{out / 'logs' / d['log']} exists but {out} has no manifest; use another --out folder"
                )
        manifest["drives"] = []
    return manifest


class SessionStopped(Exception):
    """The session ended early (a fault in a drive, or the experimenter ended it)."""

    def __init__(self, fault: Fault):
        super().__init__(fault.message)
        self.fault = fault


@dataclass
class Session:
    """Runs a :class:`SessionPlan` into a folder with one device and (optionally) a view."""

    plan: SessionPlan
    out: Path
    device: Device
    view: object | None = None
    resume: bool = False
    on_start: object | None = None
    echo: object = print
    results: list[DriveResult] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self.manifest = prepare_folder(self.out, self.plan, self.resume)
        self.n_drives = 0

    # -- folder -------------------------------------------------------------------------
    def _save_manifest(self, status: str) -> None:
        self.manifest["status"] = status
        write_json_atomic(self.out / MANIFEST, self.manifest)

    def _save_timing(self) -> None:
        periods = [r.periods for r in self.results if r.periods.size]
        dt = float(self.plan.settings.sim.dt_s)
        overrun = self.plan.rig.loop.overrun_ms * 1e-3
        all_periods = np.concatenate(periods) if periods else np.zeros(0)
        summary = summarise(all_periods, np.zeros(0), dt, overrun)
        cpu = [r.timing.get("cpu_share_loop", 0.0) * r.timing.get("wall_s", 0.0) for r in self.results]
        wall = sum(r.timing.get("wall_s", 0.0) for r in self.results)
        summary.pop("late_p99_ms", None)
        summary.pop("late_max_ms", None)
        summary["cpu_share_loop"] = sum(cpu) / wall if wall else 0.0
        summary["drives"] = [
            {
                "kind": r.meta.get("kind"),
                "condition": r.meta.get("condition"),
                "log": str(r.path.relative_to(self.out)) if r.path else None,
                "end_reason": r.end_reason,
                **r.timing,
            }
            for r in self.results
        ]
        write_json_atomic(self.out / TIMING, summary)

    # -- one drive ----------------------------------------------------------------------
    def _trial(self, condition: str, scenario: Scenario, duration_s: float | None) -> Trial:
        return Trial(
            self.plan.settings.with_condition(condition),
            self.plan.participant_params(),
            scenario,
            self.plan.seed,
            hand_source=self.device.hand_source,
            duration_s=duration_s,
        )

    def _pause(self, title: str, lines: list[str], experimenter: list[str]) -> None:
        """Wait on the pause screen for Space (Esc or closing the window ends the session)."""
        self.echo(f"- {title}")
        if self.view is None:
            return
        while True:
            self.view.draw_pause(title, lines + ["", "Space: start    Esc: end the session"], experimenter)
            self.view.present()
            for action in self.view.poll(self.device.handle_event):
                if action == "continue":
                    return
                if action == "stop":
                    raise SessionStopped(Fault(STOP_KEY, "the session was ended at the pause screen"))
                if action == "quit":
                    raise SessionStopped(Fault(WINDOW_CLOSED, "the window was closed at the pause screen"))
            time.sleep(1 / 30)

    def drive(
        self,
        kind: str,
        condition: str,
        scenario: Scenario,
        out: Path,
        fault_out: Path | None,
        stop_on_done: bool = True,
        duration_s: float | None = None,
        position: int | None = None,
        title: str = "",
    ) -> DriveResult:
        """Pause screen, then one drive; its log at ``out`` (or ``fault_out`` after a fault)."""
        self.n_drives += 1
        person = self.device.hand_source != HandSource.VIRTUAL
        lines = {
            "familiarisation": ["Drive on the empty road to get used to the wheel."],
            "practice": ["Practice: drive and overtake as you like."],
            "measured": ["Measured drive: overtake the slower vehicles as you like."],
            "free": ["Free drive."],
        }[kind]
        self._pause(
            title or f"Drive {self.n_drives}",
            lines,
            [f"{kind}  condition {condition}  scenario {scenario.name}  participant {self.plan.pid}"],
        )
        trial = self._trial(condition, scenario, duration_s)
        meta = trial.metadata()
        if person:
            meta["participant_params"] = None
        meta.update(position=position, kind=kind)
        stream = self.out / STREAMS / (out.stem + STREAM_SUFFIX)
        result = run_drive(
            trial,
            self.device,
            self.plan.rig,
            stream,
            out,
            fault_out,
            meta=meta,
            view=self.view,
            kind=kind,
            stop_on_done=stop_on_done,
            allow_next=kind in ("practice", "familiarisation"),
            on_start=self.on_start,
        )
        self.results.append(result)
        self.manifest["drives"].append(
            {
                "kind": kind,
                "condition": condition,
                "position": position,
                "log": str(result.path.relative_to(self.out)),
                "end_reason": result.end_reason,
                "lane_changes": result.lane_changes,
                "duration_s": result.meta.get("duration_s"),
                "fault": result.fault.as_dict() if result.fault else None,
            }
        )
        self._save_manifest("running")
        self._save_timing()
        self.echo(
            f"  {kind} {condition}: {result.end_reason} after {result.meta.get('duration_s', 0):.1f} s, "
            f"log {result.path.relative_to(self.out)}"
        )
        if result.fault is not None:
            raise SessionStopped(result.fault)
        return result

    # -- the protocol -------------------------------------------------------------------
    def run(self) -> dict:
        """Run every drive not yet done; return a summary. :class:`SessionStopped` on a fault."""
        out, plan = self.out, self.plan
        (out / "logs").mkdir(parents=True, exist_ok=True)
        recovered = recover(out, STREAMS, "aborted")
        for path in recovered:
            self.echo(f"recovered the log of an interrupted drive: {path.relative_to(out)}")
        self._save_manifest("running")
        name, pid = plan.scenario.name, plan.pid
        proto = plan.rig.protocol
        stamp = time.strftime("%Y%m%dT%H%M%S")
        try:
            if plan.free:
                self._logged_drive("free", plan.condition, 0, "Free drive", stamp)
            else:
                self._protocol(proto, name, pid, stamp)
        except KeyboardInterrupt:
            self._save_manifest("stopped")
            raise SessionStopped(Fault(INTERRUPTED, "interrupted (Ctrl-C) between drives")) from None
        except SessionStopped:
            self._save_manifest("stopped")
            raise
        self._save_manifest("complete")
        try:
            (out / STREAMS).rmdir()
        except OSError:
            pass
        if self.view is not None:
            self._thanks()
        return {"drives": len(self.results), "folder": str(out)}

    def _protocol(self, proto, name: str, pid: str, stamp: str) -> None:
        out, plan = self.out, self.plan
        order = plan.order()
        todo = [c for c in order if not measured_done(out / "logs" / log_name(name, pid, c))]
        if not todo:
            self.echo("every measured drive of this session is already done")
            return
        if proto.familiarisation_s > 0 and not any(
            d["kind"] == "familiarisation" for d in self.manifest["drives"]
        ):
            empty = plan.scenario.model_copy(
                update={"vehicle": (), "max_duration_s": proto.familiarisation_s}
            )
            dur = min(proto.familiarisation_s, plan.duration_s or proto.familiarisation_s)
            stem = Path(log_name(name, pid, "none")).stem.removesuffix("-none")
            self.drive(
                "familiarisation",
                "none",
                empty,
                out / "practice" / f"{stem}-familiarisation.parquet",
                None,
                stop_on_done=False,
                duration_s=dur,
                title="Familiarisation",
            )
        for position, cond in enumerate(order):
            if cond not in todo:
                continue
            stem = Path(log_name(name, pid, cond)).stem
            lane_changes, n = 0, 0
            while (
                proto.practice_lane_changes > 0
                and lane_changes < proto.practice_lane_changes
                and n < proto.max_practice_drives
            ):
                n += 1
                path = out / "practice" / f"{stem}-practice{n}-{stamp}.parquet"
                res = self.drive(
                    "practice",
                    cond,
                    plan.scenario,
                    path,
                    None,
                    duration_s=plan.duration_s,
                    position=position,
                    title=f"Condition {position + 1} of 3: practice {n}",
                )
                lane_changes += res.lane_changes
                if res.end_reason == NEXT:
                    break
            self._logged_drive(
                "measured", cond, position, f"Condition {position + 1} of 3: measured drive", stamp
            )

    def _logged_drive(self, kind: str, cond: str, position: int, title: str, stamp: str) -> DriveResult:
        """A drive whose log goes to ``logs/``, or after a fault to ``aborted/`` with ``stamp``."""
        plan = self.plan
        name = log_name(plan.scenario.name, plan.pid, cond)
        return self.drive(
            kind,
            cond,
            plan.scenario,
            self.out / "logs" / name,
            self.out / "aborted" / f"{Path(name).stem}-{stamp}.parquet",
            duration_s=plan.duration_s,
            position=position,
            title=title,
        )

    def _thanks(self) -> None:
        if self.view is None:
            return
        self.view.draw_pause("The session is complete", ["Thank you."], None)
        self.view.present()
        time.sleep(0.5)


def build_outputs_if_available(folder: Path, echo=print) -> bool:
    """Call :func:`coopsteer.study.report.build_outputs` on ``folder`` if it exists; True if it ran."""
    try:
        from coopsteer.study import report
    except ModuleNotFoundError as exc:
        if exc.name in ("coopsteer.study.report", "coopsteer.study"):
            return False
        raise
    build = getattr(report, "build_outputs", None)
    if build is None:
        return False
    build(folder)
    echo(f"metrics and report written to {folder}")
    return True
