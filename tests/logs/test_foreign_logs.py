"""Foreign logs: two rates on one time base, ROS bags, JOAN and plain tables."""

import numpy as np
import pandas as pd
import pytest

from coopsteer import metrics
from coopsteer.analysis import PAPER_METRICS
from coopsteer.logs import import_log
from coopsteer.logs.mapping import mapping_from_dict

from .foreign import BAG_MAP, FOREIGN_MAP, JOAN_MAP, foreign_mcap, joan_csv, ros_bag

#: Stated tolerance of the paper's metrics on the foreign 100 Hz / 50 Hz log against our own 100 Hz
#: log, relative (y is interpolated linearly between its 50 Hz samples; measured: 4e-6 on rms_e, 0
#: on the others). docs/log-format.md states it.
MULTIRATE_RTOL = dict.fromkeys(PAPER_METRICS, 1e-3)


@pytest.fixture(scope="module")
def foreign(drive, tmp_path_factory):
    folder = tmp_path_factory.mktemp("foreign")
    (folder / "map.toml").write_text(FOREIGN_MAP)
    return foreign_mcap(drive[0], folder / "rig.mcap"), folder / "map.toml"


def test_two_topics_at_100_and_50_hz_give_the_metrics_of_our_100_hz_log(drive, foreign):
    frame, _ = drive
    path, mapping = foreign
    ours = metrics(frame)
    theirs = metrics(path, mapping=mapping)
    for name, rtol in MULTIRATE_RTOL.items():
        assert theirs[name].iloc[0] == pytest.approx(ours[name].iloc[0], rel=rtol), name
    assert theirs["n_lane_changes"].iloc[0] == ours["n_lane_changes"].iloc[0] > 0


def test_the_foreign_log_lands_on_a_100_hz_grid_with_header_stamps_and_scales(drive, foreign):
    frame, _ = drive
    path, mapping = foreign
    imported = import_log(path, mapping)
    got = imported.frame
    assert imported.meta["import"]["time_base"]["rate_hz"] == pytest.approx(100.0)
    assert imported.meta["import"]["time_base"]["start_s"] == pytest.approx(1.7e9)
    n = len(got)
    assert n == len(frame) - (len(frame) + 1) % 2  # the 50 Hz topic ends on the last even row
    np.testing.assert_allclose(got["theta"], frame["theta"][:n], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got["tau_c"], frame["tau_c"][:n], rtol=1e-9, atol=1e-12)
    # y between its 50 Hz samples is the linear interpolation of its neighbours
    y = frame["y"].to_numpy()
    np.testing.assert_allclose(got["y"][1:n:2], 0.5 * (y[0 : n - 1 : 2] + y[2 : n + 1 : 2]), atol=1e-12)
    assert got["state"].isna().all() and "state" in imported.meta["import"]["missing"]


def test_ydot_is_derived_from_y_by_the_stated_filter_when_not_mapped(drive, foreign):
    frame, _ = drive
    path, mapping = foreign
    text = mapping.read_text().replace('[signals.ydot]\ntopic = "/loc/lateral"\nfield = "velocity"\n', "")
    imported = import_log(path, mapping_from_dict(__import__("tomllib").loads(text)))
    derived = imported.meta["import"]["derived"]["ydot"]
    assert derived["filter"] == "savgol" and derived["window_samples"] % 2 == 1
    err = imported.frame["ydot"].to_numpy() - frame["ydot"].to_numpy()[: len(imported.frame)]
    assert np.sqrt(np.mean(err**2)) < 0.01 * frame["ydot"].abs().max()


def test_metrics_of_a_foreign_log_match_when_the_mapping_sets_the_road(drive, foreign, tmp_path):
    path, mapping = foreign
    text = mapping.read_text() + '\n[road]\nlane_width_m = 3.0\ntraffic_side = "right"\n'
    (tmp_path / "right.toml").write_text(text)
    imported = import_log(path, tmp_path / "right.toml")
    assert imported.meta["settings"]["road"]["traffic_side"] == "right"
    # driven on the left-hand layout, the right-hand reading finds no lane change
    assert metrics(path, mapping=tmp_path / "right.toml")["n_lane_changes"].iloc[0] == 0


def test_plain_csv_and_parquet_with_their_own_column_names(drive, tmp_path):
    frame, _ = drive
    table = pd.DataFrame(
        {"time_ms": frame["t"] * 1000, "wheel_deg": np.rad2deg(frame["theta"]), "torque": frame["tau_c"]}
    )
    table["lat"] = frame["y"]
    mapping = mapping_from_dict(
        {
            "time": {"source": {"field": "time_ms"}, "scale": 0.001},
            "signals": {
                "theta": {"field": "wheel_deg", "scale": np.pi / 180},
                "tau_c": {"field": "torque"},
                "y": {"field": "lat"},
            },
        }
    )
    table.to_csv(tmp_path / "rig.csv", index=False)
    table.to_parquet(tmp_path / "rig.parquet")
    for name in ("rig.csv", "rig.parquet"):
        got = import_log(tmp_path / name, mapping).frame
        np.testing.assert_allclose(got["theta"], frame["theta"], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got["t"], frame["t"], atol=1e-9)


def _same_drive(got: pd.DataFrame, frame: pd.DataFrame, rows: slice = slice(None)):
    ref = frame.iloc[rows].reset_index(drop=True)
    n = len(got)
    assert n >= len(ref) - 1
    for name in ("theta", "tau_c"):
        np.testing.assert_allclose(got[name], ref[name][:n], rtol=1e-9, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(got["y"][::2], ref["y"][:n:2], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("version, storage", [(1, "bag"), (2, "sqlite3"), (2, "mcap")])
def test_ros_bags_with_standard_messages_and_array_fields(drive, tmp_path, version, storage):
    frame, _ = drive
    name = "drive.bag" if version == 1 else f"drive_{storage}"
    path = ros_bag(frame, tmp_path / name, version, storage)
    mapping = mapping_from_dict({**BAG_MAP, "time": {"source": "log_time"}})
    got = import_log(path, mapping)
    assert got.meta["import"]["format"] == ("rosbag1" if version == 1 else "rosbag2")
    _same_drive(got.frame, frame)


def test_ros2_messages_in_an_mcap_file_decode_through_mcap_ros2_support(drive, tmp_path):
    frame, _ = drive
    bag = ros_bag(frame, tmp_path / "drive_mcap", 2, "mcap")
    mcap_file = next(bag.glob("*.mcap"))
    stamped = {**BAG_MAP, "time": {"source": {"field": "header.stamp"}}}
    stamped["signals"] = {k: v for k, v in BAG_MAP["signals"].items() if k != "y"}
    got = import_log(mcap_file, mapping_from_dict(stamped))
    assert got.meta["import"]["format"] == "mcap"
    assert got.meta["import"]["time_base"]["start_s"] == pytest.approx(1.0)  # the header stamps
    np.testing.assert_allclose(got.frame["theta"], frame["theta"], rtol=1e-9, atol=1e-12)


def test_joan_csv_uses_each_modules_own_clock_and_merges_re_reads(drive, tmp_path):
    frame, _ = drive
    got = import_log(joan_csv(frame, tmp_path / "joan.csv"), mapping_from_dict(JOAN_MAP))
    info = got.meta["import"]["signals"]
    assert info["theta"]["median_rate_hz"] == pytest.approx(100.0)
    assert info["y"]["median_rate_hz"] == pytest.approx(50.0)  # re-read rows are one sample
    _same_drive(got.frame, frame)
