"""Bad foreign logs and mappings: one line naming topic/field/sample and the fix, exit 2, nothing written."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import coopsteer.logs
from coopsteer.cli import app
from coopsteer.logs import export_log

from ..cli.test_commands import assert_user_error
from .foreign import BAG_MAP, FOREIGN_MAP, foreign_mcap, ros_bag, stamp, write_json_mcap

runner = CliRunner()


def refused(tmp_path, log, mapping_text, *words, command="import"):
    (tmp_path / "map.toml").write_text(mapping_text)
    out = tmp_path / "out.parquet"
    result = runner.invoke(app, [command, str(log), "--map", str(tmp_path / "map.toml"), "--out", str(out)])
    assert_user_error(result, *words)
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    return result.output.strip()


@pytest.fixture(scope="module")
def rig(drive, tmp_path_factory):
    return foreign_mcap(drive[0].iloc[:500], tmp_path_factory.mktemp("rig") / "rig.mcap")


def wheel_log(tmp_path, times):
    msgs = [
        (i * 0.01, {"header": {"stamp": stamp(t)}, "angle_deg": 1.0, "hand_torque": 0.0})
        for i, t in enumerate(times)
    ]
    return write_json_mcap(tmp_path / "wheel.mcap", {"/rig/wheel": msgs})


WHEEL_ONLY = "\n".join(
    [
        "[time]",
        'source = { field = "header.stamp" }',
        "[signals.theta]",
        'topic = "/rig/wheel"',
        'field = "angle_deg"',
        "",
    ]
)


def test_a_topic_not_in_the_log(tmp_path, rig):
    lost = FOREIGN_MAP.replace('"/loc/lateral"', '"/loc/lat"')
    refused(tmp_path, rig, lost, "'/loc/lat'", "/rig/wheel", "topic")


def test_a_field_not_in_the_messages(tmp_path, rig):
    text = refused(
        tmp_path, rig, FOREIGN_MAP.replace('"offset"', '"ofset"'), "'ofset'", "message 0", "offset"
    )
    assert "signals.y.field" in text


def test_time_running_backwards(tmp_path):
    times = [0.0, 0.01, 0.02, 0.015, 0.04]
    refused(tmp_path, wheel_log(tmp_path, times), WHEEL_ONLY, "backwards", "message 3", "/rig/wheel")


def test_duplicate_stamps(tmp_path):
    times = [0.0, 0.01, 0.02, 0.02, 0.04]
    refused(tmp_path, wheel_log(tmp_path, times), WHEEL_ONLY, "same time stamp", "message 3", "duplicate")


def test_a_gap_longer_than_the_limit_is_refused_or_split(tmp_path):
    times = [i * 0.01 for i in range(50)] + [1.0 + i * 0.01 for i in range(50)]
    log = wheel_log(tmp_path, times)
    refused(tmp_path, log, WHEEL_ONLY, "gap of 0.51 s", "message 49", "max_gap_s", 'on_gap = "split"')
    (tmp_path / "split.toml").write_text(WHEEL_ONLY + '[align]\non_gap = "split"\n')
    out = tmp_path / "split.parquet"
    result = runner.invoke(
        app, ["import", str(log), "--map", str(tmp_path / "split.toml"), "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert "2 segment(s)" in result.output
    import pandas as pd

    frame = pd.read_parquet(out)
    assert sorted(frame["segment"].unique()) == [0, 1] and len(frame) == 100


@pytest.mark.parametrize("damage", ["garbage", "truncated"])
def test_a_corrupt_or_truncated_mcap(tmp_path, rig, damage):
    data = rig.read_bytes()
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all" * 10 if damage == "garbage" else data[: len(data) // 2])
    refused(tmp_path, bad, FOREIGN_MAP, str(bad), "corrupt or truncated", "mcap recover")


def test_a_truncated_ros2_bag(drive, tmp_path):
    bag = export_log(drive[0].iloc[:300], drive[1], tmp_path / "bag", "rosbag2")
    db = next(bag.glob("*.db3"))
    db.write_bytes(db.read_bytes()[:2000])
    own = (Path(coopsteer.logs.__file__).parent / "coopsteer.toml").read_text()
    refused(tmp_path, bag, own, str(bag), "corrupt or truncated", "reindex")


def test_a_truncated_ros1_bag(drive, tmp_path):
    bag = ros_bag(drive[0].iloc[:300], tmp_path / "drive.bag", 1)
    bag.write_bytes(bag.read_bytes()[:3000])
    text = "\n".join(
        f'[signals.{k}]\ntopic = "{v["topic"]}"\nfield = "{v["field"]}"'
        for k, v in BAG_MAP["signals"].items()
    )
    refused(tmp_path, bag, text, str(bag), "ROS 1 bag", "corrupt or truncated")


def test_a_mapping_with_an_unknown_key(tmp_path, rig):
    typo = FOREIGN_MAP.replace("scale = -1.0", "scael = -1.0")
    refused(tmp_path, rig, typo, "unknown key", "signals.tau_c.scael")
    refused(tmp_path, rig, "[tiem]\n" + FOREIGN_MAP, "unknown key", "tiem")
    refused(tmp_path, rig, FOREIGN_MAP.replace("[signals.y]", "[signals.lateral]"), "'lateral'", "log schema")


def test_bad_input_to_replay_and_metrics_is_refused_the_same_way(tmp_path, rig):
    refused(tmp_path, rig, FOREIGN_MAP.replace('"/loc/lateral"', '"/nope"'), "'/nope'", command="replay")
    (tmp_path / "map.toml").write_text(FOREIGN_MAP.replace('"velocity"', '"speed"'))
    result = runner.invoke(app, ["metrics", str(rig), "--map", str(tmp_path / "map.toml")])
    assert (
        result.exit_code == 2 and "'speed'" in result.output and len(result.output.strip().splitlines()) == 1
    )


def test_a_foreign_file_without_a_mapping_is_told_to_give_one(tmp_path, drive):
    log = tmp_path / "drive.bag"
    log.write_bytes(b"x")
    result = runner.invoke(app, ["metrics", str(log)])
    assert result.exit_code == 2 and "--map" in result.output


def test_export_refuses_an_unknown_format_and_a_non_log(tmp_path, drive_file):
    result = runner.invoke(app, ["export", str(drive_file), "--format", "hdf5"])
    assert result.exit_code == 2 and "mcap, csv, rosbag2" in result.output
    (tmp_path / "x.parquet").write_text(json.dumps({}))
    result = runner.invoke(app, ["export", str(tmp_path / "x.parquet")])
    assert result.exit_code == 2 and not (tmp_path / "x.mcap").exists()
