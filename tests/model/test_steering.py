"""Steering wheel and arm sharing one angle, Eqs. 1-2 of the paper."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopsteer.model.steering import contact_torque, integrate_wheel, wheel_acceleration

I_STR, B_STR = 0.05, 0.3
DT = 1e-3

torques = st.floats(-20.0, 20.0)
rates = st.floats(-10.0, 10.0)
inertias = st.floats(0.0, 0.3)
dampings = st.floats(0.0, 3.0)


@settings(max_examples=200, deadline=None)
@given(tau_msl=torques, theta_ddot=st.floats(-500.0, 500.0), theta_dot=rates, i_dr=inertias, b_dr=dampings)
def test_contact_torque_is_eq_2(tau_msl, theta_ddot, theta_dot, i_dr, b_dr):
    expected = tau_msl - i_dr * theta_ddot - b_dr * theta_dot
    assert contact_torque(tau_msl, theta_ddot, theta_dot, i_dr, b_dr) == pytest.approx(expected, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(tau_msl=torques, tau_das=torques, tau_v=torques, theta_dot=rates, i_dr=inertias, b_dr=dampings)
def test_wheel_alone_is_driven_by_the_contact_torque(tau_msl, tau_das, tau_v, theta_dot, i_dr, b_dr):
    """Eq. 1 minus Eq. 2: the wheel by itself obeys I_str th'' + b_str th' = tau_c + tau_das + tau_v."""
    acc = wheel_acceleration(theta_dot, tau_msl, tau_das, tau_v, I_STR, i_dr, B_STR, b_dr)
    total = tau_msl + tau_das + tau_v
    assert (I_STR + i_dr) * acc + (B_STR + b_dr) * theta_dot == pytest.approx(total, abs=1e-9)
    tau_c = contact_torque(tau_msl, acc, theta_dot, i_dr, b_dr)
    assert I_STR * acc + B_STR * theta_dot == pytest.approx(tau_c + tau_das + tau_v, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(theta_ddot=st.floats(-500.0, 500.0), theta_dot=rates)
def test_no_hands_gives_zero_contact_torque(theta_ddot, theta_dot):
    assert contact_torque(0.0, theta_ddot, theta_dot, 0.0, 0.0) == 0.0


def test_no_hands_wheel_moves_under_the_assist_alone():
    """tau_msl = 0, I_dr = b_dr = 0 must work: finite motion, and the sensor reads exactly zero."""
    theta = theta_dot = 0.0
    for _ in range(2000):
        acc = wheel_acceleration(theta_dot, 0.0, 0.5, -2.0 * theta, I_STR, 0.0, B_STR, 0.0)
        assert contact_torque(0.0, acc, theta_dot, 0.0, 0.0) == 0.0
        theta, theta_dot = integrate_wheel(theta, theta_dot, acc, DT)
    assert theta > 0  # a positive assist torque turns the wheel left
    assert theta == pytest.approx(0.25, rel=1e-2)  # spring of 2 N*m/rad balances 0.5 N*m


def test_integrate_wheel_is_semi_implicit_euler():
    theta, theta_dot = integrate_wheel(0.1, 2.0, 30.0, 0.01)
    assert theta_dot == pytest.approx(2.3)
    assert theta == pytest.approx(0.1 + 0.01 * 2.3)


@pytest.mark.parametrize(("i_dr", "b_dr"), [(0.0, 0.0), (0.06, 0.5), (0.2, 2.0)])
def test_free_wheel_energy_decays_monotonically(i_dr, b_dr):
    theta, theta_dot = 0.3, 5.0
    inertia = I_STR + i_dr
    energy = 0.5 * inertia * theta_dot**2
    for _ in range(3000):
        acc = wheel_acceleration(theta_dot, 0.0, 0.0, 0.0, I_STR, i_dr, B_STR, b_dr)
        theta, theta_dot = integrate_wheel(theta, theta_dot, acc, DT)
        new = 0.5 * inertia * theta_dot**2
        assert new < energy
        energy = new
    assert energy < 1e-3 * 0.5 * inertia * 25.0


def test_undamped_free_wheel_keeps_its_energy():
    theta_dot = 5.0
    for _ in range(1000):
        acc = wheel_acceleration(theta_dot, 0.0, 0.0, 0.0, I_STR, 0.0, 0.0, 0.0)
        assert acc == 0.0
        _, theta_dot = integrate_wheel(0.0, theta_dot, acc, DT)
    assert theta_dot == 5.0


@pytest.mark.parametrize(("tau", "i_dr", "b_dr"), [(1.0, 0.0, 0.0), (-0.7, 0.06, 0.5), (2.5, 0.1, 1.2)])
def test_constant_torque_converges_to_terminal_rate(tau, i_dr, b_dr):
    theta = theta_dot = 0.0
    for _ in range(4000):
        acc = wheel_acceleration(theta_dot, tau, 0.0, 0.0, I_STR, i_dr, B_STR, b_dr)
        theta, theta_dot = integrate_wheel(theta, theta_dot, acc, DT)
    assert theta_dot == pytest.approx(tau / (B_STR + b_dr), rel=1e-9)


def test_torques_add_in_eq_1():
    """tau_msl, tau_das and tau_v enter Eq. 1 on an equal footing."""
    a = wheel_acceleration(0.0, 1.0, 0.0, 0.0, I_STR, 0.06, B_STR, 0.5)
    assert wheel_acceleration(0.0, 0.0, 1.0, 0.0, I_STR, 0.06, B_STR, 0.5) == a
    assert wheel_acceleration(0.0, 0.0, 0.0, 1.0, I_STR, 0.06, B_STR, 0.5) == a
    assert a == pytest.approx(1.0 / (I_STR + 0.06))
