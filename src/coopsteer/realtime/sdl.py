"""Loading and starting SDL2 (through PySDL2) once per process, for the view and the wheel."""

from __future__ import annotations

import os
import warnings

_started: set[int] = set()


def sdl():
    """The ``sdl2`` module, imported quietly (pysdl2-dll announces its binaries)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import sdl2
    return sdl2


def start(subsystems: int) -> None:
    """Start the SDL subsystems in ``subsystems`` (SDL_INIT_* flags) if not yet running.

    Without a display (no ``DISPLAY`` / ``WAYLAND_DISPLAY``) and no ``SDL_VIDEODRIVER`` set,
    the dummy video driver is used, so offscreen rendering works anywhere.
    """
    from coopsteer.realtime.devices.base import DeviceError

    s = sdl()
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    s.SDL_SetHint(s.SDL_HINT_JOYSTICK_ALLOW_BACKGROUND_EVENTS, b"1")
    s.SDL_SetHint(b"SDL_NO_SIGNAL_HANDLERS", b"1")
    missing = subsystems & ~s.SDL_WasInit(0)
    if missing and s.SDL_InitSubSystem(missing) != 0:
        raise DeviceError(
            f"SDL could not start ({s.SDL_GetError().decode(errors='replace')}); "
            "set SDL_VIDEODRIVER=dummy to run without a display"
        )
    _started.add(subsystems)


def error() -> str:
    """SDL's last error message."""
    return sdl().SDL_GetError().decode(errors="replace")
