"""The one small interface every simulator is adapted to, and the wrappers shared by all.

A simulator adapter returns single observations (one ``(C, H, W)`` uint8 frame
for pixels, a float32 vector for states) and takes actions in ``[-1, 1]``.
:class:`ActionRepeat` and :class:`FrameStack` then turn it into what agents see.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Protocol, cast

import numpy as np


@dataclass
class TimeStep:
    observation: np.ndarray | None   # None only from ``step(action, observe=False)``
    reward: float
    # 0 when the episode terminated (no bootstrapping from the next state);
    # 1 on ordinary steps and on time-limit truncation.
    discount: float
    first: bool
    last: bool


def rescale_action(action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Map an agent's action in [-1, 1] (clipped to it first) linearly onto a simulator's bounds [low, high]."""
    action = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
    return low + (action + 1.0) * 0.5 * (high - low)


def observation_spec(obs_type: str, render_size: int, state_size: int) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype of an adapter's single observation: a ``(3, H, W)`` uint8 frame, or the flat float32 state."""
    if obs_type == "pixels":
        return (3, render_size, render_size), np.dtype(np.uint8)
    return (state_size,), np.dtype(np.float32)


class Env(Protocol):
    observation_shape: tuple[int, ...]
    observation_dtype: np.dtype
    action_shape: tuple[int, ...]
    #: Whether :meth:`render` needs an OpenGL context (MuJoCo-based simulators).
    requires_gl: bool

    def reset(self) -> TimeStep: ...

    def step(self, action: np.ndarray, observe: bool = True) -> TimeStep:
        """Advance one step; with ``observe=False`` the observation may be left None (not rendered)."""
        ...

    def observe(self) -> np.ndarray:
        """The observation of the current state (after a step taken with ``observe=False``)."""
        ...

    def state(self) -> np.ndarray:
        """The simulator's flat float32 state, what ``obs=state`` observes, whatever the observation type."""
        ...

    def render(self, size: int) -> np.ndarray:
        """An ``(size, size, 3)`` uint8 RGB image of the current state, for videos."""
        ...

    def close(self) -> None: ...


class Wrapper:
    def __init__(self, env: Env):
        self.env = env
        self.observation_shape = env.observation_shape
        self.observation_dtype = env.observation_dtype
        self.action_shape = env.action_shape

    def reset(self) -> TimeStep:
        return self.env.reset()

    def step(self, action: np.ndarray, observe: bool = True) -> TimeStep:
        return self.env.step(action, observe)

    def render(self, size: int) -> np.ndarray:
        return self.env.render(size)

    def state(self) -> np.ndarray:
        return self.env.state()

    def close(self) -> None:
        self.env.close()

    def __getattr__(self, name):
        return getattr(self.env, name)


class TimeLimit(Wrapper):
    """End episodes after ``max_steps`` simulator steps, as a truncation (discount stays 1)."""

    def __init__(self, env: Env, max_steps: int):
        super().__init__(env)
        self.max_steps = max_steps
        self._steps = 0

    def reset(self) -> TimeStep:
        self._steps = 0
        return self.env.reset()

    def step(self, action: np.ndarray, observe: bool = True) -> TimeStep:
        time_step = self.env.step(action, observe)
        self._steps += 1
        if self._steps >= self.max_steps:
            time_step.last = True
        return time_step


class ActionRepeat(Wrapper):
    """Repeat each action ``repeats`` times, summing rewards; stops early at the episode's end.

    Only the step whose observation is returned renders one: the repeats in
    between skip it, which for pixels is most of a simulator step's cost.
    """

    def __init__(self, env: Env, repeats: int):
        super().__init__(env)
        self.repeats = repeats

    def step(self, action: np.ndarray, observe: bool = True) -> TimeStep:
        """Always returns the observation, whatever ``observe`` (which :class:`Env` allows)."""
        reward, discount = 0.0, 1.0
        for repeat in range(self.repeats):
            time_step = self.env.step(action, observe=repeat == self.repeats - 1)
            reward += time_step.reward * discount
            discount *= time_step.discount
            if time_step.last:
                break
        if time_step.observation is None:
            time_step.observation = self.env.observe()
        time_step.reward, time_step.discount = reward, discount
        return time_step


class FrameStack(Wrapper):
    """Concatenate the last ``num_frames`` frames along channels; the first frame fills the stack at reset."""

    def __init__(self, env: Env, num_frames: int):
        super().__init__(env)
        self.num_frames = num_frames
        self._frames: deque[np.ndarray] = deque(maxlen=num_frames)
        channels, *rest = env.observation_shape
        self.observation_shape = (channels * num_frames, *rest)

    def _stacked(self, time_step: TimeStep) -> TimeStep:
        time_step.observation = np.concatenate(self._frames, axis=0)
        return time_step

    def reset(self) -> TimeStep:
        time_step = self.env.reset()
        observation = cast(np.ndarray, time_step.observation)   # reset always observes
        for _ in range(self.num_frames):
            self._frames.append(observation)
        return self._stacked(time_step)

    def step(self, action: np.ndarray, observe: bool = True) -> TimeStep:
        """Always returns the (stacked) observation, whatever ``observe`` (which :class:`Env` allows)."""
        time_step = self.env.step(action)
        self._frames.append(cast(np.ndarray, time_step.observation))   # a step with observe=True observes
        return self._stacked(time_step)
