"""Input devices behind one interface (:class:`coopsteer.realtime.devices.base.Device`).

=========  =====================  =====================================================
name       hand source            what
=========  =====================  =====================================================
sdl        MEASURED_WHEEL         force-feedback wheel via SDL2; tau_c from the observer
can        MEASURED_WHEEL         rig on CAN (python-can) with a torque sensor
keyboard   HAND_TORQUE            arrow keys command a hand torque; wheel simulated
mouse      HAND_TORQUE            pointer position commands a hand torque; wheel simulated
virtual    VIRTUAL                the virtual participant; no person, no hardware
=========  =====================  =====================================================
"""

from __future__ import annotations

from coopsteer.realtime.config import RigConfig
from coopsteer.realtime.devices.base import Device, DeviceError, DeviceLost

DEVICES = ("sdl", "can", "keyboard", "mouse", "virtual")

__all__ = ["DEVICES", "Device", "DeviceError", "DeviceLost", "make_device"]


def make_device(name: str, rig: RigConfig, dt: float) -> Device:
    """The device called ``name`` built from the rig settings (not yet opened)."""
    if name == "sdl":
        from coopsteer.realtime.devices.sdl_wheel import SdlWheel

        return SdlWheel(rig.sdl, dt)
    if name == "can":
        from coopsteer.realtime.devices.can_rig import CanRig

        return CanRig(rig.can)
    if name in ("keyboard", "mouse"):
        from coopsteer.realtime.devices.keyboard import KeyboardDevice

        return KeyboardDevice(rig.keyboard, dt, mode=name)
    if name == "virtual":
        from coopsteer.realtime.devices.virtual import VirtualDevice

        return VirtualDevice()
    raise DeviceError(f"unknown device '{name}'; use one of {', '.join(DEVICES)}")
