"""Cooperative status between driver and assist: pseudo-power, pseudo-work, Table 1."""

from coopsteer.estimation.cooperative import StatusEstimate, estimate_status

__all__ = ["StatusEstimate", "estimate_status"]
