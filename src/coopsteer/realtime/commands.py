"""Typer commands of the real experiment: ``coopsteer drive`` and ``coopsteer wheel calibrate``.

``drive`` is a plain function and ``wheel_app`` a Typer app, registered by ``coopsteer.cli``.
Bad input (unknown or missing device, wrong value, a folder holding another session) prints
one line on stderr naming what is wrong and how to fix it and exits with code 2, before
anything is written. A fault during a drive exits with code 1 (Ctrl-C: 130) after the logs
written so far are saved.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from coopsteer.config import CONDITIONS, ConfigError, Settings, load_config
from coopsteer.errors import reports_errors
from coopsteer.realtime.config import load_rig, with_updates
from coopsteer.realtime.devices import DEVICES, make_device
from coopsteer.realtime.devices.base import DeviceError
from coopsteer.realtime.safety import INTERRUPTED

wheel_app = typer.Typer(
    help="Force-feedback wheels: identify their dynamics for the hand-torque observer.", no_args_is_help=True
)


def _fail(message: str, code: int = 2):
    typer.echo(f"coopsteer: {message}", err=True)
    raise typer.Exit(code)


def _wheel_fields(wheel: str | None) -> dict:
    if wheel is None:
        return {}
    return {"index": int(wheel)} if wheel.isdigit() else {"name": wheel}


@reports_errors
def drive(
    participant: Annotated[
        str | None,
        typer.Option(
            help="participant id (P01, P02, ...): runs the paper's session (practice, then one measured "
            "drive per condition in the participant's order). Without it: one free drive of --condition."
        ),
    ] = None,
    scenario: Annotated[str, typer.Option(help="A, B or the path to a scenario .toml file")] = "A",
    device: Annotated[str, typer.Option(help=f"input device: {', '.join(DEVICES)}")] = "keyboard",
    out: Annotated[Path, typer.Option(help="result folder (the layout of `coopsteer study`)")] = Path(
        "results/drive"
    ),
    config: Annotated[
        Path | None, typer.Option(help="model settings TOML (as for `coopsteer study`)")
    ] = None,
    rig: Annotated[
        Path | None,
        typer.Option(
            help="rig settings TOML: [loop], [safety], [sdl], [can], [keyboard], [view], [protocol]"
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="study seed (condition order, virtual participant)")] = 2015,
    condition: Annotated[str, typer.Option(help=f"free drive only: {', '.join(CONDITIONS)}")] = "gain_tuned",
    duration: Annotated[float | None, typer.Option(help="end every drive after this many seconds")] = None,
    headless: Annotated[
        bool, typer.Option(help="no window (virtual or CAN device): the loop at real pace")
    ] = False,
    overlay: Annotated[
        bool | None, typer.Option(help="show the experimenter overlay at the start (H toggles)")
    ] = None,
    fullscreen: Annotated[bool, typer.Option(help="full-screen window")] = False,
    resume: Annotated[bool, typer.Option(help="continue a session in --out that stopped early")] = False,
    max_torque: Annotated[
        float | None, typer.Option(help="motor torque limit [N*m] (default per device)")
    ] = None,
    max_rate: Annotated[
        float | None, typer.Option(help="motor torque rate limit [N*m/s] (default per device)")
    ] = None,
    wheel: Annotated[str | None, typer.Option(help="SDL wheel: joystick index or part of its name")] = None,
    can_interface: Annotated[
        str | None, typer.Option(help="python-can interface (socketcan, pcan, virtual...)")
    ] = None,
    can_channel: Annotated[
        str | None, typer.Option(help="python-can channel (can0, PCAN_USBBUS1...)")
    ] = None,
) -> None:
    """Drive in real time: a person (or the virtual driver) at the wheel, the assist at 1 kHz."""
    from coopsteer.realtime.session import Session, SessionPlan, SessionStopped, build_outputs_if_available
    from coopsteer.scenario.traffic import load_scenario

    if device not in DEVICES:
        raise DeviceError(f"unknown device '{device}'; use --device with one of {', '.join(DEVICES)}")
    if condition not in CONDITIONS:
        raise ConfigError(
            f"unknown condition '{condition}'; use --condition with one of {', '.join(CONDITIONS)}"
        )
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"--duration {duration} is not a positive number of seconds")
    settings = load_config(config) if config else Settings()
    dt = settings.sim.dt_s
    if not 0.0005 <= dt <= 0.005:
        raise ConfigError(
            f"sim.dt_s = {dt} cannot be the haptic period; use 0.0005 to 0.005 s (1 kHz: 0.001)"
        )
    scen = load_scenario(scenario)
    scen.check_against(settings.road.n_lanes)
    rig_cfg = with_updates(
        load_rig(rig),
        safety={"max_torque_nm": max_torque, "max_rate_nm_per_s": max_rate},
        sdl=_wheel_fields(wheel),
        can={"interface": can_interface, "channel": can_channel},
        view={"overlay": overlay, "fullscreen": fullscreen or None},
    )
    dev = make_device(device, rig_cfg, dt)
    if headless and dev.needs_window:
        raise DeviceError(
            f"device '{device}' reads the window's keys or pointer; drop --headless or use "
            "--device virtual, sdl or can"
        )
    plan = SessionPlan(settings, rig_cfg, scen, device, participant, seed, condition, duration, headless)
    if participant is not None:
        plan.participant_params()  # checks the id
    session = Session(plan, out, dev, None, resume, echo=typer.echo)
    view = None
    dev.open()
    try:
        if not headless:
            from coopsteer.realtime.view import View

            view = View(rig_cfg.view, window=True, title=f"coopsteer drive - {scen.name} {plan.pid}")
            session.view = view
        try:
            session.run()
        except SessionStopped as stop:
            code = 130 if stop.fault.kind == INTERRUPTED else 1
            typer.echo(
                f"stopped: {stop.fault.message}; zero torque commanded, the logs so far are in {out} "
                f"(continue with --resume)",
                err=True,
            )
            raise typer.Exit(code) from None
    finally:
        dev.close()
        if view is not None:
            view.close()
    timing = (
        json.loads((Path(out) / "timing.json").read_text()) if (Path(out) / "timing.json").exists() else {}
    )
    if timing.get("count"):
        typer.echo(
            f"loop: {timing['count']} periods, mean {timing['period_mean_ms']:.4f} ms, p99 "
            f"{timing['period_p99_ms']:.4f} ms, max {timing['period_max_ms']:.3f} ms, "
            f"{timing['overruns']} over {timing['overrun_threshold_ms']:g} ms -> {Path(out) / 'timing.json'}"
        )
    if participant is not None:
        try:
            build_outputs_if_available(Path(out), typer.echo)
        except Exception as exc:  # noqa: BLE001 - the logs are safe; say why the report is missing
            _fail(f"the drives are logged in {out}, but building the metrics and report failed: {exc}", 1)


@wheel_app.command("calibrate")
@reports_errors
def calibrate(
    device: Annotated[
        str, typer.Option(help="sdl (a real wheel) or simulated (a virtual SDL wheel, no hardware)")
    ] = "sdl",
    wheel: Annotated[str | None, typer.Option(help="joystick index or part of its name")] = None,
    rig: Annotated[
        Path | None, typer.Option(help="rig file to start from (default: --out if it exists)")
    ] = None,
    out: Annotated[Path, typer.Option(help="rig file to write, with the [sdl] table calibrated")] = Path(
        "rig.toml"
    ),
    duration: Annotated[float, typer.Option(help="length of the torque chirp [s]")] = 10.0,
    amplitude: Annotated[float, typer.Option(help="chirp amplitude [N*m]")] = 0.6,
    yes: Annotated[
        bool, typer.Option("--yes", help="do not wait for Enter (hands must be off the wheel)")
    ] = False,
) -> None:
    """Identify the wheel's inertia, damping, friction and latency (hands off) for the tau_c observer."""
    from coopsteer.realtime.calibrate import (
        CalibrationError,
        calibrated_rig,
        describe,
        fix_axis_sign,
        run_calibration,
        simulated_wheel,
        write_rig,
    )
    from coopsteer.realtime.devices.base import DeviceLost

    if device not in ("sdl", "simulated"):
        raise DeviceError(
            f"cannot calibrate device '{device}'; use --device sdl (or simulated to try it out)"
        )
    if not (0.5 <= duration <= 120):
        raise ConfigError(f"--duration {duration} is out of range; use 0.5 to 120 s")
    base_path = rig if rig is not None else (out if out.exists() else None)
    base = with_updates(load_rig(base_path), sdl=_wheel_fields(wheel))
    max_torque = base.safety.resolved("sdl")[0]
    if not (0 < amplitude <= max_torque):
        raise ConfigError(
            f"--amplitude {amplitude} is out of range; use a value above 0 and at most the sdl "
            f"torque limit {max_torque} N*m"
        )
    dt = 1e-3
    if device == "simulated":
        w = simulated_wheel(base, dt)
    else:
        w = make_device("sdl", base, dt)
    w.open()
    try:
        if device == "sdl" and not yes:
            typer.prompt(
                f"Calibrating '{w.joystick_name}'. Turn the wheel about a quarter turn to the LEFT, hold it "
                "there and press Enter",
                default="",
                show_default=False,
            )
            try:
                fix_axis_sign(w)
            except CalibrationError as exc:
                _fail(str(exc), 1)
            typer.prompt(
                f"Now centre the wheel and take your hands off it; it will turn by itself for {duration:g} "
                "s. Press Enter to start (Ctrl-C cancels)",
                default="",
                show_default=False,
            )
        try:
            ident, _ = run_calibration(
                w, duration, amplitude, max_torque_nm=max_torque, dt=dt, realtime=device == "sdl"
            )
        except (CalibrationError, DeviceLost) as exc:
            _fail(f"calibration stopped, zero torque commanded: {exc}", 1)
    finally:
        w.close()
    result = calibrated_rig(base, ident, dt, signs=w.cfg)
    write_rig(out, result, describe(ident, dt))
    typer.echo("; ".join(describe(ident, dt)[1:]) + f" -> {out}")
    if ident.r_squared < 0.9:
        typer.echo(
            f"warning: the fit is poor (R^2 = {ident.r_squared:.2f}); check that the hands were off and "
            "the wheel did not reach its end stops, then run it again",
            err=True,
        )
