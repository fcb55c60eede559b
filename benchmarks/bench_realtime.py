"""Benchmark of the real-time loop: 60 s headless with the virtual device, at real pace.

Runs what ``coopsteer drive --headless --device virtual --duration 60 --out DIR`` runs, through
the library (:func:`coopsteer.realtime.plan.drive_session`), after the machine's clock floor
(``--baseline`` seconds of the bare clock), and checks the loop against its targets:

- the rate is held: 1 kHz, as many ticks as milliseconds, mean period 1 ms;
- p99 of the period error |period - 1 ms| <= 0.1 ms;
- no period longer than 2 ms (no overrun);

and reports the verdict of :mod:`coopsteer.realtime.timing`, the CPU share the haptic thread uses
(sleep-then-spin included) and the whole process's (the floor's spin included). Because a
virtual machine can take the CPU away from its guest, the hypervisor's steal time and the load
average during the run are reported beside the figures.

Usage::

    .venv/bin/python benchmarks/bench_realtime.py [--duration 60] [--out DIR]

Run by hand, never as a test; the figures go into docs/realtime.md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from coopsteer.realtime.timing import TARGET_MAX_PERIOD_MS as TARGET_OVERRUN_MS
from coopsteer.realtime.timing import TARGET_P99_ERROR_MS


def cpu_times(cpu: int | None = None) -> tuple[float, float]:
    """(total, steal) jiffies of all CPUs, or of CPU ``cpu``, from /proc/stat (Linux), else zeros."""
    name = "cpu" if cpu is None else f"cpu{cpu}"
    try:
        lines = Path("/proc/stat").read_text().splitlines()
    except OSError:
        return 0.0, 0.0
    for line in lines:
        fields = line.split()
        if fields and fields[0] == name:
            values = [float(v) for v in fields[1:]]
            return sum(values), values[7] if len(values) > 7 else 0.0
    return 0.0, 0.0


def steal_share(before: tuple[float, float], after: tuple[float, float]) -> float:
    """Share of the CPU time the hypervisor took away between two :func:`cpu_times` readings."""
    total = after[0] - before[0]
    return (after[1] - before[1]) / total if total > 0 else 0.0


def bench_rig(out: Path, base: Path | None, floor_s: float, patient: bool) -> Path:
    """A rig file: ``base`` (or the defaults), the floor's length and, if ``patient``, a 1 s stall limit."""
    from coopsteer.realtime.calibrate import write_rig
    from coopsteer.realtime.config import load_rig, with_updates

    loop = {"floor_s": floor_s} | ({"stall_limit_ms": 1000.0} if patient else {})
    path = out.parent / f"{out.name}-rig.toml"
    write_rig(path, with_updates(load_rig(base), loop=loop), ["written by benchmarks/bench_realtime.py"])
    return path


def drive(out: Path, rig: Path, duration_s: float) -> int:
    """What ``coopsteer drive --headless --device virtual --duration S`` runs, through the library."""
    from coopsteer.realtime.plan import DriveOptions, build_plan, drive_session
    from coopsteer.realtime.session import SessionStopped

    plan = build_plan(DriveOptions(device="virtual", headless=True, duration_s=duration_s, out=out, rig=rig))
    try:
        drive_session(plan)
    except SessionStopped as stop:
        print(f"the drive stopped early ({stop.fault.message}); its timing up to the fault follows")
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of driving (default 60)")
    parser.add_argument("--out", type=Path, default=None, help="result folder (default: a temporary one)")
    parser.add_argument(
        "--baseline", type=float, default=10.0, help="seconds of the bare clock (the floor) first (0: none)"
    )
    parser.add_argument("--rig", type=Path, default=None, help="rig settings file (default: the defaults)")
    parser.add_argument(
        "--patient",
        action="store_true",
        help="stall limit 1 s: measure through stalls of the machine instead of stopping at the first",
    )
    args = parser.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="bench-realtime-")) / "run"
    out.parent.mkdir(parents=True, exist_ok=True)
    rig = bench_rig(out, args.rig, args.baseline, args.patient)
    cpus0 = {c: cpu_times(c) for c in range(os.cpu_count() or 1)}
    all0 = cpu_times()
    load0 = os.getloadavg()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    if drive(out, rig, args.duration) and not (out / "timing.json").exists():
        return 1
    cpu1, wall1 = time.process_time(), time.perf_counter()
    all1 = cpu_times()
    timing = json.loads((out / "timing.json").read_text())
    drive_timing = timing["drives"][0]
    n_cpus = os.cpu_count() or 1
    pinned = drive_timing.get("granted_cpu")
    bench = {
        "command": f"coopsteer drive --headless --device virtual --duration {args.duration:g} --out {out} "
        f"--rig {rig}",
        "verdict": timing["verdict"],
        "whose": timing["whose"],
        "ended": drive_timing.get("end_reason"),
        "ticks": timing["count"] + 1,
        "rate_hz": 1e3 / timing["period_mean_ms"],
        "period_mean_ms": timing["period_mean_ms"],
        "period_p50_ms": timing["period_p50_ms"],
        "period_p99_ms": timing["period_p99_ms"],
        "period_max_ms": timing["period_max_ms"],
        "period_error_p99_ms": timing["period_error_p99_ms"],
        "overruns_past_2ms": timing["overruns"],
        "late_p99_ms": drive_timing["late_p99_ms"],
        "late_max_ms": drive_timing["late_max_ms"],
        "work_per_tick_mean_ms": drive_timing.get("work_mean_ms"),
        "work_per_tick_p99_ms": drive_timing.get("work_p99_ms"),
        "cpu_share_haptic_thread": timing["cpu_share_loop"],
        "cpu_share_process": (cpu1 - cpu0) / (wall1 - wall0),
        "sched_fifo": drive_timing.get("granted_sched_fifo"),
        "pinned_cpu": drive_timing.get("granted_cpu"),
        "cpus": n_cpus,
        "steal_share_all_cpus": steal_share(all0, all1),
        "steal_share_pinned_cpu": steal_share(cpus0[pinned], cpu_times(pinned))
        if pinned is not None
        else None,
        "load_average_before": load0[0],
        "load_average_after": os.getloadavg()[0],
    }
    checks = {
        "ran to the end without a fault": drive_timing.get("end_reason") == "duration",
        "1 kHz held (mean period 1 ms +- 0.1 %)": abs(timing["period_mean_ms"] - 1.0) <= 1e-3,
        f"p99 period error <= {TARGET_P99_ERROR_MS} ms": timing["period_error_p99_ms"] <= TARGET_P99_ERROR_MS,
        f"no period past {TARGET_OVERRUN_MS:g} ms": timing["overruns"] == 0,
    }
    floor = timing.get("floor")
    if floor:
        bench["baseline_clock_alone"] = {
            k: floor[k] for k in ("count", "period_error_p99_ms", "period_max_ms", "overruns")
        } | {"verdict": timing.get("floor_verdict")}
    bench["checks"] = checks
    (out / "bench.json").write_text(json.dumps(bench, indent=1))
    width = max(len(k) for k in bench)
    for key, value in bench.items():
        if isinstance(value, dict):
            continue
        print(f"{key:<{width}}  {value:.4f}" if isinstance(value, float) else f"{key:<{width}}  {value}")
    if floor:
        b = bench["baseline_clock_alone"]
        print(
            f"floor (the clock alone, {args.baseline:g} s before): p99 error "
            f"{b['period_error_p99_ms']:.4f} ms, max {b['period_max_ms']:.3f} ms, {b['overruns']} overruns "
            f"-> {b['verdict']}"
        )
    for name, ok in checks.items():
        print(f"{'PASS' if ok else 'FAIL'}  {name}")
    print(f"-> {out / 'bench.json'}")
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
