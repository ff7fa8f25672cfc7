"""Shared helpers: compose configs in-process, run train.py in a subprocess with tiny budgets."""

from __future__ import annotations

import copy
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from pixel_b2pd.agents.base import Batch
from pixel_b2pd.config import install

REPO = Path(__file__).resolve().parents[1]
AGENTS = sorted(path.stem for path in (REPO / "cfgs" / "agent").glob("*.yaml"))
# Agents that read states only (NNAC searches them, ALH embeds them); validation refuses them with pixels.
STATE_ONLY_AGENTS = {"alh", "nnac"}
AGENT_OBS = [(agent, obs) for agent in AGENTS for obs in ("pixels", "state")
             if obs == "state" or agent not in STATE_ONLY_AGENTS]

# A run small enough for CI: 64x64 pixels, 60-frame episodes, evaluations at frames 0, 90 and 180,
# and a few updates of batch 8.
TINY = (
    "image_size=64", "max_episode_frames=60", "num_seed_frames=60", "num_train_frames=180",
    "eval_every_frames=90", "num_eval_episodes=1", "batch_size=8", "video_size=64",
    "replay_capacity=2000", "snapshot_every_frames=90", "progress_bar=false",
)

# The same on states, in-process in a second or two: 30-frame episodes, snapshots and evaluations every 60 frames.
STATE_TINY = (
    "task=cartpole_swingup", "obs=state", "agent.hidden_dim=32", "batch_size=8", "max_episode_frames=30",
    "num_seed_frames=30", "num_train_frames=90", "eval_every_frames=60", "num_eval_episodes=1",
    "snapshot_every_frames=60", "replay_capacity=100", "use_tb=false", "progress_bar=false",
)

# What make_agent passes an agent besides its options (direct constructions in tests/test_agents_*.py).
AGENT_RUNTIME = dict(device="cpu", image_size=None, precision="fp32", channels_last=False, adam_impl="fused")

install()

# The tests' networks and batches are tiny: one intra-op thread each, for this process and the train.py
# subprocesses. On a busy 2-core machine two OpenMP threads made a batch-4 convolution about 50x slower.
os.environ.setdefault("OMP_NUM_THREADS", "1")
torch.set_num_threads(int(os.environ["OMP_NUM_THREADS"]))


@pytest.fixture(autouse=True)
def restore_stop_signal_handlers():
    """A run stopped by a signal in-process leaves the stop signals ignored (as its process is about to exit)."""
    from pixel_b2pd.guard import STOP_SIGNALS

    handlers = {signum: signal.getsignal(signum) for signum in STOP_SIGNALS}
    yield
    for signum, handler in handlers.items():
        signal.signal(signum, handler)


def compose_config(*overrides: str) -> DictConfig:
    with initialize_config_dir(str(REPO / "cfgs"), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def state_workspace(run_dir: Path, *overrides: str, **kwargs):
    """An in-process :class:`~pixel_b2pd.trainer.Workspace` of a STATE_TINY run with ``overrides``."""
    from pixel_b2pd.trainer import Workspace

    return Workspace(compose_config(*STATE_TINY, *overrides), run_dir, **kwargs)


def run_train(run_dir: Path, *overrides: str, check: bool = True, env: dict | None = None,
              timeout: float = 600) -> subprocess.CompletedProcess:
    """``python train.py`` with ``overrides``, its run directory set to ``run_dir``."""
    command = [sys.executable, str(REPO / "train.py"), f"hydra.run.dir={run_dir}",
               f"video_dir={run_dir}/video", *overrides]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=timeout,
                            env={**os.environ, **(env or {})})
    if check and result.returncode != 0:
        raise AssertionError(
            f"train.py failed ({result.returncode}):\n{result.stdout[-3000:]}\n{result.stderr[-5000:]}")
    return result


def fixed_batch(obs_shape: tuple[int, ...], n: int = 6, action_dim: int = 2, terminal_last: bool = False) -> Batch:
    """A replay batch drawn from a fixed generator: uint8 frames for ``(C, H, W)`` shapes, float states otherwise."""
    gen = torch.Generator().manual_seed(0)
    if len(obs_shape) == 3:
        obs, next_obs = (torch.randint(0, 256, (n, *obs_shape), generator=gen, dtype=torch.uint8) for _ in range(2))
    else:
        obs, next_obs = (torch.randn(n, *obs_shape, generator=gen) for _ in range(2))
    action = torch.rand(n, action_dim, generator=gen) * 2 - 1
    reward = torch.rand(n, 1, generator=gen)
    discount = torch.full((n, 1), 0.99)
    if terminal_last:
        discount[-1] = 0.0
    return Batch(obs, action, reward, discount, next_obs)


def check_critic_step(agent, batch, expected_target) -> None:
    """One critic step on ``batch`` (states: the features are the observations) against a target computed in the test.

    ``expected_target()`` runs with the same random draws as the step; the
    expected loss uses the critic as it was before the step.
    """
    critic_before = copy.deepcopy(agent.critic)
    torch.manual_seed(1)
    metrics = agent.update_critic(batch.obs, batch, batch.next_obs, step=100)
    torch.manual_seed(1)
    with torch.no_grad():
        y = expected_target()
        q1, q2 = critic_before(batch.obs, batch.action)
    assert np.isclose(metrics["critic_target_q"], y.mean().item(), atol=1e-5)
    assert np.isclose(metrics["critic_loss"], (F.mse_loss(q1, y) + F.mse_loss(q2, y)).item(), atol=1e-5)


def assert_same_weights(first: torch.nn.Module, second: torch.nn.Module, *parts: str) -> None:
    """Each named submodule (the whole module if none is named) holds bit-identical parameters in both."""
    for part in parts or ("",):
        pairs = zip(first.get_submodule(part).parameters(), second.get_submodule(part).parameters(), strict=True)
        for a, b in pairs:
            assert torch.equal(a, b), part or "a parameter"


def read_csv(path: Path) -> list[dict[str, str]]:
    import csv

    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture
def tiny() -> tuple[str, ...]:
    return TINY
