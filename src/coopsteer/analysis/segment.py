"""Segmentation of a trial into lane-change and straight regions (paper Section 5.2, "Evaluation Method").

The paper: *"A lane-changing region begins when steering angle and lateral position changes occur and ends
when the lateral position is switched to the next lane and the velocity of the steering angle converges to
almost zero"*; a straight region is *"any region in the left lane that excludes lane-changing regions"*, and
the lane keeping in the overtaking lane is not analysed. The paper gives no thresholds; ours are the fields
of :class:`SegmentParams`, explained in ``docs/metrics.md``.

Algorithm (internal lateral coordinate ``q``: travel-lane centre 0, overtaking-lane centre ``w``, marker
``w/2``, for either traffic side — see :class:`~coopsteer.analysis._validate.LaneGeometry`):

1. **Lane with hysteresis.** The CG is in the overtaking lane once ``q > w/2 + lane_entry_m`` and back in
   the travel lane once ``q < w/2 - lane_entry_m``; in between it keeps its last lane. Each switch is a
   lane change; a marker crossing that returns before reaching ``lane_entry_m`` beyond the marker (lane
   wander touching the line, an aborted change) is an *excursion*: no lane change, the samples stay in
   their lane (beyond the marker they count as lane-keeping error of the travel lane).
2. **Crossing.** The lane change's crossing is the last CG crossing of the marker before the switch.
3. **Start.** Going back from the crossing (at most ``max_lead_s``, never before the previous region's
   end), the manoeuvre is the contiguous run of samples in which the CG moves towards the new lane faster
   than ``ydot_start_m_s`` (the lateral position is changing), or the filtered wheel angle is more than
   ``theta_band_rad`` from its settled value towards the new lane (the steering has changed). The lateral
   test is on the speed, not on the offset from the lane centre: a driver who keeps an offset towards the
   marker, or starts from the far side of the lane, would otherwise start the lane change seconds early or
   late. The start is then moved back to where the steering movement began: the last sample before the
   run at which the angle was not both deviated towards the new lane and still turning that way (faster
   than a tenth of ``theta_dot_settle_rad_s``).
4. **End.** From the switch on (at most ``max_settle_s``, never past the next marker crossing), the first
   sample from which the wheel stays settled for ``settle_hold_s``: ``|θ̇| < theta_dot_settle_rad_s`` and
   (with ``settle_angle``) the angle within ``theta_band_rad`` of its settled value. If no such hold is
   found, the region ends at the first sample that meets the criterion without the hold, or else at the
   search limit, and is marked ``settled=False``.
5. **Straight regions** are the travel-lane samples outside lane-change regions; overtaking-lane samples
   outside them are reported as ``"overtaking"`` segments and not analysed.

The wheel angle and the lateral position are low-passed with a zero-phase Butterworth filter
(``filter_cutoff_hz``) and differentiated; the wheel's settled value is the median of the filtered angle
over the trial (on a straight road, the angle of straight driving, including any sensor offset).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field

from ._validate import LaneGeometry, MetricsError, lane_geometry, read_log
from .signal import derivative, lowpass, runs

Kind = Literal["lane_change", "straight", "overtaking"]

_DEG = np.pi / 180.0

#: A wheel turning faster than this fraction of the settle rate counts as moving when the start is refined.
_ONSET_FRACTION = 0.1


class SegmentParams(BaseModel):
    """Thresholds of the lane-change / straight segmentation (all SI, units in the names).

    Defaults and the reasons for them are in ``docs/metrics.md``.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    ydot_start_m_s: float = Field(
        0.2,
        gt=0.0,
        description="lateral CG speed towards the new lane above "
        "which the lateral position counts as changing [m/s]",
    )
    theta_band_rad: float = Field(
        2.0 * _DEG,
        gt=0.0,
        description="wheel-angle deviation from its settled "
        "value beyond which the wheel is steering (2 deg) [rad]",
    )
    theta_dot_settle_rad_s: float = Field(
        3.0 * _DEG,
        gt=0.0,
        description="|theta_dot| below which the wheel counts as settled (3 deg/s) [rad/s]",
    )
    settle_hold_s: float = Field(
        0.5, gt=0.0, description="time the wheel must stay settled to end a lane change [s]"
    )
    settle_angle: bool = Field(
        True,
        description="also require the angle within theta_band_rad of its settled value to end a lane change",
    )
    lane_entry_m: float = Field(
        0.75,
        gt=0.0,
        description="distance beyond the marker the CG must reach to be in the next lane (hysteresis) [m]",
    )
    max_lead_s: float = Field(
        10.0, gt=0.0, description="longest search back from the marker crossing for the start [s]"
    )
    max_settle_s: float = Field(
        10.0, gt=0.0, description="longest search forward from the lane entry for the end [s]"
    )
    filter_cutoff_hz: float = Field(
        2.0, gt=0.0, description="cut-off of the zero-phase Butterworth low-pass on the wheel angle [Hz]"
    )
    filter_order: int = Field(2, ge=1, le=8, description="order of the Butterworth design")


@dataclass(frozen=True)
class Segment:
    """One region of a trial, samples ``[i_start, i_stop)``, times ``[t_start, t_end)`` [s].

    ``direction`` is the lateral direction of a lane change in the road frame (ISO 8855: +1 to the left,
    towards +y; -1 to the right), 0 for other kinds. ``t_cross`` is the CG's marker crossing [s] (NaN for
    other kinds); ``settled`` is False when a lane change's end was not found by the held settle criterion
    (see the module docstring, step 4).
    """

    kind: Kind
    t_start: float
    t_end: float
    i_start: int
    i_stop: int
    direction: int = 0
    t_cross: float = float("nan")
    to_lane: Literal["travel", "overtaking"] | None = None
    settled: bool = True

    @property
    def duration_s(self) -> float:
        """``t_end - t_start`` [s]."""
        return self.t_end - self.t_start


@dataclass(frozen=True, eq=False)
class Segmentation:
    """Result of :func:`segment`: the segments in time order and per-sample masks.

    Attributes
    ----------
    segments : tuple of Segment
        Lane-change, straight and overtaking regions in time order (together they cover every sample).
    lane_change, straight : numpy.ndarray of bool
        Samples in lane-change regions / in straight (travel-lane, analysed) regions.
    lane : numpy.ndarray of int8
        Lane of the CG with hysteresis: 0 travel, 1 overtaking.
    excursions : tuple of float
        Times [s] of marker crossings that are not part of a lane change.
    dt : float
        Sample step [s].
    theta_f, theta_dot_f : numpy.ndarray
        Low-passed wheel angle [rad] and its derivative [rad/s], road frame.
    """

    segments: tuple[Segment, ...]
    lane_change: np.ndarray
    straight: np.ndarray
    lane: np.ndarray
    excursions: tuple[float, ...]
    dt: float
    theta_f: np.ndarray = field(repr=False)
    theta_dot_f: np.ndarray = field(repr=False)

    @property
    def lane_changes(self) -> tuple[Segment, ...]:
        """The lane-change regions."""
        return tuple(s for s in self.segments if s.kind == "lane_change")

    @property
    def straights(self) -> tuple[Segment, ...]:
        """The straight (analysed travel-lane) regions."""
        return tuple(s for s in self.segments if s.kind == "straight")

    def to_pandas(self) -> pd.DataFrame:
        """The segments as a table, one row each."""
        cols = ["kind", "t_start", "t_end", "i_start", "i_stop", "direction", "t_cross", "to_lane", "settled"]
        return pd.DataFrame([{c: getattr(s, c) for c in cols} for s in self.segments], columns=cols)

    def plot(self, ax, **kwargs):
        """Shade the segments on a matplotlib axes; see :func:`shade_segments`."""
        return shade_segments(ax, self, **kwargs)


def lane_with_hysteresis(q: np.ndarray, lane_width_m: float, entry_m: float) -> np.ndarray:
    """Lane of the CG (0 travel, 1 overtaking) with a hysteresis of ``entry_m`` about the marker.

    Parameters
    ----------
    q : numpy.ndarray
        Internal lateral position [m] (travel centre 0, overtaking centre ``lane_width_m``).
    lane_width_m, entry_m : float
        Lane width and the distance beyond the marker that makes a lane switch [m].
    """
    marker = 0.5 * lane_width_m
    state = np.where(q > marker + entry_m, 1, np.where(q < marker - entry_m, 0, -1)).astype(np.int8)
    known = state >= 0
    idx = np.where(known, np.arange(q.size), -1)
    np.maximum.accumulate(idx, out=idx)
    lane = np.where(idx >= 0, state[np.maximum(idx, 0)], (q > marker).astype(np.int8))
    return lane.astype(np.int8)


def _settled_from(quiet: np.ndarray, hold: int) -> np.ndarray:
    """True at k when ``quiet[k:k+hold]`` is all True (False where the window runs past the end)."""
    n = quiet.size
    loud = np.concatenate(([0], np.cumsum(~quiet)))
    ok = np.zeros(n, dtype=bool)
    if hold <= n:
        ok[: n - hold + 1] = (loud[hold:] - loud[: n - hold + 1]) == 0
    return ok


@dataclass(frozen=True)
class _Signals:
    """Internal-frame signals a lane-change search needs."""

    q: np.ndarray
    qd: np.ndarray
    th: np.ndarray
    thd: np.ndarray
    th_ref: float
    quiet: np.ndarray
    settled_from: np.ndarray
    crossings: np.ndarray


def _start(sig: _Signals, ic: int, lo: int, d: int, p: SegmentParams) -> int:
    """Start index of a lane change whose marker crossing is sample ``ic`` (search no earlier than ``lo``)."""
    dev = d * (sig.th[lo : ic + 1] - sig.th_ref)
    active = (d * sig.qd[lo : ic + 1] > p.ydot_start_m_s) | (dev > p.theta_band_rad)
    active[-1] = True  # the run always holds the crossing
    quiet = np.flatnonzero(~active)
    r0 = lo + (int(quiet[-1]) + 1 if quiet.size else 0)
    turning = d * sig.thd[lo:r0] > _ONSET_FRACTION * p.theta_dot_settle_rad_s
    moving = (dev[: r0 - lo] > 0.0) & turning
    still = np.flatnonzero(~moving)
    return lo + (int(still[-1]) + 1 if still.size else 0)


def _end(sig: _Signals, ie: int, limit: int) -> tuple[int, bool]:
    """End index (exclusive) of a lane change entered at ``ie``, and whether the wheel settled in time."""
    later = sig.crossings[sig.crossings > ie]
    hi = min(limit, int(later[0]) if later.size else sig.q.size)
    found = np.flatnonzero(sig.settled_from[ie:hi])
    if found.size:
        return ie + int(found[0]), True
    calm = np.flatnonzero(sig.quiet[ie:hi])
    return (ie + int(calm[0]) if calm.size else hi), False


def _crossing_time(t: np.ndarray, q: np.ndarray, i: int, marker: float, dt: float) -> float:
    """Time [s] at which ``q`` crosses ``marker`` between samples ``i - 1`` and ``i`` (linear in time)."""
    return float(t[i - 1] + (marker - q[i - 1]) / (q[i] - q[i - 1]) * dt)


def _lane_changes(
    t: np.ndarray, sig: _Signals, lane: np.ndarray, geom: LaneGeometry, dt: float, p: SegmentParams
) -> tuple[list[Segment], set[int]]:
    """Lane-change segments, and the indices of the marker crossings they use."""
    n = t.size
    marker = geom.marker_q_m
    lead = max(1, int(round(p.max_lead_s / dt)))
    settle = max(1, int(round(p.max_settle_s / dt)))
    out: list[Segment] = []
    used: set[int] = set()
    prev_stop = 0
    for ie in np.flatnonzero(lane[1:] != lane[:-1]) + 1:
        d = 1 if lane[ie] == 1 else -1
        k = int(np.searchsorted(sig.crossings, ie, side="right")) - 1
        if k < 0:  # cannot happen for a hysteresis switch, which needs a crossing; be safe
            continue
        ic = int(sig.crossings[k])
        used.add(ic)
        i0 = _start(sig, ic, max(prev_stop, ic - lead, 0), d, p)
        i1, settled = _end(sig, int(ie), int(ie) + settle)
        i1 = min(max(i1, ic + 1), n)
        out.append(
            Segment(
                kind="lane_change",
                t_start=float(t[i0]),
                t_end=_t_at(t, i1, dt),
                i_start=i0,
                i_stop=i1,
                direction=int(np.sign(d * geom.sign)),
                t_cross=_crossing_time(t, sig.q, ic, marker, dt),
                to_lane="overtaking" if d == 1 else "travel",
                settled=settled,
            )
        )
        prev_stop = i1
    return out, used


def _t_at(t: np.ndarray, i: int, dt: float) -> float:
    """Time of sample ``i``, extrapolated one step past the last sample."""
    return float(t[i]) if i < t.size else float(t[-1] + dt)


def _other_segments(t: np.ndarray, mask: np.ndarray, kind: Kind, dt: float) -> list[Segment]:
    return [
        Segment(kind=kind, t_start=float(t[a]), t_end=_t_at(t, int(b), dt), i_start=int(a), i_stop=int(b))
        for a, b in runs(mask)
    ]


def _signals(
    q: np.ndarray, th_q: np.ndarray, thd_q: np.ndarray, dt: float, geom: LaneGeometry, p: SegmentParams
) -> _Signals:
    """Internal-frame signals, the settle masks and the marker crossings of one trial."""
    th_ref = float(np.median(th_q))
    quiet = np.abs(thd_q) < p.theta_dot_settle_rad_s
    if p.settle_angle:
        quiet &= np.abs(th_q - th_ref) < p.theta_band_rad
    side = q > geom.marker_q_m
    crossings = np.flatnonzero(side[1:] != side[:-1]) + 1
    hold = max(1, int(round(p.settle_hold_s / dt)))
    qd = derivative(lowpass(q, 1.0 / dt, p.filter_cutoff_hz, p.filter_order), dt)
    return _Signals(q, qd, th_q, thd_q, th_ref, quiet, _settled_from(quiet, hold), crossings)


def check_entry(geom: LaneGeometry, params: SegmentParams) -> None:
    """Refuse a lane-entry hysteresis that reaches the lane centre (``lane_entry_m`` < w / 2).

    Parameters
    ----------
    geom : LaneGeometry
        Lane width and traffic side.
    params : SegmentParams
        The segmentation's thresholds.
    """
    if params.lane_entry_m >= geom.marker_q_m:
        raise MetricsError(
            f"SegmentParams.lane_entry_m ({params.lane_entry_m} m) must be smaller than half the lane width "
            f"({geom.marker_q_m} m)"
        )


def segment_arrays(
    t: np.ndarray, y: np.ndarray, theta: np.ndarray, dt: float, geom: LaneGeometry, params: SegmentParams
) -> Segmentation:
    """:func:`segment` on checked arrays: time [s], CG lateral position y [m], wheel angle θ [rad]."""
    check_entry(geom, params)
    q = geom.sign * y
    th_f = lowpass(theta, 1.0 / dt, params.filter_cutoff_hz, params.filter_order)
    thd_f = derivative(th_f, dt)
    sig = _signals(q, geom.sign * th_f, geom.sign * thd_f, dt, geom, params)
    lane = lane_with_hysteresis(q, geom.lane_width_m, params.lane_entry_m)
    changes, used = _lane_changes(t, sig, lane, geom, dt, params)
    lc = np.zeros(t.size, dtype=bool)
    for s in changes:
        lc[s.i_start : s.i_stop] = True
    straight = (lane == 0) & ~lc
    others = _other_segments(t, straight, "straight", dt)
    others += _other_segments(t, (lane == 1) & ~lc, "overtaking", dt)
    marker = geom.marker_q_m
    return Segmentation(
        segments=tuple(sorted(changes + others, key=lambda s: s.i_start)),
        lane_change=lc,
        straight=straight,
        lane=lane,
        excursions=tuple(_crossing_time(t, q, int(i), marker, dt) for i in sig.crossings if i not in used),
        dt=dt,
        theta_f=th_f,
        theta_dot_f=thd_f,
    )


def segment(
    frame: pd.DataFrame,
    *,
    lane_width_m: float = 3.0,
    traffic_side: str = "left",
    params: SegmentParams | None = None,
) -> Segmentation:
    """Split one trial into lane-change, straight and overtaking regions (paper Section 5.2).

    Parameters
    ----------
    frame : pandas.DataFrame
        One trial's log (:data:`coopsteer.sim.log.COLUMNS`); needs ``t`` [s], ``y`` [m] and
        ``theta`` [rad], uniformly sampled (any rate).
    lane_width_m : float
        Lane width [m]; the marker is half a lane from the travel-lane centre y = 0.
    traffic_side : {"left", "right"}
        "left" (Japan, the paper): overtaking lane at y = -lane_width_m; "right" mirrors it to +lane_width_m.
    params : SegmentParams, optional
        Thresholds; defaults as documented in ``docs/metrics.md``.

    Returns
    -------
    Segmentation
        Segments in time order, per-sample masks, marker excursions and the filtered wheel signals.

    Raises
    ------
    MetricsError
        Bad input (missing or non-finite columns, bad time base, several trials in one frame).
    """
    params = SegmentParams() if params is None else params
    if not isinstance(params, SegmentParams):
        raise MetricsError(f"params must be a SegmentParams, got {type(params).__name__}")
    geom = lane_geometry(lane_width_m, traffic_side)
    several = isinstance(frame, pd.DataFrame) and "trial" in frame.columns
    if several and frame["trial"].nunique(dropna=False) > 1:
        raise MetricsError(
            "segment() takes one trial but the frame holds several 'trial' values; "
            "select one (frame[frame.trial == k]) or use metrics(), which groups by trial"
        )
    cols, dt = read_log(frame, required=("t", "y", "theta"))
    return segment_arrays(cols["t"], cols["y"], cols["theta"], dt, geom, params)


_STYLE = {
    "lane_change": ("tab:orange", "lane change"),
    "straight": ("tab:green", "straight"),
    "overtaking": ("0.6", "overtaking lane"),
}


def shade_segments(
    ax,
    segments: Segmentation | Iterable[Segment],
    *,
    kinds: Iterable[Kind] = ("lane_change", "straight"),
    alpha: float = 0.15,
    colors: dict[str, str] | None = None,
    label: bool = True,
) -> list:
    """Shade segments as vertical spans on a matplotlib axes whose x axis is time [s].

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    segments : Segmentation or iterable of Segment
        What to shade.
    kinds : iterable of str
        Which kinds to shade (default lane changes and straight regions).
    alpha : float
        Opacity of the spans.
    colors : dict, optional
        Colour per kind, overriding the defaults (orange, green, grey).
    label : bool
        Label the first span of each kind, so ``ax.legend()`` lists them once.

    Returns
    -------
    list
        The created ``Polygon``/``Rectangle`` artists.
    """
    segs = segments.segments if isinstance(segments, Segmentation) else tuple(segments)
    wanted = set(kinds)
    labelled: set[str] = set()
    artists = []
    for s in segs:
        if s.kind not in wanted:
            continue
        color, name = _STYLE[s.kind]
        color = (colors or {}).get(s.kind, color)
        text = name if label and s.kind not in labelled else None
        labelled.add(s.kind)
        artists.append(ax.axvspan(s.t_start, s.t_end, color=color, alpha=alpha, lw=0, label=text))
    return artists
