"""The experimenter's live view in the terminal (textual): traces, protocol progress, loop health, stop.

``coopsteer drive --live`` runs this dashboard in a process of its own (drawing it must not take
the interpreter lock from the haptic thread), fed by the drive through a queue
(:class:`coopsteer.realtime.live.ProcessFeed`). About 30 times a second it draws the last ten
seconds of tau_c, tau_das, theta, y, the cooperative status I-IV and the gain K as scrolling
traces (textual sparklines, each with its current value), the protocol's progress (which drive
of which condition), the loop's health (p99 and maximum period of the last second, overruns,
the motor command) and the session's messages. **S** (or Esc, or Ctrl-C) is the stop key: the
drive stops with zero torque at once (a stop-key fault; the log is kept and ``--resume``
continues the session). **Q** stops too and closes the dashboard; it closes by itself
``CLOSE_AFTER_S`` after the session's end.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable

from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.css.query import NoMatches
from textual.widgets import Footer, Header, Sparkline, Static

from coopsteer.codes import Status
from coopsteer.errors import UserError
from coopsteer.realtime.live import FEED_RATE_HZ, TRACES, LiveFeed, ProcessFeed, drain
from coopsteer.realtime.loop import DriveHooks

#: The dashboard closes by itself this long after the session has ended [s].
CLOSE_AFTER_S = 30.0


def trace_label(name: str, values: list[float]) -> str:
    """The label of a trace: its name, unit and current value (the status as I-IV)."""
    if not values:
        return f"{name:<8} [{TRACES[name]}]      -"
    if name == "status":
        code = int(values[-1])
        roman = Status(code).roman if Status.I <= code <= Status.IV else "?"
        return f"{name:<8} [{TRACES[name]}]  {roman:>6}"
    return f"{name:<8} [{TRACES[name]}]  {values[-1]:+7.3f}"


def health_text(health: dict, drive: dict) -> str:
    """The loop's health and the current drive, one line."""
    if not health:
        return "loop: waiting for the first drive"
    return (
        f"{drive.get('kind', '')} {drive.get('condition', '')} on {drive.get('device', '')}   "
        f"loop p99 {health.get('p99_ms', 0.0):.3f} ms  max {health.get('max_ms', 0.0):.2f} ms  "
        f"overruns {health.get('overruns', 0)}   motor {health.get('motor', 0.0):+.2f} N*m   "
        f"steps {health.get('steps', 0)}"
    )


class Dashboard(App):
    """The live view of a :class:`LiveFeed`; ``work`` (if given) runs on a worker thread, and its
    exception (if any) is kept in :attr:`error` for the caller."""

    TITLE = "coopsteer drive: experimenter"
    CSS = """
    Vertical { height: auto; }
    Horizontal { height: 2; }
    Sparkline { height: 2; width: 1fr; }
    .label { width: 28; }
    #progress { color: $accent; }
    """
    BINDINGS = [
        Binding("s", "stop", "stop (zero torque)"),
        Binding("escape", "stop", "stop", show=False),
        Binding("ctrl+c", "stop", "stop", show=False, priority=True),
        Binding("q", "quit_after_stop", "stop and quit"),
    ]

    def __init__(self, feed: LiveFeed, work: Callable[[], object] | None = None):
        super().__init__()
        self.feed, self.work = feed, work
        self.error: BaseException | None = None
        self.finished = False

    def compose(self) -> ComposeResult:
        yield Header()
        yield Static("", id="progress", markup=False)
        yield Static("", id="health", markup=False)
        with Vertical():
            for name in TRACES:
                with Horizontal():
                    yield Static(trace_label(name, []), id=f"label-{name}", classes="label", markup=False)
                    yield Sparkline([], id=f"trace-{name}")
        yield Static("", id="messages", markup=False)
        yield Footer()

    def on_mount(self) -> None:
        self.set_interval(1.0 / FEED_RATE_HZ, self.refresh_feed)
        if self.work is not None:
            self.run_worker(self._run_work, thread=True, exit_on_error=False)

    def _run_work(self) -> None:
        try:
            self.work()
        except BaseException as exc:  # noqa: BLE001 - handed to the caller after the app ends
            self.error = exc
        finally:
            self.finished = True
            self.feed.message("the session has ended; Q closes this view")

    def refresh_feed(self) -> None:
        """Redraw everything from a snapshot of the feed (nothing once the view is closing)."""
        try:
            self._redraw(self.feed.snapshot())
        except NoMatches:  # the widgets are gone: the app is shutting down
            pass

    def _redraw(self, snap: dict) -> None:
        for name in TRACES:
            values = snap["traces"][name]
            self.query_one(f"#trace-{name}", Sparkline).data = values
            self.query_one(f"#label-{name}", Static).update(trace_label(name, values))
        self.query_one("#progress", Static).update(snap["progress"] or "starting")
        self.query_one("#health", Static).update(health_text(snap["health"], snap["drive"]))
        self.query_one("#messages", Static).update("\n".join(snap["messages"]))

    def action_stop(self) -> None:
        """The stop key: zero torque now, end the drive (a stop-key fault)."""
        self.feed.request_stop()
        self.feed.message("STOP pressed: zero torque commanded")

    def action_quit_after_stop(self) -> None:
        self.action_stop()
        if self.finished or self.work is None:
            self.exit()


def _feed_from(queue, stop_event, app_holder: dict) -> LiveFeed:
    """A :class:`LiveFeed` in this (the dashboard's) process, filled from ``queue`` by a thread."""
    feed = LiveFeed(stop_event=stop_event)

    def pump() -> None:
        while drain(queue, feed):
            pass
        feed.message("the session has ended; Q closes this view")
        app = app_holder.get("app")
        if app is not None:
            app.finished = True
        time.sleep(CLOSE_AFTER_S)
        if app is not None:
            app.call_from_thread(app.exit)

    threading.Thread(target=pump, name="dashboard-feed", daemon=True).start()
    return feed


def dashboard_main(queue, stop_event, tty: str | None = None) -> None:
    """The dashboard process: a :class:`Dashboard` of what the drive puts on ``queue``, on the terminal
    ``tty`` (a child process's standard input is closed; the terminal is opened again)."""
    if tty is not None:
        sys.stdin = sys.__stdin__ = open(tty)  # noqa: SIM115 - the process's input until it ends
    holder: dict = {}
    feed = _feed_from(queue, stop_event, holder)
    app = holder["app"] = Dashboard(feed)
    app.run()


def terminal() -> str:
    """The terminal this process reads from; :class:`UserError` if it reads from none."""
    if not (sys.stdin is not None and sys.stdin.isatty()):
        raise UserError("--live needs a terminal to draw the dashboard in; run it in one, or drop --live")
    return os.ttyname(sys.stdin.fileno())


def _start_process(queue, stop_event):
    process = multiprocessing.get_context("spawn").Process(
        target=dashboard_main,
        args=(queue, stop_event, terminal()),
        name="coopsteer-dashboard",
        daemon=True,
    )
    process.start()
    return process


def run_with_dashboard(
    session: Callable[[DriveHooks, Callable[[str], None]], object], echo=print, start=_start_process
) -> object:
    """Run ``session(hooks, echo)`` here with the dashboard in its own process (``start(queue, stop)``).

    The session's messages go to the dashboard and, once it has closed, to ``echo``; an exception of
    the session is raised after the dashboard has closed.
    """
    mp = multiprocessing.get_context("spawn")
    queue, stop_event = mp.Queue(maxsize=2000), mp.Event()
    view = start(queue, stop_event)
    feed = ProcessFeed(queue, stop_event)
    lines: list[str] = []

    def say(text: str) -> None:
        lines.append(text)
        feed.message(text)

    try:
        return session(DriveHooks(feed=feed), say)
    finally:
        feed.end()
        view.join()
        queue.cancel_join_thread()  # what the closed view did not read is dropped, not waited for
        for line in lines:
            echo(line)
