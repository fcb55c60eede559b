"""The hand-torque observer and the identification of a wheel, on a simulated wheel."""

import math

import numpy as np
import pytest

from coopsteer.realtime.devices.simulated import SimulatedWheel, sine_hand
from coopsteer.realtime.observer import WheelObserver, chirp_torque, identify_wheel

DT = 1e-3
#: Stated accuracy of the observer (docs/realtime.md): RMS error of tau_c for a 1 N*m hand
#: torque of 0.3-1.3 Hz on a 16-bit, 900-degree wheel, after 0.5 s.
OBSERVER_RMS_NM = 0.06


def run_observer(wheel: SimulatedWheel, observer: WheelObserver, seconds: float = 5.0):
    quantum = wheel.range_rad / 65535.0
    n = int(seconds / DT)
    est, true = np.empty(n), np.empty(n)
    u = 0.0
    for k in range(n):
        observer.update(u, wheel.axis_value(-1) * -1 * quantum)
        est[k], true[k] = observer.tau_c, wheel.tau_hand
        u = (
            0.5 * math.sin(2 * math.pi * 2.0 * k * DT) - 0.3 * observer.theta_dot
        )  # an assist-like motor torque
        wheel.advance(u)
    return est, true


@pytest.mark.parametrize("delay, coulomb", [(0, 0.0), (2, 0.03)])
def test_observer_recovers_a_known_hand_torque(delay, coulomb):
    wheel = SimulatedWheel(
        0.03, 0.05, DT, coulomb=coulomb, hand=sine_hand(1.0, stiffness_nm_per_rad=2.0), delay_steps=delay
    )
    observer = WheelObserver(0.03, 0.05, DT, wheel.range_rad / 65535.0, coulomb=coulomb, delay_steps=delay)
    est, true = run_observer(wheel, observer)
    err = est[500:] - true[500:]
    assert np.sqrt(np.mean(err**2)) < OBSERVER_RMS_NM
    assert np.corrcoef(est[500:], true[500:])[0, 1] > 0.99


def test_observer_with_the_wrong_inertia_is_worse():
    wheel = SimulatedWheel(0.03, 0.05, DT, hand=sine_hand(1.0, stiffness_nm_per_rad=2.0))
    right = run_observer(wheel, WheelObserver(0.03, 0.05, DT, wheel.range_rad / 65535.0))
    wheel = SimulatedWheel(0.03, 0.05, DT, hand=sine_hand(1.0, stiffness_nm_per_rad=2.0))
    wrong = run_observer(wheel, WheelObserver(0.09, 0.5, DT, wheel.range_rad / 65535.0))

    def rms(pair):
        return np.sqrt(np.mean((pair[0][500:] - pair[1][500:]) ** 2))

    assert rms(wrong) > 2 * rms(right)


def test_observer_is_at_rest_without_torque():
    ob = WheelObserver(0.03, 0.05, DT, 1e-4)
    ob.reset(0.2)
    for _ in range(200):
        ob.update(0.0, 0.2)
    assert ob.theta == pytest.approx(0.2)
    assert abs(ob.theta_dot) < 1e-9 and abs(ob.tau_c) < 1e-9


def identify(inertia, damping, coulomb, delay, seconds=8.0):
    wheel = SimulatedWheel(inertia, damping, DT, coulomb=coulomb, delay_steps=delay)
    t = np.arange(int(seconds / DT)) * DT
    chirp = chirp_torque(t, 0.6)
    quantum = wheel.range_rad / 65535.0
    theta, tau = np.empty(t.size), np.empty(t.size)
    for k in range(t.size):
        theta[k] = wheel.axis_value(-1) * -1 * quantum
        tau[k] = chirp[k] - 1.0 * theta[k]  # the calibration's centring spring
        wheel.advance(tau[k])
    return identify_wheel(tau, theta, DT)


@pytest.mark.parametrize(
    "inertia, damping, coulomb, delay", [(0.03, 0.05, 0.0, 0), (0.045, 0.08, 0.03, 2), (0.1, 0.3, 0.05, 4)]
)
def test_identification_recovers_inertia_damping_friction_latency(inertia, damping, coulomb, delay):
    got = identify(inertia, damping, coulomb, delay)
    assert got.inertia_kgm2 == pytest.approx(inertia, rel=0.03)
    assert got.damping_nms_per_rad == pytest.approx(damping, rel=0.05, abs=0.005)
    assert got.coulomb_nm == pytest.approx(coulomb, abs=0.01)
    assert got.delay_steps == delay
    assert got.r_squared > 0.99
    assert got.motor_sign == 1


def test_identification_notices_a_reversed_motor():
    wheel = SimulatedWheel(0.03, 0.05, DT)
    t = np.arange(6000) * DT
    tau = chirp_torque(t, 0.5)
    quantum = wheel.range_rad / 65535.0
    theta = np.empty(t.size)
    for k in range(t.size):
        theta[k] = wheel.axis_value(-1) * -1 * quantum
        wheel.advance(-tau[k])  # the force acts against the commanded sign
    got = identify_wheel(tau, theta, DT)
    assert got.motor_sign == -1
    assert got.inertia_kgm2 == pytest.approx(0.03, rel=0.05)


def test_identification_refuses_a_too_short_recording():
    with pytest.raises(ValueError, match="too short"):
        identify_wheel(np.zeros(50), np.zeros(50), DT)
