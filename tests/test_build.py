"""build(cfg): the run's parts from its configuration, the same for the trainer and the benchmarks."""

import numpy as np
import pytest
import torch

from conftest import STATE_TINY, TINY, compose_config, state_workspace
from pixel_b2pd import build as build_module
from pixel_b2pd.bench.measure import TrainingLoop
from pixel_b2pd.build import build
from pixel_b2pd.errors import ConfigError
from pixel_b2pd.snapshot import rng_state, set_rng_state


def test_the_parts_follow_the_configuration():
    parts = build(compose_config(*STATE_TINY, "agent=b2pd_sac", "replay_capacity=77", "precision=auto"))
    assert parts.cfg.precision in ("fp32", "bf16") and parts.agent.precision == parts.cfg.precision
    assert parts.agent.b2pd is not None and parts.agent.obs_type == "state"
    assert parts.replay.capacity == 77 and parts.replay.frame_shape == parts.train_env.observation_shape
    assert parts.agent.action_dim == int(np.prod(parts.train_env.action_shape))
    # The evaluation environment is seeded apart from the training one.
    assert not np.array_equal(parts.train_env.reset().observation, parts.eval_env.reset().observation)
    parts.close()


def test_a_pixel_run_stores_each_stacked_frame_once():
    parts = build(compose_config("task=cartpole_swingup", "obs=pixels", "agent=drqv2", *TINY))
    assert parts.train_env.observation_shape == (9, 64, 64)
    assert parts.replay.frame_shape == (3, 64, 64) and parts.replay.frame_stack == 3
    parts.close()


def test_two_builds_of_one_configuration_are_the_same_run():
    first, second = (build(compose_config(*STATE_TINY, "seed=5")) for _ in range(2))
    for a, b in zip(first.agent.state_dict().values(), second.agent.state_dict().values()):
        assert torch.equal(a, b)
    assert np.array_equal(first.train_env.reset().observation, second.train_env.reset().observation)
    other = build(compose_config(*STATE_TINY, "seed=6"))
    assert not torch.equal(next(iter(first.agent.parameters())), next(iter(other.agent.parameters())))


@pytest.mark.parametrize("native", [False, True])
def test_bf16_without_native_bfloat16_is_built_with_a_warning_that_says_what_to_use(monkeypatch, recwarn, native):
    monkeypatch.setattr(build_module, "native_bf16", lambda device: native)
    for precision in ("fp32", "bf16"):
        build(compose_config(*STATE_TINY, f"precision={precision}")).close()
    slow = [str(w.message) for w in recwarn if "precision=bf16" in str(w.message)]
    if native:
        assert slow == []
    else:
        assert len(slow) == 1 and "Use precision=auto" in slow[0] and "emulates" in slow[0]


def test_an_invalid_configuration_builds_nothing(monkeypatch):
    def unexpected(*args, **kwargs):
        raise AssertionError("an environment was built for an invalid configuration")

    monkeypatch.setattr(build_module, "make_env", unexpected)
    with pytest.raises(ConfigError, match="batch_size=0"):
        build(compose_config(*STATE_TINY, "batch_size=0"))


def test_the_benchmarks_loop_trains_what_the_trainer_trains(tmp_path):
    """From one configuration, the bench's TrainingLoop on build(cfg) ends with the weights a Workspace's run has."""
    parts = build(compose_config(*STATE_TINY, "agent=sac"))
    built = rng_state()   # the global random streams as build() leaves them; the Workspace below seeds them again
    workspace = state_workspace(tmp_path, "agent=sac")
    assert workspace.cfg == parts.cfg
    workspace.train()
    set_rng_state(built)
    seed_steps = parts.cfg.num_seed_frames // parts.cfg.action_repeat
    loop = TrainingLoop(parts)
    loop.run(seed_steps, update=False)
    loop.run(parts.cfg.num_train_frames // parts.cfg.action_repeat - seed_steps, update=True)
    assert workspace.agent.num_updates == parts.agent.num_updates > 0
    for a, b in zip(workspace.agent.parameters(), parts.agent.parameters()):
        assert torch.equal(a, b)
