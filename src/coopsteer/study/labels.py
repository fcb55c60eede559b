"""Names, order and colours of conditions and metrics in the study's tables and figures.

Conditions come from the data (a study may hold more than the paper's three): their order and
labels come from :class:`coopsteer.codes.Condition` where it knows them, and any other
condition follows, labelled by its own name.
"""

from __future__ import annotations

from collections.abc import Iterable

from coopsteer.codes import Condition, is_policy
from coopsteer.codes import condition_label as policy_label

#: Colours of the built-in conditions, one each; others take a colour of :data:`EXTRA_COLORS`.
CONDITION_COLORS = {
    "none": "#777777",
    "gain_tuned": "#1f77b4",
    "tlc": "#d62728",
    "fdca": "#bcbd22",
    "loha_tlc": "#17becf",
    "bandwidth": "#e377c2",
    "override": "#8c564b",
    "game": "#2ca02c",
    "external": "#9467bd",
    "policy": "#ff7f0e",
}
EXTRA_COLORS = ("#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#bcbd22")

#: The paper's wording of its Table 2 metrics (with units).
METRIC_LABELS = {
    "rms_e": "RMS(e) [m]",
    "rms_tau_c": "RMS(τ_c) [N·m]",
    "max_abs_tau_c": "max|τ_c| [N·m]",
    "srr": "SRR [1/s]",
    "max_abs_theta": "max|θ| [deg]",
}


def condition_label(key: str) -> str:
    """The paper's name of a condition (``"gain_tuned"`` -> ``"Gain-tuned"``), else the key itself."""
    if is_policy(key):
        return policy_label(key)
    try:
        return Condition.from_key(key).label
    except ValueError:
        return key


def ordered_conditions(keys: Iterable[str]) -> list[str]:
    """The distinct condition keys in the paper's order, unknown ones after it in sorted order."""
    keys = set(keys)
    known = [c.key for c in Condition if c.key in keys]
    return known + sorted(keys - set(known))


def condition_color(key: str) -> str:
    """A fixed colour per condition (each built-in its own, then a palette by the key's name)."""
    if key in CONDITION_COLORS:
        return CONDITION_COLORS[key]
    return EXTRA_COLORS[sum(map(ord, key)) % len(EXTRA_COLORS)]


def metric_label(metric: str, unit: str = "") -> str:
    """A metric's label for tables and axes: the paper's wording, else ``name [unit]``."""
    return METRIC_LABELS.get(metric, f"{metric} [{unit}]" if unit else metric)
