"""A verdict on the loop's timing: the machine's own clock floor, the drive's figures, PASS/WARN/FAIL.

Before a session the bare clock runs alone for a few seconds (:func:`measure_floor`): the same
thread settings (real-time priority, pinned CPU, sleep-then-spin) and no step, no device, no
other thread. That is the best this machine gives at this moment; the drive's figures mean
little without it beside them.

:func:`grade` judges a set of timing figures against absolute targets a lab can trust:

- **PASS**: p99 of |period - nominal| <= 0.1 ms and no period longer than 2 ms;
- **WARN**: the p99 target is met, but a few periods are longer than 2 ms (at most one per 10 s
  of driving, none near the stall limit): isolated hiccups of the machine;
- **FAIL**: anything worse.

:func:`verdict` grades the drive and the floor and says whose the misses are: a drive no worse
than the floor misses what the machine misses (change the machine: docs/realtime.md, *Timing*);
a drive worse than the floor adds jitter of its own.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from coopsteer.realtime.clock import PeriodicClock, PeriodStats, tune_thread, untune_thread
from coopsteer.realtime.config import LoopConfig

#: Absolute targets: p99 of the period error [ms], the longest allowed period [ms].
TARGET_P99_ERROR_MS = 0.1
TARGET_MAX_PERIOD_MS = 2.0
#: WARN allows at most this many periods over the target per second of driving.
WARN_OVERRUNS_PER_S = 0.1
PASS, WARN, FAIL = "PASS", "WARN", "FAIL"
ADVICE = (
    "to improve the timing: run on bare metal, grant real-time scheduling (root, or setcap "
    "cap_sys_nice+ep on the Python binary), set the CPU governor to performance, isolate the haptic "
    "CPU (isolcpus=, nohz_full=, IRQs away from it); see docs/realtime.md, Timing"
)


def measure_floor(seconds: float, cfg: LoopConfig, period_s: float) -> dict:
    """Run the bare clock for ``seconds`` on a thread tuned like the haptic thread; its timing figures.

    Returns :meth:`coopsteer.realtime.clock.PeriodStats.summary` plus ``seconds``, ``sched_fifo``
    and ``cpu`` (what was granted).
    """
    n = max(2, int(round(seconds / period_s)))
    out: dict = {}

    def run() -> None:
        granted = tune_thread(cfg.realtime_priority, cfg.priority, cfg.cpu if cfg.pin_cpu else None)
        stats = PeriodStats(n + 1, period_s, cfg.overrun_ms * 1e-3)
        clock = PeriodicClock(period_s, cfg.spin_us * 1e-6)
        clock.start()
        try:
            for _ in range(n):
                stats.record(*clock.wait())
        finally:
            untune_thread()
        out.update(stats.summary(), seconds=seconds, sched_fifo=granted["sched_fifo"], cpu=granted["cpu"])

    thread = threading.Thread(target=run, name="clock-floor")
    thread.start()
    thread.join()
    return out


@dataclass(frozen=True)
class Grade:
    """A grade of one set of timing figures and the reasons for it."""

    level: str
    reasons: tuple[str, ...]


def grade(figures: dict, stall_limit_ms: float = 20.0) -> Grade:
    """PASS / WARN / FAIL for timing figures (a :func:`coopsteer.realtime.clock.summarise` dict)."""
    if not figures.get("count"):
        return Grade(FAIL, ("no periods were measured",))
    p99, max_ms, over = figures["period_error_p99_ms"], figures["period_max_ms"], figures["overruns"]
    seconds = figures["count"] * figures["nominal_period_ms"] * 1e-3
    reasons = []
    if p99 > TARGET_P99_ERROR_MS:
        reasons.append(f"p99 period error {p99:.3f} ms > {TARGET_P99_ERROR_MS} ms")
    if over:
        reasons.append(f"{over} periods over {TARGET_MAX_PERIOD_MS:g} ms (max {max_ms:.2f} ms)")
    if not reasons:
        return Grade(PASS, ())
    isolated = over <= max(1.0, WARN_OVERRUNS_PER_S * seconds) and max_ms < 0.5 * stall_limit_ms
    return Grade(WARN if p99 <= TARGET_P99_ERROR_MS and isolated else FAIL, tuple(reasons))


def verdict(drive: dict, floor: dict | None, stall_limit_ms: float = 20.0) -> dict:
    """The verdict on a drive's timing, with the floor beside it.

    Returns ``verdict`` (PASS/WARN/FAIL), ``reasons``, ``floor_verdict``, ``whose`` ("", "machine"
    or "loop": whether the drive is no worse than the floor) and ``advice`` (empty on PASS).
    """
    g = grade(drive, stall_limit_ms)
    out = {"verdict": g.level, "reasons": list(g.reasons), "targets": _targets()}
    if floor:
        fg = grade(floor, stall_limit_ms)
        out.update(floor_verdict=fg.level, floor_reasons=list(fg.reasons))
    out["whose"] = "" if g.level == PASS else _whose(drive, floor)
    out["advice"] = "" if g.level == PASS else ADVICE
    return out


def _targets() -> dict:
    return {"period_error_p99_ms": TARGET_P99_ERROR_MS, "max_period_ms": TARGET_MAX_PERIOD_MS}


def _whose(drive: dict, floor: dict | None) -> str:
    """ "machine" if each target the drive misses, the floor misses as badly (p99 error at most 1.5 x the
    floor's + 0.02 ms; overruns per period at most twice the floor's), else "loop"."""
    if not floor or not floor.get("count") or not drive.get("count"):
        return "loop"
    p99_ok = drive["period_error_p99_ms"] <= max(
        TARGET_P99_ERROR_MS, 1.5 * floor["period_error_p99_ms"] + 0.02
    )
    rate_ok = drive["overruns"] == 0 or (
        drive["overruns"] / drive["count"] <= 2 * floor["overruns"] / floor["count"] + 1e-9
    )
    return "machine" if p99_ok and rate_ok else "loop"


def describe(drive: dict, floor: dict | None, judged: dict) -> list[str]:
    """The console lines: the verdict, the drive's figures and the floor's beside them, advice."""

    def figures(f: dict) -> str:
        return (
            f"p50 {f['period_p50_ms']:.4f} / p99 {f['period_p99_ms']:.4f} / max {f['period_max_ms']:.3f} ms, "
            f"p99 error {f['period_error_p99_ms']:.4f} ms, {f['overruns']} over {TARGET_MAX_PERIOD_MS:g} ms"
        )

    lines = [f"timing {judged['verdict']}: drive {drive['count']} periods, {figures(drive)}"]
    if floor and floor.get("count"):
        lines.append(
            f"  floor {judged.get('floor_verdict')}: the clock alone {floor['seconds']:g} s before, "
            f"{figures(floor)}"
        )
    if judged["reasons"]:
        whose = {"machine": "within the machine's floor", "loop": "worse than the floor"}[judged["whose"]]
        lines.append(f"  {'; '.join(judged['reasons'])} ({whose}); {judged['advice']}")
    return lines


def floor_refusal(floor: dict, stall_limit_ms: float) -> str | None:
    """With ``--strict``: the one-line refusal if the machine's floor fails, else None."""
    g = grade(floor, stall_limit_ms)
    if g.level != FAIL:
        return None
    return (
        f"--strict: this machine's clock floor fails the timing targets ({'; '.join(g.reasons)}); "
        "fix the machine (docs/realtime.md, Timing) or drop --strict"
    )
