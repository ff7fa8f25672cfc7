"""SAC's losses on a tiny fixed batch against values computed here, its temperature, and tiny training runs."""

import math

import numpy as np
import pytest
import torch

from conftest import AGENT_RUNTIME, check_critic_step, fixed_batch
from pixel_b2pd.agents.base import Batch
from pixel_b2pd.agents.sac import SACAgent
from pixel_b2pd.options import SACOptions, defaults

LOG_STD_BOUNDS = (-5.0, 2.0)


def make_agent(obs_type="state", **overrides) -> SACAgent:
    obs_shape = (9, 32, 32) if obs_type == "pixels" else (7,)
    kwargs = defaults(SACOptions, **AGENT_RUNTIME, obs_shape=obs_shape, action_shape=(2,), obs_type=obs_type, lr=1e-3,
                  feature_dim=8 if obs_type == "pixels" else None, hidden_dim=16, critic_target_tau=0.005,
                  num_expl_steps=10, augmentation="shift", init_temperature=0.5, alpha_lr=1e-2,
                  log_std_bounds=LOG_STD_BOUNDS)
    kwargs.update(overrides)
    return SACAgent(**kwargs)


def make_batch(obs_type="state", n=6) -> Batch:
    # The last transition is terminal.
    return fixed_batch((9, 32, 32) if obs_type == "pixels" else (7,), n, terminal_last=True)


def squashed_sample(actor, features):
    """A tanh-Gaussian sample and its log-probability, written out from the SAC paper (its appendix C)."""
    mean, raw_log_std = actor(features)
    low, high = LOG_STD_BOUNDS
    log_std = low + 0.5 * (high - low) * (torch.tanh(raw_log_std) + 1)
    std = log_std.exp()
    pre_tanh = mean + std * torch.randn_like(mean)
    action = torch.tanh(pre_tanh)
    gaussian = -0.5 * ((pre_tanh - mean) / std) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    log_prob = (gaussian - torch.log(1 - action ** 2)).sum(-1, keepdim=True)
    return action, log_prob


def test_critic_target_has_the_entropy_term_on_the_next_action_and_min_of_target_twins():
    torch.manual_seed(0)
    agent = make_agent()
    batch = make_batch()

    def soft_target():
        next_action, next_log_prob = squashed_sample(agent.actor, batch.next_obs)
        tq1, tq2 = agent.critic_target(batch.next_obs, next_action)
        return batch.reward + batch.discount * (torch.min(tq1, tq2) - 0.5 * next_log_prob)

    check_critic_step(agent, batch, soft_target)
    # The terminal transition's target is its reward alone.
    target, _ = agent.critic_target_value(batch.reward, batch.discount, batch.next_obs, step=100)
    assert torch.isclose(target[-1], batch.reward[-1]).all()


def test_actor_loss_is_alpha_log_prob_minus_min_q_and_trains_only_the_actor():
    torch.manual_seed(0)
    agent = make_agent()
    torch.manual_seed(0)
    fresh = make_agent()   # the same initial weights
    batch = make_batch()
    torch.manual_seed(2)
    metrics = agent.update_actor(batch.obs, step=100)
    torch.manual_seed(2)
    with torch.no_grad():
        action, log_prob = squashed_sample(fresh.actor, batch.obs)
        q = torch.min(*fresh.critic(batch.obs, action))
        expected = (0.5 * log_prob - q).mean()
    assert np.isclose(metrics["actor_loss"], expected.item(), atol=1e-5)
    assert all(torch.equal(a, b) for a, b in zip(agent.critic.parameters(), fresh.critic.parameters()))
    assert any(not torch.equal(a, b) for a, b in zip(agent.actor.parameters(), fresh.actor.parameters()))


@pytest.mark.parametrize("target_entropy, direction", [(50.0, +1), (-50.0, -1)])
def test_temperature_loss_and_its_gradient_sign(target_entropy, direction):
    torch.manual_seed(0)
    agent = make_agent(target_entropy=target_entropy)
    batch = make_batch()
    actor_step = agent.actor_objective(batch.obs, agent.critic.embed(batch.obs), step=100)
    log_prob = actor_step.log_prob.detach()
    expected = (0.5 * (-log_prob - target_entropy)).mean()
    metrics = agent.after_actor_step(actor_step)
    assert np.isclose(metrics["alpha_loss"], expected.item(), atol=1e-5)
    # The entropy -log pi is far below (above) the target: the temperature must rise (fall).
    assert np.sign(metrics["alpha"] - 0.5) == direction
    assert np.isclose(math.log(metrics["alpha"]), math.log(0.5) + direction * 1e-2, atol=1e-4), \
        "one Adam step of lr 1e-2 on log alpha"


def test_default_target_entropy_is_minus_action_dim_and_std_is_bounded():
    agent = make_agent()
    assert agent.target_entropy == -2.0
    features = torch.randn(64, 7) * 100
    std = agent.policy(features, 0).std
    assert torch.all(std >= math.exp(-5) - 1e-9) and torch.all(std <= math.exp(2) + 1e-6)


def test_update_returns_exactly_the_metric_names_and_acting_follows_the_phases():
    torch.manual_seed(0)
    agent = make_agent("pixels")
    metrics = agent.update(make_batch("pixels"), step=100)
    assert set(metrics) == set(agent.metric_names)
    obs = np.zeros((9, 32, 32), np.uint8)
    evals = {tuple(agent.act(obs, step=50, eval_mode=True)) for _ in range(3)}
    samples = {tuple(agent.act(obs, step=50, eval_mode=False)) for _ in range(3)}
    assert len(evals) == 1 and len(samples) == 3
    assert np.all(np.abs(next(iter(evals))) < 1)


def test_snapshot_restores_temperature_and_its_optimiser():
    torch.manual_seed(0)
    agent = make_agent()
    agent.update(make_batch(), step=100)
    state = agent.snapshot_state()
    assert "alpha" in state["optimizers"] and "log_alpha" in state["modules"]
    restored = make_agent(init_temperature=3.0)
    restored.load_snapshot_state(state)
    assert restored.alpha.item() == agent.alpha.item()
    assert restored.alpha_opt.state_dict()["state"]
