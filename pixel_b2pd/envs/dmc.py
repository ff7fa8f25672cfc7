"""DeepMind Control Suite tasks, by ``domain_task`` name (e.g. ``walker_walk``, ``cup_catch``)."""

from __future__ import annotations

import numpy as np

from pixel_b2pd.envs import rendering
from pixel_b2pd.envs.base import TimeStep, observation_spec, rescale_action

# DrQ-v2's short names for domains whose own name has an underscore.
ALIASES = {"cup": "ball_in_cup"}


def all_tasks() -> dict[str, tuple[str, str]]:
    """Every DMC task name this adapter accepts, mapped to its (domain, task)."""
    rendering.configure()
    from dm_control import suite

    names = {f"{domain}_{task}": (domain, task) for domain, task in suite.ALL_TASKS}
    for short, domain in ALIASES.items():
        names.update({f"{short}_{task}": (domain, task) for d, task in suite.ALL_TASKS if d == domain})
    return names


class DMCEnv:
    """A DMC task with actions in [-1, 1] and pixel (camera 2 for quadruped, 0 otherwise) or flat state observations."""

    requires_gl = True

    def __init__(self, name: str, obs_type: str, seed: int, render_size: int = 84):
        tasks = all_tasks()
        if name not in tasks:
            raise ValueError(
                f"Unknown DeepMind Control task {name!r}. Valid names are "
                f"{', '.join(sorted(tasks))}."
            )
        if obs_type == "pixels":
            rendering.require()
        from dm_control import suite

        domain, task = tasks[name]
        self._env = suite.load(domain, task, task_kwargs={"random": seed}, visualize_reward=False)
        self._obs_type = obs_type
        self._render_size = render_size
        self._camera_id = 2 if domain == "quadruped" else 0
        spec = self._env.action_spec()
        self._action_low = spec.minimum.astype(np.float32)
        self._action_high = spec.maximum.astype(np.float32)
        self.action_shape = spec.shape
        state_size = sum(int(np.prod(s.shape)) for s in self._env.observation_spec().values())
        self.observation_shape, self.observation_dtype = observation_spec(obs_type, render_size, state_size)

    def observe(self) -> np.ndarray:
        if self._obs_type == "pixels":
            return self.render(self._render_size).transpose(2, 0, 1).copy()
        return self.state()

    def state(self) -> np.ndarray:
        return np.concatenate(
            [np.asarray(v, dtype=np.float32).ravel() for v in self._dm_time_step.observation.values()]
        )

    def _time_step(self, dm_time_step, observe: bool = True) -> TimeStep:
        self._dm_time_step = dm_time_step
        return TimeStep(
            observation=self.observe() if observe else None,
            reward=float(dm_time_step.reward or 0.0),
            discount=float(1.0 if dm_time_step.discount is None else dm_time_step.discount),
            first=dm_time_step.first(),
            last=dm_time_step.last(),
        )

    def reset(self) -> TimeStep:
        return self._time_step(self._env.reset())

    def step(self, action: np.ndarray, observe: bool = True) -> TimeStep:
        return self._time_step(self._env.step(rescale_action(action, self._action_low, self._action_high)), observe)

    def render(self, size: int) -> np.ndarray:
        return self._env.physics.render(height=size, width=size, camera_id=self._camera_id)

    def close(self) -> None:
        self._env.close()
