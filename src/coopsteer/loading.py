"""Loading a process's libraries without the garbage collector's full passes over them.

Importing pandas, scipy, numba and matplotlib makes millions of objects that live as long as
the process. While they load, the collector's full (generation 2) passes walk all of them again
and again: in the default study that was 0.5 s of the command's start (four passes of about
0.1 s) and 0.2 s of each drawing process's. :func:`loading_libraries` pauses the collector
while a block imports and then freezes what is loaded (``gc.freeze``): later passes walk only
the objects made since.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def loading_libraries() -> Iterator[None]:
    """Import inside this block with the garbage collector paused; then freeze every object
    alive (none is ever collected again) and restore the collector as it was."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if enabled:
            gc.enable()
