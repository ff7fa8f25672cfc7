"""Evaluation episodes (:func:`run_episodes`), and what evaluation measures besides the return: the critic's
bias, and trajectories for the toy figure.

**Q bias** (the paper's overestimation figure, sec. "value estimation"): at
every state-action pair an evaluation episode visits, the critic's estimate
``min(Q1, Q2)(s_t, a_t)`` against the discounted return that followed,
``G_t = r_t + gamma * d_t * G_{t+1}`` (``d_t`` the environment's discount, 0
on termination). A terminated episode gives every pair its exact return; a
truncated one (time limit) does not show the return beyond its end, so pairs
whose unseen future weighs more than ``tail_weight`` (``gamma ** steps_left >
tail_weight``) are left out: with gamma = 0.99 and 0.05, the last 299 steps of a
truncated episode. The estimate is of the critic's own target: for SAC and
RAD it includes the entropy bonus, which the return does not.

**Trajectories** (the paper's toy figure): at given frames, a number of
episodes of the current policy, in an environment of their own, with the
random number generators of the training run saved and restored around them,
so that recording them leaves the training run unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np
import torch
from omegaconf import DictConfig

from pixel_b2pd.envs.base import Env, TimeStep

if TYPE_CHECKING:
    from pixel_b2pd.video import VideoRecorder

TRAJECTORY_SEED_OFFSET = 200_000
_Q_BATCH = 256


def run_episodes(agent, env: Env, episodes: int, step: int, *, video: VideoRecorder | None = None,
                 video_name: str = "eval.mp4", q_bias: QBias | None = None,
                 check: Callable[[TimeStep], None] | None = None, interrupted: Callable[[], bool] | None = None,
                 on_episode: Callable[[int], None] | None = None) -> tuple[float, int] | None:
    """``episodes`` episodes of the agent's mean action at training step ``step``: (summed reward, agent steps).

    ``video`` records the first episode as ``video_name``; ``q_bias`` scores the critic at each visited pair;
    ``check`` sees every time step before it counts; ``on_episode(k)`` is called as episode k (0-based)
    starts. None, with the interrupted episode's frames dropped, as soon as ``interrupted()`` is true.
    """
    try:
        return _episodes(agent, env, episodes, step, video, video_name, q_bias, check, interrupted, on_episode)
    finally:
        agent.end_evaluation()


def _episodes(agent, env: Env, episodes: int, step: int, video: VideoRecorder | None, video_name: str,
              q_bias: QBias | None, check: Callable[[TimeStep], None] | None, interrupted: Callable[[], bool] | None,
              on_episode: Callable[[int], None] | None) -> tuple[float, int] | None:
    total_reward, total_steps = 0.0, 0
    for episode in range(episodes):
        if on_episode is not None:
            on_episode(episode)
        agent.start_episode(evaluation=True)
        time_step = env.reset()
        if video is not None:
            video.init(env, enabled=episode == 0)
        while not time_step.last:
            if interrupted is not None and interrupted():
                if video is not None:
                    video.init(env, enabled=False)
                return None
            observation = cast(np.ndarray, time_step.observation)   # every step but a reset's observes
            action = agent.act(observation, step, eval_mode=True)
            time_step = env.step(action)
            if check is not None:
                check(time_step)
            agent.observe(observation, action, time_step.reward, evaluation=True)
            if q_bias is not None:
                q_bias.add(observation, action, time_step)
            if video is not None:
                video.record(env)
            total_reward += time_step.reward
            total_steps += 1
        if video is not None:
            video.save(video_name)
    return total_reward, total_steps


class QBias:
    """Accumulates critic estimates and discounted returns over one evaluation's episodes."""

    columns = ("q_estimate", "q_true_return", "q_bias", "q_pairs")

    def __init__(self, agent, discount: float, tail_weight: float):
        self.agent = agent
        self.discount = discount
        # Pairs of a truncated episode need at least this many steps after them.
        self.min_steps_left = math.ceil(math.log(tail_weight) / math.log(discount)) if discount < 1 else math.inf
        self._episode: list[tuple[np.ndarray, np.ndarray, float, float]] = []
        self._q_sum = self._return_sum = 0.0
        self._pairs = 0


    @classmethod
    def of_run(cls, agent, cfg: DictConfig) -> QBias | None:
        """The scoring of a run's evaluations (its discount and tail weight); None with ``q_bias=false``."""
        return cls(agent, cfg.discount, cfg.q_bias_tail_weight) if cfg.q_bias else None
    def add(self, observation: np.ndarray, action: np.ndarray, time_step: TimeStep) -> None:
        """The pair (``observation``, ``action``) and the step it led to; the episode is scored at its end."""
        self._episode.append((observation, action, time_step.reward, time_step.discount))
        if time_step.last:
            self._end_episode(terminated=time_step.discount == 0.0)

    def _end_episode(self, terminated: bool) -> None:
        observations, actions, rewards, discounts = zip(*self._episode)
        self._episode = []
        returns = np.zeros(len(rewards))
        future = 0.0
        for t in reversed(range(len(rewards))):
            future = rewards[t] + self.discount * discounts[t] * future
            returns[t] = future
        steps_left = len(rewards) - np.arange(len(rewards))
        keep = np.ones(len(rewards), bool) if terminated else steps_left >= self.min_steps_left
        if not keep.any():
            return
        index = np.flatnonzero(keep)
        estimates = []
        for start in range(0, len(index), _Q_BATCH):
            chunk = index[start:start + _Q_BATCH]
            obs = torch.as_tensor(np.stack([observations[i] for i in chunk]), device=self.agent.device)
            act = torch.as_tensor(np.stack([actions[i] for i in chunk]), device=self.agent.device)
            estimates.append(self.agent.q_value(obs, act).float().cpu().numpy().ravel())
        self._q_sum += float(np.concatenate(estimates).sum())
        self._return_sum += float(returns[index].sum())
        self._pairs += len(index)

    def result(self) -> dict[str, float | int | None]:
        """Means over the scored pairs (None without any pair), and the pair count."""
        if self._pairs == 0:
            return {"q_estimate": None, "q_true_return": None, "q_bias": None, "q_pairs": 0}
        q, g = self._q_sum / self._pairs, self._return_sum / self._pairs
        return {"q_estimate": q, "q_true_return": g, "q_bias": q - g, "q_pairs": self._pairs}


class TrajectoryRecorder:
    """Saves ``episodes`` episodes of states at each checkpoint frame to ``<run_dir>/trajectories/``.

    Each file ``frame_<checkpoint>.npz`` holds ``states`` (all visited states,
    the initial one of each episode included, as the simulator's state vectors
    whatever the agent observes: the toy task's positions, from pixels too), ``episode`` (the episode index
    of each state), ``rewards`` (per episode, summed), ``frame``, ``step`` and
    ``policy``.
    """

    def __init__(self, run_dir: Path, checkpoints, episodes: int, policy: str,
                 make_env: Callable[[int], Env], seed: int, start_frame: int, resumed: bool):
        checkpoints = sorted(int(c) for c in checkpoints or ())   # validated: frames
        self.folder = Path(run_dir) / "trajectories"
        self.episodes = episodes
        self.policy = policy
        self.make_env = make_env
        self.seed = seed
        # A resumed run recorded every checkpoint up to its snapshot's frame before writing the snapshot.
        self.pending = [c for c in checkpoints if c > start_frame or (not resumed and c == start_frame)]

    def due(self, frame: int) -> bool:
        return bool(self.pending) and frame >= self.pending[0]

    def record(self, agent, frame: int, step: int) -> Path:
        checkpoint = self.pending[0]
        self.pending = [c for c in self.pending if c > frame]
        env = self.make_env(self.seed + TRAJECTORY_SEED_OFFSET + checkpoint)
        numpy_state = np.random.get_state()
        states: list[np.ndarray] = []
        episode_index: list[int] = []
        returns: list[float] = []
        devices = [agent.device] if agent.device.type == "cuda" else []
        with torch.random.fork_rng(devices=devices):
            for episode in range(self.episodes):
                time_step = env.reset()
                states.append(env.state())
                total = 0.0
                while not time_step.last:
                    action = agent.act(time_step.observation, step, eval_mode=self.policy == "eval")
                    time_step = env.step(action)
                    states.append(env.state())
                    total += time_step.reward
                episode_index += [episode] * (len(states) - len(episode_index))
                returns.append(total)
        np.random.set_state(numpy_state)
        env.close()
        self.folder.mkdir(exist_ok=True)
        path = self.folder / f"frame_{checkpoint}.npz"
        tmp = path.with_name(path.stem + ".tmp.npz")
        np.savez_compressed(tmp, states=np.asarray(states, np.float32), episode=np.asarray(episode_index),
                            rewards=np.asarray(returns), frame=frame, step=step, policy=self.policy)
        tmp.replace(path)
        return path
