"""Start-up time of the command line and the package (issue: `coopsteer --help` under 0.5 s warm).

Runs each command in a fresh interpreter N times after one warm-up run and prints the median wall
time and the median CPU time (user + system, of the child), which load on the machine moves less.

    .venv/bin/python benchmarks/bench_startup.py [N]
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

BIN = Path(sys.executable).parent
COMMANDS = {
    "coopsteer --help": [str(BIN / "coopsteer"), "--help"],
    "import coopsteer": [sys.executable, "-c", "import coopsteer"],
    "import coopsteer.config": [sys.executable, "-c", "import coopsteer.config"],
}


def timed(argv: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds of one run of ``argv``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv, stdout=subprocess.DEVNULL, check=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(n: int = 7) -> None:
    print(f"load average {os.getloadavg()[0]:.1f}; median of {n} warm runs")
    for name, argv in COMMANDS.items():
        timed(argv)
        runs = [timed(argv) for _ in range(n)]
        wall = statistics.median(r[0] for r in runs)
        cpu = statistics.median(r[1] for r in runs)
        print(f"{name:26s} {wall:6.3f} s wall  {cpu:6.3f} s CPU")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
