"""The timing verdict: PASS / WARN / FAIL against the absolute targets, and whose the misses are."""

import pytest

from coopsteer.realtime.config import LoopConfig
from coopsteer.realtime.timing import FAIL, PASS, WARN, describe, floor_refusal, grade, measure_floor, verdict


def figures(p99_error=0.02, overruns=0, max_ms=1.05, count=60_000):
    return {
        "count": count,
        "nominal_period_ms": 1.0,
        "period_p50_ms": 1.0,
        "period_p99_ms": 1.0 + p99_error,
        "period_max_ms": max_ms,
        "period_error_p99_ms": p99_error,
        "overruns": overruns,
    }


@pytest.mark.parametrize(
    "f, level",
    [
        (figures(), PASS),
        (figures(p99_error=0.1), PASS),  # at the target
        (figures(overruns=4, max_ms=2.8), WARN),  # a few isolated periods past 2 ms in 60 s
        (figures(overruns=7, max_ms=2.8), FAIL),  # more than one per 10 s
        (figures(overruns=1, max_ms=12.0), FAIL),  # one period near the stall limit
        (figures(p99_error=0.11), FAIL),
        ({"count": 0, "nominal_period_ms": 1.0}, FAIL),
    ],
)
def test_grades(f, level):
    assert grade(f, stall_limit_ms=20.0).level == level


def test_the_verdict_says_whose_the_misses_are():
    floor = figures(p99_error=0.03, overruns=3, max_ms=2.5, count=3000) | {"seconds": 3.0}
    machine = verdict(figures(p99_error=0.04, overruns=4, max_ms=2.8), floor)
    assert machine["verdict"] == WARN and machine["whose"] == "machine" and machine["floor_verdict"] == FAIL
    assert "docs/realtime.md" in machine["advice"]
    loop = verdict(figures(p99_error=0.5, overruns=900, max_ms=3.0), figures(count=3000) | {"seconds": 3.0})
    assert loop["verdict"] == FAIL and loop["whose"] == "loop"
    lines = describe(figures(), floor, verdict(figures(), floor))
    assert lines[0].startswith("timing PASS") and lines[1].lstrip().startswith("floor FAIL")
    assert len(lines) == 2  # no advice on a pass


def test_a_failing_floor_is_refused_only_when_it_fails():
    assert floor_refusal(figures(), 20.0) is None
    assert "--strict" in floor_refusal(figures(p99_error=1.0), 20.0)


def test_the_floor_is_measured_with_the_loops_thread_settings():
    floor = measure_floor(0.05, LoopConfig(realtime_priority=False, pin_cpu=False), 1e-3)
    assert floor["count"] == 49 and floor["seconds"] == 0.05 and floor["sched_fifo"] is False
    assert floor["period_mean_ms"] > 0
