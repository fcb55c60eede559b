"""The lane-keeping assist: Eq. 11 torque, Eq. 12 gain, Eqs. 13-14 target switch, Eq. 15 TLC."""

from coopsteer.assist.gain import gain

CONDITION_CODES = {"none": 0, "gain_tuned": 1, "tlc": 2}

__all__ = ["CONDITION_CODES", "gain"]
