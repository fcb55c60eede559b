"""What the experimenter's live view shows, shared between the drive and the dashboard.

The drive's supervising thread pushes one sample of the live signals (tau_c, tau_das, theta, y,
status, K, ...) and the loop's health about 30 times a second into a feed; a dashboard
(:mod:`coopsteer.realtime.dashboard`, or any other reader) draws the last seconds of them as
scrolling traces, with the protocol's progress. The dashboard's stop key calls
:meth:`LiveFeed.request_stop`, and the drive turns that into a stop-key fault: zero torque at once.

:class:`LiveFeed` is the feed within one process. :class:`ProcessFeed` is its writing end in the
drive's process when the dashboard runs in a process of its own (so that drawing it never takes
the interpreter lock from the haptic thread): the drive puts messages on a queue,
:func:`drain` applies them to a :class:`LiveFeed` in the dashboard's process, and the stop key
sets an event both processes share.
"""

from __future__ import annotations

import queue as _queue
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

    def __init__(self, seconds: float = 10.0, rate_hz: float = FEED_RATE_HZ, stop_event=None):
        self.rate_hz = rate_hz
        n = max(2, int(seconds * rate_hz))
        self._lock = threading.Lock()
        self._traces = {name: deque(maxlen=n) for name in ("t", *TRACES)}
        self._health: dict = {}
        self._drive: dict = {}
        self._progress = ""
        self._messages: deque[str] = deque(maxlen=8)
        self._stop = stop_event if stop_event is not None else threading.Event()
        self.samples = 0
        self.ended = False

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


class ProcessFeed:
    """The drive's end of a feed read in another process: the writing methods of :class:`LiveFeed`
    as messages on ``queue`` (dropped when the reader lags, never blocking the drive), and the stop
    flag from ``stop_event`` (a ``multiprocessing`` event)."""

    def __init__(self, queue, stop_event, rate_hz: float = FEED_RATE_HZ):
        self.queue, self._stop, self.rate_hz = queue, stop_event, rate_hz

    def _put(self, *message) -> None:
        try:
            self.queue.put_nowait(message)
        except _queue.Full:
            pass

    def push(self, sample: dict, health: dict) -> None:
        self._put("push", dict(sample), dict(health))

    def start_drive(self, info: dict) -> None:
        self._put("start_drive", dict(info))

    def set_progress(self, text: str) -> None:
        self._put("set_progress", text)

    def message(self, text: str) -> None:
        self._put("message", text)

    def end(self) -> None:
        """The session has ended (the dashboard may close)."""
        self._put("end")

    @property
    def stop_requested(self) -> bool:
        return self._stop.is_set()


def drain(queue, feed: LiveFeed, timeout_s: float = 0.1) -> bool:
    """Apply every message waiting on ``queue`` (waiting up to ``timeout_s`` for the first) to ``feed``;
    False once the session's end has come."""
    try:
        message = queue.get(timeout=timeout_s)
    except _queue.Empty:
        return True
    while True:
        kind, *args = message
        if kind == "end":
            feed.ended = True
            return False
        getattr(feed, kind)(*args)
        try:
            message = queue.get_nowait()
        except _queue.Empty:
            return True
