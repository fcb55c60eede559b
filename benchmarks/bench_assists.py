"""Closed-loop throughput with each assist: every built-in and a user assist of gain-tuned's law.

Run by hand: ``.venv/bin/python benchmarks/bench_assists.py``. For each condition, a batch of
Scenario B trials (ten participants) runs warm on one thread, three times; the best and median
rates are printed in M steps/s, and the user assist's time relative to the built-in
``gain_tuned``. Targets: every built-in >= 5 M steps/s per core; the user assist within 1.5x of
``gain_tuned``. ``--conditions game,gain_tuned,game,gain_tuned`` times only those, in that order
(interleaved, so that a change of the machine's load falls on both).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from coopsteer.codes import BUILTIN_CONDITIONS
from coopsteer.config import Settings
from coopsteer.driver.population import sample
from coopsteer.scenario import load_scenario
from coopsteer.sim.run import Trial, run_batch, run_trial

USER = f"{Path(__file__).with_name('user_gain_tuned.py')}:gain_tuned_copy"


def rates(condition: str, participants: int, repeats: int) -> list[float]:
    """M steps/s of ``repeats`` warm batches of Scenario B trials with ``condition``."""
    scen, people = load_scenario("B"), sample(participants, 2015)
    settings = Settings().with_condition(condition)
    run_trial(Trial(settings, people[0], scen, 1, duration_s=5.0))  # compile / warm up
    out = []
    for _ in range(repeats):
        trials = [Trial(settings, p, scen, 7) for p in people]
        t0 = time.perf_counter()
        results = run_batch(trials, threads=1)
        out.append(sum(r.meta["steps"] for r in results) / (time.perf_counter() - t0) / 1e6)
    return out


def main(participants: int, repeats: int, conditions: list[str]) -> None:
    best = {}
    for condition in conditions:
        r = sorted(rates(condition, participants, repeats))
        best[condition] = max(r[-1], best.get(condition, 0.0))
        name = "user gain_tuned copy" if condition == USER else condition
        print(f"{name:22s} best {r[-1]:.2f}  median {r[len(r) // 2]:.2f} M steps/s (one thread)")
    if set(best) != {*BUILTIN_CONDITIONS, USER}:
        return
    ratio = best["gain_tuned"] / best[USER]
    print(f"user assist takes {ratio:.2f}x the time of the built-in gain_tuned (target <= 1.5x)")
    slow = [c for c in BUILTIN_CONDITIONS if best[c] < 5.0]
    print("every built-in >= 5 M steps/s per core" if not slow else f"below 5 M steps/s: {', '.join(slow)}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=10, help="trials per batch")
    parser.add_argument("--repeats", type=int, default=3, help="batches per condition")
    parser.add_argument("--conditions", help="comma-separated built-ins in this order, repeats allowed")
    args = parser.parse_args()
    main(
        args.participants,
        args.repeats,
        args.conditions.split(",") if args.conditions else [*BUILTIN_CONDITIONS, USER],
    )
