"""Scenario files and the other vehicles' motion: constant speed, the beside-host rule, checks."""

import numpy as np
import pytest

from coopsteer.scenario import load_scenario
from coopsteer.scenario.traffic import Scenario, ScenarioError, Vehicle, vehicle_x

GROUP = Scenario(
    name="group",
    vehicle=(
        Vehicle(id="head", x_m=100.0, speed_kph=36.0, lane=0),
        Vehicle(id="middle", x_m=60.0, speed_kph=72.0, lane=0, beside_host="head", min_gap_m=12.0),
    ),
)


def test_a_vehicle_drives_at_constant_speed_from_its_start():
    traffic = GROUP.traffic_array(2)
    assert traffic[0]["speed"] == pytest.approx(10.0)  # 36 km/h in m/s
    assert vehicle_x(traffic, 0, 3.0, 0.0) == pytest.approx(130.0)


def test_the_middle_vehicle_keeps_beside_the_host_and_behind_its_head():
    traffic = GROUP.traffic_array(2)
    # at t = 0 it is at its own position; the host far behind does not pull it back
    assert vehicle_x(traffic, 1, 0.0, -50.0) == pytest.approx(60.0)
    # the host draws level (x = 75 m ahead of the vehicle's own 20 m/s * 0.5 s + 60 m): it keeps beside
    assert vehicle_x(traffic, 1, 0.5, 75.0) == pytest.approx(75.0)
    # never closer than min_gap_m behind the head (head at 100 + 10 t)
    assert vehicle_x(traffic, 1, 1.0, 200.0) == pytest.approx(110.0 - 12.0)


def test_the_bundled_scenarios_load_and_their_traffic_is_si():
    for name, n in (("A", 3), ("B", 18)):
        scenario = load_scenario(name)
        traffic = scenario.traffic_array(2)
        assert len(traffic) == n
        assert np.all(traffic["speed"] < 60.0 / 3.6)  # every other vehicle is slower than the host


def test_a_vehicle_in_a_missing_lane_or_overlapping_the_host_is_refused():
    with pytest.raises(ScenarioError, match="lane 2"):
        Scenario(name="x", vehicle=(Vehicle(id="v", x_m=50.0, speed_kph=50.0, lane=2),)).check_against(2)
    with pytest.raises(ScenarioError, match="overlap"):
        Scenario(name="x", vehicle=(Vehicle(id="v", x_m=2.0, speed_kph=50.0),)).check_against(2)


def test_a_beside_host_vehicle_must_name_a_vehicle_ahead_in_its_lane():
    with pytest.raises(ValueError, match="no vehicle"):
        Scenario(name="x", vehicle=(Vehicle(id="m", x_m=0.0, speed_kph=50.0, beside_host="ghost"),))
    with pytest.raises(ValueError, match="min_gap_m behind"):
        Scenario(
            name="x",
            vehicle=(
                Vehicle(id="h", x_m=10.0, speed_kph=50.0),
                Vehicle(id="m", x_m=5.0, speed_kph=50.0, beside_host="h"),
            ),
        )
