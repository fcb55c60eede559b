"""Keyboard and mouse: the person commands a hand torque into the step's simulated wheel."""

import threading

import pytest

from coopsteer.codes import HandSource
from coopsteer.config import Settings
from coopsteer.driver.population import sample
from coopsteer.realtime.config import KeyboardConfig, ViewConfig
from coopsteer.realtime.devices.keyboard import KeyboardDevice
from coopsteer.realtime.loop import DriveHooks, DriveSpec, run_drive
from coopsteer.scenario import load_scenario
from coopsteer.sim.log import read_parquet
from coopsteer.sim.params import initial_state
from coopsteer.sim.run import Trial

PARAMS = Trial(Settings(), sample(1, 0)[0], load_scenario("A"), 0).params


def key_event(sdl, sym, down=True):
    e = sdl.SDL_Event()
    e.type = sdl.SDL_KEYDOWN if down else sdl.SDL_KEYUP
    e.key.keysym.sym = sym
    return e


def test_arrow_keys_ramp_the_hand_torque(events):
    sdl = events.sdl
    dev = KeyboardDevice(KeyboardConfig(key_torque_nm=1.0, rise_s=0.1), 1e-3)
    s = initial_state(PARAMS)[0]
    dev.handle_event(key_event(sdl, sdl.SDLK_LEFT))
    for _ in range(100):
        dev.sense(s)
    assert s["hand"]["tau"] == pytest.approx(1.0 - 1 / 2.718281828, abs=0.01)  # one time constant
    for _ in range(900):
        dev.sense(s)
    assert s["hand"]["tau"] == pytest.approx(1.0, abs=1e-3)
    dev.handle_event(key_event(sdl, sdl.SDLK_RIGHT))  # both held: nothing
    for _ in range(1000):
        dev.sense(s)
    assert abs(s["hand"]["tau"]) < 1e-3
    dev.handle_event(key_event(sdl, sdl.SDLK_LEFT, down=False))
    for _ in range(1000):
        dev.sense(s)
    assert s["hand"]["tau"] == pytest.approx(-1.0, abs=1e-3)  # right steers right: negative


def test_the_mouse_position_is_the_hand_torque(events):
    sdl = events.sdl
    dev = KeyboardDevice(KeyboardConfig(mouse_torque_nm=2.0), 1e-3, mode="mouse")
    dev.set_window_size(800, 600)
    e = sdl.SDL_Event()
    e.type = sdl.SDL_MOUSEMOTION
    e.motion.x = 200  # halfway to the left edge
    dev.handle_event(e)
    s = initial_state(PARAMS)[0]
    dev.sense(s)
    assert s["hand"]["tau"] == pytest.approx(1.0)


def test_holding_left_in_the_window_steers_the_simulated_wheel_left(tmp_path, rig, make_trial, events):
    from coopsteer.realtime.view import View

    view = View(ViewConfig(width=320, height=180), window=True)
    dev = KeyboardDevice(rig.keyboard, 1e-3)
    try:
        result = run_drive(
            make_trial(HandSource.HAND_TORQUE, duration_s=1.0, condition="none"),
            dev,
            rig,
            DriveSpec(tmp_path / "s.arrows", tmp_path / "k.parquet"),
            view=view,
            hooks=DriveHooks(
                on_start=lambda loop: threading.Timer(0.1, events.key, (events.sdl.SDLK_LEFT,)).start()
            ),
        )
    finally:
        view.close()
    assert result.fault is None
    log, meta = read_parquet(result.path)
    assert meta["hand_source"] == "hand_torque"
    end = log.iloc[-1]
    assert end["tau_msl"] == pytest.approx(rig.keyboard.key_torque_nm, rel=0.05)  # the commanded torque
    assert end["tau_c"] == pytest.approx(end["tau_msl"])  # no arm: tau_c is the hand torque
    assert end["theta"] > 0.05 and end["yaw_rate"] > 0  # the wheel turned left, and the car
