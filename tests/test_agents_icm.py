"""ICM's curiosity bonus on hand-built inputs: the reward, the loss, what the models learn, and eta = 0."""

import numpy as np
import pytest
import torch

from conftest import assert_same_weights, compose_config, fixed_batch, read_csv, state_workspace
from pixel_b2pd.config import make_agent
from pixel_b2pd.envs.base import TimeStep
from pixel_b2pd.replay import ReplayBuffer


def build(*overrides: str, agent: str = "icm"):
    cfg = compose_config(f"agent={agent}", "obs=state", "task=toy", "agent.hidden_dim=16", "precision=fp32",
                         *overrides)
    return make_agent(cfg, (7,), (2,), torch.device("cpu"))


def test_the_td_targets_reward_adds_eta_half_the_forward_models_squared_error():
    torch.manual_seed(0)
    agent = build("agent.icm.eta=0.5")
    batch = fixed_batch((7,))
    models = agent.icm.models
    with torch.no_grad():
        predicted = models.forward_model(torch.cat([models.phi(batch.obs), batch.action], -1))
        error = 0.5 * ((predicted - models.phi(batch.next_obs)) ** 2).sum(-1, keepdim=True)
        reward, metrics = agent.icm.reward(batch, batch.obs, batch.next_obs)
    assert torch.allclose(reward, batch.reward + 0.5 * error)
    assert metrics["icm_intrinsic_reward"].item() == pytest.approx((0.5 * error).mean().item())


def test_an_episodes_intrinsic_return_sums_eta_times_the_bonus_over_that_episodes_transitions_only():
    torch.manual_seed(0)
    agent = build("agent.icm.eta=0.5")
    agent.icm.return_chunk = 4   # its 6 transitions in two chunks
    replay = ReplayBuffer(100, (7,), np.float32, 1, (2,), 1, 0.99)
    gen = np.random.default_rng(0)
    for length in (3, 6):
        states = gen.standard_normal((length + 1, 7)).astype(np.float32)
        actions = gen.uniform(-1, 1, (length, 2)).astype(np.float32)
        replay.add(TimeStep(states[0], 0.0, 1.0, first=True, last=False))
        for t in range(length):
            replay.add(TimeStep(states[t + 1], 1.0, 1.0, first=False, last=t == length - 1), action=actions[t])
    models = agent.icm.models
    with torch.no_grad():
        obs, next_obs = torch.as_tensor(states[:-1]), torch.as_tensor(states[1:])
        predicted = models.forward_model(torch.cat([models.phi(obs), torch.as_tensor(actions)], -1))
        error = 0.5 * ((predicted - models.phi(next_obs)) ** 2).sum(-1)
    metrics = agent.end_of_episode(replay, step=0, learning=False)
    assert metrics["icm_intrinsic_return"] == pytest.approx(0.5 * error.sum().item(), rel=1e-5)


def test_a_training_run_logs_each_episodes_intrinsic_return_beside_its_extrinsic_one(tmp_path):
    state_workspace(tmp_path, "agent=icm", "agent.icm.eta=1").train()
    train_rows, eval_rows = read_csv(tmp_path / "train.csv"), read_csv(tmp_path / "eval.csv")
    assert len(train_rows) == 3 and all(float(row["icm_intrinsic_return"]) > 0 for row in train_rows)
    assert all(row["episode_reward"] for row in train_rows)
    # An evaluation row holds the mean over the training episodes since the previous one.
    assert float(eval_rows[-1]["icm_intrinsic_return"]) > 0


def test_the_curiosity_loss_weighs_the_forward_model_by_beta_and_the_inverse_model_by_one_minus_beta():
    torch.manual_seed(0)
    agent = build("agent.icm.beta=0.3")
    batch = fixed_batch((7,))
    models = agent.icm.models
    loss, metrics = agent.icm.auxiliary_loss(batch.obs, batch.next_obs, batch, agent.critic, agent.critic_target, None)
    phi, next_phi = models.phi(batch.obs), models.phi(batch.next_obs)
    inverse = ((torch.tanh(models.inverse(torch.cat([phi, next_phi], -1))) - batch.action) ** 2).mean()
    forward = (0.5 * ((models.forward_model(torch.cat([phi, batch.action], -1)) - next_phi) ** 2).sum(-1)).mean()
    assert loss.item() == pytest.approx((0.7 * inverse + 0.3 * forward).item(), rel=1e-5)
    assert metrics["icm_inverse_loss"].item() == pytest.approx(inverse.item(), rel=1e-5)
    # Both models' losses train phi.
    for beta in ("0", "1"):
        other = build(f"agent.icm.beta={beta}")
        loss, _ = other.icm.auxiliary_loss(batch.obs, batch.next_obs, batch, other.critic, other.critic_target, None)
        grads = torch.autograd.grad(loss, list(other.icm.models.phi.parameters()))
        assert all(g.abs().sum() > 0 for g in grads[::2]), beta


def test_curiosity_fades_on_transitions_the_forward_model_has_learned():
    torch.manual_seed(0)
    agent = build("agent.icm.eta=1")
    batch = fixed_batch((7,), n=32)
    before = agent.icm.reward(batch, batch.obs, batch.next_obs)[1]["icm_intrinsic_reward"].item()
    for _ in range(300):
        loss, _ = agent.icm.auxiliary_loss(batch.obs, batch.next_obs, batch, agent.critic, agent.critic_target, None)
        agent.icm.optimizer.zero_grad()
        loss.backward()
        agent.icm.optimizer.step()
    after = agent.icm.reward(batch, batch.obs, batch.next_obs)[1]["icm_intrinsic_reward"].item()
    assert after < 0.1 * before


def test_eta_zero_trains_exactly_what_sac_trains_and_the_update_steps_the_models():
    batch = fixed_batch((7,))
    agents = []
    for name, overrides in (("sac", ()), ("icm", ("agent.icm.eta=0",))):
        torch.manual_seed(3)
        agents.append(build(*overrides, agent=name))
    sac, icm = agents
    models_before = [p.clone() for p in icm.icm.parameters()]
    for _ in range(3):
        for agent in agents:
            torch.manual_seed(7 + agent.num_updates)
            metrics = agent.update(batch, step=10_000)
    assert metrics["icm_intrinsic_reward"] == 0.0 and metrics["icm_forward_loss"] > 0
    assert_same_weights(sac, icm, "actor", "critic", "critic_target")
    assert any(not torch.equal(a, b) for a, b in zip(models_before, icm.icm.parameters()))
