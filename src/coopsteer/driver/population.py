"""Virtual participants: per-participant parameters drawn from stated distributions.

Every parameter of the three driver layers has a truncated normal distribution
(:class:`coopsteer.config.Distribution`: mean, sd, low, high) in the settings tree
``[driver]``; :func:`sample` draws ``n`` participants from one seed. The defaults are the
Scenario A calibration documented in ``docs/calibration.md``. A participant's parameters
never depend on the condition or the scenario.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np
from scipy.stats import truncnorm

from coopsteer.config import ConfigError, DriverPopulationConfig, check_seed


@dataclass(frozen=True)
class Participant:
    """One virtual participant's parameters (SI units; see ``docs/driver-model.md``)."""

    id: str
    preview_s: float
    delay_s: float
    steer_gain: float
    ff_gain: float
    integral_s: float
    wander_m: float
    tolerance_m: float
    wander_tau_s: float
    activation_s: float
    k_arm_nm_per_rad: float
    lc_stiffening: float
    sat_comp: float
    motor_noise_nm: float
    motor_noise_tau_s: float
    arm_inertia_kgm2: float
    arm_damping_nms_per_rad: float
    lc_duration_s: float
    start_gap_m: float
    start_ttc_s: float
    return_gap_m: float
    ahead_clear_m: float

    def as_dict(self) -> dict:
        return asdict(self)

    def without_hands(self) -> Participant:
        """The same participant with hands off the wheel: tau_msl = 0, I_dr = b_dr = 0."""
        zero = (
            "steer_gain",
            "ff_gain",
            "wander_m",
            "k_arm_nm_per_rad",
            "sat_comp",
            "motor_noise_nm",
            "arm_inertia_kgm2",
            "arm_damping_nms_per_rad",
        )
        return Participant(**{**self.as_dict(), **{k: 0.0 for k in zero}})


PARAMETERS = tuple(f.name for f in fields(Participant) if f.name != "id")


def participant_id(index: int) -> str:
    """The id of the participant with 0-based ``index``: P01, P02, ..."""
    return f"P{index + 1:02d}"


def sample(n: int, seed: int, population: DriverPopulationConfig | None = None) -> list[Participant]:
    """Draw ``n`` participants from ``population`` (the calibrated default) with one ``seed``.

    Participant i is the same for every n >= i + 1: each has its own random stream.
    """
    if n < 1:
        raise ConfigError(f"n = {n}: a population needs at least one participant")
    seed = check_seed(seed)
    population = population or DriverPopulationConfig()
    out = []
    for i in range(n):
        # one uniform per parameter from the participant's own stream, mapped through the
        # truncated normal's quantile function: independent, and stable when parameters are added
        stream = np.random.SeedSequence(seed, spawn_key=(0x5EED, i))
        uniforms = np.random.default_rng(stream).random(len(PARAMETERS))
        values = {}
        for name, u in zip(PARAMETERS, uniforms, strict=True):
            d = getattr(population, name)
            if d.sd == 0:
                values[name] = d.mean
                continue
            lo, hi = (d.low - d.mean) / d.sd, (d.high - d.mean) / d.sd
            values[name] = float(truncnorm.ppf(u, lo, hi, loc=d.mean, scale=d.sd))
        out.append(Participant(id=participant_id(i), **values))
    return out
