"""What the experimenter's live view shows, shared between the drive and the dashboard.

The drive's supervising thread pushes one sample of the live signals (tau_c, tau_das, theta, y,
status, K, ...) and the loop's health about 30 times a second into a :class:`LiveFeed`; a
dashboard (:mod:`coopsteer.realtime.dashboard`, or any other reader) draws the last seconds of
them as scrolling traces, with the protocol's progress. The dashboard's stop key calls
:meth:`LiveFeed.request_stop`, and the drive turns that into a stop-key fault: zero torque at once.
"""

from __future__ import annotations

import threading
from collections import deque

#: Live signals drawn as traces, with their units.
TRACES: dict[str, str] = {
    "tau_c": "N*m",
    "tau_das": "N*m",
    "theta": "rad",
    "y": "m",
    "status": "I-IV",
    "K": "N*m/m",
}
#: Rate at which the drive publishes samples [Hz].
FEED_RATE_HZ = 30.0


class LiveFeed:
    """A thread-safe window of the last ``seconds`` of live samples, progress text and a stop flag."""

    def __init__(self, seconds: float = 10.0, rate_hz: float = FEED_RATE_HZ):
        self.rate_hz = rate_hz
        n = max(2, int(seconds * rate_hz))
        self._lock = threading.Lock()
        self._traces = {name: deque(maxlen=n) for name in ("t", *TRACES)}
        self._health: dict = {}
        self._drive: dict = {}
        self._progress = ""
        self._messages: deque[str] = deque(maxlen=8)
        self._stop = threading.Event()
        self.samples = 0

    # -- written by the drive -----------------------------------------------------------
    def push(self, sample: dict, health: dict) -> None:
        """Add one sample (a :func:`coopsteer.realtime.record.live_sample` dict) and the loop's health."""
        with self._lock:
            for name, trace in self._traces.items():
                trace.append(float(sample[name]))
            self._health = dict(health)
            self.samples += 1

    def start_drive(self, info: dict) -> None:
        """A new drive begins (kind, condition, ...): its traces start empty."""
        with self._lock:
            for trace in self._traces.values():
                trace.clear()
            self._drive = dict(info)

    def set_progress(self, text: str) -> None:
        with self._lock:
            self._progress = text

    def message(self, text: str) -> None:
        with self._lock:
            self._messages.append(text)

    # -- read by the dashboard ----------------------------------------------------------
    def snapshot(self) -> dict:
        """A copy of it all: ``traces`` (name -> list), ``health``, ``drive``, ``progress``, ``messages``."""
        with self._lock:
            return {
                "traces": {k: list(v) for k, v in self._traces.items()},
                "health": dict(self._health),
                "drive": dict(self._drive),
                "progress": self._progress,
                "messages": list(self._messages),
            }

    # -- the stop key -------------------------------------------------------------------
    def request_stop(self) -> None:
        """Stop the drive now (zero torque, a stop-key fault)."""
        self._stop.set()

    @property
    def stop_requested(self) -> bool:
        return self._stop.is_set()
