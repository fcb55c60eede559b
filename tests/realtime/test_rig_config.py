"""Rig settings: safe defaults per device, validation with messages that name the field."""

import pytest

from coopsteer.config import ConfigError
from coopsteer.realtime.config import SAFETY_DEFAULTS, RigConfig, load_rig, rig_from_dict, with_updates


def test_every_device_has_safe_defaults():
    rig = RigConfig()
    for device, (torque, rate) in SAFETY_DEFAULTS.items():
        assert rig.safety.resolved(device) == (torque, rate)
        assert 0 < torque <= 5.0 and 0 < rate <= 200.0


def test_set_limits_override_the_defaults():
    rig = rig_from_dict({"safety": {"max_torque_nm": 1.5}})
    assert rig.safety.resolved("sdl") == (1.5, SAFETY_DEFAULTS["sdl"][1])


@pytest.mark.parametrize(
    "table, key, value, words",
    [
        ("safety", "max_torque_nm", 25.0, "safety.max_torque_nm"),
        ("safety", "max_rate_nm_per_s", -1.0, "safety.max_rate_nm_per_s"),
        ("loop", "stall_limit_ms", 0.5, "loop.stall_limit_ms"),
        ("sdl", "axis_sign", 2, "sdl.axis_sign"),
        ("can", "angle_id", 0x800, "can.angle_id"),
        ("view", "hfov_deg", 200, "view.hfov_deg"),
    ],
)
def test_bad_values_name_the_field(table, key, value, words):
    with pytest.raises(ConfigError, match=words.replace(".", r"\.")):
        rig_from_dict({table: {key: value}})


def test_unknown_keys_are_rejected():
    with pytest.raises(ConfigError, match="unknown setting 'sdl.inertia'"):
        rig_from_dict({"sdl": {"inertia": 0.1}})


def test_rig_file_errors(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_rig(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[safety\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_rig(bad)
    good = tmp_path / "rig.toml"
    good.write_text("[can]\nchannel = 'vcan0'\nangle_id = 0x181\n")
    rig = load_rig(good)
    assert rig.can.channel == "vcan0" and rig.can.angle_id == 0x181


def test_with_updates_ignores_unset_values_and_validates():
    rig = with_updates(RigConfig(), safety={"max_torque_nm": None}, can={"channel": "x"})
    assert rig.safety.max_torque_nm is None and rig.can.channel == "x"
    with pytest.raises(ConfigError):
        with_updates(RigConfig(), safety={"max_torque_nm": 0.0})
