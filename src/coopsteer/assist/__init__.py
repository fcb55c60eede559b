"""The lane-keeping assist: Eq. 11 torque, Eq. 12 gain, Eqs. 13-14 target switch, Eq. 15 TLC.

The assist's parameter record ``p.assist`` and state record ``s.assist`` are declared here;
:func:`assist_params` computes the parameters from the assist settings.
"""

from __future__ import annotations

from coopsteer.assist.gain import GAIN_FORMS, gain
from coopsteer.codes import Condition
from coopsteer.model.lag import decay_factor
from coopsteer.records import record_dtype

#: The assist's parameter record ``p.assist``.
PARAMS = (
    ("condition", "i8", "-", "which assist runs (coopsteer.codes.Condition)"),
    ("literal", "i8", "-", "1: Eq. 12 as printed, 0: the smooth reading"),
    ("k0_nm_per_m", "f8", "N*m/m", "K0 of Eq. 12"),
    ("a", "f8", "s/(N*m^2)", "sigmoid slope of Eq. 12"),
    ("b", "f8", "N*m^2/s", "sigmoid offset of Eq. 12"),
    ("lag_factor", "f8", "-", "exp(-dt / T) of the Eq. 11 lag"),
    ("preview_m", "f8", "m", "preview distance L = V t_p of Eq. 11"),
    ("delta_sq", "f8", "-", "delta^2 of Eq. 13"),
    ("tlc_threshold_s", "f8", "s", "TLC switch threshold of Eq. 15"),
    ("max_torque_nm", "f8", "N*m", "saturation of tau_das"),
)
#: The assist's state record ``s.assist``.
STATE = (
    ("K", "f8", "N*m/m", "gain K(w_das), Eq. 12; 0 for no assist"),
    ("target_lane", "i8", "-", "the lane the assist keeps (0 = travel lane)"),
    ("latched", "i8", "-", "1 once the target moved in this State II episode (Eq. 14)"),
    ("y_d", "f8", "m", "target lane centre (for no assist: centre of the lane the CG is in)"),
    ("e", "f8", "m", "lateral error y_d - y"),
    ("tau_das", "f8", "N*m", "the torque commanded now, held over the next step (Eq. 11)"),
)
PARAMS_DTYPE = record_dtype(PARAMS)
STATE_DTYPE = record_dtype(STATE)


def assist_params(asst, speed_mps: float, dt_s: float) -> dict[str, float]:
    """The values of ``p.assist`` from the assist settings, the speed [m/s] and the step [s]."""
    return dict(
        condition=Condition.from_key(asst.condition),
        literal=GAIN_FORMS[asst.gain_form],
        k0_nm_per_m=asst.k0_nm_per_m,
        a=asst.a,
        b=asst.b,
        lag_factor=decay_factor(dt_s, asst.lag_s),
        preview_m=speed_mps * asst.preview_time_s,
        delta_sq=asst.delta_sq,
        tlc_threshold_s=asst.tlc_threshold_s,
        max_torque_nm=asst.max_torque_nm,
    )


__all__ = ["PARAMS", "STATE", "assist_params", "gain"]
