"""The experimenter's live dashboard, headless through textual's test pilot: traces fill, the stop key
zeros the torque and ends the drive with a stop-key fault, its log kept."""

import asyncio

import pytest

from coopsteer.realtime.dashboard import Dashboard, health_text, trace_label
from coopsteer.realtime.live import TRACES, LiveFeed
from coopsteer.realtime.loop import DriveHooks, DriveSpec, run_drive
from coopsteer.realtime.safety import STOP_KEY
from coopsteer.sim.log import read_parquet


async def _until(condition, timeout_s: float = 60.0) -> None:
    """Wait (without asserting on time: the timeout only guards against a hang) until ``condition()``."""
    for _ in range(int(timeout_s / 0.02)):
        if condition():
            return
        await asyncio.sleep(0.02)
    raise AssertionError("the condition did not come true")


def test_the_stop_key_zeros_the_torque_and_keeps_the_log(tmp_path, rig, make_trial, faulty):
    feed = LiveFeed()
    device = faulty(at=10**9, action=None)
    spec = DriveSpec(tmp_path / "s.arrows", tmp_path / "ok.parquet", tmp_path / "stopped.parquet")
    trial = make_trial(duration_s=30.0)
    results = []
    app = Dashboard(
        feed, lambda: results.append(run_drive(trial, device, rig, spec, hooks=DriveHooks(feed=feed)))
    )

    async def drive_and_stop():
        async with app.run_test() as pilot:
            await _until(lambda: feed.samples >= 10)
            await pilot.pause()
            snap = feed.snapshot()
            assert all(len(snap["traces"][name]) >= 10 for name in TRACES)
            await pilot.press("s")
            await _until(lambda: app.finished)
            await pilot.pause(0.1)
            assert "STOP pressed" in str(app.query_one("#messages").render())

    asyncio.run(drive_and_stop())
    assert app.error is None
    [result] = results
    assert result.fault is not None and result.fault.kind == STOP_KEY
    assert device.commands[-1] == 0.0 and any(c != 0.0 for c in device.commands)
    log, meta = read_parquet(result.path)
    assert result.path.name == "stopped.parquet" and meta["fault"]["kind"] == STOP_KEY
    assert 0 < log["t"].iloc[-1] < 30.0  # it ended well before its 30 s


def test_the_labels_show_the_current_values():
    assert trace_label("status", [1.0, 2.0]) == "status   [I-IV]      II"
    assert trace_label("K", [0.5]).endswith("+0.500")
    assert trace_label("y", []).endswith("-")
    assert "p99 0.050 ms" in health_text({"p99_ms": 0.05, "max_ms": 1.2, "overruns": 3}, {"kind": "measured"})


def test_an_exception_of_the_session_reaches_the_caller(monkeypatch):
    from coopsteer.realtime import dashboard

    def fails(hooks, echo):
        echo("about to fail")
        raise ValueError("injected")

    async def run(self):  # the app as `run` would, but headless, closed once the work has failed
        async with self.run_test() as pilot:
            await _until(lambda: self.finished)
            await pilot.press("q")

    monkeypatch.setattr(dashboard.Dashboard, "run", lambda self: asyncio.run(run(self)))
    seen = []
    with pytest.raises(ValueError, match="injected"):
        dashboard.run_with_dashboard(fails, seen.append)
    assert seen == ["about to fail"]
