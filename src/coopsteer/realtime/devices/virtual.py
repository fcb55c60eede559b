"""The virtual driver as a device: no person, no hardware; the whole real-time path runs.

The closed-loop step's own virtual participant (``VIRTUAL`` hand source: tactical,
operational and neuromuscular layers) steers the simulated wheel. The motor command the
loop computes is kept (``last_command``, ``commands``) but goes nowhere.
"""

from __future__ import annotations

from coopsteer.codes import HandSource
from coopsteer.realtime.devices.base import Device


class VirtualDevice(Device):
    """The virtual participant of :mod:`coopsteer.driver` at the simulated wheel."""

    name = "virtual"
    hand_source = HandSource.VIRTUAL
    has_motor = False

    def __init__(self, keep_commands: bool = False) -> None:
        super().__init__()
        self.commands: list[float] | None = [] if keep_commands else None

    def _send(self, tau_nm: float) -> None:
        if self.commands is not None:
            self.commands.append(tau_nm)
