"""Typed, frozen settings for every part of coopsteer, with the defaults of SPEC.md.

Settings are read from TOML by :func:`load_config`; unknown keys, wrong types and values out
of range are rejected with a :class:`ConfigError` whose message names the field, the value
and what is allowed. Degrees and km/h appear only here, at the edge, in fields whose names
say so; the properties convert them to SI for the code.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from coopsteer.errors import UserError

Condition = Literal["none", "gain_tuned", "tlc"]
CONDITIONS: tuple[str, ...] = ("none", "gain_tuned", "tlc")


class ConfigError(UserError):
    """A settings file or value is wrong; the message says which field and what is allowed."""


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True, strict=True)


class VehicleConfig(_Frozen):
    """Linear single-track vehicle (Section 5.1: E-Class sedan, 3.05 m wheelbase, 60 km/h)."""

    speed_kph: float = Field(60.0, gt=0, le=250, description="constant forward speed V [km/h]")
    mass_kg: float = Field(1800.0, gt=0)
    yaw_inertia_kgm2: float = Field(3800.0, gt=0)
    lf_m: float = Field(1.40, gt=0, description="CG to front axle")
    lr_m: float = Field(1.65, gt=0, description="CG to rear axle")
    cf_n_per_rad: float = Field(120e3, gt=0, description="front axle cornering stiffness")
    cr_n_per_rad: float = Field(150e3, gt=0, description="rear axle cornering stiffness")
    steering_ratio: float = Field(14.0, gt=0, description="G_s: wheel angle / road-wheel angle")
    trail_m: float = Field(0.04, ge=0, description="pneumatic + mechanical trail")
    feel_factor: float = Field(0.35, ge=0, le=5, description="eta_feel: share of aligning torque felt")
    viscosity_nms_per_rad: float = Field(0.3, ge=0, description="b_v: simulator viscosity on the wheel")
    tyre: Literal["linear", "saturating"] = Field("linear", description="tyre force model")
    friction_coefficient: float = Field(0.9, gt=0, le=2, description="mu, for the saturating tyre")

    @property
    def speed_mps(self) -> float:
        return self.speed_kph / 3.6

    @property
    def wheelbase_m(self) -> float:
        return self.lf_m + self.lr_m


class SteeringConfig(_Frozen):
    """Steering wheel and the driver's arm, Eqs. 1-2."""

    wheel_inertia_kgm2: float = Field(0.05, gt=0, description="I_str")
    wheel_damping_nms_per_rad: float = Field(0.3, ge=0, description="b_str")


class RoadConfig(_Frozen):
    """Straight road with parallel lanes; lane 0 is the travel lane (centre y = 0)."""

    lane_width_m: float = Field(3.0, gt=0, le=10)
    n_lanes: int = Field(2, ge=1, le=6)
    traffic_side: Literal["left", "right"] = Field("left", description="the side traffic keeps to")


class EstimatorConfig(_Frozen):
    """Pseudo-power and pseudo-work (Eqs. 3-8), Table 1 thresholds (Eqs. 9-10), sensor noise."""

    window_s: float = Field(0.5, gt=0, le=30, description="Delta T of Eqs. 6-8")
    gamma1_sq: float = Field(0.2, ge=0, description="gamma_1^2 [N*m^2/s], Eq. 9")
    gamma2_sq: float = Field(0.1, ge=0, description="gamma_2^2 [N*m^2/s], Eq. 10")
    tau_c_noise_nm: float = Field(0.0, ge=0, description="std of white noise on measured tau_c")
    ydot_noise_mps: float = Field(0.0, ge=0, description="std of white noise on measured ydot")


class AssistConfig(_Frozen):
    """The lane-keeping assist (Eqs. 11-15)."""

    condition: Condition = "gain_tuned"
    k0_nm_per_m: float = Field(0.5, ge=0, le=50, description="K0 of Eq. 12")
    a: float = Field(10.0, gt=0, description="sigmoid slope of Eq. 12 [s/(N*m^2)]")
    b: float = Field(0.4, description="sigmoid offset of Eq. 12")
    gain_form: Literal["smooth", "paper-literal"] = Field("smooth", description="reading of Eq. 12")
    lag_s: float = Field(0.15, gt=0, description="T of Eq. 11")
    preview_time_s: float = Field(1.3, ge=0, description="t_p of Eq. 11")
    delta_sq: float = Field(0.3, gt=0, lt=1, description="delta^2 of Eq. 13")
    tlc_threshold_s: float = Field(1.5, gt=0, description="TLC switch threshold, Eq. 15")
    max_torque_nm: float = Field(3.0, gt=0, description="saturation of tau_das")


class SimConfig(_Frozen):
    """Fixed-step integration and logging."""

    dt_s: float = Field(0.001, gt=0, le=0.02, description="fixed step (1 ms = the haptic loop)")
    log_every: int = Field(10, ge=1, le=1000, description="log one row every N steps")
    driver_rate_hz: float = Field(100.0, gt=0, le=1000, description="update rate of the driver's decisions")
    traffic_rate_hz: float = Field(
        20.0, gt=0, le=1000, description="rate of traffic perception: gaps, collisions, end of the trial"
    )


class Distribution(_Frozen):
    """A truncated normal distribution of one driver parameter: mean, sd, and its bounds."""

    mean: float
    sd: float = Field(ge=0)
    low: float
    high: float

    @model_validator(mode="after")
    def _ordered(self) -> Distribution:
        if self.low > self.high:
            raise ValueError(f"low = {self.low} is above high = {self.high}; give low <= high")
        if not self.low <= self.mean <= self.high:
            raise ValueError(
                f"needs low <= mean <= high, got {self.low}, {self.mean}, {self.high} "
                "(give low and high in the same table to move the bounds)"
            )
        return self


def _dist(mean: float, sd: float, low: float, high: float):
    return Field(default_factory=lambda: Distribution(mean=mean, sd=sd, low=low, high=high))


#: Default correlations of the Gaussian copula over the driver parameters (``docs/driver-model.md``):
#: a brisk driver has short lane changes, a high steering gain and a stiff arm; perception and
#: muscle delays go together; so do wander and tolerance, and the two overtaking thresholds.
DEFAULT_CORRELATION: dict[str, dict[str, float]] = {
    "delay_s": {"activation_s": 0.3},
    "steer_gain": {"k_arm_nm_per_rad": 0.3, "lc_stiffening": 0.2, "lc_duration_s": -0.4},
    "wander_m": {"tolerance_m": 0.4},
    "k_arm_nm_per_rad": {"lc_stiffening": 0.3, "lc_duration_s": -0.3},
    "lc_stiffening": {"lc_duration_s": -0.3},
    "start_gap_m": {"start_ttc_s": 0.5},
    "return_gap_m": {"ahead_clear_m": 0.3},
}


def _merge_correlation(names: list[str], base: dict, given: dict) -> dict:
    """``given`` pairs over ``base``, each pair stored once under the parameter that comes first."""
    order = {n: i for i, n in enumerate(names)}
    out = {a: dict(row) for a, row in base.items()}
    seen: dict[tuple[str, str], float] = {}
    for a, row in given.items():
        if not isinstance(row, dict):
            return given  # let validation name the wrong type
        for b, r in row.items():
            first, second = sorted((a, b), key=lambda n: order.get(n, -1))
            if seen.get((first, second), r) != r:
                raise ValueError(
                    f"correlation of {first} and {second} is given twice ({seen[first, second]}, {r})"
                )
            seen[first, second] = r
            out.setdefault(first, {})[second] = r
    return out


class DriverPopulationConfig(_Frozen):
    """Distributions of the virtual participants' parameters (``docs/driver-model.md``).

    The defaults are the Scenario A calibration of ``docs/calibration.md``. A table may give only
    some of ``mean, sd, low, high``; the others keep their defaults. ``copula = "gaussian"`` (the
    default) draws the parameters jointly through a Gaussian copula with the pairwise
    ``correlation`` (merged over :data:`DEFAULT_CORRELATION`; a pair set to 0 is independent);
    ``copula = "independent"`` ignores the correlations and gives the independent draw of
    coopsteer 0.1 exactly.
    """

    @model_validator(mode="before")
    @classmethod
    def _fill_partial(cls, data):
        if not isinstance(data, dict):
            return data
        filled = dict(data)
        names = cls.parameter_names()
        for name, value in data.items():
            if name in names and isinstance(value, dict):
                default = cls.model_fields[name].get_default(call_default_factory=True)
                filled[name] = {**default.model_dump(), **value}
        if isinstance(data.get("correlation"), dict):
            filled["correlation"] = _merge_correlation(names, DEFAULT_CORRELATION, data["correlation"])
        return filled

    @classmethod
    def parameter_names(cls) -> list[str]:
        """The distributed parameters, in the order of the settings (and of the participant record)."""
        return [n for n, f in cls.model_fields.items() if f.annotation is Distribution]

    preview_s: Distribution = _dist(1.2, 0.1, 0.8, 2.0)
    delay_s: Distribution = _dist(0.2, 0.04, 0.1, 0.35)
    steer_gain: Distribution = _dist(0.6, 0.1, 0.2, 1.2)
    ff_gain: Distribution = _dist(1.0, 0.05, 0.0, 1.5)
    integral_s: Distribution = _dist(15.0, 3.0, 3.0, 60.0)
    wander_m: Distribution = _dist(0.25, 0.08, 0.0, 0.8)
    tolerance_m: Distribution = _dist(0.3, 0.1, 0.0, 1.0)
    wander_tau_s: Distribution = _dist(4.0, 1.0, 1.0, 10.0)
    activation_s: Distribution = _dist(0.1, 0.02, 0.05, 0.2)
    k_arm_nm_per_rad: Distribution = _dist(4.0, 1.0, 1.0, 15.0)
    lc_stiffening: Distribution = _dist(8.0, 2.0, 1.0, 20.0)
    sat_comp: Distribution = _dist(0.9, 0.1, 0.3, 1.3)
    motor_noise_nm: Distribution = _dist(0.2, 0.1, 0.0, 0.6)
    motor_noise_tau_s: Distribution = _dist(0.15, 0.0, 0.15, 0.15)
    arm_inertia_kgm2: Distribution = _dist(0.06, 0.01, 0.01, 0.2)
    arm_damping_nms_per_rad: Distribution = _dist(0.5, 0.1, 0.05, 2.0)
    lc_duration_s: Distribution = _dist(4.0, 0.5, 3.0, 7.0)
    start_gap_m: Distribution = _dist(45.0, 8.0, 20.0, 75.0)
    start_ttc_s: Distribution = _dist(7.0, 1.0, 3.0, 15.0)
    return_gap_m: Distribution = _dist(20.0, 5.0, 8.0, 40.0)
    ahead_clear_m: Distribution = _dist(60.0, 5.0, 30.0, 80.0)
    copula: Literal["gaussian", "independent"] = Field(
        "gaussian", description="joint draw of the parameters: Gaussian copula or independent"
    )
    correlation: dict[str, dict[str, float]] = Field(
        default_factory=lambda: {a: dict(row) for a, row in DEFAULT_CORRELATION.items()},
        description="pairwise correlations of the Gaussian copula, [driver.correlation.<a>] <b> = r",
    )

    @field_validator("correlation")
    @classmethod
    def _positive_definite(cls, correlation: dict) -> dict:
        names = cls.parameter_names()
        for a, row in correlation.items():
            for b, r in row.items():
                bad = next((n for n in (a, b) if n not in names), None)
                if bad is not None:
                    raise ValueError(f"{bad!r} is not a driver parameter")
                if a == b or not -1.0 < r < 1.0:
                    raise ValueError(f"the pair {a}, {b} = {r} needs two parameters and -1 < r < 1")
        smallest = float(np.linalg.eigvalsh(correlation_matrix(correlation, names)).min())
        if smallest <= 1e-9:
            raise ValueError(
                f"the correlation matrix is not positive definite (smallest eigenvalue {smallest:.3g}); "
                "lower some correlations"
            )
        return correlation

    def correlation_matrix(self, names: list[str]) -> np.ndarray:
        """The copula's correlation matrix over ``names`` (identity where no pair is given)."""
        return correlation_matrix(self.correlation, names)


def correlation_matrix(correlation: dict[str, dict[str, float]], names: list[str]) -> np.ndarray:
    """Symmetric matrix over ``names`` with the pairs of ``correlation``, 1 on the diagonal."""
    index = {n: i for i, n in enumerate(names)}
    c = np.eye(len(names))
    for a, row in correlation.items():
        for b, r in row.items():
            if a in index and b in index:
                c[index[a], index[b]] = c[index[b], index[a]] = r
    return c


class Settings(_Frozen):
    """The whole tree of settings of one trial or study."""

    vehicle: VehicleConfig = VehicleConfig()
    steering: SteeringConfig = SteeringConfig()
    road: RoadConfig = RoadConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    assist: AssistConfig = AssistConfig()
    sim: SimConfig = SimConfig()
    driver: DriverPopulationConfig = DriverPopulationConfig()

    @model_validator(mode="after")
    def _window_longer_than_step(self) -> Settings:
        if self.estimator.window_s < self.sim.dt_s:
            raise ValueError(
                f"estimator.window_s = {self.estimator.window_s} is shorter than one step "
                f"(sim.dt_s = {self.sim.dt_s}); use window_s >= dt_s"
            )
        return self

    def with_condition(self, condition: str) -> Settings:
        """These settings with the assist condition replaced (validated like any other value)."""
        data = self.model_dump()
        data["assist"]["condition"] = condition
        return settings_from_dict(data)


def _describe(err: ValidationError) -> str:
    """One line naming the first failing field, its value and the constraint."""
    first = err.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or "settings"
    value = first.get("input")
    kind = first["type"]
    if kind == "extra_forbidden":
        return f"unknown setting '{where}' (value {value!r}); remove it or check the spelling"
    if kind == "missing":
        return f"missing setting '{where}'; add it"
    ctx = first.get("ctx") or {}
    bounds = ", ".join(f"{k} {v}" for k, v in ctx.items() if k in ("gt", "ge", "lt", "le"))
    allowed = f" (allowed: {bounds})" if bounds else ""
    msg = first["msg"].removeprefix("Value error, ")
    return f"setting '{where}' = {value!r} is invalid: {msg}{allowed}"


def check_seed(seed) -> int:
    """``seed`` if it is a whole number >= 0 (what NumPy's seed sequences take), else ConfigError."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ConfigError(f"seed {seed!r} is invalid: use a whole number 0 or more")
    return int(seed)


def settings_from_dict(data: dict, model: type[BaseModel] = Settings):
    """Validate a nested dict into a settings model, raising :class:`ConfigError` on failure."""
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_describe(err)) from None


def load_config(path: str | Path) -> Settings:
    """Read a TOML settings file; every table is optional, every key is checked."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"settings file {path} does not exist; pass the path to a .toml file")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"settings file {path} is not valid TOML: {exc}") from None
    return settings_from_dict(data)
