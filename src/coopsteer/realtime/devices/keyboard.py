"""Keyboard or mouse: the person commands a hand torque; the wheel is simulated by the step.

The hand source is ``HAND_TORQUE``: the torque written to ``s['hand_tau']`` acts on the
simulated wheel of Eqs. 1-2 with no arm (tau_c = tau_msl = the commanded torque).

- keyboard: holding the left (right) arrow key applies ``+key_torque_nm`` (``-``) through a
  first-order lag of ``rise_s`` (left is positive, ISO 8855); both or none give zero.
- mouse: the horizontal position of the pointer in the window; the centre is zero, the left
  (right) edge ``+mouse_torque_nm`` (``-``).
"""

from __future__ import annotations

import math

from coopsteer.codes import HandSource
from coopsteer.realtime.config import KeyboardConfig
from coopsteer.realtime.devices.base import Device


class KeyboardDevice(Device):
    """Hand torque from the arrow keys (``mode="keyboard"``) or the pointer (``mode="mouse"``)."""

    hand_source = HandSource.HAND_TORQUE
    has_motor = False
    needs_window = True

    def __init__(self, cfg: KeyboardConfig, dt: float, mode: str = "keyboard") -> None:
        super().__init__()
        if mode not in ("keyboard", "mouse"):
            raise ValueError(f"mode must be 'keyboard' or 'mouse', not {mode!r}")
        self.name = mode
        self.cfg = cfg
        self.dt = dt
        self.left = False
        self.right = False
        self.pointer = 0.0  # -1 (left edge) .. +1 (right edge)
        self.width = 1
        self.hand_tau = 0.0
        self._blend = 1.0 - math.exp(-dt / cfg.rise_s)

    def handle_event(self, event) -> None:
        import sdl2

        kind = event.type
        if kind in (sdl2.SDL_KEYDOWN, sdl2.SDL_KEYUP):
            down = kind == sdl2.SDL_KEYDOWN
            sym = event.key.keysym.sym
            if sym == sdl2.SDLK_LEFT:
                self.left = down
            elif sym == sdl2.SDLK_RIGHT:
                self.right = down
        elif kind == sdl2.SDL_MOUSEMOTION:
            self.pointer = min(max(2.0 * event.motion.x / max(self.width, 1) - 1.0, -1.0), 1.0)

    def arm(self) -> None:
        self.hand_tau = 0.0
        super().arm()

    def set_window_size(self, width: int, height: int) -> None:
        self.width = width

    def target(self) -> float:
        """The hand torque the person asks for now [N*m]."""
        if self.name == "mouse":
            return -self.cfg.mouse_torque_nm * self.pointer
        return self.cfg.key_torque_nm * (float(self.left) - float(self.right))

    def sense(self, s) -> None:
        if self.name == "mouse":
            self.hand_tau = self.target()
        else:
            self.hand_tau += (self.target() - self.hand_tau) * self._blend
        s["hand"]["tau"] = self.hand_tau

    def describe(self) -> dict:
        return super().describe() | {"keyboard": self.cfg.model_dump()}
