"""Per-trial evaluation metrics: the paper's five (Section 5.2, Eqs. 16–17, Table 2) and a few beyond it.

Every metric is computed on the regions of :func:`~coopsteer.analysis.segment.segment`; integrals over time
use the rectangle rule on the uniform sample grid (each sample weighs ``dt``), pooled over all regions of a
kind, so a region's weight is its duration. Definitions, units and the reasons for every default are in
``docs/metrics.md``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field

from coopsteer.codes import Status

from ._validate import LaneGeometry, MetricsError, lane_geometry, read_log
from .segment import Segmentation, SegmentParams, segment_arrays
from .signal import derivative, gap_reversals, lowpass, sign_changes, stationary_points

_DEG = np.pi / 180.0

#: The metrics of the paper's Table 2, in its order.
PAPER_METRICS: tuple[str, ...] = ("rms_e", "rms_tau_c", "max_abs_tau_c", "srr", "max_abs_theta")

#: Unit of every metric, in output column order. All SI except ``max_abs_theta`` (degrees, as in Table 2).
METRIC_UNITS: dict[str, str] = {
    "rms_e": "m",
    "rms_tau_c": "N*m",
    "max_abs_tau_c": "N*m",
    "srr": "1/s",
    "max_abs_theta": "deg",
    "srr_gap": "1/s",
    "tau_das_peak_rate": "N*m/s",
    "tau_das_peak_jerk": "N*m/s^2",
    "time_in_state_ii_per_lc": "s",
    "opposing_work": "N*m^2",
    "lc_duration": "s",
    "n_lane_changes": "-",
    "false_target_switches": "-",
    "target_followed": "-",
    "min_tlc": "s",
    "n_marker_excursions": "-",
    "conflict_share": "-",
    "assist_negative_work": "N*m^2",
    "sdlp": "m",
}

#: The conflict metrics of the second table (``conflict.csv``), in its order.
CONFLICT_METRICS: tuple[str, ...] = (
    "conflict_share",
    "assist_negative_work",
    "sdlp",
    "min_tlc",
    "target_followed",
)

#: Columns every trial must have (finite); the others are optional and give NaN metrics when absent.
REQUIRED_COLUMNS: tuple[str, ...] = ("t", "y", "theta", "tau_c")
OPTIONAL_COLUMNS: tuple[str, ...] = ("tau_das", "ydot", "state", "y_d", "tlc")

#: Per-trial descriptors copied to the output when constant within a trial.
CARRIED_COLUMNS: tuple[str, ...] = ("scenario", "condition", "participant")


class MetricParams(BaseModel):
    """Settings of the metrics; the segmentation's are nested in ``segment``. Units are in the names."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    segment: SegmentParams = Field(default_factory=SegmentParams)
    srr_hysteresis_rad_s: float = Field(
        1.0 * _DEG,
        ge=0.0,
        description="half-width of the dead band on "
        "the filtered theta_dot for the paper's SRR (1 deg/s) [rad/s]",
    )
    gap_rad: float = Field(
        3.0 * _DEG,
        gt=0.0,
        description="gap theta_min of the J2944 / Markkula & Engstroem reversal count (3 deg) [rad]",
    )
    gap_cutoff_hz: float = Field(0.6, gt=0.0, description="low-pass cut-off for the gap method [Hz]")
    gap_filter_order: int = Field(2, ge=1, le=8, description="Butterworth order for the gap method")
    tau_das_cutoff_hz: float = Field(
        5.0, gt=0.0, description="low-pass cut-off on tau_das before the jerk is taken [Hz]"
    )
    conflict_floor_nm: float = Field(
        0.1,
        ge=0.0,
        description="both |tau_c| and |tau_das| above this for a sample to count as a conflict [N*m]",
    )
    target_horizon_s: float = Field(
        8.0,
        gt=0.0,
        description="time within which the CG must enter a newly "
        "targeted lane for the switch not to count as false [s]",
    )


def _resolve(params: MetricParams | SegmentParams | None) -> MetricParams:
    if params is None:
        return MetricParams()
    if isinstance(params, MetricParams):
        return params
    if isinstance(params, SegmentParams):
        return MetricParams(segment=params)
    raise MetricsError(f"params must be a MetricParams or SegmentParams, got {type(params).__name__}")


def _usable(cols: dict[str, np.ndarray], name: str) -> np.ndarray | None:
    """An optional column, or None when it is absent or has any NaN (never a silently partial metric)."""
    a = cols.get(name)
    if a is None or np.isnan(a).any():
        return None
    return a


def _lc_bounds(seg: Segmentation) -> list[tuple[int, int]]:
    return [(s.i_start, s.i_stop) for s in seg.lane_changes]


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else float("nan")


def rms_lateral_error(y: np.ndarray, seg: Segmentation, geom: LaneGeometry) -> float:
    """RMS(e), Eq. 16, pooled over all straight regions [m].

    ``e`` is the CG's lateral distance from the travel-lane centre (straight regions are travel-lane
    samples by construction, so this is the centre of the lane the CG is in — including the samples of a
    marker excursion that did not reach the next lane). NaN without straight samples.
    """
    return _rms(geom.sign * y[seg.straight])


def srr_sign_changes(seg: Segmentation, band_rad_s: float) -> float:
    """Paper's SRR [1/s]: hysteresis sign changes of the filtered θ̇ per second of lane-change region.

    Counted per lane-change region (a reversal never spans two regions) and divided by the pooled duration
    of the regions. NaN without lane changes.
    """
    bounds = _lc_bounds(seg)
    if not bounds:
        return float("nan")
    count = sum(sign_changes(seg.theta_dot_f[a:b], band_rad_s) for a, b in bounds)
    return count / (sum(b - a for a, b in bounds) * seg.dt)


def srr_gap(theta: np.ndarray, seg: Segmentation, p: MetricParams) -> float:
    """Gap-method reversal rate [1/s] (Markkula & Engström 2006; SAE J2944) in lane-change regions.

    The wheel angle is low-passed (zero phase, ``gap_cutoff_hz``) over the whole trial; in each lane-change
    region the reversals larger than ``gap_rad`` are counted through the region's stationary points followed
    by its last sample (the region ends on a settled wheel, so the final swing into the settled angle counts;
    the first swing out of the settled angle at the start is the initiation, not a reversal). NaN without
    lane changes.
    """
    bounds = _lc_bounds(seg)
    if not bounds:
        return float("nan")
    th = lowpass(theta, 1.0 / seg.dt, p.gap_cutoff_hz, p.gap_filter_order)
    sp = stationary_points(th)
    count = 0
    for a, b in bounds:
        idx = np.unique(np.append(sp[(sp >= a) & (sp < b)], b - 1))
        count += gap_reversals(th[idx], p.gap_rad)
    return count / (sum(b - a for a, b in bounds) * seg.dt)


def tau_das_smoothness(
    tau_das: np.ndarray | None, seg: Segmentation, cutoff_hz: float
) -> tuple[float, float]:
    """Peak |dτ_das/dt| [N·m/s] of the raw signal and peak |d²τ_das/dt²| [N·m/s²] of the low-passed one.

    Both in lane-change regions. τ_das is the output of the first-order lag of Eq. 11, so its first
    derivative is bounded and rate independent; its second derivative has impulses where the rate jumps
    (a target-lane switch), hence the low-pass before the jerk. NaN without τ_das or lane changes.
    """
    lc = seg.lane_change
    if tau_das is None or not lc.any():
        return float("nan"), float("nan")
    rate = derivative(tau_das, seg.dt)
    jerk = derivative(derivative(lowpass(tau_das, 1.0 / seg.dt, cutoff_hz), seg.dt), seg.dt)
    return _max_abs(rate[lc]), _max_abs(jerk[lc])


def target_lane(y_d: np.ndarray, geom: LaneGeometry) -> np.ndarray:
    """Index of the lane whose centre is nearest to ``y_d`` [m]: 0 travel lane, 1 overtaking lane."""
    return np.round(geom.sign * y_d / geom.lane_width_m)


def false_target_switches(
    y: np.ndarray, y_d: np.ndarray | None, dt: float, geom: LaneGeometry, horizon_s: float
) -> float:
    """Target-lane switches not followed by the CG entering that lane within ``horizon_s`` [count].

    A switch is a change of the lane whose centre is nearest to ``y_d`` (so a smooth target trajectory
    between lanes switches once). The CG has entered the lane when it is within half a lane width of the
    lane's centre at some sample in ``[switch, switch + horizon_s]``. Switches whose horizon runs past the
    end of the log and are not (yet) followed by an entry are censored and not counted. NaN without ``y_d``.
    """
    if y_d is None:
        return float("nan")
    w = geom.lane_width_m
    q, target = geom.sign * y, target_lane(y_d, geom)
    horizon = int(round(horizon_s / dt))
    count = 0
    for k in np.flatnonzero(target[1:] != target[:-1]) + 1:
        window = q[k : k + horizon + 1]
        entered = bool(np.any(np.abs(window - target[k] * w) < 0.5 * w))
        if not entered and k + horizon < q.size:
            count += 1
    return float(count)


def target_followed(y_d: np.ndarray | None, seg: Segmentation, geom: LaneGeometry) -> float:
    """Share of the lane changes in which the assist's target moved with the driver [-].

    A lane change is followed when the target lane — the lane whose centre is nearest to ``y_d``,
    as for :func:`false_target_switches` — is the lane left at the first sample of its region and
    the lane entered at the last. This is the paper's claim for the gain-tuned system, that the
    target follows the driver into the other lane (Eqs. 13-14), as a number. NaN without ``y_d``
    or without lane changes.
    """
    if y_d is None or not seg.lane_changes:
        return float("nan")
    target = target_lane(y_d, geom)
    entered = {"travel": 0, "overtaking": 1}
    followed = [
        target[lc.i_start] == 1 - entered[lc.to_lane] and target[lc.i_stop - 1] == entered[lc.to_lane]
        for lc in seg.lane_changes
    ]
    return float(np.mean(followed))


def conflict_share(tau_c: np.ndarray, tau_das: np.ndarray | None, floor_nm: float) -> float:
    """Share of the trial's time in which driver and assist push against each other [-].

    A sample is in conflict when ``tau_c * tau_das < 0`` and both ``|tau_c|`` and ``|tau_das|``
    exceed ``floor_nm`` [N*m] (so sensor noise around zero is no conflict). NaN without ``tau_das``.
    """
    if tau_das is None:
        return float("nan")
    opposed = (tau_c * tau_das < 0.0) & (np.abs(tau_c) > floor_nm) & (np.abs(tau_das) > floor_nm)
    return float(np.mean(opposed))


def assist_negative_work(tau_das: np.ndarray | None, ydot: np.ndarray | None, dt: float) -> float:
    """The assist's negative pseudo-work over the trial, sum of min(0, tau_das ydot) dt [N*m^2] (<= 0).

    ``tau_das * ydot`` is the assist's pseudo-power (Eq. 8's integrand); its negative part is the
    assist braking the lateral motion the vehicle makes. NaN without ``tau_das`` or ``ydot``.
    """
    if tau_das is None or ydot is None:
        return float("nan")
    return float(np.sum(np.minimum(0.0, tau_das * ydot)) * dt)


def sdlp(y: np.ndarray, seg: Segmentation, geom: LaneGeometry) -> float:
    """SDLP: sample standard deviation (ddof 1) of the lateral position in straight regions [m]."""
    y_straight = geom.sign * y[seg.straight]
    return float(np.std(y_straight, ddof=1)) if y_straight.size > 1 else float("nan")


def _per_lane_change(total: float, n_lc: int) -> float:
    return total / n_lc if n_lc else float("nan")


def _extras(cols: dict[str, np.ndarray], seg: Segmentation, geom: LaneGeometry, p: MetricParams) -> dict:
    lc, dt, n_lc = seg.lane_change, seg.dt, len(seg.lane_changes)
    tau_das, ydot, state = _usable(cols, "tau_das"), _usable(cols, "ydot"), _usable(cols, "state")
    tlc = _usable(cols, "tlc")
    rate, jerk = tau_das_smoothness(tau_das, seg, p.tau_das_cutoff_hz)
    opposing = float("nan")
    if tau_das is not None and ydot is not None:
        opposing = _per_lane_change(float(np.sum(np.maximum(0.0, -tau_das[lc] * ydot[lc])) * dt), n_lc)
    in_ii = float("nan")
    if state is not None:
        in_ii = _per_lane_change(float(np.sum(state[lc] == Status.II)) * dt, n_lc)
    straight_tlc = tlc[seg.straight] if tlc is not None else np.empty(0)
    durations = [s.duration_s for s in seg.lane_changes]
    return {
        "srr_gap": srr_gap(cols["theta"], seg, p),
        "tau_das_peak_rate": rate,
        "tau_das_peak_jerk": jerk,
        "time_in_state_ii_per_lc": in_ii,
        "opposing_work": opposing,
        "lc_duration": float(np.mean(durations)) if durations else float("nan"),
        "n_lane_changes": n_lc,
        "false_target_switches": false_target_switches(
            cols["y"], _usable(cols, "y_d"), dt, geom, p.target_horizon_s
        ),
        "target_followed": target_followed(_usable(cols, "y_d"), seg, geom),
        "min_tlc": float(np.min(straight_tlc)) if straight_tlc.size else float("nan"),
        "n_marker_excursions": len(seg.excursions),
        "conflict_share": conflict_share(cols["tau_c"], tau_das, p.conflict_floor_nm),
        "assist_negative_work": assist_negative_work(tau_das, ydot, dt),
        "sdlp": sdlp(cols["y"], seg, geom),
    }


def trial_metrics(frame: pd.DataFrame, geom: LaneGeometry, params: MetricParams) -> dict[str, float]:
    """All metrics of one trial, as a dict in :data:`METRIC_UNITS` order (see :func:`metrics`)."""
    cols, dt = read_log(frame, REQUIRED_COLUMNS, OPTIONAL_COLUMNS)
    return array_metrics(cols, dt, geom, params)


def array_metrics(
    cols: dict[str, np.ndarray], dt: float, geom: LaneGeometry, params: MetricParams
) -> dict[str, float]:
    """:func:`trial_metrics` on checked float64 arrays by column name and the sample step ``dt`` [s].

    For callers whose arrays are valid by construction (the simulator's logs, scored in memory);
    anything else goes through :func:`trial_metrics`, which checks the log first.
    """
    seg = segment_arrays(cols["t"], cols["y"], cols["theta"], dt, geom, params.segment)
    lc = seg.lane_change
    row = {
        "rms_e": rms_lateral_error(cols["y"], seg, geom),
        "rms_tau_c": _rms(cols["tau_c"][lc]),
        "max_abs_tau_c": _max_abs(cols["tau_c"][lc]),
        "srr": srr_sign_changes(seg, params.srr_hysteresis_rad_s),
        "max_abs_theta": float(np.rad2deg(_max_abs(cols["theta"][lc]))),
    }
    row.update(_extras(cols, seg, geom, params))
    return {name: row[name] for name in METRIC_UNITS}


def _carried(group: pd.DataFrame) -> dict:
    out = {}
    for name in CARRIED_COLUMNS:
        if name in group.columns and group[name].nunique(dropna=False) == 1:
            out[name] = group[name].iloc[0]
    return out


def metrics(
    frame: pd.DataFrame,
    *,
    lane_width_m: float = 3.0,
    traffic_side: str = "left",
    params: MetricParams | SegmentParams | None = None,
) -> pd.DataFrame:
    """Evaluation metrics per trial (paper Section 5.2, Eqs. 16–17, Table 2, and extras).

    Parameters
    ----------
    frame : pandas.DataFrame
        Log rows (:data:`coopsteer.sim.log.COLUMNS`), uniformly sampled at any rate. Required columns
        ``t`` [s], ``y`` [m], ``theta`` [rad], ``tau_c`` [N·m]; optional ``tau_das`` [N·m], ``ydot``
        [m/s], ``state`` (1–4), ``y_d`` [m], ``tlc`` [s] — metrics needing an absent (or partly NaN)
        optional column are NaN. With a ``trial`` column, each trial is analysed on its own rows.
    lane_width_m : float
        Lane width [m].
    traffic_side : {"left", "right"}
        "left" (the paper): overtaking lane at y = -lane_width_m; "right" mirrors it.
    params : MetricParams or SegmentParams, optional
        Thresholds (a SegmentParams sets the segmentation only); defaults in ``docs/metrics.md``.

    Returns
    -------
    pandas.DataFrame
        One row per trial: ``trial`` (when the input has it), ``scenario``/``condition``/``participant``
        (when present and constant within the trial), then the metrics of :data:`METRIC_UNITS` in that
        order — ``rms_e`` [m] (Eq. 16, straight regions), ``rms_tau_c`` [N·m] (Eq. 17), ``max_abs_tau_c``
        [N·m], ``srr`` [1/s], ``max_abs_theta`` [deg] (lane-change regions), and the extras.

    Raises
    ------
    MetricsError
        A required column missing or non-finite, time not strictly increasing or not uniform (1 %),
        fewer than two rows, or bad arguments; the message names the trial, column and row.
    """
    p = _resolve(params)
    geom = lane_geometry(lane_width_m, traffic_side)
    if not isinstance(frame, pd.DataFrame):
        raise MetricsError(f"expected a pandas DataFrame of log rows, got {type(frame).__name__}")
    if "trial" not in frame.columns:
        return pd.DataFrame([trial_metrics(frame, geom, p)], columns=list(METRIC_UNITS))
    missing = frame["trial"].isna().to_numpy()
    if missing.any():
        raise MetricsError(
            f"column 'trial' is empty at row {frame.index[int(np.argmax(missing))]!r}; "
            "give every row its trial id"
        )
    rows = []
    for key, group in frame.groupby("trial", sort=False):
        try:
            values = trial_metrics(group, geom, p)
        except MetricsError as exc:
            raise MetricsError(f"trial {key!r}: {exc}") from None
        rows.append({"trial": key, **_carried(group), **values})
    carried = [c for c in CARRIED_COLUMNS if any(c in r for r in rows)]
    return pd.DataFrame(rows, columns=["trial", *carried, *METRIC_UNITS])
