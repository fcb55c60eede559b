"""The compiled step and the very same code run as plain Python (NUMBA_DISABLE_JIT=1) agree."""

import json
import os
import subprocess
import sys

import numpy as np

SCRIPT = """
import json, sys
import numpy as np
from coopsteer.config import Settings
from coopsteer.driver.population import sample
from coopsteer.scenario import load_scenario
from coopsteer.sim.run import Trial, run_trial
trial = Trial(Settings().with_condition(sys.argv[1]), sample(2, 5)[1], load_scenario("B"), 3, duration_s=1.5)
log = run_trial(trial).log
print(json.dumps({n: log[n].astype(float).tolist() for n in log.dtype.names}))
"""


def run(condition: str, disable_jit: bool) -> dict:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1" if disable_jit else "0"}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, condition], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


def test_compiled_and_python_steps_agree():
    for condition in ("gain_tuned", "tlc"):
        compiled, python = run(condition, False), run(condition, True)
        assert compiled.keys() == python.keys()
        for name in compiled:
            a, b = np.array(compiled[name]), np.array(python[name])
            if name == "tlc":  # -(y - y_m) / ydot is ill-conditioned where ydot ~ 0: compare the useful range
                keep = np.isfinite(b) & (b < 100.0)
                a, b = a[keep], b[keep]
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9, equal_nan=True, err_msg=name)
        assert np.abs(np.array(compiled["theta"])).max() > 0  # the trial did steer
