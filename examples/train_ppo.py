"""Train a small PPO assist on the CPU, export it, and compare it with the paper's assists.

Needs the optional extra: ``pip install 'coopsteer[rl]'`` (Stable-Baselines3 and torch; install
torch's CPU-only wheel first to keep the download small). Then::

    python examples/train_ppo.py --minutes 5 --out results/ppo

1. trains PPO (a 2 x 32 tanh MLP) on ``coopsteer/SharedSteeringLaneChange-v0`` — a new virtual
   participant and traffic every episode — for ``--minutes`` of wall time, observations and
   rewards normalised by VecNormalize;
2. exports the deterministic actor to ``OUT/policy.npz`` (``coopsteer.gym.export.export_sb3``);
3. runs ``coopsteer study --conditions none,gain_tuned,tlc,policy:OUT/policy.npz`` on held-out
   participants (a population seed the training never drew from) in Scenario A, into ``OUT/study``;
4. writes ``OUT/comparison.md`` (means and SDs over participants) and ``OUT/comparison.png``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

METRICS = {
    "rms_e": "RMS(e) [m]",
    "rms_tau_c": "RMS(τ_c) [N·m]",
    "conflict_share": "conflict share [-]",
    "assist_negative_work": "assist negative work [N·m²]",
    "collision_samples": "collision samples",
}


def train(minutes: float, n_envs: int, period_s: float, seed: int, out: Path) -> Path:
    """PPO for ``minutes`` of wall time; returns the exported policy file."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from coopsteer.gym import SharedSteeringEnv
    from coopsteer.gym.export import export_sb3

    class StopAfter(BaseCallback):
        """Stop training at a wall-clock deadline."""

        def __init__(self, seconds: float):
            super().__init__()
            self.deadline = time.monotonic() + seconds

        def _on_step(self) -> bool:
            return time.monotonic() < self.deadline

    torch.set_num_threads(1)
    env = make_vec_env(
        SharedSteeringEnv,
        n_envs=n_envs,
        seed=seed,
        env_kwargs={"scenario": "lane_change", "decision_period_s": period_s},
    )
    env = VecNormalize(env, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=0.99)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=256,
        batch_size=256,
        learning_rate=3e-4,
        gamma=0.99,
        policy_kwargs={"net_arch": [32, 32], "activation_fn": torch.nn.Tanh, "log_std_init": -1.5},
        seed=seed,
        device="cpu",
        verbose=0,
    )
    model.learn(total_timesteps=10**9, callback=StopAfter(60.0 * minutes))
    hours = model.num_timesteps * period_s / 3600
    print(f"trained {model.num_timesteps:,} decisions ({hours:.1f} h of driving)")
    out.mkdir(parents=True, exist_ok=True)
    return export_sb3(model, out / "policy.npz", period_s, obs_rms=env.obs_rms, clip_obs=10.0)


def compare(policy: Path, participants: int, seed: int, out: Path) -> pd.DataFrame:
    """The study of the policy beside none, gain_tuned and tlc; means (SD) per condition."""
    conditions = f"none,gain_tuned,tlc,policy:{policy}"
    study = out / "study"
    cmd = [sys.executable, "-m", "coopsteer", "study", "--conditions", conditions, "--scenarios", "A"]
    cmd += ["--participants", str(participants), "--seed", str(seed), "--out", str(study), "--yes"]
    subprocess.run(cmd, check=True)
    metrics = pd.read_csv(study / "metrics.csv")
    metrics["condition"] = metrics["condition"].str.replace(r"^policy:.*", "PPO policy", regex=True)
    return metrics.groupby("condition")[list(METRICS)].agg(["mean", "std"])


def report(table: pd.DataFrame, out: Path) -> None:
    """``comparison.md`` and ``comparison.png`` (one bar chart per metric, SD as error bars)."""
    rows = ["| condition | " + " | ".join(METRICS.values()) + " |", "|---" * (len(METRICS) + 1) + "|"]
    for cond, row in table.iterrows():
        cells = [f"{row[(m, 'mean')]:.3g} ({row[(m, 'std')]:.2g})" for m in METRICS]
        rows.append(f"| {cond} | " + " | ".join(cells) + " |")
    (out / "comparison.md").write_text("\n".join(rows) + "\n")
    fig, axes = plt.subplots(1, len(METRICS), figsize=(3.2 * len(METRICS), 3.2))
    for ax, (m, label) in zip(axes, METRICS.items(), strict=True):
        ax.bar(table.index, table[(m, "mean")], yerr=table[(m, "std")], color="0.6", capsize=3)
        ax.set_title(label, fontsize=9)
        ax.tick_params(axis="x", labelrotation=45, labelsize=8)
    fig.tight_layout()
    fig.savefig(out / "comparison.png", dpi=120)
    print((out / "comparison.md").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=5.0, help="wall time of the training")
    parser.add_argument("--envs", type=int, default=8, help="environments PPO collects from")
    parser.add_argument("--period", type=float, default=0.05, help="decision period [s]")
    parser.add_argument("--seed", type=int, default=0, help="training seed")
    parser.add_argument("--participants", type=int, default=10, help="held-out participants")
    parser.add_argument("--study-seed", type=int, default=7, help="held-out population's seed")
    parser.add_argument("--out", type=Path, default=Path("results/ppo"))
    args = parser.parse_args()
    policy = train(args.minutes, args.envs, args.period, args.seed, args.out)
    report(compare(policy, args.participants, args.study_seed, args.out), args.out)


if __name__ == "__main__":
    main()
