"""Straight road of parallel lanes, both traffic sides."""

import pytest

from coopsteer.model.road import lane_center, lane_of, lane_toward, side_sign

W = 3.0
LEFT = side_sign("left")
RIGHT = side_sign("right")


def test_side_sign():
    assert LEFT == -1.0
    assert RIGHT == 1.0


def test_lane_center_left_hand_traffic():
    assert lane_center(0, W, LEFT) == 0.0
    assert lane_center(1, W, LEFT) == -3.0
    assert lane_center(2, W, LEFT) == -6.0


def test_lane_center_right_hand_traffic():
    assert lane_center(0, W, RIGHT) == 0.0
    assert lane_center(1, W, RIGHT) == 3.0
    assert lane_center(1, 3.5, RIGHT) == 3.5


@pytest.mark.parametrize(
    ("y", "lane"),
    [(0.0, 0), (1.4, 0), (-1.4, 0), (-1.6, 1), (-3.0, 1), (-4.4, 1), (5.0, 0), (-4.6, 1), (-100.0, 1)],
)
def test_lane_of_left_hand_traffic_two_lanes(y, lane):
    assert lane_of(y, W, LEFT, 2) == lane


@pytest.mark.parametrize(("y", "lane"), [(0.0, 0), (1.6, 1), (3.0, 1), (-5.0, 0), (4.6, 1), (50.0, 1)])
def test_lane_of_right_hand_traffic_two_lanes(y, lane):
    assert lane_of(y, W, RIGHT, 2) == lane


def test_lane_of_more_lanes_and_one_lane():
    assert lane_of(-6.0, W, LEFT, 3) == 2
    assert lane_of(-60.0, W, LEFT, 3) == 2
    assert lane_of(6.0, W, RIGHT, 3) == 2
    assert lane_of(-3.0, W, LEFT, 1) == 0
    assert lane_of(3.0, W, RIGHT, 1) == 0


@pytest.mark.parametrize(("side", "sign"), [(LEFT, -1.0), (RIGHT, 1.0)])
def test_lane_toward(side, sign):
    # towards the further lanes (direction = side) from lane 0 gives lane 1; back again gives lane 0
    assert lane_toward(0, sign, side, 2) == 1
    assert lane_toward(1, -sign, side, 2) == 0
    # off the road on either side: none
    assert lane_toward(0, -sign, side, 2) == -1
    assert lane_toward(1, sign, side, 2) == -1
    assert lane_toward(1, sign, side, 3) == 2
    # no direction, no lane
    assert lane_toward(0, 0.0, side, 2) == -1
    # the magnitude of the direction does not matter, only its sign
    assert lane_toward(0, 0.2 * sign, side, 2) == 1


def test_left_hand_traffic_overtakes_to_the_right():
    """Japan: the overtaking lane (1) is to the right of the travel lane, at y = -3 m."""
    assert lane_toward(0, -1.0, LEFT, 2) == 1
    assert lane_toward(0, 1.0, LEFT, 2) == -1
