"""The conflict metrics on synthetic logs with known answers: conflict share, the assist's negative
pseudo-work, SDLP."""

import numpy as np
import pytest

from coopsteer.analysis import MetricParams, metrics
from tests.analysis.analysis_synth import lane_change_log


def one(frame, **params):
    return metrics(frame, params=MetricParams(**params)).iloc[0]


def test_conflict_share_counts_opposed_torques_above_the_floor():
    frame = lane_change_log(dt=0.01, duration_s=40.0)  # 4000 samples
    t = frame.t.to_numpy()
    frame["tau_das"] = 0.5
    frame["tau_c"] = np.where(t < 10.0, -0.3, 0.0)  # 10 s of 40 opposed, above the 0.1 N*m floor
    frame.loc[(t >= 20.0) & (t < 24.0), "tau_c"] = -0.05  # opposed but below the floor
    frame.loc[(t >= 30.0) & (t < 34.0), "tau_c"] = 0.4  # the same way: no conflict
    assert one(frame).conflict_share == pytest.approx(10.0 / 40.0, abs=1e-12)
    assert one(frame, conflict_floor_nm=0.01).conflict_share == pytest.approx(14.0 / 40.0, abs=1e-12)
    assert one(frame, conflict_floor_nm=0.5).conflict_share == 0.0  # tau_das = 0.5 is not above it
    assert np.isnan(one(frame.drop(columns="tau_das")).conflict_share)


def test_assist_negative_work_is_the_integral_of_its_braking_power():
    """tau_das = +0.5 throughout: it brakes the move by -3 m (work -1.5) and aids the one back."""
    frame = lane_change_log(dt=0.01)
    frame["tau_das"] = 0.5
    assert one(frame).assist_negative_work == pytest.approx(-0.5 * 3.0, rel=1e-4)
    frame["tau_das"] = -0.5  # now it brakes the return instead
    assert one(frame).assist_negative_work == pytest.approx(-0.5 * 3.0, rel=1e-4)
    frame["tau_das"] = np.sign(frame["ydot"]) * 2.0  # always pushing the way it moves: no braking
    assert one(frame).assist_negative_work == 0.0
    assert np.isnan(one(frame.drop(columns="ydot")).assist_negative_work)


def test_sdlp_is_the_sd_of_the_lateral_position_while_lane_keeping():
    frame = lane_change_log(dt=0.01, duration_s=40.0, changes=())
    t = frame.t.to_numpy()
    frame["y"] = 0.2 * np.sin(2 * np.pi * 0.1 * t) + 0.3  # whole periods: SD = 0.2 / sqrt(2)
    assert one(frame).sdlp == pytest.approx(0.2 / np.sqrt(2.0), rel=1e-3)
    frame["y"] = 0.4
    assert one(frame).sdlp == pytest.approx(0.0, abs=1e-12)
