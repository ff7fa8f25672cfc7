"""Evaluation episodes; Q bias against returns computed by hand; trajectory checkpoints end to end, leaving
training unchanged."""

import numpy as np
import pytest
import torch

from conftest import TINY, compose_config, read_csv, run_train
from pixel_b2pd.analysis.runs import find_runs
from pixel_b2pd.analysis.toy_heatmap import write_toy_heatmap
from pixel_b2pd.config import make_agent
from pixel_b2pd.envs import make_env
from pixel_b2pd.envs.base import TimeStep
from pixel_b2pd.errors import ConfigError
from pixel_b2pd.evaluation import QBias, TrajectoryRecorder, run_episodes
from pixel_b2pd.validation import validate

TIMING = {"fps", "total_time", "eval_time"}


class ConstantCritic:
    """q_value = 10 * observation[0], to check which pairs are scored."""

    device = torch.device("cpu")

    def q_value(self, obs, action):
        return 10.0 * obs[:, :1]


def episode(q_bias, rewards, terminated):
    for t, reward in enumerate(rewards):
        last = t == len(rewards) - 1
        q_bias.add(np.array([float(t)], np.float32), np.zeros(1, np.float32),
                   TimeStep(np.zeros(1), reward, 0.0 if (last and terminated) else 1.0, False, last))


def test_terminated_episode_scores_every_pair_against_its_exact_return():
    q_bias = QBias(ConstantCritic(), discount=0.5, tail_weight=0.25)
    episode(q_bias, [1.0, 2.0, 3.0], terminated=True)
    # G_2 = 3, G_1 = 2 + 0.5 * 3 = 3.5, G_0 = 1 + 0.5 * 3.5 = 2.75; Q = 0, 10, 20
    result = q_bias.result()
    assert result["q_pairs"] == 3
    assert result["q_true_return"] == pytest.approx((2.75 + 3.5 + 3.0) / 3)
    assert result["q_estimate"] == pytest.approx(10.0)
    assert result["q_bias"] == pytest.approx(10.0 - (2.75 + 3.5 + 3.0) / 3)
    empty = QBias(ConstantCritic(), discount=0.5, tail_weight=0.25).result()
    assert empty == {"q_estimate": None, "q_true_return": None, "q_bias": None, "q_pairs": 0}


def test_truncated_episode_leaves_out_pairs_near_its_end():
    # gamma^k <= 0.25 needs k >= 2 steps left: of 3 pairs, t = 0 (3 left) and t = 1 (2 left) are kept.
    q_bias = QBias(ConstantCritic(), discount=0.5, tail_weight=0.25)
    episode(q_bias, [1.0, 2.0, 3.0], terminated=False)
    episode(q_bias, [4.0], terminated=False)   # too short: nothing kept
    result = q_bias.result()
    assert result["q_pairs"] == 2
    assert result["q_true_return"] == pytest.approx((2.75 + 3.5) / 2)
    assert result["q_estimate"] == pytest.approx(5.0)


@pytest.mark.parametrize("override, message", [("q_bias_tail_weight=0", "q_bias_tail_weight"),
                                               ("trajectory_policy=greedy", "trajectory_policy"),
                                               ("trajectory_episodes=0", "trajectory_episodes")])
def test_diagnostic_options_are_validated(override, message):
    with pytest.raises(ConfigError, match=message):
        validate(compose_config("task=toy", "obs=state", override))


def test_agent_q_value_is_the_min_of_the_twin_critics():
    cfg = compose_config("task=toy", "obs=state", "agent.hidden_dim=16")
    agent = make_agent(cfg, (2,), (2,), torch.device("cpu"))
    obs, action = torch.rand(5, 2), torch.rand(5, 2) * 2 - 1
    with torch.no_grad(), agent.autocast():   # the precision the agent computes in (precision=auto)
        q1, q2 = agent.critic(agent.encoder(obs), action)
    torch.testing.assert_close(agent.q_value(obs, action), torch.min(q1, q2))


TOY = ("task=toy", "obs=state", *TINY, "num_train_frames=180", "q_bias_tail_weight=1.0")


@pytest.mark.slow
def test_trajectories_at_checkpoints_leave_the_training_run_unchanged(tmp_path):
    with_trajectories, without = tmp_path / "with", tmp_path / "without"
    run_train(with_trajectories, *TOY, "trajectory_checkpoints=[0,90]", "trajectory_episodes=3")
    run_train(without, *TOY)
    saved = sorted(p.name for p in (with_trajectories / "trajectories").iterdir())
    assert saved == ["frame_0.npz", "frame_90.npz"]
    with np.load(with_trajectories / "trajectories" / "frame_90.npz") as data:
        # 3 episodes of 60 steps (max_episode_frames=60), each with its initial state
        assert data["states"].shape == (3 * 61, 2) and data["rewards"].shape == (3,)
        assert np.array_equal(np.bincount(data["episode"]), [61, 61, 61]) and int(data["frame"]) == 90
        assert data["states"].min() >= 0.0 and data["states"].max() <= 6.0
    rows = read_csv(with_trajectories / "eval.csv")
    assert all(int(row["q_pairs"]) == 60 for row in rows) and rows[-1]["q_bias"] != ""
    assert rows[-1]["actor_entropy"] != ""
    strip = [{k: v for k, v in row.items() if k not in TIMING} for row in rows]
    assert strip == [{k: v for k, v in row.items() if k not in TIMING} for row in read_csv(without / "eval.csv")]
    # ... and the toy figure reads them back.
    paths = write_toy_heatmap(find_runs([with_trajectories]), tmp_path / "figs", checkpoints=(0, 90))
    assert [p.name for p in paths] == ["toy_heatmap.png", "toy_heatmap.pdf"]


class SteadyPixelAgent:
    """Acts (0.5, 0.5) from 3 stacked 16x16 frames, which it checks it is given."""

    device = torch.device("cpu")

    def act(self, observation, step, eval_mode):
        assert observation.shape == (9, 16, 16) and observation.dtype == np.uint8
        return np.full(2, 0.5, np.float32)


def test_trajectories_of_a_pixel_agent_are_the_toy_tasks_positions(tmp_path):
    def make_pixel_env(seed):
        return make_env("toy", "toy", "pixels", seed=seed, action_repeat=1, frame_stack=3, render_size=16,
                        max_episode_frames=20)

    recorder = TrajectoryRecorder(tmp_path, [0], 2, "eval", make_env=make_pixel_env, seed=1, start_frame=0,
                                  resumed=False)
    with np.load(recorder.record(SteadyPixelAgent(), 0, 0)) as data:
        states, episode = data["states"], data["episode"]
    assert states.shape == (2 * 21, 2) and np.array_equal(np.bincount(episode), [21, 21])
    for one in (states[episode == 0], states[episode == 1]):
        assert np.abs(one[0] - 0.5).max() <= 0.1, "each episode starts near (0.5, 0.5)"
        np.testing.assert_allclose(np.diff(one, axis=0), 0.05, atol=1e-6)   # 0.1 * 0.5 per step


def test_trajectory_checkpoints_are_recorded_in_frame_order(tmp_path):
    def recorder(checkpoints):
        return TrajectoryRecorder(tmp_path, checkpoints, 10, "explore", make_env=None, seed=1,
                                  start_frame=0, resumed=False)

    assert recorder([]).due(10**9) is False
    assert recorder([0, 5000, 100]).pending == [0, 100, 5000]


def test_a_resumed_run_records_only_the_checkpoints_after_its_snapshot(tmp_path):
    resumed = TrajectoryRecorder(tmp_path, [100, 200, 300], 1, "eval", make_env=None, seed=1,
                                 start_frame=200, resumed=True)
    assert resumed.pending == [300] and not resumed.due(299) and resumed.due(300)


class CountingEnv:
    """Episodes of ``length`` steps with reward 1.0 each."""

    def __init__(self, length: int):
        self.length, self.t = length, 0

    def reset(self) -> TimeStep:
        self.t = 0
        return TimeStep(np.zeros(1, np.float32), 0.0, 1.0, True, False)

    def step(self, action) -> TimeStep:
        self.t += 1
        return TimeStep(np.full(1, self.t, np.float32), 1.0, 1.0, False, self.t == self.length)


class MeanActionAgent:
    """An agent's acting interface: act, and the episode calls its extensions follow (ALH's hypothesis)."""

    def __init__(self):
        self.calls = []
        self.events = []

    def act(self, observation, step, eval_mode):
        self.calls.append((step, eval_mode))
        return np.zeros(1, np.float32)

    def start_episode(self, evaluation):
        self.events.append(("start", evaluation))

    def observe(self, observation, action, reward, evaluation):
        self.events.append(("observe", float(observation[0]), reward, evaluation))

    def end_evaluation(self):
        self.events.append(("end",))


class FakeVideo:
    def __init__(self):
        self.events = []

    def init(self, env, enabled=True):
        self.events.append(("init", enabled))

    def record(self, env):
        self.events.append("frame")

    def save(self, name):
        self.events.append(("save", name))


def test_evaluation_episodes_sum_rewards_and_steps_with_the_mean_action():
    agent, video, seen, started = MeanActionAgent(), FakeVideo(), [], []
    totals = run_episodes(agent, CountingEnv(4), 3, step=7, video=video, video_name="90.mp4",
                          check=seen.append, on_episode=started.append)
    assert totals == (12.0, 12)
    assert set(agent.calls) == {(7, True)} and len(agent.calls) == 12
    assert len(seen) == 12 and started == [0, 1, 2]
    assert video.events[0] == ("init", True) and video.events.count(("init", False)) == 2   # only the first
    assert video.events.count(("save", "90.mp4")) == 3
    # Each episode starts as an evaluation's, each step is observed with its reward, and the evaluation ends once.
    first_episode = [("start", True)] + [("observe", float(t), 1.0, True) for t in range(4)]
    assert agent.events == first_episode * 3 + [("end",)]


def test_an_interrupted_evaluation_returns_nothing_and_drops_its_frames():
    agent, video = MeanActionAgent(), FakeVideo()
    totals = run_episodes(agent, CountingEnv(10), 2, step=0, video=video, interrupted=lambda: len(agent.calls) >= 3)
    assert totals is None and len(agent.calls) == 3
    assert agent.events[-1] == ("end",), "an interrupted evaluation still hands the training rollout back"
    assert video.events[-1] == ("init", False) and ("save", "eval.mp4") not in video.events
