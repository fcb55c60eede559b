"""Power analysis: the simulated power of a known case matches the analytic paired-t power."""

import numpy as np
import pandas as pd
import pytest

from coopsteer.config import ConfigError
from coopsteer.study.power import analytic_paired_t_power, parse_counts, power_table


def synthetic_pool(dz: float, size: int = 4000, seed: int = 0) -> pd.DataFrame:
    """No system far from both systems (always significant); gain-tuned minus TLC has effect size dz."""
    rng = np.random.default_rng(seed)
    base = rng.normal(0.0, 1.0, size)
    none, gain = base, base + 10 + rng.normal(0.0, np.sqrt(0.5), size)
    tlc = base + 10 + dz + rng.normal(0.0, np.sqrt(0.5), size)  # sd of gain - tlc is 1
    rows = []
    for cond, values in (("none", none), ("gain_tuned", gain), ("tlc", tlc)):
        for i, v in enumerate(values):
            rows.append({"scenario": "A", "participant": f"P{i:04d}", "condition": cond, "rms_e": v})
    return pd.DataFrame(rows)


@pytest.mark.parametrize(("dz", "n"), [(0.6, 10), (0.8, 8), (0.5, 20)])
def test_simulated_power_matches_the_analytic_paired_t_power(dz, n):
    table = power_table(synthetic_pool(dz), [n], 3000, seed=1, metrics=("rms_e",), tests=("paired_t",))
    power = table.set_index("comparison")["power"]
    expected = analytic_paired_t_power(dz, n)
    assert 0.2 < expected < 0.95  # a case where the comparison can miss and can hit
    assert abs(power["gain_tuned vs tlc"] - expected) < 0.03
    # the large differences are found in every experiment: Holm then tests the small one at alpha
    assert power["none vs gain_tuned"] == 1.0 and power["none vs tlc"] == 1.0


def test_no_effect_gives_the_false_positive_rate():
    table = power_table(synthetic_pool(0.0), [10], 2000, seed=2, metrics=("rms_e",), tests=("paired_t",))
    assert abs(table.set_index("comparison").loc["gain_tuned vs tlc", "power"] - 0.05) < 0.02


def test_counts_are_checked():
    assert parse_counts("10, 5,20,5") == [5, 10, 20]
    for bad in ("", "2,5", "five"):
        with pytest.raises(ConfigError, match="--n"):
            parse_counts(bad)
    with pytest.raises(ConfigError, match="raise --pool"):
        power_table(synthetic_pool(0.5, size=6), [8], 10, seed=1, metrics=("rms_e",))


def test_the_vectorised_tests_are_the_studys_tests():
    from coopsteer.analysis.stats import paired_t, wilcoxon
    from coopsteer.study.power import pairwise_p

    rng = np.random.default_rng(5)
    samples = rng.normal(size=(4, 9, 3)) + np.array([0.0, 0.4, 0.9])
    for test, fn in (("paired_t", paired_t), ("wilcoxon", wilcoxon)):
        p = pairwise_p(samples, test)
        for k in range(4):
            x = samples[k]
            expected = [fn(x[:, 0], x[:, 1])[1], fn(x[:, 0], x[:, 2])[1], fn(x[:, 1], x[:, 2])[1]]
            assert np.allclose(p[k], expected, rtol=1e-12)


def test_the_power_command_simulates_a_pool_and_refuses_bad_counts(tmp_path):
    from typer.testing import CliRunner

    from coopsteer.cli import app

    cli = CliRunner()
    out = tmp_path / "p"
    args = ["power", "--out", str(out), "--scenarios", "A", "--n", "3", "--pool", "4", "--studies", "20"]
    result = cli.invoke(app, args)
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "power.csv")
    assert len(table) == 5 * 2 * 3 and table["power"].between(0, 1).all()  # metrics x tests x comparisons
    assert len(pd.read_parquet(out / "pool" / "metrics.parquet")) == 12 and (out / "power.png").is_file()
    for bad, words in (
        (["--n", "2"], "3 or more"),
        (["--pool", "2"], "--pool 2"),
        (["--studies", "0"], "--studies"),
    ):
        fresh = tmp_path / "q"
        result = cli.invoke(app, ["power", "--out", str(fresh), "--scenarios", "A", "--n", "3", *bad])
        text = result.output.strip()
        assert result.exit_code == 2 and text.startswith("coopsteer: ") and len(text.splitlines()) == 1, text
        assert words in text and not fresh.exists()
