"""The gymnasium adapter: action scaling, terminations vs truncations (through replay into the TD target),
seeding, MuJoCo and PyBullet observations, and the errors for unknown tasks and missing simulators."""

import sys

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium import spaces

from conftest import compose_config
from pixel_b2pd.agents.base import Batch
from pixel_b2pd.config import make_agent
from pixel_b2pd.envs import make_env, rendering
from pixel_b2pd.envs.gym import GymEnv, MujocoGymEnv, PyBulletGymEnv
from pixel_b2pd.replay import ReplayBuffer


class Corridor(gymnasium.Env):
    """Moves by the action along one axis with bounds [-2, 4]; terminates at step ``terminate_at``."""

    def __init__(self, terminate_at: int | None = None):
        self.action_space = spaces.Box(-2.0, 4.0, (1,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.terminate_at = terminate_at
        self.received, self.seeds = [], []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.seeds.append(seed)
        self.t, self.x = 0, float(self.np_random.uniform())
        return np.array([self.x, 0.0]), {}

    def step(self, action):
        self.received.append(float(action[0]))
        self.t += 1
        self.x += float(action[0])
        return np.array([self.x, self.t]), 1.0, self.t == self.terminate_at, False, {}


class CorridorAdapter(GymEnv):
    def render(self, size: int) -> np.ndarray:
        return np.full((size, size, 3), self._env.unwrapped.t, np.uint8)


def corridor(terminate_at=None, max_steps=3, seed=0) -> CorridorAdapter:
    return CorridorAdapter(gymnasium.wrappers.TimeLimit(Corridor(terminate_at), max_steps), "state", seed)


def test_actions_in_minus_one_one_are_rescaled_to_the_envs_bounds_and_clipped():
    env = corridor(max_steps=10)
    env.reset()
    for action in (-1.0, 1.0, 0.0, 0.5, 3.0, -7.0):
        env.step(np.array([action], np.float32))
    assert env._env.unwrapped.received == [-2.0, 4.0, 1.0, 2.5, 4.0, -2.0]
    assert env.action_shape == (1,)


def test_termination_has_discount_zero_and_truncation_discount_one_both_last():
    terminated = corridor(terminate_at=3, max_steps=5)
    truncated = corridor(terminate_at=None, max_steps=3)
    for env, final_discount in ((terminated, 0.0), (truncated, 1.0)):
        first = env.reset()
        assert first.first and not first.last and first.observation.dtype == np.float32
        steps = [env.step(np.zeros(1, np.float32)) for _ in range(3)]
        assert [s.last for s in steps] == [False, False, True]
        assert [s.discount for s in steps] == [1.0, 1.0, final_discount]


def test_only_the_first_reset_is_seeded():
    env = corridor(seed=7)
    first = env.reset().observation
    again = corridor(seed=7).reset().observation
    second = env.reset().observation
    assert env._env.unwrapped.seeds == [7, None]
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, second)


def test_replay_and_td_target_bootstrap_on_truncation_but_not_on_termination():
    cfg = compose_config("task=toy", "agent=drqv2", "obs=state", "nstep=1", "discount=0.9", "agent.hidden_dim=32")
    torch.manual_seed(0)
    targets = {}
    for name, env in (("terminated", corridor(terminate_at=3, max_steps=5)),
                      ("truncated", corridor(terminate_at=None, max_steps=3))):
        agent = make_agent(cfg, env.observation_shape, env.action_shape, torch.device("cpu"))
        replay = ReplayBuffer(100, env.observation_shape, np.float32, 1, env.action_shape, nstep=1, discount=0.9)
        replay.add(env.reset())
        time_step = None
        while time_step is None or not time_step.last:
            action = np.zeros(1, np.float32)
            time_step = env.step(action)
            replay.add(time_step, action)
        # Position 2 holds the observation before the final step; its transition ends the episode.
        batch = Batch.from_numpy(replay.transitions(np.array([2])), torch.device("cpu"))
        next_features = agent.encode_next(batch.next_obs)
        torch.manual_seed(1)
        target, _ = agent.critic_target_value(batch.reward, batch.discount, next_features, step=0)
        torch.manual_seed(1)
        next_action = agent.next_action(next_features, step=0).action
        next_value = torch.min(*agent.critic_target(next_features, next_action))
        targets[name] = (batch.reward.item(), batch.discount.item(), target.item(), next_value.item())
    reward, discount, target, _ = targets["terminated"]
    assert (reward, discount, target) == (1.0, 0.0, 1.0)
    reward, discount, target, next_value = targets["truncated"]
    assert discount == pytest.approx(0.9)
    assert target == pytest.approx(reward + 0.9 * next_value) and abs(next_value) > 1e-4


@pytest.fixture(scope="module")
def gl():
    rendering.require()


def test_mujoco_state_observations_are_float32_vectors():
    env = make_env("mujoco", "hopper", "state", seed=0, action_repeat=1, frame_stack=1, render_size=84)
    assert env.requires_gl and env.observation_shape == (11,) and env.action_shape == (3,)
    observation = env.reset().observation
    assert observation.dtype == np.float32 and observation.shape == (11,)


def robot_pixels(frame: np.ndarray) -> int:
    """How many pixels have the hopper's orange-brown (the floor is green-white, the sky grey-blue)."""
    red, green, blue = frame.astype(int).transpose(2, 0, 1)
    return int(((red > green + 25) & (red > blue + 40)).sum())


@pytest.mark.slow
def test_mujoco_pixels_track_the_robot_as_gymnasium_renders_its_track_camera(gl):
    env = make_env("mujoco", "hopper", "pixels", seed=3, action_repeat=1, frame_stack=1, render_size=48)
    reference = gymnasium.make("Hopper-v5", render_mode="rgb_array", width=48, height=48, camera_name="track")
    reference.unwrapped.model.vis.quality.shadowsize = MujocoGymEnv.shadow_map_size
    first = env.reset().observation
    reference.reset(seed=3)
    assert first.shape == (3, 48, 48) and first.dtype == np.uint8
    action = np.full(3, 0.5, np.float32)
    for _ in range(5):
        observation = env.step(action).observation
        reference.step(action)
    np.testing.assert_array_equal(observation.transpose(1, 2, 0), reference.render())
    assert np.abs(observation.astype(int) - first).mean() > 1.0, "the frame follows the state"
    # Moving the robot 5 m forward keeps it in view: the camera tracks it (gymnasium's default one does not).
    hopper = env.env._env.unwrapped
    assert robot_pixels(env.render(48)) > 20
    qpos = hopper.data.qpos.copy()
    qpos[0] += 5.0
    hopper.set_state(qpos, hopper.data.qvel)
    assert robot_pixels(env.render(48)) > 20
    assert env.render(96).shape == (96, 96, 3), "videos render at their own size"


def test_inverted_pendulum_pixels_frame_the_pole_and_termination_ends_with_discount_zero(gl):
    env = make_env("mujoco", "inverted_pendulum", "pixels", seed=0, action_repeat=1, frame_stack=1, render_size=32)
    first = env.reset().observation
    assert first.shape == (3, 32, 32)
    assert (first.max(axis=0) > 60).mean() > 0.01, "the pole and cart fill part of the frame"
    for _ in range(200):
        time_step = env.step(np.ones(1, np.float32))
        if time_step.last:
            break
    assert time_step.last and time_step.discount == 0.0, "pushing one way makes the pole fall"
    assert not np.array_equal(time_step.observation, first)


def test_pybullet_state_run_seeded_and_float32():
    env = make_env("pybullet", "hopper_bullet", "state", seed=4, action_repeat=1, frame_stack=1, render_size=84)
    assert not env.requires_gl and env.observation_shape == (15,) and env.action_shape == (3,)
    first = env.reset().observation
    np.testing.assert_array_equal(
        first, make_env("pybullet", "hopper_bullet", "state", 4, 1, 1, 84).reset().observation)
    assert first.dtype == np.float32
    rewards = [env.step(np.random.uniform(-1, 1, 3).astype(np.float32)).reward for _ in range(20)]
    assert np.isfinite(rewards).all() and len(set(rewards)) > 1


def test_pybullet_pixels_come_from_its_cpu_renderer_at_render_size():
    env = make_env("pybullet", "walker2d_bullet", "pixels", seed=0, action_repeat=1, frame_stack=1, render_size=40)
    assert not env.requires_gl and env.observation_shape == (3, 40, 40)
    first = env.reset().observation
    assert first.shape == (3, 40, 40) and first.dtype == np.uint8
    for _ in range(10):
        observation = env.step(np.ones(6, np.float32)).observation
    assert np.abs(observation.astype(int) - first).mean() > 1.0
    assert env.render(64).shape == (64, 64, 3)


def test_a_pybullet_env_renders_after_the_processs_first_pybullet_env_is_closed():
    # PyBullet asks client 0 for the GUI camera whatever client is named; CI once failed on it when the
    # garbage collector freed an earlier test's env in the middle of this module's pixel test.
    first = make_env("pybullet", "hopper_bullet", "state", seed=0, action_repeat=1, frame_stack=1, render_size=84)
    first.reset()
    second = make_env("pybullet", "walker2d_bullet", "pixels", seed=0, action_repeat=1, frame_stack=1,
                      render_size=40)
    second.reset()
    first.close()
    assert second.step(np.ones(6, np.float32)).observation.shape == (3, 40, 40)
    assert second.render(64).shape == (64, 64, 3)


def test_a_missing_simulator_package_is_named_with_its_pip_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "pybullet_envs_gymnasium", None)
    with pytest.raises(ImportError, match=r'pip install "pybullet-envs-gymnasium"'):
        PyBulletGymEnv.from_task("ant_bullet", "state", 0, 84)


@pytest.mark.parametrize("suite, name, expected", [
    ("mujoco", "hoper", "Unknown MuJoCo task 'hoper'. Valid names are ant, halfcheetah, hopper,"),
    ("pybullet", "hopper", "hopper_bullet"),
    ("gym", "hopper", "expected one of: dmc, mujoco, pybullet, toy"),
])
def test_unknown_tasks_and_suites_list_the_valid_names(suite, name, expected):
    with pytest.raises(ValueError, match=expected):
        make_env(suite, name, "state", 0, 1, 1, 84)


def test_every_gym_task_has_a_yaml_and_a_camera():
    from conftest import REPO
    from pixel_b2pd.envs.gym import SUITES

    for suite, adapter in SUITES.items():
        for name in adapter.tasks:
            cfg = compose_config(f"task={name}")
            assert (cfg.task.suite, cfg.task.name) == (suite, name)
            assert (REPO / "cfgs" / "task" / f"{name}.yaml").exists()
    assert set(MujocoGymEnv.cameras) == set(MujocoGymEnv.tasks.values())
