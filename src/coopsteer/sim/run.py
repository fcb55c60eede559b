"""Offline runs: one trial or a batch of trials through the compiled closed-loop step.

A :class:`Trial` bundles what the step needs (state, params, traffic, buffers, noise); its
random numbers all come from one seed. :func:`run_trial` simulates it to the end and
returns a :class:`TrialResult` with ``.to_pandas()``, ``.plot()`` and ``.save()``.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
import pandas as pd

from coopsteer import __version__
from coopsteer._jit import borrowed, jit
from coopsteer.assist import CONDITION_CODES
from coopsteer.assist.tlc import approaching_marker
from coopsteer.config import Settings, check_seed
from coopsteer.driver.population import Participant
from coopsteer.estimation.cooperative import window_rings
from coopsteer.scenario.traffic import Scenario
from coopsteer.sim.log import LOG_DTYPE, to_frame, write_parquet
from coopsteer.sim.params import VIRTUAL, initial_state, pack_params
from coopsteer.sim.step import step


@jit
def write_row(log, i, s, p):
    """Copy the logged quantities of state ``s`` into row ``i`` of the structured log.

    The time to line crossing (Eq. 15) is computed here, for every condition, from the logged
    position and lateral velocity (the TLC assist computes it for itself every step).
    """
    r = log[i]
    r.t = s.t
    r.x = s.x
    r.y = s.y
    r.ydot = s.ydot
    r.psi = s.psi
    r.yaw_rate = s.r
    r.theta = s.theta
    r.theta_dot = s.theta_dot
    r.tau_c = s.tau_c
    r.tau_msl = s.tau_msl
    r.tau_das = s.tau_das
    r.tau_v = s.tau_v
    r.tau_motor = s.tau_motor
    r.y_d = s.y_d
    r.K = s.K
    r.e = s.e
    r.w_c = s.w_c
    r.w_das = s.w_das
    r.w_msl = s.w_msl
    r.state = s.status
    r.tlc = approaching_marker(s.y, s.ydot, p.lane_width, p.side, p.n_lanes)[0]
    r.gap_ahead = s.gap_ahead
    r.gap_beside = s.gap_beside
    r.y_ref = s.y_ref
    r.maneuver = s.mode
    r.collision = s.collision


@jit
def borrow(traffic, rings, delay, noise, sensor):
    """The step's arrays as :func:`coopsteer._jit.borrowed` views (no reference counting)."""
    return borrowed(traffic), borrowed(rings), borrowed(delay), borrowed(noise), borrowed(sensor)


@jit
def simulate(state, params, traffic, rings, delay, noise, sensor, log):
    """Run the step until the scenario ends or ``max_steps``; log every ``log_every`` steps.

    Returns the number of log rows written (row 0 is t = 0).
    """
    s = state[0]
    p = params[0]
    traffic, rings, delay, noise, sensor = borrow(traffic, rings, delay, noise, sensor)
    log = borrowed(log)
    n = 0
    write_row(log, n, s, p)
    n += 1
    next_row = s.k + p.log_every
    while s.done == 0 and s.k < p.max_steps:
        step(s, p, traffic, rings, delay, noise, sensor)
        if s.k == next_row and n < log.shape[0]:
            write_row(log, n, s, p)
            n += 1
            next_row += p.log_every
    return n


@jit
def advance(state, params, traffic, rings, delay, noise, sensor, n_steps):
    """Advance by ``n_steps`` steps without logging (the real-time loop calls it with 1)."""
    s = state[0]
    p = params[0]
    traffic, rings, delay, noise, sensor = borrow(traffic, rings, delay, noise, sensor)
    for _ in range(n_steps):
        step(s, p, traffic, rings, delay, noise, sensor)


def trial_seed(seed: int, participant: str, scenario: str, condition: str) -> np.random.SeedSequence:
    """The seed sequence of one trial, derived from the study seed and the trial's identity."""
    words = tuple(ord(c) for c in f"{participant}|{scenario}")
    return np.random.SeedSequence(check_seed(seed), spawn_key=(CONDITION_CODES[condition], *words))


@dataclass
class Trial:
    """Everything the compiled step needs for one trial, built from settings and one seed."""

    settings: Settings
    participant: Participant
    scenario: Scenario
    seed: int
    hand_source: int = VIRTUAL
    duration_s: float | None = None
    state: np.ndarray = field(init=False)
    params: np.ndarray = field(init=False)
    traffic: np.ndarray = field(init=False)
    rings: np.ndarray = field(init=False)
    delay: np.ndarray = field(init=False)
    noise: np.ndarray = field(init=False)
    sensor: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        cond = self.settings.assist.condition
        self.params = pack_params(
            self.settings, self.participant, self.scenario, self.hand_source, self.duration_s
        )
        p = self.params[0]
        self.state = initial_state(self.params)
        self.traffic = self.scenario.traffic_array(self.settings.road.n_lanes)
        self.rings = window_rings(3, int(p["n_window"]))
        self.delay = np.zeros((int(p["d_delay_n"]) + 1, 2))
        rng = np.random.default_rng(trial_seed(self.seed, self.participant.id, self.scenario.name, cond))
        n_ticks = int(p["max_steps"]) // int(p["driver_every"]) + 2
        self.noise = rng.standard_normal((n_ticks, 2))
        est = self.settings.estimator
        noisy = est.tau_c_noise_nm > 0 or est.ydot_noise_mps > 0
        self.sensor = rng.standard_normal((int(p["max_steps"]) + 1, 2)) if noisy else np.zeros((0, 2))

    def metadata(self) -> dict:
        """Settings, seed, identity and version, as stored beside the log."""
        return {
            "version": __version__,
            "seed": self.seed,
            "scenario": self.scenario.name,
            "condition": self.settings.assist.condition,
            "participant": self.participant.id,
            "participant_params": self.participant.as_dict(),
            "settings": self.settings.model_dump(mode="json"),
            "scenario_def": self.scenario.model_dump(mode="json"),
        }


@dataclass
class TrialResult:
    """The log of one simulated trial and its metadata."""

    log: np.ndarray
    meta: dict

    def to_pandas(self) -> pd.DataFrame:
        return to_frame(self.log)

    def save(self, path: str | Path) -> Path:
        """Write the log as Parquet (atomically) with the metadata."""
        return write_parquet(self.to_pandas(), path, self.meta)

    def plot(self, path: str | Path | None = None):
        """A Fig. 5-style time course; saved to ``path`` when given. Returns the figure."""
        from coopsteer.sim.plot import time_course

        return time_course(self.to_pandas(), self.meta, path)

    @property
    def completed(self) -> bool:
        return bool(self.meta.get("completed"))


def records(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """The structured arrays as the step wants them: as they are when compiled, and as
    ``np.recarray`` views (attribute access to fields) when numba is disabled."""
    if numba.config.DISABLE_JIT:
        return tuple(a.view(np.recarray) for a in arrays)
    return arrays


def run_trial(trial: Trial) -> TrialResult:
    """Simulate ``trial`` to its end through the compiled step.

    The log is the first ``n`` rows of a buffer sized for ``max_steps``; the rows after them are
    never written, so the operating system never backs them with memory.
    """
    p = trial.params[0]
    log = np.empty(int(p["max_steps"]) // int(p["log_every"]) + 2, dtype=LOG_DTYPE)
    state, params, traffic, rec_log = records(trial.state, trial.params, trial.traffic, log)
    n = simulate(state, params, traffic, trial.rings, trial.delay, trial.noise, trial.sensor, rec_log)
    s = trial.state[0]
    meta = trial.metadata()
    meta.update(
        completed=bool(s["done"]),
        duration_s=float(s["t"]),
        collisions=int(s["n_collisions"]),
        lane_changes=int(s["lane_changes"]),
        steps=int(s["k"]),
    )
    return TrialResult(log[:n], meta)


def run_batch(trials: list[Trial], threads: int = 1) -> list[TrialResult]:
    """Simulate several trials in this process; results in the order of ``trials``.

    With ``threads`` > 1 the trials run on that many threads at once (the compiled loop releases
    the GIL, so they use as many cores). Each trial owns its state and buffers, so a batch must
    not hold the same :class:`Trial` twice; a trial's result does not depend on ``threads``.
    """
    if threads < 1:
        raise ValueError(f"threads = {threads}; give 1 or more")
    if len({id(t) for t in trials}) != len(trials):
        raise ValueError("the batch holds one Trial more than once; build a Trial per run")
    if threads == 1:
        return [run_trial(t) for t in trials]
    with ThreadPoolExecutor(max_workers=threads) as pool:
        return list(pool.map(run_trial, trials))
