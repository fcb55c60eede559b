"""Throughput of the vectorised Gymnasium environment with a trivial policy (zero torque).

Run by hand: ``.venv/bin/python benchmarks/bench_gym.py [--envs 16] [--seconds 10]``. Prints the
plant steps per second of ``SharedSteeringVectorEnv.step`` (one compiled call per decision period
for all environments, autoreset included), best of three timed runs, on one thread; and of the
single environment for comparison. Figures go in docs/performance.md.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from coopsteer.gym import SharedSteeringEnv, SharedSteeringVectorEnv


def steps_per_second(env, actions, seconds: float) -> tuple[float, float]:
    """Plant steps per second of wall time and per second of this process's CPU time."""
    env.reset(seed=1)
    env.step(actions)  # compiled already; this is the first period
    start_steps, t0, c0 = env.plant_steps, time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        for _ in range(50):
            env.step(actions)
    steps = env.plant_steps - start_steps
    return steps / (time.perf_counter() - t0), steps / (time.process_time() - c0)


def single_steps_per_second(seconds: float) -> float:
    """Plant steps per second of the single environment (10 steps per ``step``)."""
    env = SharedSteeringEnv()
    env.reset(seed=1)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(np.zeros(1))
        n += 1
        if term or trunc:
            env.reset()
    return n * env.episodes.n_steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    env = SharedSteeringVectorEnv(num_envs=args.envs)
    actions = np.zeros((args.envs, 1), np.float32)
    steps_per_second(env, actions, 0.5)  # warm up: compile, first episodes
    runs = [steps_per_second(env, actions, args.seconds) for _ in range(3)]
    print(f"load average {os.getloadavg()[0]:.2f}; vector env, {args.envs} envs, zero torque, 10 ms periods")
    print("M plant steps/s of wall time, three runs: " + ", ".join(f"{w / 1e6:.2f}" for w, _ in runs))
    print("M plant steps/s of CPU time, three runs: " + ", ".join(f"{c / 1e6:.2f}" for _, c in runs))
    print(f"single env: {single_steps_per_second(args.seconds) / 1e6:.2f} M plant steps/s")


if __name__ == "__main__":
    main()
