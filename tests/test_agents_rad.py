"""RAD: crops from the larger render, its target encoder (EMA at encoder tau), the TD target it reads, and tiny runs."""

import pytest
import torch

from conftest import AGENT_RUNTIME, compose_config, fixed_batch
from pixel_b2pd.agents.base import Batch
from pixel_b2pd.agents.rad import RADAgent
from pixel_b2pd.options import RADOptions, defaults


def make_agent(obs_type="pixels", **overrides) -> RADAgent:
    obs_shape = (9, 40, 40) if obs_type == "pixels" else (7,)
    kwargs = defaults(RADOptions, **{**AGENT_RUNTIME, "image_size": 32}, obs_shape=obs_shape, action_shape=(2,),
                  obs_type=obs_type, lr=1e-3, feature_dim=8 if obs_type == "pixels" else None, hidden_dim=16,
                  critic_target_tau=0.01, encoder_target_tau=0.05, actor_update_every=2, target_update_every=2,
                  num_expl_steps=10, augmentation="crop", trunk_tanh=False, encoder_centre=False,
                  conv_init="delta_orthogonal", init_temperature=0.1, alpha_lr=1e-4, alpha_betas=(0.5, 0.999),
                  log_std_bounds=(-10, 2))
    kwargs.update(overrides)
    return RADAgent(**kwargs)


def make_batch(n=6, size=40) -> Batch:
    return fixed_batch((9, size, size), n)


def test_encoder_reads_crops_of_the_larger_render_drawn_per_sample():
    torch.manual_seed(0)
    agent = make_agent()
    assert agent.encoder.repr_dim == 32 * 9 * 9   # a 32x32 input, not the 40x40 render (32 * 13 * 13)
    batch = make_batch(n=32)
    same = batch.obs[:1].expand(32, -1, -1, -1)
    crops = agent.augment(same)
    assert crops.shape == (32, 9, 32, 32)
    assert len({tuple(c.flatten()[:50].tolist()) for c in crops}) > 8
    obs = batch.obs[0].numpy()
    assert agent.act(obs, step=50, eval_mode=True).shape == (2,)   # acting sees the centre crop
    centre = batch.obs[:, :, 4:36, 4:36]
    with torch.no_grad():
        expected = torch.min(*agent.critic(agent.encoder(centre), batch.action))
    assert torch.allclose(agent.q_value(batch.obs, batch.action), expected)   # so do the Q diagnostics


def test_td_target_reads_next_obs_through_the_target_encoder_and_the_action_through_the_online_one():
    torch.manual_seed(0)
    agent = make_agent()
    with torch.no_grad():
        for p in agent.encoder_target.parameters():
            p.mul_(1.5)
    next_obs = agent.augment(make_batch().next_obs)
    online = agent.encoder(next_obs).detach()
    target = agent.target_features(next_obs, online)
    assert torch.allclose(target, agent.encoder_target(next_obs)) and not torch.allclose(target, online)
    batch = make_batch()
    torch.manual_seed(1)
    y, _ = agent.critic_target_value(batch.reward, batch.discount, online, step=100, target_next_features=target)
    torch.manual_seed(1)
    with torch.no_grad():
        nxt = agent.next_action(online, step=100)
        expected = batch.reward + batch.discount * (
            torch.min(*agent.critic_target(target, nxt.action)) - agent.alpha * nxt.log_prob)
    assert torch.allclose(y, expected)


def test_targets_move_every_second_update_encoder_and_trunk_at_encoder_tau_heads_at_critic_tau():
    torch.manual_seed(0)
    agent = make_agent()
    batch = make_batch()
    agent.update(batch, step=100)   # update 1: no target update
    encoder_target = [p.clone() for p in agent.encoder_target.parameters()]
    trunk_target = [p.clone() for p in agent.critic_target.trunk.parameters()]
    heads_target = [p.clone() for p in agent.critic_target.q_heads.parameters()]
    agent.update(batch, step=100)   # update 2: targets move
    for old, online, new in zip(encoder_target, agent.encoder.parameters(), agent.encoder_target.parameters()):
        assert torch.allclose(new, 0.95 * old + 0.05 * online, atol=1e-6)
    for old, online, new in zip(trunk_target, agent.critic.trunk.parameters(), agent.critic_target.trunk.parameters()):
        assert torch.allclose(new, 0.95 * old + 0.05 * online, atol=1e-6)
    for old, online, new in zip(heads_target, agent.critic.q_heads.parameters(),
                                agent.critic_target.q_heads.parameters()):
        assert torch.allclose(new, 0.99 * old + 0.01 * online, atol=1e-6)


def test_first_update_leaves_targets_and_the_actor_alone_and_returns_critic_metrics():
    torch.manual_seed(0)
    agent = make_agent()
    encoder_target = [p.clone() for p in agent.encoder_target.parameters()]
    actor = [p.clone() for p in agent.actor.parameters()]
    metrics = agent.update(make_batch(), step=100)
    assert all(torch.equal(a, b) for a, b in zip(encoder_target, agent.encoder_target.parameters()))
    assert all(torch.equal(a, b) for a, b in zip(actor, agent.actor.parameters()))
    assert set(metrics) == set(agent.metric_names) - {"actor_loss", "actor_std", "actor_entropy", "alpha", "alpha_loss"}
    assert set(agent.update(make_batch(), step=100)) == set(agent.metric_names)


def test_rad_encoder_is_unit_range_and_delta_orthogonal():
    agent = make_agent()
    first = agent.encoder.convnet[0]
    assert agent.encoder.shift == 0.0
    off_centre = first.weight.clone()
    off_centre[:, :, 1, 1] = 0
    assert torch.all(off_centre == 0) and torch.any(first.weight[:, :, 1, 1] != 0)
    assert not any(isinstance(m, torch.nn.Tanh) for m in agent.critic.trunk.modules())


def test_state_mode_is_sac_with_an_identity_encoder_and_no_augmentation():
    torch.manual_seed(0)
    agent = make_agent("state", augmentation="crop")
    states = torch.randn(6, 7)
    assert torch.equal(agent.encoder_target(states), states)
    batch = Batch(states, torch.zeros(6, 2), torch.ones(6, 1), torch.full((6, 1), 0.99), torch.randn(6, 7))
    for _ in range(2):
        metrics = agent.update(batch, step=100)
    assert set(metrics) == set(agent.metric_names)


@pytest.mark.parametrize("task, action_repeat, lr", [
    ("cartpole_swingup", 8, 1e-3), ("walker_walk", 2, 1e-3), ("cheetah_run", 4, 2e-4), ("reacher_easy", 4, 1e-3),
    ("finger_spin", 2, 1e-3), ("ball_in_cup_catch", 4, 1e-3), ("cartpole_balance", 8, 1e-3), ("hopper_hop", 4, 1e-3),
])
def test_per_task_defaults(task, action_repeat, lr):
    cfg = compose_config(f"task={task}", "agent=rad")
    assert (cfg.action_repeat, cfg.agent.lr, cfg.batch_size, cfg.render_size, cfg.image_size) == \
        (action_repeat, lr, 128, 100, 84)
    assert cfg.num_seed_frames == 1000 * action_repeat
    state = compose_config(f"task={task}", "agent=rad", "obs=state")
    assert (state.action_repeat, state.agent.feature_dim) == (1, None)
