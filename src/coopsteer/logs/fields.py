"""Field paths into decoded messages: ``header.stamp``, ``position[0]``, ``agents.Car 1.speed``.

A path is dot-separated names with optional ``[i]`` indices. Decoded ROS messages are objects
(attributes), JSON messages and JOAN values are dicts and lists (items); a getter works on both.
Time stamps may be numbers or ROS time structs (``sec``/``nanosec``, ROS 1 ``secs``/``nsecs``,
Foxglove ``sec``/``nsec``, OSI ``seconds``/``nanos``), converted exactly to nanoseconds.
"""

from __future__ import annotations

import operator
import re
from collections.abc import Callable

import numpy as np

_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")
_TIME_KEYS = (("sec", "nanosec"), ("secs", "nsecs"), ("sec", "nsec"), ("seconds", "nanos"))


def parse_path(path: str) -> tuple[str | int, ...]:
    """The parts of a field path: names as str, indices as int."""
    parts = tuple(m.group(1) if m.group(1) is not None else int(m.group(2)) for m in _PART.finditer(path))
    if not parts:
        raise ValueError(f"field {path!r} is empty")
    return parts


def getter(path: str) -> Callable:
    """A function of one decoded message returning the value at ``path``."""
    parts = parse_path(path)
    if all(isinstance(p, str) for p in parts):
        attr = operator.attrgetter(".".join(parts))  # type: ignore[arg-type]
        if len(parts) == 1:
            item = operator.itemgetter(parts[0])

            def get(msg):
                return item(msg) if isinstance(msg, dict) else attr(msg)

            return get

    def walk(msg):
        for p in parts:
            msg = msg[p] if isinstance(p, int) or isinstance(msg, dict) else getattr(msg, p)
        return msg

    return walk


def fields_of(msg) -> list[str]:
    """Names of the fields of a decoded message (for error messages)."""
    if isinstance(msg, dict):
        return list(msg)
    for attr in ("__dataclass_fields__", "__slots__"):
        names = getattr(msg, attr, None)
        if names:
            return [n for n in names if not n.startswith("_")]
    return [n for n in dir(msg) if not n.startswith("_")]


def time_keys(value) -> tuple[str, str] | None:
    """The (seconds, nanoseconds) names of a ROS/JSON time struct, or None for a plain number."""
    for sec, nsec in _TIME_KEYS:
        if isinstance(value, dict):
            if sec in value and nsec in value:
                return sec, nsec
        elif hasattr(value, sec) and hasattr(value, nsec):
            return sec, nsec
    return None


def stamps_ns(values: list, keys: tuple[str, str]) -> np.ndarray:
    """Integer nanoseconds of a list of time structs with the field names ``keys``."""
    sec, nsec = keys
    if isinstance(values[0], dict):
        pairs = [(v[sec], v[nsec]) for v in values]
    else:
        get = operator.attrgetter(sec, nsec)
        pairs = [get(v) for v in values]
    arr = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return arr[:, 0] * 1_000_000_000 + arr[:, 1]
