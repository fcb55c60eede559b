"""The session protocol: practice then one measured drive per condition in the participant's
order, the folder layout of `coopsteer study`, resuming after a fault, the report hook."""

import json
import sys
import types
from dataclasses import replace

import pytest

from coopsteer.config import ConfigError, Settings
from coopsteer.realtime.config import rig_from_dict
from coopsteer.realtime.devices.virtual import VirtualDevice
from coopsteer.realtime.loop import DriveHooks
from coopsteer.realtime.session import Session, SessionPlan, SessionStopped, build_outputs_if_available
from coopsteer.scenario.traffic import load_scenario
from coopsteer.sim.log import read_parquet
from coopsteer.study.design import condition_order, log_name


@pytest.fixture
def plan(tiny_scenario):
    path = tiny_scenario
    rig = rig_from_dict(
        {
            "loop": {"stall_limit_ms": 250.0, "floor_s": 0.0},
            "protocol": {"familiarisation_s": 0.2, "practice_lane_changes": 10, "max_practice_drives": 1},
        }
    )
    return SessionPlan(Settings(), rig, load_scenario(path), "virtual", participant="P02", seed=11)


def session(plan, out, device, resume=False, on_start=None, echo=lambda *a: None, **kw):
    """A :class:`Session` of ``plan`` into ``out``."""
    return Session(
        replace(plan, out=out, resume=resume), device, hooks=DriveHooks(on_start=on_start), echo=echo, **kw
    )


def test_a_whole_session_writes_the_study_layout(tmp_path, plan):
    out = tmp_path / "out"
    lines = []
    session(plan, out, VirtualDevice(), echo=lines.append).run()
    order = condition_order("P02", "T", 11)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["participant"] == "P02" and manifest["order"] == list(order)
    assert manifest["seed"] == 11 and manifest["status"] == "complete" and manifest["version"]
    assert manifest["settings"] == Settings().model_dump(mode="json")
    assert [d["kind"] for d in manifest["drives"]] == ["familiarisation"] + ["practice", "measured"] * 3
    assert [d["condition"] for d in manifest["drives"] if d["kind"] == "measured"] == list(order)
    assert sorted(p.name for p in (out / "logs").iterdir()) == sorted(log_name("T", "P02", c) for c in order)
    for position, cond in enumerate(order):
        frame, meta = read_parquet(out / "logs" / log_name("T", "P02", cond))
        assert meta["condition"] == cond and meta["participant"] == "P02" and meta["seed"] == 11
        assert meta["kind"] == "measured" and meta["position"] == position and meta["fault"] is None
        assert meta["participant_params"]["id"] == "P02"  # the virtual participant drove
        assert meta["settings"]["assist"]["condition"] == cond and len(frame) == 31
    practice = sorted(p.name for p in (out / "practice").iterdir())
    assert len(practice) == 4 and practice[0].startswith("T-P02-familiarisation")
    timing = json.loads((out / "timing.json").read_text())
    assert timing["count"] > 0 and len(timing["drives"]) == 7
    assert not (out / ".streams").exists()


@pytest.mark.parametrize("action, kind", [("raise", "exception"), ("lost", "device_lost")])
def test_a_fault_stops_the_session_and_resume_continues_it(tmp_path, plan, faulty, action, kind):
    out = tmp_path / "out"
    plan.rig = rig_from_dict(
        {**plan.rig.model_dump(), "protocol": {"familiarisation_s": 0.0, "practice_lane_changes": 0}}
    )
    order = condition_order("P02", "T", 11)
    dev = faulty(at=10**9)
    drives = {"n": 0}

    def second_drive_fails(loop):
        drives["n"] += 1
        dev.ticks, dev.at, dev.action = 0, (150 if drives["n"] == 2 else 10**9), action

    with pytest.raises(SessionStopped, match="injected"):
        session(plan, out, dev, on_start=second_drive_fails, echo=lambda *a: None).run()
    assert (out / "logs" / log_name("T", "P02", order[0])).exists()
    assert not (out / "logs" / log_name("T", "P02", order[1])).exists()
    [aborted] = list((out / "aborted").iterdir())  # the faulted measured drive is kept
    assert aborted.name.startswith(f"T-P02-{order[1]}")
    assert read_parquet(aborted)[1]["fault"]["kind"] == kind  # e.g. an unplugged device
    assert json.loads((out / "manifest.json").read_text())["status"] == "stopped"
    with pytest.raises(ConfigError, match="--resume"):
        session(plan, out, VirtualDevice())
    session(plan, out, VirtualDevice(), resume=True, echo=lambda *a: None).run()
    assert sorted(p.name for p in (out / "logs").iterdir()) == sorted(log_name("T", "P02", c) for c in order)
    assert aborted.exists()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(manifest["drives"]) == 4


def test_another_session_in_the_same_folder_is_refused(tmp_path, plan):
    out = tmp_path / "out"
    plan.rig = rig_from_dict(
        {**plan.rig.model_dump(), "protocol": {"familiarisation_s": 0.0, "practice_lane_changes": 0}}
    )
    session(plan, out, VirtualDevice(), echo=lambda *a: None).run()
    plan.participant = "P03"
    with pytest.raises(ConfigError, match="another session"):
        session(plan, out, VirtualDevice(), resume=True)


def test_a_folder_with_an_unreadable_manifest_is_refused_and_left_as_it_is(tmp_path, plan):
    out = tmp_path / "out"
    out.mkdir()
    (out / "manifest.json").write_text("{not json")
    with pytest.raises(ConfigError, match="manifest.json is not valid JSON"):
        session(plan, out, VirtualDevice(), resume=True)
    assert (out / "manifest.json").read_text() == "{not json"


def test_a_free_drive_uses_the_same_layout(tmp_path, plan):
    plan.participant, plan.condition, plan.duration_s = None, "tlc", 0.2
    out = tmp_path / "free"
    session(plan, out, VirtualDevice(), echo=lambda *a: None).run()
    frame, meta = read_parquet(out / "logs" / log_name("T", "free", "tlc"))
    assert meta["kind"] == "free" and meta["condition"] == "tlc" and len(frame) == 21
    assert json.loads((out / "manifest.json").read_text())["kind"] == "realtime-free-drive"


def test_bad_participant_ids_are_refused(plan):
    plan.participant = "participant-3"
    with pytest.raises(ConfigError, match="like P01"):
        plan.participant_params()


def test_the_report_is_built_when_the_study_provides_it(tmp_path, monkeypatch):
    import coopsteer.study

    seen = []
    fake = types.ModuleType("coopsteer.study.report")
    fake.build_outputs = seen.append
    monkeypatch.setitem(sys.modules, "coopsteer.study.report", fake)
    monkeypatch.setattr(coopsteer.study, "report", fake, raising=False)
    assert build_outputs_if_available(tmp_path, echo=lambda *a: None)
    assert seen == [tmp_path]
    without = types.ModuleType("coopsteer.study.report")
    monkeypatch.setitem(sys.modules, "coopsteer.study.report", without)
    monkeypatch.setattr(coopsteer.study, "report", without, raising=False)
    assert not build_outputs_if_available(tmp_path, echo=lambda *a: None)


def test_any_set_of_conditions_is_driven_in_the_studys_williams_order(tmp_path, plan):
    from coopsteer.study.design import williams_square

    chosen = ("none", "fdca", "game", "override")
    orders = [replace(plan, participant=f"P0{i + 1}", conditions=chosen).order() for i in range(4)]
    assert orders == [tuple(chosen[j] for j in row) for row in williams_square(4)]
    assert all(sorted(o[k] for o in orders) == sorted(chosen) for k in range(4))  # each once per position
    assert orders[1] == condition_order("P02", "T", 11, chosen, 1)
    # the session drives them in that order and says so in its manifest
    quick = rig_from_dict(
        {**plan.rig.model_dump(), "protocol": {"familiarisation_s": 0.0, "practice_lane_changes": 0}}
    )
    pair = replace(plan, rig=quick, conditions=("game", "fdca"))
    session(pair, tmp_path / "out", VirtualDevice()).run()
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    measured = [d["condition"] for d in manifest["drives"] if d["kind"] == "measured"]
    assert manifest["order"] == measured == list(condition_order("P02", "T", 11, ("game", "fdca"), 1))
    assert measured == ["fdca", "game"]  # row 1 of the square of two
