"""Scoring one's own logs: road and time options, resampling, keep-going, and the sanity warnings."""

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from coopsteer.analysis.own_logs import read_own_log, resample, score_files
from coopsteer.analysis.sanity import sanity_warnings
from coopsteer.cli import app


def lane_change_log(n=3000, dt=0.01, sign=-1.0) -> pd.DataFrame:
    """A drive with one lane change to the overtaking lane (sign -1: left-hand traffic; +1 its mirror)."""
    t = np.arange(n) * dt
    y = sign * 1.5 * (1 + np.tanh((t - 15) / 1.5))
    theta = 0.05 * np.gradient(y, dt)  # steers the way the car moves
    return pd.DataFrame({"t": t, "y": y, "theta": theta, "tau_c": -sign * 0.1 * np.cos(t)})


@pytest.fixture
def logs(tmp_path):
    paths = {}
    for name, frame in {
        "left": lane_change_log(),
        "right": lane_change_log(sign=1.0),
        "ms": lane_change_log().assign(t=lambda f: f["t"] * 1000),
    }.items():
        paths[name] = tmp_path / f"{name}.csv"
        frame.to_csv(paths[name], index=False)
    paths["semicolon"] = tmp_path / "semicolon.csv"
    lane_change_log().to_csv(paths["semicolon"], index=False, sep=";")
    return paths


def test_right_hand_traffic_needs_its_option_and_is_warned_without(logs):
    wrong = score_files([logs["right"]])
    assert wrong.table.loc[0, "n_lane_changes"] == 0
    assert any("no lane change" in w and "--traffic-side" in w for w in wrong.warnings)
    right = score_files([logs["right"]], traffic_side="right")
    left = score_files([logs["left"]])
    assert right.table.loc[0, "n_lane_changes"] == left.table.loc[0, "n_lane_changes"] == 1
    assert right.table.loc[0, "rms_e"] == pytest.approx(left.table.loc[0, "rms_e"])
    assert not right.warnings


def test_milliseconds_are_warned_about_and_converted_by_time_unit(logs):
    raw = score_files([logs["ms"]])
    assert any("--time-unit ms" in w for w in raw.warnings)
    fixed = score_files([logs["ms"]], time_unit="ms").table
    reference = score_files([logs["left"]]).table
    assert fixed.loc[0, "lc_duration"] == pytest.approx(reference.loc[0, "lc_duration"])
    assert fixed.loc[0, "srr"] == pytest.approx(reference.loc[0, "srr"])


def test_a_semicolon_csv_reads_as_the_comma_one(logs):
    assert read_own_log(logs["semicolon"])[0].equals(read_own_log(logs["left"])[0])


def test_resampling_a_jittered_log_recovers_the_scores(tmp_path):
    clean = lane_change_log()
    jittered = clean.assign(t=clean["t"] + np.random.default_rng(2).uniform(-3e-4, 3e-4, len(clean)))
    jittered["state"] = np.where(jittered["t"] > 15, 2, 1)
    out = resample(jittered, 100.0)
    assert np.allclose(np.diff(out["t"]), 0.01)
    assert set(out["state"].unique()) == {1, 2}  # codes are not interpolated into 1.5
    path = tmp_path / "j.csv"
    jittered.to_csv(path, index=False)
    got = score_files([path], resample_hz=100.0).table
    want = score_files(
        [tmp_path / "c.csv"] if clean.to_csv(tmp_path / "c.csv", index=False) is None else []
    ).table
    assert got.loc[0, "rms_e"] == pytest.approx(want.loc[0, "rms_e"], rel=0.05)
    assert got.loc[0, "n_lane_changes"] == want.loc[0, "n_lane_changes"]


def test_keep_going_writes_the_good_scores_lists_the_bad_and_exits_2(logs, tmp_path):
    bad = tmp_path / "bad.csv"
    lane_change_log().drop(columns="tau_c").to_csv(bad, index=False)
    out = tmp_path / "scores.csv"
    args = ["metrics", str(logs["left"]), str(bad), str(logs["right"]), "--traffic-side", "left"]
    result = CliRunner().invoke(app, [*args, "--out", str(out), "--keep-going"])
    assert result.exit_code == 2
    assert "bad.csv" in result.output and "1 of 3 logs could not be scored" in result.output
    assert list(pd.read_csv(out)["log"]) == [str(logs["left"]), str(logs["right"])]
    without = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "none.csv")])
    assert without.exit_code == 2 and not (tmp_path / "none.csv").exists()


def test_sanity_warnings_name_degrees_and_off_road_positions():
    frame = lane_change_log()
    scores = pd.Series({"n_lane_changes": 1, "lc_duration": 5.0})
    assert sanity_warnings(frame, scores, 3.0) == []
    turned = frame.assign(theta=np.radians(457) * np.ones(len(frame)))
    assert any("457 deg" in w for w in sanity_warnings(turned, scores, 3.0))
    far = frame.assign(y=frame["y"] * 10)
    assert any("|y| reaches" in w for w in sanity_warnings(far, scores, 3.0))
