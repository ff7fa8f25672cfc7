"""A run's parts built from its configuration, apart from the loop that trains them: :func:`build`.

As TD-MPC2's train.py hands its trainer what it built, :func:`build` returns
the environments, the agent and the replay of a validated configuration,
with its device, precision, threads and seeds applied. The training loop
(:class:`pixel_b2pd.trainer.Workspace`) adds what belongs to a run directory
(its lock, snapshots, logger, videos and meta.json: the logger opens the
CSVs at the frame of the snapshot it resumes, which needs the built agent
and replay first); the benchmarks use the parts alone.
:func:`restore_agent` builds a finished (or running) run's agent from its
directory, for the analyses that look inside a trained agent.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from pixel_b2pd import snapshot as snap
from pixel_b2pd.config import make_agent, native_bf16, resolve_device, resolve_precision
from pixel_b2pd.envs import make_env, rendering
from pixel_b2pd.envs.base import Env
from pixel_b2pd.errors import ConfigError, SnapshotError
from pixel_b2pd.launch import configure_torch_threads
from pixel_b2pd.replay import ReplayBuffer
from pixel_b2pd.utils import set_seed_everywhere
from pixel_b2pd.validation import validate

if TYPE_CHECKING:
    from pixel_b2pd.agents.base import ActorCriticAgent

# Evaluation episodes use their own environment, seeded apart from the training one.
EVAL_SEED_OFFSET = 100_000


@dataclass
class RunParts:
    """What one run trains and evaluates; ``cfg`` is resolved, with ``precision`` the one in use."""

    cfg: DictConfig
    device: torch.device
    train_env: Env
    eval_env: Env
    agent: ActorCriticAgent
    replay: ReplayBuffer

    def make_env(self, seed: int) -> Env:
        """Another environment of the run's task, e.g. for the toy figure's trajectories."""
        return make_run_env(self.cfg, seed)

    def close(self) -> None:
        self.train_env.close()
        self.eval_env.close()


def make_run_env(cfg: DictConfig, seed: int) -> Env:
    """The run's task, observations, action repeat, frame stack and time limit, seeded with ``seed``."""
    # The evaluation and trajectory environments' seeds are offsets of cfg.seed (< 2^32, validated), which
    # the simulators' seeding (NumPy's RandomState) needs below 2^32.
    return make_env(cfg.task.suite, cfg.task.name, cfg.obs.type, seed % 2**32, cfg.action_repeat,
                    cfg.frame_stack, cfg.render_size, cfg.max_episode_frames)


def make_replay(cfg: DictConfig, observation_shape: tuple[int, ...], observation_dtype: np.dtype,
                action_shape: tuple[int, ...]) -> ReplayBuffer:
    """The run's replay for these (stacked) observations: each frame stored once, stacks rebuilt when sampled."""
    stack = int(cfg.frame_stack)
    frame_shape = (observation_shape[0] // stack, *observation_shape[1:]) if stack > 1 else observation_shape
    return ReplayBuffer(capacity=int(cfg.replay_capacity), frame_shape=tuple(frame_shape),
                        frame_dtype=observation_dtype, frame_stack=stack, action_shape=tuple(action_shape),
                        nstep=int(cfg.nstep), discount=float(cfg.discount), seed=int(cfg.seed))


def build(cfg: DictConfig, *, validated: bool = False) -> RunParts:
    """Validate and resolve ``cfg`` (in place), apply its device, precision, threads and seeds, and build the run.

    Raises :class:`pixel_b2pd.errors.ConfigError` for a configuration that
    :func:`pixel_b2pd.validation.validate` refuses, before anything is built;
    ``validated``: the caller has just validated it (the Workspace does, before it takes the run directory).
    """
    if not validated:
        validate(cfg)
    # Resolved once: an unresolved ${tuned:...} is looked up again on every access (milliseconds each).
    OmegaConf.resolve(cfg)
    device = resolve_device(cfg.device)
    cfg.precision = resolve_precision(cfg.precision, device)   # config.yaml and meta.json record which
    if cfg.precision == "bf16" and not native_bf16(device):
        warnings.warn(
            f"precision=bf16 on a {device.type} without native bfloat16 arithmetic (on CPUs: AMX or AVX512-BF16): "
            "PyTorch emulates it, and convolutions fall back to its slow reference kernels (a DrQ-v2 update "
            "from 32x32 pixels took 20 times as long as in fp32 on an AVX2 CPU). Use precision=auto, which "
            "picks fp32 here, unless the run is meant to measure bf16 itself.", stacklevel=2)
    if device.type == "cuda":
        torch.backends.cudnn.benchmark = True   # fixed input shapes: let cuDNN pick its fastest convolutions
    configure_torch_threads(cfg.torch_threads)
    set_seed_everywhere(cfg.seed)
    train_env = make_run_env(cfg, cfg.seed)
    eval_env = make_run_env(cfg, cfg.seed + EVAL_SEED_OFFSET)
    if cfg.save_video and eval_env.requires_gl:
        rendering.require()
    agent = make_agent(cfg, train_env.observation_shape, train_env.action_shape, device)
    replay = make_replay(cfg, train_env.observation_shape, train_env.observation_dtype, train_env.action_shape)
    return RunParts(cfg, device, train_env, eval_env, agent, replay)


def run_identity(cfg: DictConfig, env: Env) -> dict:
    """What a snapshot must share with the run that loads it: task, agent, observations, seed, repeat, shapes."""
    return {"task": cfg.task.name, "agent": cfg.agent.name, "obs": cfg.obs.type, "seed": int(cfg.seed),
            "action_repeat": int(cfg.action_repeat), "obs_shape": list(env.observation_shape),
            "action_shape": list(env.action_shape)}


@dataclass
class RestoredAgent:
    """A run's agent as its snapshot left it, with the run's configuration and an environment of its task."""

    cfg: DictConfig
    env: Env
    agent: ActorCriticAgent
    payload: dict
    step: int   # the agent steps the run had trained for when it wrote the snapshot (an action schedule's clock)

    @property
    def frame(self) -> int:
        return self.step * int(self.cfg.action_repeat)


def restore_agent(run_dir: Path, device: str = "cpu", env_seed: int | None = None) -> RestoredAgent:
    """The agent of ``run_dir``'s snapshot, built on ``device`` from its config.yaml in the run's precision.

    The environment is seeded with ``env_seed`` (default: the run's seed).
    Raises :class:`ConfigError` for a folder without the config.yaml train.py
    writes, :class:`SnapshotError` for a snapshot that is missing, unreadable,
    another configuration's, or whose networks do not fit the agent.
    """
    config_path = run_dir / "config.yaml"
    if not config_path.exists():
        raise ConfigError(f"{run_dir} has no config.yaml, so it is not a run directory that train.py wrote (or its "
                          "run stopped before writing one). Point at a run directory: the folder of a run's "
                          "eval.csv and snapshot.pt.")
    if not (run_dir / snap.SNAPSHOT_NAME).exists():
        raise SnapshotError(f"{run_dir} has no {snap.SNAPSHOT_NAME}, so there is no trained agent to restore: the "
                            "run stopped before its first snapshot (one is written at the first episode end past "
                            "every snapshot_every_frames, and when the run finishes). Resume it with resume=auto "
                            "and let it reach one.")
    cfg = cast(DictConfig, OmegaConf.load(config_path))   # a mapping
    payload = snap.load(run_dir / snap.SNAPSHOT_NAME)
    env = make_run_env(cfg, cfg.seed if env_seed is None else env_seed)
    try:
        try:
            step = snap.Counters.from_state(payload["counters"]).global_step
        except (KeyError, TypeError, ValueError) as error:
            raise SnapshotError(f"The snapshot of {run_dir} is malformed ({type(error).__name__}: {error}); it has "
                                "been left as it is. Use another copy of it, or train the run again.") from None
        snap.check_compatible(payload, run_identity(cfg, env), run_dir)
        agent = make_agent(cfg, env.observation_shape, env.action_shape, resolve_device(device))
        snap.restore_agent_state(agent, payload, run_dir)
    except BaseException:
        env.close()
        raise
    return RestoredAgent(cfg, env, agent, payload, step)
