"""Named records for the compiled code: each component declares its fields once, with units.

A component (the vehicle, the wheel, the estimator, ...) declares its parameter and state
fields as ``(name, dtype, unit, meaning)`` rows — the same form as the log schema — and a
function that computes its parameter values from its settings. :func:`record_dtype` makes an
aligned structured dtype of such rows, :func:`nested_dtype` one record of several components
(``p.vehicle.speed_mps``), and :func:`fill` writes a component's values into its record,
refusing a missing or unknown field. numba reads nested records by offset, at no cost.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

Field = tuple[str, str, str, str]


def record_dtype(fields: Sequence[Field]) -> np.dtype:
    """The aligned structured dtype of ``(name, dtype, unit, meaning)`` rows."""
    return np.dtype([(f[0], f[1]) for f in fields], align=True)


def nested_dtype(parts: Mapping[str, np.dtype]) -> np.dtype:
    """One aligned record holding each component's record under its name."""
    return np.dtype(list(parts.items()), align=True)


def fill(record: np.void, values: Mapping[str, float | int]) -> None:
    """Write ``values`` into ``record``; every field exactly once (a typo fails here, not silently)."""
    names = set(record.dtype.names)
    missing, unknown = names - set(values), set(values) - names
    if missing or unknown:
        raise KeyError(f"record fields missing {sorted(missing)}, unknown {sorted(unknown)}")
    for name, value in values.items():
        record[name] = value


def units(fields: Sequence[Field]) -> dict[str, str]:
    """The unit of every field, by name."""
    return {f[0]: f[2] for f in fields}
