"""Sensitivity analysis: ranges checked against the settings, Sobol' points, a resumable run."""

import pandas as pd
import pytest
from typer.testing import CliRunner

from coopsteer.cli import app
from coopsteer.config import ConfigError, Settings
from coopsteer.study import runner
from coopsteer.study.sensitivity import (
    SENSITIVITY_COLUMNS,
    check_range,
    parse_range,
    run_sensitivity,
    sample_points,
)


def test_ranges_are_parsed_and_checked_against_the_settings_bounds():
    assert parse_range("estimator.window_s=0.2:2") == ("estimator.window_s", 0.2, 2.0)
    for bad, words in (
        ("estimator.window_s=2:0.2", "below"),
        ("x=1:1", "below"),
        ("estimator.window_s", "form"),
    ):
        with pytest.raises(ConfigError, match=words):
            parse_range(bad)
    s = Settings()
    check_range(s, "estimator.window_s", 0.2, 30.0)  # le 30: the bound itself is allowed
    check_range(s, "driver.lc_speed_mps", 0.5, 2.5)  # a driver mean within its distribution's bounds
    for key, low, high, words in (
        ("estimator.window_s", 0.0, 2.0, r"range \(0, 30\]"),
        ("assist.gain_tuned.delta_sq", 0.1, 1.0, r"range \(0, 1\)"),
        ("driver.lc_speed_mps", 0.2, 2.0, r"range \[0.5, 2.5\]"),
        ("sim.log_every", 1.0, 5.0, "int setting"),
        ("estimator.nothing", 1.0, 2.0, "not a setting"),
    ):
        with pytest.raises(ConfigError, match=words):
            check_range(s, key, low, high)


def test_points_fill_the_ranges_and_zero_samples_are_refused():
    ranges = [("estimator.window_s", 0.2, 2.0), ("assist.gain_tuned.b", 0.2, 0.8)]
    points = sample_points(ranges, 16, seed=1)
    assert points.shape == (16 * 4, 2)
    assert (points[:, 0] >= 0.2).all() and (points[:, 0] <= 2.0).all() and points[:, 1].max() <= 0.8
    for bad in (0, 3, -4):
        with pytest.raises(ConfigError, match="power of two"):
            sample_points(ranges, bad, seed=1)


def test_a_small_analysis_writes_its_indices_and_resumes_without_simulating_again(tmp_path, monkeypatch):
    ranges = [("assist.k0_nm_per_m", 0.3, 0.7), ("assist.gain_tuned.b", 0.2, 0.8)]
    table = run_sensitivity(
        tmp_path, Settings(), ranges, samples=2, participants=1, progress=False, workers=1
    )
    assert list(table.columns) == SENSITIVITY_COLUMNS
    assert len(pd.read_parquet(tmp_path / "points.parquet")) == 2 * 4 * 3  # points x conditions
    gain = table[table["condition"] == "gain_tuned"]
    assert gain["ST"].notna().any() and (tmp_path / "sensitivity.png").is_file()
    assert table[table["condition"] == "none"]["ST"].isna().all()  # the assist's settings do nothing there

    def no_more(job):
        raise AssertionError("a finished point was simulated again")

    monkeypatch.setattr(runner, "run_job", no_more)
    again = run_sensitivity(
        tmp_path, Settings(), ranges, samples=2, participants=1, progress=False, workers=1
    )
    pd.testing.assert_frame_equal(again, table)
    with pytest.raises(ConfigError, match="another analysis"):
        run_sensitivity(tmp_path, Settings(), ranges[:1], samples=2, participants=1, progress=False)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("--param", "estimator.window_s=2:0.2"), ("below",)),
        (("--param", "estimator.window_s=0:2"), ("outside", "(0, 30]")),
        (("--param", "assist.gain_tuned.b=0.2:0.8", "--samples", 0), ("--samples 0",)),
        (("--param", "assist.gain_tuned.b=0.2:0.8", "--param", "assist.gain_tuned.b=0.3:0.5"), ("twice",)),
    ],
)
def test_bad_sensitivity_input_is_one_line_and_writes_nothing(tmp_path, args, words):
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sensitivity", "--out", str(out), *map(str, args)])
    assert result.exit_code == 2, result.output
    text = result.output.strip()
    assert text.startswith("coopsteer: ") and len(text.splitlines()) == 1, text
    assert all(w in text for w in words), text
    assert not out.exists()
