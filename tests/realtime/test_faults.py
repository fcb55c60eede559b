"""Fault injection: every fault commands zero torque at once, stops, and keeps the log so far."""

import threading

import numpy as np
import pytest

from coopsteer.realtime.config import rig_from_dict
from coopsteer.realtime.loop import DriveHooks, DriveSpec, run_drive
from coopsteer.realtime.safety import DEVICE_LOST, EXCEPTION, STALL, STOP_KEY, WINDOW_CLOSED
from coopsteer.sim.log import read_parquet


def drive(tmp_path, make_trial, device, rig, duration_s=1.5, on_start=None, view=None):
    trial = make_trial(duration_s=duration_s)
    spec = DriveSpec(tmp_path / "x.arrows", tmp_path / "ok.parquet", tmp_path / "fault.parquet")
    return run_drive(trial, device, rig, spec, view=view, hooks=DriveHooks(on_start=on_start))


def check_stopped_with_zero_torque(result, device, kind, fault_tick):
    assert result.fault is not None and result.fault.kind == kind
    assert result.path.name == "fault.parquet"
    assert device.commands[-1] == 0.0  # the last command is zero
    assert any(c != 0.0 for c in device.commands[:-2])  # and there was torque before
    log, meta = read_parquet(result.path)  # the log up to the fault is readable
    assert meta["fault"]["kind"] == kind and meta["completed"] is False
    assert len(log) == fault_tick // 10 + 1 or len(log) == (fault_tick - 1) // 10 + 1
    assert log["t"].iloc[-1] <= fault_tick * 1e-3 + 1e-9
    assert np.all(np.diff(log["t"]) > 0)


def test_an_exception_in_the_device(tmp_path, rig, make_trial, faulty):
    dev = faulty(at=300, action="raise")
    result = drive(tmp_path, make_trial, dev, rig)
    check_stopped_with_zero_torque(result, dev, EXCEPTION, 300)
    assert "injected failure" in result.fault.message and "sense" in result.fault.where


def test_a_lost_device(tmp_path, rig, make_trial, faulty):
    dev = faulty(at=420, action="lost")
    result = drive(tmp_path, make_trial, dev, rig)
    check_stopped_with_zero_torque(result, dev, DEVICE_LOST, 420)
    assert "unplugged" in result.fault.message


def test_a_stalled_loop_is_stopped_by_the_watchdog_while_it_hangs(tmp_path, make_trial, faulty):
    rig = rig_from_dict({"loop": {"stall_limit_ms": 100.0}})
    dev = faulty(at=250, action="stall", stall_s=0.6)
    zero_during_stall = []

    def watch_zero(loop):
        def check():  # 0.4 s into the 0.6 s stall the torque must already be zero
            zero_during_stall.append((dev.commands[-1], loop.fault is not None))

        threading.Timer(0.25 + 0.4, check).start()

    result = drive(tmp_path, make_trial, dev, rig, on_start=watch_zero)
    check_stopped_with_zero_torque(result, dev, STALL, 250)
    assert zero_during_stall == [(0.0, True)]
    assert "no step" in result.fault.message or "late" in result.fault.message


def test_a_nonfinite_torque_is_a_fault(tmp_path, rig, make_trial, faulty):
    dev = faulty(at=200, action="nan")
    result = drive(tmp_path, make_trial, dev, rig)
    assert result.fault.kind == EXCEPTION and "not finite" in result.fault.message
    assert dev.commands[-1] == 0.0


@pytest.mark.parametrize("how, kind", [("esc", STOP_KEY), ("close", WINDOW_CLOSED)])
def test_the_stop_key_and_closing_the_window(tmp_path, rig, make_trial, faulty, events, how, kind):
    from coopsteer.realtime.config import ViewConfig
    from coopsteer.realtime.view import View

    view = View(ViewConfig(width=320, height=180), window=True)
    dev = faulty(action=None)
    try:
        press = (lambda: events.key(events.sdl.SDLK_ESCAPE)) if how == "esc" else events.quit
        result = drive(
            tmp_path,
            make_trial,
            dev,
            rig,
            view=view,
            on_start=lambda loop: threading.Timer(0.4, press).start(),
        )
    finally:
        view.close()
    assert result.fault.kind == kind
    assert dev.commands[-1] == 0.0
    log, meta = read_parquet(result.path)
    assert meta["fault"]["kind"] == kind and 10 < len(log) < 150


def test_a_clean_drive_ends_with_zero_torque(tmp_path, rig, make_trial, faulty):
    dev = faulty(action=None)
    result = drive(tmp_path, make_trial, dev, rig, duration_s=0.5)
    assert result.fault is None and result.path.name == "ok.parquet"
    assert dev.commands[-1] == 0.0 and len(read_parquet(result.path)[0]) == 51


def test_a_failing_log_writer_stops_the_drive(tmp_path, rig, make_trial, faulty, monkeypatch):
    from coopsteer.realtime import logger as logger_module
    from coopsteer.realtime.safety import WRITER

    real = logger_module.StreamLogger._batch
    calls = {"n": 0}

    def fails_after_the_warm_up(self, chunk, n):
        calls["n"] += 1
        if calls["n"] > 2:  # the warm-up and the first half second are written
            raise OSError("disk full")
        return real(self, chunk, n)

    monkeypatch.setattr(logger_module.StreamLogger, "_batch", fails_after_the_warm_up)
    dev = faulty(action=None)
    result = drive(tmp_path, make_trial, dev, rig, duration_s=2.0)
    assert result.fault.kind == WRITER and "disk full" in result.fault.message
    assert dev.commands[-1] == 0.0
    log, meta = read_parquet(result.path)
    assert len(log) == 50 and meta["fault"]["kind"] == WRITER  # the half second that reached the disk
