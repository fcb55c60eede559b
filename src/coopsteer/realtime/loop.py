"""The real-time loop: the closed-loop step at 1 kHz on its own thread, supervised.

Per tick of the haptic thread (:class:`HapticLoop`), at an absolute deadline of
:class:`coopsteer.realtime.clock.PeriodicClock`:

1. the device writes what it measured into the state (hand torque, or wheel angle, rate and tau_c);
2. :func:`coopsteer.sim.run.advance` runs the very step of the offline simulation once
   (compiled, releasing the GIL);
3. the motor command ``tau_das + tau_v`` (assist plus the vehicle's feel) goes through the
   torque limiter to the device;
4. every ``log_every`` steps a log row goes to the background writer.

:func:`run_drive` runs one drive: it warms up the compiled code, starts the writer, the
haptic thread and a watchdog, draws the picture at 60 Hz on the calling (main) thread and
turns every fault into zero torque at once: an exception in any thread, a tick later than
``stall_limit_ms`` or no tick for that long, a lost device, a closed window, the stop key,
Ctrl-C. The log written so far is always kept: it becomes a Parquet file on a clean stop and
on a fault alike.
"""

from __future__ import annotations

import gc
import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from coopsteer.codes import HandSource
from coopsteer.model.road import lane_of
from coopsteer.realtime.clock import PeriodicClock, PeriodStats, tune_thread, untune_thread
from coopsteer.realtime.config import RigConfig
from coopsteer.realtime.devices.base import Device, DeviceLost
from coopsteer.realtime.logger import StreamLogger, finalize
from coopsteer.realtime.safety import (
    DEVICE_LOST,
    EXCEPTION,
    INTERRUPTED,
    STALL,
    STOP_KEY,
    WINDOW_CLOSED,
    WRITER,
    Fault,
    TorqueLimiter,
)
from coopsteer.sim.log import LOG_DTYPE
from coopsteer.sim.run import Context, Trial, advance, write_row

#: Why a drive ended without a fault.
DONE, DURATION, NEXT = "done", "duration", "next"


class Stalled(RuntimeError):
    """The haptic loop fell behind its deadlines by more than the stall limit."""


class HapticLoop:
    """The 1 kHz thread: sense, step, limit, actuate, log; a fault zeroes the torque at once.

    ``stop_on_done`` ends the drive when the scenario is complete (``s.done``); it always ends
    after ``params.max_steps`` steps. ``on_fault`` is called once with the first fault.
    """

    def __init__(
        self,
        ctx: Context,
        device: Device,
        limiter: TorqueLimiter,
        logger: StreamLogger,
        rig: RigConfig,
        stop_on_done: bool = True,
    ):
        run, road = ctx.params[0]["run"], ctx.params[0]["road"]
        self.ctx = ctx
        self.device = device
        self.limiter = limiter
        self.logger = logger
        self.cfg = rig.loop
        self.stop_on_done = stop_on_done
        self.dt = float(run["dt_s"])
        self.log_every = int(run["log_every"])
        self.max_steps = int(run["max_steps"])
        self.lane_width, self.side = float(road["lane_width_m"]), float(road["side"])
        self.n_lanes = int(road["n_lanes"])
        self.stats = PeriodStats(self.max_steps + 16, self.dt, self.cfg.overrun_ms * 1e-3)
        self.stall_s = self.cfg.stall_limit_ms * 1e-3
        self.stop_event = threading.Event()
        self.finished = threading.Event()
        self.fault: Fault | None = None
        self._fault_lock = threading.Lock()
        self.end_reason = ""
        self.heartbeat = math.inf
        self.steps = 0
        self.lane_changes = 0
        self.granted: dict = {}
        self.cpu_s = 0.0
        self.wall_s = 0.0
        self.motor = 0.0
        self.thread = threading.Thread(target=self.run, name="haptic-loop", daemon=True)
        self.watchdog = threading.Thread(target=self.watch, name="haptic-watchdog", daemon=True)

    # -- control from other threads -----------------------------------------------------
    def set_fault(self, fault: Fault) -> bool:
        """Record ``fault`` (the first one wins), zero the torque now, and stop; True if it was first."""
        with self._fault_lock:
            first = self.fault is None
            if first:
                self.fault = fault
        self.device.zero()
        self.stop_event.set()
        return first

    def request_stop(self, reason: str) -> None:
        """End the drive without a fault (e.g. the experimenter skips a practice drive)."""
        if not self.end_reason:
            self.end_reason = reason
        self.stop_event.set()

    def sim_time(self) -> float:
        return float(self.ctx.state[0]["run"]["t"])

    # -- the haptic thread --------------------------------------------------------------
    def run(self) -> None:
        state, params, traffic, rings, delay, noise, sensor = self.ctx.arrays
        s, p = state[0], params[0]
        device, limiter, logger, stats, stop = (
            self.device,
            self.limiter,
            self.logger,
            self.stats,
            self.stop_event,
        )
        log_every, max_steps, stall, stop_on_done = (
            self.log_every,
            self.max_steps,
            self.stall_s,
            self.stop_on_done,
        )
        width, side, n_lanes = self.lane_width, self.side, self.n_lanes
        lane = lane_of(float(s["vehicle"]["y"]), width, side, n_lanes)
        allowed = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
        self.granted = tune_thread(
            self.cfg.realtime_priority, self.cfg.priority, self.cfg.cpu if self.cfg.pin_cpu else None
        )
        clock = PeriodicClock(self.dt, self.cfg.spin_us * 1e-6)
        k = 0
        cpu0 = time.thread_time()
        wall0 = clock.start()
        self.heartbeat = wall0
        try:
            while not stop.is_set():
                deadline, now = clock.wait()
                stats.record(deadline, now)
                if now - deadline > stall:
                    raise Stalled(
                        f"the haptic loop started a tick {(now - deadline) * 1e3:.1f} ms late "
                        f"(limit {stall * 1e3:g} ms)"
                    )
                device.sense(s)
                if stop.is_set():
                    break
                advance(state, params, traffic, rings, delay, noise, sensor, 1)
                want = s["assist"]["tau_das"] + s["wheel"]["tau_v"]
                if not math.isfinite(want):
                    t_s = s["run"]["t"]
                    raise FloatingPointError(f"the motor torque is not finite ({want}) at t = {t_s:.3f} s")
                self.motor = limiter(want)
                s["hand"]["tau_motor"] = self.motor
                device.actuate(self.motor)
                self.heartbeat = time.perf_counter()
                stats.worked(self.heartbeat - now)
                k += 1
                self.steps = k
                if k % log_every == 0:
                    logger.row(s, p)
                    now_lane = lane_of(s["vehicle"]["y"], width, side, n_lanes)
                    if now_lane != lane:
                        self.lane_changes += 1
                        lane = now_lane
                if stop_on_done and s["traffic"]["done"]:
                    self.request_stop(DONE)
                elif k >= max_steps:
                    self.request_stop(DURATION)
        except DeviceLost as exc:
            self.set_fault(Fault.from_exception(exc, self.sim_time(), DEVICE_LOST))
        except Stalled as exc:
            self.set_fault(Fault(STALL, str(exc), self.sim_time()))
        except BaseException as exc:  # noqa: BLE001 - every exception is a fault
            kind = WRITER if logger.error is not None else EXCEPTION
            self.set_fault(Fault.from_exception(exc, self.sim_time(), kind))
        finally:
            device.zero()
            self.cpu_s = time.thread_time() - cpu0
            self.wall_s = time.perf_counter() - wall0
            untune_thread(allowed)
            self.finished.set()

    def watch(self) -> None:
        """Watchdog: no completed tick for ``stall_limit_ms`` is a fault (zero torque from here)."""
        if self.cfg.realtime_priority:
            tune_thread(True, max(1, self.cfg.priority - 1), None)
        poll = min(0.005, self.stall_s / 4)
        while not self.finished.wait(poll):
            age = time.perf_counter() - self.heartbeat
            if age > self.stall_s + self.dt:
                self.set_fault(
                    Fault(
                        STALL,
                        f"the haptic loop made no step for {age * 1e3:.0f} ms "
                        f"(limit {self.stall_s * 1e3:g} ms)",
                        self.sim_time(),
                    )
                )
                return

    def start(self) -> None:
        self.thread.start()
        self.watchdog.start()

    def join(self) -> None:
        self.thread.join()
        self.watchdog.join()


@dataclass
class DriveResult:
    """What one drive produced: its log, why it ended, its timing."""

    path: Path | None
    meta: dict
    fault: Fault | None
    end_reason: str
    timing: dict
    periods: np.ndarray = field(repr=False)
    lane_changes: int = 0

    @property
    def completed(self) -> bool:
        return bool(self.meta.get("completed"))


def warm_up(ctx: Context) -> None:
    """Run the compiled functions once on copies, so no compilation happens on the haptic thread."""
    state, params, traffic, rings, delay, noise, sensor = ctx.arrays
    state = state.copy()
    advance(state, params, traffic.copy(), rings.copy(), delay.copy(), noise, sensor, 1)
    write_row(np.zeros(1, dtype=LOG_DTYPE), 0, state[0], params[0])
    lane_of(0.0, 3.0, -1.0, 2)


def overlay_info(loop: HapticLoop, kind: str, condition: str, recent: dict) -> dict:
    """The numbers the experimenter overlay shows, from the live state."""
    s = loop.ctx.state[0]
    est, asst = s["estimator"], s["assist"]
    return {
        "state": int(est["status"]),
        "K": float(asst["K"]),
        "tau_c": float(s["wheel"]["tau_c"]),
        "tau_das": float(asst["tau_das"]),
        "w_c": float(est["w_c"]),
        "w_das": float(est["w_das"]),
        "target_lane": int(asst["target_lane"]),
        "y": float(s["vehicle"]["y"]),
        "t": float(s["run"]["t"]),
        "kind": kind,
        "condition": condition,
        "motor": loop.motor,
        "limited": loop.limiter.limited,
        "device": loop.device.name,
        **recent,
    }


def _recent_timing(loop: HapticLoop) -> dict:
    per = loop.stats.recent(1000)
    if per.size == 0:
        return {"p99_ms": 0.0, "max_ms": 0.0, "overruns": 0}
    return {
        "p99_ms": float(np.percentile(per, 99) * 1e3),
        "max_ms": float(per.max() * 1e3),
        "overruns": loop.stats.overruns,
    }


def start_context(trial: Trial, device: Device) -> Context:
    """A fresh context for a drive with ``device``, complete at t = 0.

    A person's own lateral reference is not known; a real wheel starts where it is, and its
    muscle torque is not known.
    """
    ctx = trial.context()
    s = ctx.state[0]
    if device.hand_source != HandSource.VIRTUAL:
        s["driver"]["y_ref"] = math.nan
    if device.hand_source == HandSource.MEASURED_WHEEL:
        theta0 = device.initial_angle()
        s["wheel"]["theta"] = theta0
        s["hand"]["theta"], s["hand"]["theta_dot"], s["hand"]["tau_c"] = theta0, 0.0, 0.0
        s["wheel"]["tau_msl"] = s["estimator"]["w_msl"] = math.nan
    return ctx.begin()


def run_drive(
    trial: Trial,
    device: Device,
    rig: RigConfig,
    stream: Path,
    out: Path,
    fault_out: Path | None = None,
    meta: dict | None = None,
    view=None,
    kind: str = "measured",
    stop_on_done: bool = True,
    allow_next: bool = False,
    on_start=None,
) -> DriveResult:
    """Drive ``trial`` in real time with ``device``; write its log; return what happened.

    The log is streamed to ``stream`` while driving and becomes ``out`` (or ``fault_out`` after
    a fault) as Parquet. ``view`` draws the picture (None: headless). ``allow_next`` lets the
    experimenter end the drive with N (practice drives). ``on_start(loop)`` is called once the
    haptic thread runs (tests use it to inject faults).
    """
    ctx = start_context(trial, device)
    p = ctx.params[0]
    dt = float(p["run"]["dt_s"])
    torque, rate = rig.safety.resolved(device.name)
    limiter = TorqueLimiter(torque, rate, dt)
    s = ctx.state[0]
    warm_up(ctx)
    chunk_rows = max(1, int(0.5 / (dt * int(p["run"]["log_every"]))))
    base = dict(meta if meta is not None else trial.metadata())
    base.update(
        kind=kind,
        realtime=True,
        device=device.describe(),
        hand_source=HandSource(device.hand_source).key,
        safety={"max_torque_nm": torque, "max_rate_nm_per_s": rate},
        started_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    )
    helper_priority = max(1, rig.loop.priority - 2) if rig.loop.realtime_priority else None
    logger = StreamLogger(stream, base, chunk_rows, priority=helper_priority).start()
    logger.row(s, p)  # row 0 is t = 0, as offline
    loop = HapticLoop(ctx, device, limiter, logger, rig, stop_on_done)
    old_switch = sys.getswitchinterval()
    gc.collect()
    gc.disable()
    sys.setswitchinterval(rig.loop.switch_interval_us * 1e-6)
    if helper_priority is not None:  # a GIL holder must not wait behind other processes
        tune_thread(True, max(1, helper_priority - 1), None)
    device.arm()
    try:
        loop.start()
        if on_start is not None:
            on_start(loop)
        if view is None:
            while loop.thread.is_alive():
                loop.thread.join(0.05)
        else:
            _frames(loop, view, rig, kind, str(base.get("condition", "")), allow_next)
    except KeyboardInterrupt:
        loop.set_fault(Fault(INTERRUPTED, "interrupted (Ctrl-C)", loop.sim_time()))
    except BaseException as exc:  # noqa: BLE001 - a fault in the main thread
        loop.set_fault(Fault.from_exception(exc, loop.sim_time()))
    finally:
        loop.stop_event.set()
        if loop.thread.is_alive():
            loop.join()
        elif loop.watchdog.is_alive():
            loop.watchdog.join()
        device.zero()
        if helper_priority is not None:
            untune_thread()
        sys.setswitchinterval(old_switch)
        gc.enable()
        logger.close()
    if logger.error is not None and loop.fault is None:
        loop.fault = Fault(WRITER, f"the log writer failed: {logger.error}", loop.sim_time())
    timing = loop.stats.summary()
    timing.update(
        cpu_share_loop=loop.cpu_s / loop.wall_s if loop.wall_s > 0 else 0.0,
        wall_s=loop.wall_s,
        steps=loop.steps,
        **{f"granted_{k}": v for k, v in loop.granted.items()},
    )
    fault = loop.fault
    end_reason = fault.kind if fault is not None else (loop.end_reason or DURATION)
    update = {
        "completed": bool(s["traffic"]["done"]),
        "duration_s": float(s["run"]["t"]),
        "steps": int(s["run"]["k"]),
        "collisions": int(s["traffic"]["n_collisions"]),
        "lane_changes": loop.lane_changes,
        "end_reason": end_reason,
        "fault": fault.as_dict() if fault else None,
        "timing": timing,
        "safety": limiter.as_dict(),
    }
    if device.hand_source == HandSource.VIRTUAL:
        update["driver_lane_changes"] = int(s["driver"]["lane_changes"])
    target = out if fault is None or fault_out is None else fault_out
    path = finalize(stream, target, update)
    meta_out = {**base, **update}
    return DriveResult(path, meta_out, fault, end_reason, timing, loop.stats.periods(), loop.lane_changes)


def _frames(loop: HapticLoop, view, rig: RigConfig, kind: str, condition: str, allow_next: bool) -> None:
    """The picture at ``frame_rate_hz`` on this (the main) thread until the drive ends."""
    period = 1.0 / rig.loop.frame_rate_hz
    device = loop.device
    device.set_window_size(view.width, view.height)
    ctx = loop.ctx
    p = ctx.params[0]
    speed_kph = float(p["vehicle"]["speed_mps"]) * 3.6
    simulated_wheel = device.hand_source != HandSource.MEASURED_WHEEL
    next_frame = time.perf_counter()
    recent = _recent_timing(loop)
    last_timing = next_frame
    snap = ctx.state.copy()
    while loop.thread.is_alive():
        for action in view.poll(device.handle_event):
            if action == "quit":
                loop.set_fault(Fault(WINDOW_CLOSED, "the window was closed", loop.sim_time()))
            elif action == "stop":
                loop.set_fault(Fault(STOP_KEY, "the stop key (Esc) was pressed", loop.sim_time()))
            elif action == "next" and allow_next:
                loop.request_stop(NEXT)
        snap[:] = ctx.state
        s = snap[0]
        view.draw_scene(s, p, ctx.traffic)
        view.draw_hud(
            speed_kph,
            float(s["wheel"]["theta"]) if simulated_wheel else None,
            float(s["hand"]["tau"]) if device.hand_source == HandSource.HAND_TORQUE else None,
        )
        now = time.perf_counter()
        if now - last_timing > 0.5:
            recent, last_timing = _recent_timing(loop), now
        view.draw_overlay(
            overlay_info(loop, kind, condition, recent) | {"state": int(s["estimator"]["status"])}
        )
        view.present()
        next_frame += period
        delay = next_frame - time.perf_counter()
        if delay > 0:
            loop.finished.wait(delay)
        else:
            next_frame = time.perf_counter()
