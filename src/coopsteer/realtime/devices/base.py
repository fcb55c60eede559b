"""The one small interface every input device implements.

A device reads what the person does and, where it has a motor, commands motor torque:

- :meth:`Device.sense` writes this tick's measurements into the state record ``s`` before the
  closed-loop step: ``s['hand']['tau']`` for a commanded hand torque (``HAND_TORQUE``), or
  ``s['hand']['theta']``, ``['theta_dot']``, ``['tau_c']`` for a real wheel
  (``MEASURED_WHEEL``); nothing for the virtual driver (``VIRTUAL``).
- :meth:`Device.actuate` commands a motor torque [N*m] (already limited by
  :class:`coopsteer.realtime.safety.TorqueLimiter`).
- :meth:`Device.zero` commands zero torque at once, from any thread, never raises, and latches
  the device safe: further :meth:`actuate` calls send nothing until :meth:`arm`.

A device that has gone away raises :class:`DeviceLost` from :meth:`sense` or :meth:`actuate`;
a device that cannot be opened or is set up wrongly raises :class:`DeviceError` from
:meth:`open`, with a message that says how to fix it.
"""

from __future__ import annotations

import threading

from coopsteer.config import ConfigError


class DeviceError(ConfigError):
    """A device is unknown, missing or set up wrongly (bad input: the command exits with code 2)."""


class DeviceLost(RuntimeError):
    """A device stopped answering or was unplugged during a drive (a fault)."""


class Device:
    """Base class: the locking and the safe latch; subclasses implement ``_send`` and ``sense``."""

    name = "device"
    hand_source = 0
    has_motor = False
    needs_window = False

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._safe = True
        self.last_command = 0.0
        self.sent = 0

    # -- lifecycle -----------------------------------------------------------------------
    def open(self) -> None:
        """Connect to the device (raise :class:`DeviceError` if it is missing)."""

    def arm(self) -> None:
        """Allow torque commands (at the start of a drive)."""
        with self._lock:
            self._safe = False

    def close(self) -> None:
        """Zero the torque and release the device."""
        self.zero()
        self._close()

    def _close(self) -> None:
        pass

    # -- per tick ------------------------------------------------------------------------
    def sense(self, s) -> None:
        """Write this tick's measurements into the state record ``s``."""

    def actuate(self, tau_nm: float) -> None:
        """Command motor torque ``tau_nm`` [N*m] unless the device is latched safe."""
        with self._lock:
            if self._safe:
                return
            self._send(tau_nm)
            self.last_command = tau_nm
            self.sent += 1

    def zero(self) -> None:
        """Command zero torque now and latch safe; safe to call from any thread, never raises."""
        got = self._lock.acquire(timeout=0.05)
        try:
            self._safe = True
            try:
                self._send(0.0)
            except Exception:  # noqa: BLE001 - the device may be gone; zero is best effort
                pass
            self.last_command = 0.0
        finally:
            if got:
                self._lock.release()

    def _send(self, tau_nm: float) -> None:
        """Put ``tau_nm`` on the motor (subclasses with a motor)."""

    # -- window events (keyboard, mouse) -------------------------------------------------
    def handle_event(self, event) -> None:
        """An SDL event from the window (only devices that need a window use it)."""

    def set_window_size(self, width: int, height: int) -> None:
        """The window's size in pixels (for the mouse)."""

    def describe(self) -> dict:
        """What is stored about the device beside every log."""
        return {"device": self.name, "hand_source": self.hand_source, "has_motor": self.has_motor}

    def initial_angle(self) -> float:
        """The wheel's angle at the start [rad] (0 for simulated wheels)."""
        return 0.0
