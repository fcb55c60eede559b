"""Hand-torque observer and identification of a wheel without a torque sensor.

Consumer force-feedback wheels measure only their angle, so the torque between hand and
wheel, tau_c of Eq. 2, is estimated from the wheel's own dynamics

    I * theta_dd + b * theta_d + f_c * tanh(theta_d / w_s) = tau_motor + tau_c

(the wheel alone: the arm is outside it, so what the hand puts on it is exactly tau_c).
:class:`WheelObserver` is a Kalman filter on the state ``[theta, theta_d, tau_c]`` with
tau_c a random walk (a disturbance observer): discretised exactly (zero-order hold) at the
loop period, with its steady-state gain, so one update is a handful of multiply-adds in
compiled code. The measurement is the quantised angle; quantisation noise is q^2 / 12.

:func:`identify_wheel` finds I, b, f_c and the command latency from a recording with the
hands off the wheel (a torque chirp), by least squares on derivatives from a
Savitzky-Golay filter; ``coopsteer wheel calibrate`` runs it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_discrete_are
from scipy.signal import savgol_filter

from coopsteer._jit import jit

#: Velocity scale of the smooth dry-friction model [rad/s].
FRICTION_SMOOTHING_RAD_S = 0.05


@jit
def observer_update(x, ad, bd, gain, u, z):
    """One predict-correct step of the steady-state Kalman filter, in place on ``x``.

    ``x`` = [theta, theta_d, tau_c]; ``ad`` (3x3) and ``bd`` (3) the discrete model;
    ``gain`` (3) the Kalman gain; ``u`` the known torque this period (motor minus friction)
    [N*m]; ``z`` the measured angle [rad].
    """
    p0 = ad[0, 0] * x[0] + ad[0, 1] * x[1] + ad[0, 2] * x[2] + bd[0] * u
    p1 = ad[1, 0] * x[0] + ad[1, 1] * x[1] + ad[1, 2] * x[2] + bd[1] * u
    p2 = ad[2, 0] * x[0] + ad[2, 1] * x[1] + ad[2, 2] * x[2] + bd[2] * u
    r = z - p0
    x[0] = p0 + gain[0] * r
    x[1] = p1 + gain[1] * r
    x[2] = p2 + gain[2] * r


def discrete_model(inertia: float, damping: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of ``[theta, theta_d, tau_c]`` with the torque input."""
    a = np.array([[0.0, 1.0, 0.0], [0.0, -damping / inertia, 1.0 / inertia], [0.0, 0.0, 0.0]])
    b = np.array([0.0, 1.0 / inertia, 0.0])
    m = np.zeros((4, 4))
    m[:3, :3] = a * dt
    m[:3, 3] = b * dt
    e = expm(m)
    return e[:3, :3].copy(), e[:3, 3].copy()


class WheelObserver:
    """Estimate angle, rate and hand torque tau_c of a wheel from its quantised angle.

    Parameters
    ----------
    inertia, damping, coulomb:
        I [kg*m^2], b [N*m*s/rad], f_c [N*m] of the wheel (from :func:`identify_wheel`).
    dt:
        Update period [s].
    angle_quantum:
        Angle resolution [rad] (range / 65536 for a 16-bit SDL axis).
    hand_torque_noise:
        Random-walk intensity of tau_c [N*m/sqrt(s)]: larger follows faster, noisier.
    angle_noise:
        Extra angle noise std [rad] beyond quantisation.
    delay_steps:
        Latency from a torque command to the torque acting, in periods.
    """

    def __init__(
        self,
        inertia: float,
        damping: float,
        dt: float,
        angle_quantum: float,
        hand_torque_noise: float = 1.0,
        angle_noise: float = 0.0,
        coulomb: float = 0.0,
        delay_steps: int = 0,
    ):
        if inertia <= 0 or damping < 0 or dt <= 0:
            raise ValueError(f"needs inertia > 0, damping >= 0, dt > 0; got {inertia}, {damping}, {dt}")
        self.inertia, self.damping, self.coulomb, self.dt = inertia, damping, coulomb, dt
        self.ad, self.bd = discrete_model(inertia, damping, dt)
        r = angle_quantum**2 / 12.0 + angle_noise**2
        q = np.zeros((3, 3))
        q[2, 2] = hand_torque_noise**2 * dt
        c = np.array([[1.0, 0.0, 0.0]])
        p = solve_discrete_are(self.ad.T, c.T, q, np.array([[max(r, 1e-18)]]))
        self.gain = (p @ c.T / (c @ p @ c.T + r)).ravel()
        self.x = np.zeros(3)
        self.delay = np.zeros(max(0, int(delay_steps)) + 1)
        self.delay_pos = 0
        observer_update(np.zeros(3), self.ad, self.bd, self.gain, 0.0, 0.0)  # compile or load it now

    def reset(self, theta: float = 0.0) -> None:
        """Start at rest at angle ``theta`` with no hand torque."""
        self.x[:] = (theta, 0.0, 0.0)
        self.delay[:] = 0.0

    def update(self, tau_motor: float, theta_measured: float) -> None:
        """Advance one period: ``tau_motor`` was commanded over the last period, then ``theta`` was read."""
        n = self.delay.shape[0]
        self.delay[self.delay_pos] = tau_motor
        self.delay_pos = (self.delay_pos + 1) % n
        u = self.delay[self.delay_pos]  # the command of (n - 1) periods ago
        if self.coulomb > 0.0:
            u -= self.coulomb * math.tanh(self.x[1] / FRICTION_SMOOTHING_RAD_S)
        observer_update(self.x, self.ad, self.bd, self.gain, u, theta_measured)

    @property
    def theta(self) -> float:
        return float(self.x[0])

    @property
    def theta_dot(self) -> float:
        return float(self.x[1])

    @property
    def tau_c(self) -> float:
        return float(self.x[2])


@dataclass(frozen=True)
class WheelIdentification:
    """Result of :func:`identify_wheel`: the wheel's dynamics and how well they fit."""

    inertia_kgm2: float
    damping_nms_per_rad: float
    coulomb_nm: float
    delay_steps: int  # latency beyond the one period a command is held
    r_squared: float
    motor_sign: int

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _derivatives(theta: np.ndarray, dt: float, window: int) -> tuple[np.ndarray, np.ndarray]:
    d1 = savgol_filter(theta, window, 3, deriv=1, delta=dt)
    d2 = savgol_filter(theta, window, 3, deriv=2, delta=dt)
    return d1, d2


def identify_wheel(
    tau_motor: np.ndarray,
    theta: np.ndarray,
    dt: float,
    max_delay_steps: int = 10,
    window_s: float = 0.04,
    friction: bool = True,
) -> WheelIdentification:
    """Least-squares I, b, f_c of ``I theta_dd + b theta_d + f_c tanh(theta_d / w) = tau_motor``.

    ``tau_motor[k]`` is the command sent at step k and ``theta[k]`` the angle read at step k
    (hands off the wheel). Derivatives come from a cubic Savitzky-Golay filter of ``window_s``
    seconds; the same filter smooths the torque, so both sides have the same (zero) phase. The
    latency is the delay of the torque (0 to ``max_delay_steps`` steps) that fits best. A
    negative inertia means the motor pushes against the axis sign: the result then has
    ``motor_sign = -1`` and the magnitudes.
    """
    tau_motor = np.asarray(tau_motor, float)
    theta = np.asarray(theta, float)
    if tau_motor.shape != theta.shape or tau_motor.ndim != 1:
        raise ValueError("tau_motor and theta must be 1-D arrays of the same length")
    window = max(5, int(round(window_s / dt)) | 1)
    if theta.size < 4 * window + max_delay_steps:
        raise ValueError(
            f"recording too short: {theta.size} samples, needs at least {4 * window + max_delay_steps}"
        )
    w, acc = _derivatives(theta, dt, window)
    u_all = savgol_filter(tau_motor, window, 3)
    edge = window + max_delay_steps
    best = None
    for d in range(0, max_delay_steps + 1):
        # the torque commanded at k - d acts at k
        sl = slice(edge, theta.size - window)
        u = u_all[edge - d : theta.size - window - d]
        cols = [acc[sl], w[sl]]
        if friction:
            cols.append(np.tanh(w[sl] / FRICTION_SMOOTHING_RAD_S))
        a = np.column_stack(cols)
        coef, *_ = np.linalg.lstsq(a, u, rcond=None)
        resid = u - a @ coef
        r2 = 1.0 - float(resid @ resid) / max(float((u - u.mean()) @ (u - u.mean())), 1e-30)
        if best is None or r2 > best[0]:
            best = (r2, d, coef)
    r2, d, coef = best
    # a command is held for one period before the next angle is read: that step is the hold,
    # not latency
    sign = 1 if coef[0] > 0 else -1
    coef = coef * sign
    coulomb = max(0.0, float(coef[2])) if friction else 0.0
    return WheelIdentification(
        float(coef[0]), max(0.0, float(coef[1])), coulomb, max(0, int(d) - 1), float(r2), sign
    )


def chirp_torque(
    t: np.ndarray,
    amplitude_nm: float,
    f0_hz: float = 0.3,
    f1_hz: float = 6.0,
    duration_s: float | None = None,
) -> np.ndarray:
    """A logarithmic torque chirp from ``f0_hz`` to ``f1_hz`` over ``duration_s`` with soft ends."""
    t = np.asarray(t, float)
    duration = float(t[-1] if duration_s is None else duration_s) or 1.0
    k = (f1_hz / f0_hz) ** (1.0 / duration)
    phase = 2 * np.pi * f0_hz * (k**t - 1.0) / np.log(k)
    ramp = np.clip(np.minimum(t, duration - t) / (0.1 * duration), 0.0, 1.0)
    return amplitude_nm * ramp * np.sin(phase)
