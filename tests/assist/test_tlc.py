"""The time-to-line-crossing baseline, Eq. 15."""

import math

import pytest

from coopsteer.assist.tlc import approaching_marker, time_to_line_crossing, tlc_switch
from coopsteer.model.road import side_sign

W = 3.0
THRESHOLD = 1.5
LEFT, RIGHT = side_sign("left"), side_sign("right")


def test_tlc_formula():
    assert time_to_line_crossing(-1.0, -0.5, -1.5) == pytest.approx(1.0)
    assert time_to_line_crossing(0.0, -1.5, -1.5) == pytest.approx(1.0)
    assert time_to_line_crossing(-2.5, 0.25, -1.5) == pytest.approx(4.0)
    assert time_to_line_crossing(1.0, 0.2, 1.5) == pytest.approx(2.5)


def test_tlc_is_inf_when_not_approaching():
    assert time_to_line_crossing(-1.0, 0.5, -1.5) == math.inf  # moving away
    assert time_to_line_crossing(-1.0, 0.0, -1.5) == math.inf  # not moving
    assert time_to_line_crossing(-2.0, -0.5, -1.5) == math.inf  # already past it, moving on
    assert time_to_line_crossing(-1.5, -0.5, -1.5) == math.inf  # on the marker


def test_approaching_marker_left_hand_traffic():
    # travel lane, drifting right towards the marker at -1.5 m; beyond it the overtaking lane
    tlc, beyond = approaching_marker(-1.0, -0.5, W, LEFT, 2)
    assert tlc == pytest.approx(1.0) and beyond == 1
    # overtaking lane, drifting back left
    tlc, beyond = approaching_marker(-2.0, 0.5, W, LEFT, 2)
    assert tlc == pytest.approx(1.0) and beyond == 0
    # road edges: no lane beyond
    assert approaching_marker(0.5, 0.5, W, LEFT, 2) == (math.inf, -1)
    assert approaching_marker(-3.5, -0.5, W, LEFT, 2) == (math.inf, -1)
    # not moving
    assert approaching_marker(-1.0, 0.0, W, LEFT, 2) == (math.inf, -1)


def test_approaching_marker_more_lanes():
    tlc, beyond = approaching_marker(-3.5, -0.5, W, LEFT, 3)
    assert tlc == pytest.approx(2.0) and beyond == 2


def test_approaching_marker_mirrored():
    tlc, beyond = approaching_marker(1.0, 0.5, W, RIGHT, 2)
    assert tlc == pytest.approx(1.0) and beyond == 1
    tlc, beyond = approaching_marker(2.0, -0.5, W, RIGHT, 2)
    assert tlc == pytest.approx(1.0) and beyond == 0
    assert approaching_marker(-0.5, -0.5, W, RIGHT, 2) == (math.inf, -1)
    assert approaching_marker(3.5, 0.5, W, RIGHT, 2) == (math.inf, -1)


def test_switch_only_below_the_threshold():
    assert tlc_switch(0, 1.0, 1, THRESHOLD) == 1
    assert tlc_switch(0, 1.6, 1, THRESHOLD) == 0
    assert tlc_switch(0, THRESHOLD, 1, THRESHOLD) == 0  # strict: 0 < TLC < threshold
    assert tlc_switch(0, 0.0, 1, THRESHOLD) == 0
    assert tlc_switch(0, -0.5, 1, THRESHOLD) == 0
    assert tlc_switch(0, math.inf, 1, THRESHOLD) == 0


def test_switch_needs_a_lane_beyond():
    assert tlc_switch(0, 0.5, -1, THRESHOLD) == 0
    assert tlc_switch(1, 0.5, -1, THRESHOLD) == 1


def test_switch_is_idempotent():
    target = tlc_switch(0, 1.0, 1, THRESHOLD)
    assert tlc_switch(target, 0.9, 1, THRESHOLD) == 1
    assert tlc_switch(tlc_switch(target, 0.8, 1, THRESHOLD), 0.7, 1, THRESHOLD) == 1


def drive_across(y0, y1, ydot, side, target, dt=0.01, n_lanes=2):
    """Move the CG at constant ``ydot`` from ``y0`` to ``y1``; return the target history."""
    y = y0
    history = [target]
    for _ in range(int(round(abs(y1 - y0) / abs(ydot) / dt))):
        tlc, beyond = approaching_marker(y, ydot, W, side, n_lanes)
        target = tlc_switch(target, tlc, beyond, THRESHOLD)
        history.append(target)
        y += ydot * dt
    return history


def changes(history):
    return sum(a != b for a, b in zip(history, history[1:], strict=False))


@pytest.mark.parametrize(("side", "sign"), [(LEFT, -1.0), (RIGHT, 1.0)])
def test_once_per_crossing(side, sign):
    # over to the overtaking lane: one switch, made before the marker is reached
    out = drive_across(0.0, sign * 3.0, sign * 0.5, side, 0)
    assert changes(out) == 1 and out[-1] == 1
    first = out.index(1) - 1  # the step index of the switch
    y_at_switch = first * 0.01 * sign * 0.5
    assert abs(y_at_switch) == pytest.approx(1.5 - THRESHOLD * 0.5, abs=0.01)
    # and back: again exactly one switch
    back = drive_across(sign * 3.0, 0.0, -sign * 0.5, side, 1)
    assert changes(back) == 1 and back[-1] == 0


def test_slow_drift_does_not_switch():
    # 0.1 m/s from the centre: TLC 15 s at the start, below 1.5 s only from -1.35 m
    out = drive_across(0.0, -1.3, -0.1, LEFT, 0)
    assert changes(out) == 0
