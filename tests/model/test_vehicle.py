"""Single-track vehicle: steady state, straight line, tyres, aligning torque."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopsteer.config import Settings, VehicleConfig
from coopsteer.model.vehicle import (
    GRAVITY_MPS2,
    aligning_torque,
    axle_force,
    integrate_vehicle,
    lateral_velocity,
    steady_yaw_rate_gain,
    tyre_forces,
    understeer_gradient,
)

from .conftest import make_params

CAR = VehicleConfig()  # mass, inertia and trail of every record below

DT = 1e-3


def step(x, y, psi, vy, r, f_yf, f_yr, p, dt):
    """``integrate_vehicle``'s new ``(x, y, psi, vy, r)`` (it may also return the new ydot)."""
    return integrate_vehicle(x, y, psi, vy, r, f_yf, f_yr, p, dt)[:5]


def simulate(p, delta, t_end, dt=DT):
    """Integrate the vehicle from rest on the lane centre at constant road-wheel angle ``delta``."""
    x = y = psi = vy = r = 0.0
    for _ in range(int(round(t_end / dt))):
        f_yf, f_yr = tyre_forces(vy, r, delta, p)
        x, y, psi, vy, r = step(x, y, psi, vy, r, f_yf, f_yr, p, dt)
    return x, y, psi, vy, r


def gain_of(p):
    return steady_yaw_rate_gain(
        p["speed_mps"], CAR.mass_kg, p["lf_m"], p["lr_m"], p["cf_n_per_rad"], p["cr_n_per_rad"]
    )


def linear_steady_state(p, delta):
    """(vy, r) solving the two steady-state equations of the linear model directly (independent check)."""
    v, m, lf, lr, cf, cr = (
        p["speed_mps"],
        CAR.mass_kg,
        p["lf_m"],
        p["lr_m"],
        p["cf_n_per_rad"],
        p["cr_n_per_rad"],
    )
    # F_yf = cf (delta - (vy + lf r)/v), F_yr = -cr (vy - lr r)/v
    # 0 = F_yf + F_yr - m v r ;  0 = lf F_yf - lr F_yr
    a = np.array(
        [
            [-(cf + cr) / v, (-cf * lf + cr * lr) / v - m * v],
            [(-lf * cf + lr * cr) / v, (-cf * lf**2 - cr * lr**2) / v],
        ]
    )
    rhs = -np.array([cf * delta, lf * cf * delta])
    return np.linalg.solve(a, rhs)


def test_understeer_gradient_formula():
    m, lf, lr, cf, cr = 1800.0, 1.40, 1.65, 120e3, 150e3
    expected = m / (lf + lr) * (lr / cf - lf / cr)
    assert understeer_gradient(m, lf, lr, cf, cr) == pytest.approx(expected, rel=1e-12)
    # the default car understeers
    assert understeer_gradient(m, lf, lr, cf, cr) > 0


def test_steady_yaw_rate_gain_closed_form():
    v, m, lf, lr, cf, cr = 20.0, 1500.0, 1.2, 1.5, 90e3, 110e3
    k_us = m / (lf + lr) * (lr / cf - lf / cr)
    assert steady_yaw_rate_gain(v, m, lf, lr, cf, cr) == pytest.approx(v / (lf + lr + k_us * v**2), rel=1e-12)


@pytest.mark.parametrize("speed_kph", [60.0, 100.0])
@pytest.mark.parametrize("delta", [2e-3, -1e-3])
def test_steady_state_yaw_rate_gain(speed_kph, delta):
    p = make_params(Settings(vehicle=VehicleConfig(speed_kph=speed_kph)))
    _, _, _, vy, r = simulate(p, delta, 20.0)
    assert r / delta == pytest.approx(gain_of(p), rel=1e-3)
    vy_ss, r_ss = linear_steady_state(p, delta)
    assert r == pytest.approx(r_ss, rel=1e-6)
    assert vy == pytest.approx(vy_ss, rel=1e-6)


def test_positive_road_wheel_angle_turns_left(params):
    """ISO 8855: a positive angle gives a positive yaw rate and moves the car to the left (+y)."""
    _, y, psi, _, r = simulate(params, 1e-3, 2.0)
    assert r > 0 and psi > 0 and y > 0


def test_straight_line_at_zero_input(params):
    x = y = psi = vy = r = 0.0
    n = 5000
    for _ in range(n):
        f_yf, f_yr = tyre_forces(vy, r, 0.0, params)
        assert f_yf == 0.0 and f_yr == 0.0
        x, y, psi, vy, r = step(x, y, psi, vy, r, f_yf, f_yr, params, DT)
        assert y == 0.0 and psi == 0.0 and vy == 0.0 and r == 0.0
    assert x == pytest.approx(params["speed_mps"] * n * DT, rel=1e-12)


def test_lateral_velocity():
    assert lateral_velocity(0.0, 0.7, 16.0) == pytest.approx(0.7)
    assert lateral_velocity(0.1, 0.0, 16.0) == pytest.approx(16.0 * math.sin(0.1))
    assert lateral_velocity(0.05, -0.3, 16.0) == pytest.approx(16.0 * math.sin(0.05) - 0.3 * math.cos(0.05))


def test_integrate_vehicle_is_semi_implicit_euler(params):
    p, dt = params, 0.01
    x, y, psi, vy, r, f_yf, f_yr = 5.0, -0.2, 0.03, 0.1, -0.02, 800.0, -300.0
    out = integrate_vehicle(x, y, psi, vy, r, f_yf, f_yr, p, dt)
    v = p["speed_mps"]
    vy_new = vy + dt * ((f_yf + f_yr) / CAR.mass_kg - v * r)
    r_new = r + dt * (p["lf_m"] * f_yf - p["lr_m"] * f_yr) / CAR.yaw_inertia_kgm2
    psi_new = psi + dt * r_new
    ydot = lateral_velocity(psi_new, vy_new, v)
    assert out[3] == pytest.approx(vy_new, rel=1e-12)
    assert out[4] == pytest.approx(r_new, rel=1e-12)
    assert out[2] == pytest.approx(psi_new, rel=1e-12)
    assert out[0] == pytest.approx(x + dt * (v * math.cos(psi_new) - vy_new * math.sin(psi_new)), rel=1e-12)
    assert out[1] == pytest.approx(y + dt * ydot, rel=1e-12)
    if len(out) > 5:  # the road-frame lateral velocity of the new state
        assert out[5] == pytest.approx(ydot, rel=1e-12)


def test_linear_tyre_forces(params):
    vy, r, delta = 0.1, 0.02, 0.01
    v = params["speed_mps"]
    f_yf, f_yr = tyre_forces(vy, r, delta, params)
    assert f_yf == pytest.approx(params["cf_n_per_rad"] * (delta - (vy + params["lf_m"] * r) / v), rel=1e-12)
    assert f_yr == pytest.approx(-params["cr_n_per_rad"] * (vy - params["lr_m"] * r) / v, rel=1e-12)


def test_saturating_limits_are_the_static_axle_loads(saturating_params):
    p = saturating_params
    assert p["saturating"] == 1
    load_f = CAR.mass_kg * GRAVITY_MPS2 * p["lr_m"] / (p["lf_m"] + p["lr_m"])
    load_r = CAR.mass_kg * GRAVITY_MPS2 * p["lf_m"] / (p["lf_m"] + p["lr_m"])
    assert p["fyf_max_n"] == pytest.approx(0.9 * load_f, rel=1e-12)
    assert p["fyr_max_n"] == pytest.approx(0.9 * load_r, rel=1e-12)


def test_saturating_tyre_is_linear_at_small_slip(params, saturating_params):
    for vy, r, delta in [(0.0, 0.0, 1e-5), (1e-4, -2e-5, -3e-5), (-2e-4, 1e-5, 0.0)]:
        lin = tyre_forces(vy, r, delta, params)
        sat = tyre_forces(vy, r, delta, saturating_params)
        assert sat[0] == pytest.approx(lin[0], rel=1e-6)
        assert sat[1] == pytest.approx(lin[1], rel=1e-6)


def test_saturating_tyre_saturates_at_f_max(saturating_params):
    p = saturating_params
    f_yf, f_yr = tyre_forces(0.0, 0.0, 1.5, p)
    assert f_yf == pytest.approx(p["fyf_max_n"], rel=1e-9)
    f_yf, f_yr = tyre_forces(-p["speed_mps"], 0.0, 0.0, p)
    assert f_yr == pytest.approx(p["fyr_max_n"], rel=1e-9)
    assert f_yf == pytest.approx(p["fyf_max_n"], rel=1e-9)


@settings(max_examples=200, deadline=None)
@given(alpha=st.floats(-1.5, 1.5), stiffness=st.floats(1e3, 3e5), f_max=st.floats(100.0, 2e4))
def test_axle_force_bounded_odd_and_below_linear(alpha, stiffness, f_max):
    f = axle_force(stiffness, alpha, True, f_max)
    assert abs(f) <= f_max * (1 + 1e-12)
    assert abs(f) <= abs(stiffness * alpha) * (1 + 1e-12) + 1e-300  # subnormal slips round up
    assert axle_force(stiffness, -alpha, True, f_max) == -f
    assert axle_force(stiffness, alpha, False, f_max) == stiffness * alpha


def test_aligning_torque_restores(params):
    """A positive front force (steering left) gives a negative, restoring torque on the wheel."""
    assert aligning_torque(1000.0, 0.0, params) < 0
    assert aligning_torque(-1000.0, 0.0, params) > 0
    assert aligning_torque(0.0, 0.0, params) == 0.0
    # viscosity opposes the wheel's motion
    assert aligning_torque(0.0, 1.0, params) < 0


def test_aligning_torque_formula(params):
    f, w = 2500.0, -0.4
    p = params
    expected = -CAR.trail_m * f / p["steering_ratio"] * CAR.feel_factor - p["viscosity_nms_per_rad"] * w
    assert aligning_torque(f, w, params) == pytest.approx(expected, rel=1e-12)
