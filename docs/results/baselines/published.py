"""The authors' published learning curves for the baselines' tasks, as one reference CSV for
``python -m pixel_b2pd.analysis curves --reference`` and a table of their returns at our budget.

Sources (public repositories; their result files, not their code, are read):
  - sfujim/TD3 ``learning_curves/``: TD3 as its paper ran it (HalfCheetah-v1, Hopper-v1; 400-300
    networks, batch 100, 10,000 random steps), 10 seeds.
  - PreferredAI/ALH ``results/``: TD3, DDPG (Lillicrap et al.'s settings: 400-300, tau 0.001, actor lr 1e-4),
    ALH-g (``memTD3``) and ALH-a (``memTD32``) on HalfCheetah-v3 and Hopper-v3, 25,000 random steps, 10 seeds.
Both evaluate every 5,000 steps from step 0 (10 episodes), so entry i of a file is the return at 5,000 i steps.

Usage: python published.py TD3_CHECKOUT ALH_CHECKOUT [--frames 100000] [--out published_curves.csv]
where the checkouts are ``git clone https://github.com/sfujim/TD3`` and ``.../PreferredAI/ALH``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from pixel_b2pd.analysis.stats import mean_ci

EVAL_EVERY = 5000
SEEDS = range(10)
TASKS = {"halfcheetah": "HalfCheetah", "hopper": "Hopper"}
# (reference label, repository, path of seed 0's file with {env} and {seed} to fill)
SOURCES = (
    ("td3 [TD3 paper, v1]", "td3", "learning_curves/{env}/TD3_{env}-v1_{seed}.npy"),
    ("td3 [ALH authors, v3]", "alh", "results/TD3_{env}-v3_{seed}.npy"),
    ("ddpg [ALH authors, Lillicrap's settings, v3]", "alh", "results/DDPG_{env}-v3_{seed}.npy"),
    ("alh [ALH-a, its authors, v3]", "alh", "results/memTD32_{env}-v3_{seed}.npy"),
    ("alh [ALH-g, its authors, v3]", "alh", "results/memTD3_{env}-v3_{seed}.npy"),
)


def curves(roots: dict[str, Path], frames: int) -> pd.DataFrame:
    """Every source's seeds as rows agent, task, seed, frame, episode_reward, up to ``frames``."""
    rows = []
    for label, repo, pattern in SOURCES:
        for task, env in TASKS.items():
            for seed in SEEDS:
                returns = np.load(roots[repo] / pattern.format(env=env, seed=seed))
                for index, value in enumerate(returns[: frames // EVAL_EVERY + 1]):
                    rows.append((label, task, seed, index * EVAL_EVERY, float(value)))
    return pd.DataFrame(rows, columns=["agent", "task", "seed", "frame", "episode_reward"])


def table(reference: pd.DataFrame, frames: int) -> str:
    """Markdown: mean and 95% CI over seeds at ``frames``, and of each seed's mean over the evaluations up to it."""
    lines = [f"| source | task | at {frames:,} steps | mean of the evaluations 0-{frames:,} |", "|---|---|---:|---:|"]
    for (agent, task), rows in reference.groupby(["agent", "task"], sort=False):
        last = mean_ci(rows[rows["frame"] == frames]["episode_reward"].to_numpy())
        early = mean_ci(rows.groupby("seed")["episode_reward"].mean().to_numpy())
        lines.append(f"| {agent} | {task} | {last.mean:.1f} ± {last.half_width:.1f} "
                     f"| {early.mean:.1f} ± {early.half_width:.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("td3_checkout", type=Path)
    parser.add_argument("alh_checkout", type=Path)
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("published_curves.csv"))
    args = parser.parse_args()
    reference = curves({"td3": args.td3_checkout, "alh": args.alh_checkout}, args.frames)
    reference.to_csv(args.out, index=False)
    print(table(reference, args.frames))


if __name__ == "__main__":
    main()
