"""The shared wrappers on any simulator: action scaling, time limit, action repeat, frame stacking of vectors."""

import numpy as np
import pytest

from pixel_b2pd.envs import make_env
from pixel_b2pd.envs.base import ActionRepeat, TimeLimit, TimeStep, rescale_action
from pixel_b2pd.replay import ReplayBuffer


class Countdown:
    """Observation [t]; reward t; terminates at step ``terminate_at``; counts the observations it computes."""

    observation_shape, observation_dtype, action_shape, requires_gl = (1,), np.dtype(np.float32), (1,), False

    def __init__(self, terminate_at: int = 100):
        self.terminate_at = terminate_at
        self.observed = 0

    def reset(self) -> TimeStep:
        self.t = 0
        return TimeStep(self.observe(), 0.0, 1.0, True, False)

    def observe(self) -> np.ndarray:
        self.observed += 1
        return np.array([self.t], np.float32)

    def step(self, action, observe: bool = True) -> TimeStep:
        self.t += 1
        end = self.t == self.terminate_at
        return TimeStep(self.observe() if observe else None, float(self.t), 0.0 if end else 1.0, False, end)


def test_rescale_action_maps_the_unit_box_onto_the_bounds_after_clipping():
    low, high = np.array([-2.0, 0.0], np.float32), np.array([4.0, 1.0], np.float32)
    np.testing.assert_allclose(rescale_action(np.array([-1.0, 1.0]), low, high), [-2.0, 1.0])
    np.testing.assert_allclose(rescale_action(np.array([0.0, 0.5]), low, high), [1.0, 0.75])
    np.testing.assert_allclose(rescale_action(np.array([9.0, -9.0]), low, high), [4.0, 0.0])


def test_time_limit_truncates_with_discount_one():
    env = TimeLimit(Countdown(), max_steps=2)
    env.reset()
    steps = [env.step(None), env.step(None)]
    assert [(s.last, s.discount) for s in steps] == [(False, 1.0), (True, 1.0)]


def test_action_repeat_sums_rewards_and_stops_at_a_termination_with_discount_zero():
    env = ActionRepeat(Countdown(terminate_at=5), repeats=3)
    env.reset()
    first, second = env.step(None), env.step(None)
    assert (first.reward, first.discount, first.last) == (1 + 2 + 3, 1.0, False)
    assert (second.reward, second.discount, second.last) == (4 + 5, 0.0, True)


def test_action_repeat_computes_one_observation_per_agent_step_even_when_stopping_early():
    inner = Countdown(terminate_at=5)
    env = ActionRepeat(TimeLimit(inner, max_steps=100), repeats=3)
    env.reset()
    first, second = env.step(None), env.step(None)
    assert inner.observed == 1 + 2, "the reset's, then one per agent step"
    assert first.observation.tolist() == [3.0] and second.observation.tolist() == [5.0]


def test_dmc_pixels_render_once_per_agent_step(monkeypatch):
    from pixel_b2pd.envs.dmc import DMCEnv

    rendered = []
    monkeypatch.setattr(DMCEnv, "render", lambda self, size: rendered.append(size) or np.zeros((size, size, 3)))
    env = make_env("dmc", "cartpole_swingup", "pixels", seed=0, action_repeat=4, frame_stack=3, render_size=16)
    env.reset()
    for _ in range(5):
        env.step(np.zeros(1, np.float32))
    assert len(rendered) == 1 + 5


@pytest.mark.parametrize("suite, name", [("dmc", "cartpole_swingup"), ("toy", "toy")])
def test_state_is_what_obs_state_observes_whatever_the_observation_type(suite, name, monkeypatch):
    from pixel_b2pd.envs.dmc import DMCEnv

    monkeypatch.setattr(DMCEnv, "render", lambda self, size: np.zeros((size, size, 3), np.uint8))
    pixels = make_env(suite, name, "pixels", seed=0, action_repeat=2, frame_stack=3, render_size=16)
    states = make_env(suite, name, "state", seed=0, action_repeat=2, frame_stack=1, render_size=16)
    pixel_step, state_step = pixels.reset(), states.reset()
    start = pixels.state()
    actions = np.random.default_rng(0).uniform(-1, 1, (4, *pixels.action_shape)).astype(np.float32)
    for action in actions:
        assert pixel_step.observation.shape == (9, 16, 16)
        assert pixels.state().dtype == np.float32
        np.testing.assert_array_equal(pixels.state(), state_step.observation)
        np.testing.assert_array_equal(states.state(), state_step.observation)
        pixel_step, state_step = pixels.step(action), states.step(action)
    assert not np.array_equal(pixels.state(), start), "the actions moved the simulator"


def test_frame_stack_concatenates_state_vectors_and_replay_rebuilds_them():
    env = make_env("toy", "toy", "state", seed=0, action_repeat=1, frame_stack=3, render_size=84)
    assert env.observation_shape == (6,)
    first = env.reset().observation
    np.testing.assert_array_equal(first, np.tile(first[:2], 3))
    replay = ReplayBuffer(50, (2,), np.float32, 3, (2,), nstep=1, discount=0.99)
    replay.add(env.reset())
    observations = []
    for _ in range(4):
        time_step = env.step(np.ones(2, np.float32))
        replay.add(time_step, np.ones(2, np.float32))
        observations.append(time_step.observation)
    assert observations[-1].shape == (6,)
    np.testing.assert_allclose(observations[-1][:4], observations[-2][2:])
    batch = replay.transitions(np.array([2]))
    np.testing.assert_array_equal(batch["obs"][0], observations[1])
    np.testing.assert_array_equal(batch["next_obs"][0], observations[2])
