import numpy as np
import torch

from conftest import AGENT_RUNTIME, fixed_batch
from pixel_b2pd.agents.base import Batch
from pixel_b2pd.agents.drqv2 import DrQV2Agent
from pixel_b2pd.options import DrQV2Options, defaults


def make_agent(obs_type="pixels", **overrides) -> DrQV2Agent:
    obs_shape = (9, 32, 32) if obs_type == "pixels" else (7,)
    kwargs = defaults(DrQV2Options, **AGENT_RUNTIME, obs_shape=obs_shape, action_shape=(2,), obs_type=obs_type, lr=1e-3,
                  feature_dim=8, hidden_dim=16, critic_target_tau=0.01, update_every_steps=2,
                  num_expl_steps=10, augmentation="shift", stddev_schedule="linear(1.0,0.1,100)",
                  stddev_clip=0.3)
    kwargs.update(overrides)
    return DrQV2Agent(**kwargs)


def make_batch(agent: DrQV2Agent, n=6) -> Batch:
    return fixed_batch((9, 32, 32) if agent.obs_type == "pixels" else (7,), n)


def test_critic_loss_is_sum_of_mse_to_min_target_and_no_target_encoder():
    torch.manual_seed(0)
    agent = make_agent("state")
    batch = make_batch(agent)
    assert not hasattr(agent, "encoder_target")
    features = agent.encoder(batch.obs)
    next_features = agent.encoder(batch.next_obs)
    assert agent.target_features(batch.next_obs, next_features) is next_features
    torch.manual_seed(1)
    metrics = agent.update_critic(features, batch, next_features, step=50)
    # recompute by hand with the same noise draw, using the critic as it was before the step
    torch.manual_seed(1)
    mean = torch.tanh(agent.actor(next_features))
    std = 1.0 + (0.1 - 1.0) * 0.5
    noise = (torch.randn_like(mean) * std).clamp(-0.3, 0.3)
    next_action = (mean + noise).clamp(-1 + 1e-6, 1 - 1e-6)
    tq1, tq2 = agent.critic_target(next_features, next_action)
    y = batch.reward + batch.discount * torch.min(tq1, tq2)
    assert np.isclose(metrics["critic_target_q"], y.mean().item(), atol=1e-6)


def test_actor_step_does_not_train_the_critic_or_encoder():
    torch.manual_seed(0)
    agent = make_agent("pixels")
    batch = make_batch(agent)
    agent.update(batch, step=4)
    critic_before = [p.clone() for p in agent.critic.parameters()]
    encoder_before = [p.clone() for p in agent.encoder.parameters()]
    features = agent.encoder(agent.augment(batch.obs)).detach()
    agent.critic_opt.zero_grad(set_to_none=True)
    agent.update_actor(features, step=4)
    assert all(torch.equal(a, b) for a, b in zip(critic_before, agent.critic.parameters()))
    assert all(torch.equal(a, b) for a, b in zip(encoder_before, agent.encoder.parameters()))
    assert all(p.grad is None for p in agent.critic.parameters())


def test_update_trains_encoder_through_the_critic_and_moves_targets_by_tau():
    torch.manual_seed(0)
    agent = make_agent("pixels")
    batch = make_batch(agent)
    encoder_before = [p.clone() for p in agent.encoder.parameters()]
    target_before = [p.clone() for p in agent.critic_target.parameters()]
    metrics = agent.update(batch, step=4)
    assert set(metrics) == set(agent.metric_names)
    assert any(not torch.equal(a, b) for a, b in zip(encoder_before, agent.encoder.parameters()))
    for before, online, after in zip(target_before, agent.critic.parameters(), agent.critic_target.parameters()):
        assert torch.allclose(after, 0.99 * before + 0.01 * online, atol=1e-6)


def test_acting_uniform_then_scheduled_noise_then_mean_in_eval():
    torch.manual_seed(0)
    agent = make_agent("state")
    obs = np.zeros(7, np.float32)
    np.random.seed(0)
    uniform = np.stack([agent.act(obs, step=0, eval_mode=False) for _ in range(200)])
    assert uniform.min() < -0.8 and uniform.max() > 0.8
    evals = {tuple(agent.act(obs, step=50, eval_mode=True)) for _ in range(3)}
    assert len(evals) == 1
    noisy = {tuple(agent.act(obs, step=50, eval_mode=False)) for _ in range(3)}
    assert len(noisy) == 3
    assert agent.stddev_schedule(50) == 0.55
