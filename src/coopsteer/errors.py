"""Bad input, reported once: every error a user can fix derives from :class:`UserError`.

A leaf module. The command line wraps every command in :func:`reports_errors`, which turns a
:class:`UserError` (settings, scenario, log, metrics, device, output path) into one line
``coopsteer: <message>`` on stderr and exit code 2, with no traceback.
"""

from __future__ import annotations

import functools
import sys

#: Exit code of a command refused for bad input.
BAD_INPUT_EXIT = 2


class UserError(ValueError):
    """A mistake in what the user asked for or gave; its message names it and how to fix it."""


def reports_errors(func):
    """Run a command; a :class:`UserError` or a missing file becomes one stderr line and exit 2."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except (UserError, FileNotFoundError) as exc:
            print(f"coopsteer: {exc}", file=sys.stderr)
            raise SystemExit(BAD_INPUT_EXIT) from None

    return wrapper
