"""Gymnasium simulators behind the env interface: MuJoCo (``-v5`` ids), PyBullet and the toy task.

:class:`GymEnv` adapts a gymnasium env: actions in [-1, 1] are rescaled to the
env's bounds; ``terminated`` ends the episode with discount 0 (nothing to
bootstrap from) and ``truncated`` ends it with discount 1 (the TD target
bootstraps from the last observation); observations are float32 vectors, or
``(3, H, W)`` uint8 frames of :meth:`GymEnv.render` at ``render_size``. Only the
first reset is seeded; later resets continue the env's own random stream.
A subclass per simulator names its tasks and the package that provides them,
and draws frames at any size (observations and videos differ in size).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import gymnasium
import numpy as np
from gymnasium import spaces

from pixel_b2pd.envs import rendering, toy
from pixel_b2pd.envs.base import TimeStep, observation_spec, rescale_action

if TYPE_CHECKING:
    from gymnasium.envs.mujoco.mujoco_env import MujocoEnv


class GymEnv:
    """One gymnasium env with pixel_b2pd's interface; subclasses say how to draw a frame (:meth:`render`)."""

    requires_gl = False
    #: The simulator's name in messages.
    title = "gymnasium"
    #: ``task=`` name -> gymnasium id.
    tasks: dict[str, str] = {}
    #: Modules the simulator needs, and the pip package that provides them.
    modules: tuple[str, ...] = ()
    package = ""

    def __init__(self, env: gymnasium.Env, obs_type: str, seed: int, render_size: int = 84):
        space = env.action_space
        if not (isinstance(space, spaces.Box) and np.isfinite(space.low).all() and np.isfinite(space.high).all()):
            raise ValueError(
                f"{env.spec.id if env.spec else env} has action space {space}; pixel_b2pd's agents need a "
                "bounded continuous (Box) action space to rescale their [-1, 1] actions onto."
            )
        self._env = env
        self._obs_type = obs_type
        self._seed: int | None = seed
        self._render_size = render_size
        self._action_low = space.low.astype(np.float32)
        self._action_high = space.high.astype(np.float32)
        self.action_shape = space.shape
        self.observation_shape, self.observation_dtype = observation_spec(
            obs_type, render_size, int(np.prod(cast(tuple[int, ...], env.observation_space.shape))))   # a Box's

    @classmethod
    def from_task(cls, name: str, obs_type: str, seed: int, render_size: int) -> GymEnv:
        if name not in cls.tasks:
            raise ValueError(f"Unknown {cls.title} task {name!r}. Valid names are {', '.join(sorted(cls.tasks))}.")
        if cls.requires_gl:
            rendering.configure()   # before the simulator's first import, which reads MUJOCO_GL
        for module in cls.modules:
            try:
                importlib.import_module(module)
            except ImportError as error:
                raise ImportError(
                    f"The {cls.title} task {name!r} needs the Python package {cls.package}, which is not "
                    f"installed here ({error}). Install it with `pip install \"{cls.package}\"`, or pick a "
                    "task of another simulator."
                ) from error
        if obs_type == "pixels" and cls.requires_gl:
            rendering.require()
        return cls(cls.make(cls.tasks[name]), obs_type, seed, render_size)

    @classmethod
    def make(cls, env_id: str) -> gymnasium.Env:
        return gymnasium.make(env_id, render_mode="rgb_array")

    def render(self, size: int) -> np.ndarray:
        """An ``(size, size, 3)`` uint8 RGB image of the current state."""
        raise NotImplementedError

    def observe(self) -> np.ndarray:
        if self._obs_type == "pixels":
            return self.render(self._render_size).transpose(2, 0, 1).copy()
        return self.state()

    def state(self) -> np.ndarray:
        return np.asarray(self._observation, dtype=np.float32).ravel()

    def reset(self) -> TimeStep:
        self._observation, _ = self._env.reset(seed=self._seed)
        self._seed = None
        return TimeStep(self.observe(), 0.0, 1.0, first=True, last=False)

    def step(self, action: np.ndarray, observe: bool = True) -> TimeStep:
        self._observation, reward, terminated, truncated, _ = self._env.step(
            rescale_action(action, self._action_low, self._action_high))
        return TimeStep(self.observe() if observe else None, float(reward), discount=0.0 if terminated else 1.0,
                        first=False, last=bool(terminated or truncated))

    def close(self) -> None:
        self._env.close()


@dataclass(frozen=True)
class FreeCamera:
    """A MuJoCo free camera looking at ``lookat`` from ``distance`` (degrees for the angles)."""

    lookat: tuple[float, float, float]
    distance: float
    elevation: float = 0.0
    azimuth: float = 90.0


class MujocoGymEnv(GymEnv):
    """Gymnasium's MuJoCo tasks, drawn with ``mujoco.Renderer`` from one camera per task, at any size.

    The locomotion models' own ``track`` camera follows the torso's centre of
    mass (gymnasium renders it with ``camera_name="track"``; by default gymnasium
    1.x renders a free camera that stays put, so a running robot leaves the
    picture). The pendulums have no model camera: a fixed side view frames their
    rail and upright pole.

    Shadows use a 1024-pixel shadow map instead of the models' 4096: at 84x84
    the images differ in a few edge pixels (mean difference under 0.1 of 255),
    and software (CPU) rendering is about 2.5x faster. DMC's models use 2048.
    """

    requires_gl = True
    title = "MuJoCo"
    tasks = {
        "halfcheetah": "HalfCheetah-v5", "ant": "Ant-v5", "hopper": "Hopper-v5", "walker2d": "Walker2d-v5",
        "humanoid": "Humanoid-v5", "inverted_double_pendulum": "InvertedDoublePendulum-v5",
        "inverted_pendulum": "InvertedPendulum-v5",
    }
    modules = ("mujoco",)
    package = "gymnasium[mujoco]"
    shadow_map_size = 1024
    cameras: dict[str, str | FreeCamera] = {
        "HalfCheetah-v5": "track", "Ant-v5": "track", "Hopper-v5": "track", "Walker2d-v5": "track",
        "Humanoid-v5": "track",
        "InvertedPendulum-v5": FreeCamera(lookat=(0.0, 0.0, 0.3), distance=2.6),
        "InvertedDoublePendulum-v5": FreeCamera(lookat=(0.0, 0.0, 0.55), distance=2.9),
    }

    def __init__(self, env: gymnasium.Env, obs_type: str, seed: int, render_size: int = 84):
        super().__init__(env, obs_type, seed, render_size)
        self._renderers: dict = {}
        assert env.spec is not None, "gymnasium.make sets it"
        self._camera = self._mjv_camera(self.cameras[env.spec.id])

    @classmethod
    def make(cls, env_id: str) -> gymnasium.Env:
        return gymnasium.make(env_id)

    @staticmethod
    def _mjv_camera(camera: str | FreeCamera):
        if isinstance(camera, str):
            return camera
        import mujoco

        mjv_camera = mujoco.MjvCamera()
        mjv_camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        mjv_camera.lookat[:] = camera.lookat
        mjv_camera.distance, mjv_camera.elevation, mjv_camera.azimuth = (
            camera.distance, camera.elevation, camera.azimuth)
        return mjv_camera

    def render(self, size: int) -> np.ndarray:
        import mujoco

        unwrapped = cast("MujocoEnv", self._env.unwrapped)
        model, data = unwrapped.model, unwrapped.data
        if size not in self._renderers:
            # The offscreen framebuffer must be at least as large as the image.
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, size)
            model.vis.global_.offheight = max(model.vis.global_.offheight, size)
            model.vis.quality.shadowsize = min(model.vis.quality.shadowsize, self.shadow_map_size)
            self._renderers[size] = mujoco.Renderer(model, size, size)
        renderer = self._renderers[size]
        renderer.update_scene(data, camera=self._camera)
        return renderer.render()

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
        super().close()


class PyBulletGymEnv(GymEnv):
    """pybullet-envs-gymnasium's locomotion tasks; frames from PyBullet's CPU renderer and the envs' chase camera.

    In PyBullet's DIRECT mode (no GUI) ``getCameraImage`` falls back to its
    software TinyRenderer, so pixels need no OpenGL.
    """

    title = "PyBullet"
    tasks = {
        "halfcheetah_bullet": "HalfCheetahBulletEnv-v0", "ant_bullet": "AntBulletEnv-v0",
        "hopper_bullet": "HopperBulletEnv-v0", "walker2d_bullet": "Walker2DBulletEnv-v0",
    }
    modules = ("pybullet", "pybullet_envs_gymnasium")
    package = "pybullet-envs-gymnasium"

    def __init__(self, env: gymnasium.Env, obs_type: str, seed: int, render_size: int = 84):
        super().__init__(env, obs_type, seed, render_size)
        # The envs' render first moves the GUI's debug camera, which DIRECT mode does not have, through
        # getDebugVisualizerCamera; PyBullet 3.2.7 sends that to client 0 whatever client is named, so once
        # the process's first env is gone every other env's render raises "Not connected to physics server".
        # The frame itself comes from a view matrix on the robot and does not depend on that camera.
        cast(Any, env.unwrapped).camera_adjust = lambda: None

    def render(self, size: int) -> np.ndarray:
        bullet_env: Any = self._env.unwrapped   # pybullet_envs_gymnasium's, untyped
        bullet_env._render_width = bullet_env._render_height = size
        return cast(np.ndarray, self._env.render())   # render_mode="rgb_array": a frame


class ToyGymEnv(GymEnv):
    """The paper's toy task (:mod:`pixel_b2pd.envs.toy`), drawn without OpenGL."""

    title = "toy"
    tasks = {"toy": toy.ENV_ID}

    def render(self, size: int) -> np.ndarray:
        return cast(toy.ToyEnv, self._env.unwrapped).draw(size)


SUITES: dict[str, type[GymEnv]] = {"mujoco": MujocoGymEnv, "pybullet": PyBulletGymEnv, "toy": ToyGymEnv}


def make_gym_env(suite: str, name: str, obs_type: str, seed: int, render_size: int) -> GymEnv:
    if suite not in SUITES:
        raise ValueError(
            f"Unknown simulator suite {suite!r} for task {name!r}; expected one of: dmc, {', '.join(SUITES)}."
        )
    return SUITES[suite].from_task(name, obs_type, seed, render_size)
