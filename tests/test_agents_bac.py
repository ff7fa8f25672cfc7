"""BAC's BEE operator on hand-built inputs: the expectile loss, the blended target, what V learns, and lambda = 0."""

import copy

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from conftest import assert_same_weights, compose_config, fixed_batch
from pixel_b2pd.agents.bac import expectile_loss
from pixel_b2pd.config import make_agent


def build(*overrides: str):
    cfg = compose_config("agent=bac", "obs=state", "task=toy", "agent.hidden_dim=16", "precision=fp32",
                         *overrides)
    return make_agent(cfg, (7,), (2,), torch.device("cpu"))


def test_the_expectile_loss_weighs_values_above_v_by_tau_and_below_by_one_minus_tau():
    difference = torch.tensor([2.0, -1.0, 0.5, -3.0])
    expected = (0.9 * 4.0 + 0.1 * 1.0 + 0.9 * 0.25 + 0.1 * 9.0) / 4
    assert expectile_loss(difference, 0.9).item() == pytest.approx(expected)
    assert expectile_loss(difference, 0.5).item() == pytest.approx(0.5 * (difference**2).mean().item())


def test_the_td_target_blends_the_exploitation_value_and_the_soft_value_by_lambda():
    torch.manual_seed(0)
    agent = build("agent.bac.lam=0.3")
    batch = fixed_batch((7,))
    critic_before = copy.deepcopy(agent.critic)
    torch.manual_seed(1)
    metrics = agent.update_critic(batch.obs, batch, batch.next_obs, step=100)
    torch.manual_seed(1)
    with torch.no_grad():
        dist = agent.policy(batch.next_obs, 100)
        next_action = dist.sample()
        soft = torch.min(*agent.critic_target(batch.next_obs, next_action)) - agent.alpha * dist.log_prob(next_action)
        exploit = agent.bac.value(batch.next_obs)
        y = batch.reward + batch.discount * (0.3 * exploit + 0.7 * soft)
        q1, q2 = critic_before(batch.obs, batch.action)
    assert np.isclose(metrics["critic_target_q"], y.mean().item(), atol=1e-5)
    assert np.isclose(metrics["critic_loss"], (F.mse_loss(q1, y) + F.mse_loss(q2, y)).item(), atol=1e-5)
    assert np.isclose(metrics["bac_exploit_gap"], (exploit - soft).mean().item(), atol=1e-5)


@pytest.mark.parametrize("expectile", [0.5, 0.9])
def test_v_learns_the_expectile_of_the_target_critic_over_the_replays_actions(expectile):
    """One state with many replay actions: V(s) goes to the tau-expectile of min_i Q'_i(s, a) over them."""
    torch.manual_seed(0)
    agent = build(f"agent.bac.expectile={expectile}", "agent.bac.lr=1e-2")
    batch = fixed_batch((7,), n=256)
    state = batch.obs[:1].expand(256, 7)
    action = torch.rand(256, 2) * 2 - 1
    batch = batch._replace(obs=state, action=action)
    with torch.no_grad():
        q = torch.min(*agent.critic_target(state, action)).squeeze(1)
    # The expectile solves sum_i |tau - 1[q_i < v]| (q_i - v) = 0.
    grid = torch.linspace(q.min().item(), q.max().item(), 20001)
    weights = torch.where(q[None] < grid[:, None], 1 - expectile, expectile)
    target = grid[(weights * (q[None] - grid[:, None])).sum(1).abs().argmin()].item()
    for _ in range(600):
        loss, _ = agent.bac.auxiliary_loss(state, state, batch, agent.critic, agent.critic_target, None)
        agent.bac.optimizer.zero_grad()
        loss.backward()
        agent.bac.optimizer.step()
    assert agent.bac.value(state[:1]).item() == pytest.approx(target, abs=0.02 * (q.max() - q.min()).item())
    if expectile > 0.5:
        assert target > q.mean().item()


def test_lambda_zero_trains_exactly_what_sac_trains():
    batch = fixed_batch((7,))
    agents = []
    for name in ("sac", "bac"):
        torch.manual_seed(3)
        cfg = compose_config(f"agent={name}", "obs=state", "task=toy", "agent.hidden_dim=16", "precision=fp32",
                             *(["agent.bac.lam=0"] if name == "bac" else []))
        agents.append(make_agent(cfg, (7,), (2,), torch.device("cpu")))
    sac, bac = agents
    for _ in range(3):
        for agent in agents:
            torch.manual_seed(7 + agent.num_updates)
            agent.update(batch, step=10_000)
    assert_same_weights(sac, bac, "actor", "critic", "critic_target")
    assert sac.log_alpha.item() == bac.log_alpha.item()
