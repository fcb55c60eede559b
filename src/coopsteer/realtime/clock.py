"""A periodic clock that holds its period: absolute deadlines, sleep then spin.

Deadline k is ``t0 + k * period`` on the monotonic clock, never "now + period", so small
delays do not accumulate. Each wait sleeps (releasing the GIL) until ``spin_s`` before the
deadline and then spins on :func:`time.perf_counter` until it, which removes the sleep's
wake-up jitter. A tick that starts late is not skipped: the following ticks run back to back
until the clock has caught up, so the simulated time stays equal to the wall time (a tick
too late is the supervisor's business, see :mod:`coopsteer.realtime.loop`).

:class:`PeriodStats` records every tick's start time for the timing figures.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import time

import numpy as np

_PR_SET_TIMERSLACK = 29


class PeriodicClock:
    """Ticks every ``period_s`` seconds from the first call of :meth:`start`."""

    def __init__(self, period_s: float, spin_s: float = 250e-6):
        if period_s <= 0:
            raise ValueError(f"period_s = {period_s}: the period must be positive")
        self.period_s = float(period_s)
        self.spin_s = max(0.0, float(spin_s))
        self.t0 = 0.0
        self.k = 0

    def start(self, t0: float | None = None) -> float:
        """Set deadline 0 to ``t0`` (now by default); return it."""
        self.t0 = time.perf_counter() if t0 is None else t0
        self.k = 0
        return self.t0

    def deadline(self, k: int | None = None) -> float:
        """Absolute time of deadline ``k`` (the next one by default) [s, perf_counter]."""
        return self.t0 + (self.k if k is None else k) * self.period_s

    def wait(self) -> tuple[float, float]:
        """Wait for the next deadline; return ``(deadline, now)``. ``now - deadline`` is the lateness."""
        deadline = self.t0 + self.k * self.period_s
        self.k += 1
        now = time.perf_counter()
        remaining = deadline - now - self.spin_s
        if remaining > 0:
            time.sleep(remaining)
        now = time.perf_counter()
        while now < deadline:
            now = time.perf_counter()
        return deadline, now


def tune_thread(realtime_priority: bool, priority: int = 50, cpu: int | None = -1) -> dict:
    """Make the calling thread a good periodic thread; return what was granted.

    Sets the timer slack to 1 ns (Linux prctl) so that sleeps end on time; when asked, the
    SCHED_FIFO policy (needs CAP_SYS_NICE or root; refused quietly otherwise); and pins the
    thread to one CPU (``cpu``; -1 = the last allowed CPU if there are two or more, None =
    no pinning), which spares it migrations between CPUs.
    """
    granted = {"timer_slack_ns": None, "sched_fifo": False, "cpu": None}
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        try:
            allowed = sorted(os.sched_getaffinity(0))
            pick = allowed[-1] if cpu == -1 and len(allowed) > 1 else cpu if cpu in allowed else None
            if pick is not None:
                os.sched_setaffinity(0, {pick})
                granted["cpu"] = pick
        except OSError:
            pass
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0) == 0:
            granted["timer_slack_ns"] = 1
    except (OSError, AttributeError):
        pass
    if realtime_priority and hasattr(os, "sched_setscheduler"):
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            granted["sched_fifo"] = True
        except (OSError, PermissionError):
            pass
    return granted


def untune_thread(allowed: set[int] | None = None) -> None:
    """Return the calling thread to the normal policy and to the CPUs ``allowed`` (best effort)."""
    if allowed and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, allowed)
        except OSError:
            pass
    if hasattr(os, "sched_setscheduler"):
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except (OSError, PermissionError):
            pass


class PeriodStats:
    """Start times of every tick, preallocated, and the timing figures derived from them."""

    def __init__(self, capacity: int, period_s: float, overrun_s: float = 2e-3):
        self.starts = np.zeros(max(2, capacity))
        self.late = np.zeros(max(2, capacity))
        self.work = np.zeros(max(2, capacity))
        self.n = 0
        self.overruns = 0  # periods longer than overrun_s so far
        self.last = 0.0
        self.period_s = period_s
        self.overrun_s = overrun_s

    def record(self, deadline: float, now: float) -> None:
        """Note a tick that started at ``now`` for ``deadline``."""
        n = self.n
        if n >= self.starts.shape[0]:
            self.starts = np.concatenate([self.starts, np.zeros_like(self.starts)])
            self.late = np.concatenate([self.late, np.zeros_like(self.late)])
            self.work = np.concatenate([self.work, np.zeros_like(self.work)])
        self.starts[n] = now
        self.late[n] = now - deadline
        if n and now - self.last > self.overrun_s:
            self.overruns += 1
        self.last = now
        self.n = n + 1

    def worked(self, seconds: float) -> None:
        """Note how long the last recorded tick's work took (from its start to its motor command)."""
        self.work[self.n - 1] = seconds

    def periods(self) -> np.ndarray:
        """Intervals between successive tick starts [s]."""
        return np.diff(self.starts[: self.n])

    def recent(self, n: int = 1000) -> np.ndarray:
        """The last ``n`` periods [s] (for the overlay)."""
        lo = max(0, self.n - n - 1)
        return np.diff(self.starts[lo : self.n])

    def summary(self) -> dict:
        """Period mean, p50, p99, max, p99 of |period - nominal|, overruns and lateness [ms]."""
        out = summarise(self.periods(), self.late[: self.n], self.period_s, self.overrun_s)
        if self.n:
            work = self.work[: self.n]
            out.update(
                work_mean_ms=float(work.mean() * 1e3),
                work_p99_ms=float(np.percentile(work, 99) * 1e3),
                work_max_ms=float(work.max() * 1e3),
            )
        return out


def summarise(periods: np.ndarray, late: np.ndarray, period_s: float, overrun_s: float) -> dict:
    """Timing figures of a loop from its periods and lateness (both in seconds); values in ms."""
    ms = 1e3
    if periods.size == 0:
        return {"count": 0, "nominal_period_ms": period_s * ms}
    err = np.abs(periods - period_s)
    return {
        "count": int(periods.size),
        "nominal_period_ms": period_s * ms,
        "period_mean_ms": float(periods.mean() * ms),
        "period_p50_ms": float(np.percentile(periods, 50) * ms),
        "period_p99_ms": float(np.percentile(periods, 99) * ms),
        "period_max_ms": float(periods.max() * ms),
        "period_min_ms": float(periods.min() * ms),
        "period_error_p99_ms": float(np.percentile(err, 99) * ms),
        "period_error_max_ms": float(err.max() * ms),
        "overruns": int(np.count_nonzero(periods > overrun_s)),
        "overrun_threshold_ms": overrun_s * ms,
        "late_p99_ms": float(np.percentile(late, 99) * ms) if late.size else 0.0,
        "late_max_ms": float(late.max() * ms) if late.size else 0.0,
    }
