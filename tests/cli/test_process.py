"""The command line's own process: BLAS on one thread, unless the user asks for more."""

import os
import subprocess
import sys

import pytest

PROBE = (
    "import os, coopsteer.cli, numpy, scipy.linalg\n"
    "numpy.ones((200, 200)) @ numpy.ones((200, 200))\n"
    "print(os.environ.get('OPENBLAS_NUM_THREADS', '-'), len(os.listdir('/proc/self/task')))"
)


def probe(**env) -> tuple[str, int]:
    """OPENBLAS_NUM_THREADS and the threads of a fresh process that loaded the command line,
    numpy and scipy's BLAS and multiplied two matrices."""
    base = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    run = subprocess.run(
        [sys.executable, "-c", PROBE], env=base | env, capture_output=True, text=True, check=True
    )
    value, threads = run.stdout.split()
    return value, int(threads)


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="counts threads in /proc")
def test_the_command_line_runs_blas_on_its_own_thread_alone():
    assert probe() == ("1", 1)


def test_a_users_own_blas_thread_count_is_kept():
    assert probe(OPENBLAS_NUM_THREADS="2")[0] == "2"
