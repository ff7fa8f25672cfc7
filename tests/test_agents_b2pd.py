"""B2PD's equations on tiny fixed batches, against values computed independently here."""

import math

import pytest
import torch
import torch.nn as nn

from pixel_b2pd.agents.b2pd import B2PD, DISTILLS, distillation_weight, divergence, gaussian_kl, min_q_fp32, sda_tau
from pixel_b2pd.distributions import SquashedNormal, TruncatedNormal
from pixel_b2pd.nets import Critic
from pixel_b2pd.options import B2PDOptions, defaults

REPR, ACTIONS = 5, 2


def make_b2pd(**overrides) -> B2PD:
    torch.manual_seed(0)
    kwargs = defaults(B2PDOptions, repr_dim=REPR, action_dim=ACTIONS, device=torch.device("cpu"), feature_dim=None,
                      hidden_dim=16, lr=1e-3, distill="mse", seed=3, adam_impl="fused")
    kwargs.update(overrides)
    return B2PD(**kwargs)


class QuadraticCritic(nn.Module):
    """A hand-built twin critic: Q1 = -||a - target||^2, Q2 = Q1 + offset, independent of the state."""

    def __init__(self, target: torch.Tensor, offset: float = 1.0):
        super().__init__()
        self.target, self.offset = target, offset
        self.weight = nn.Parameter(torch.ones(()))   # so that freezing has something to freeze

    def embed(self, features):
        return features

    def heads(self, embedding, action):
        q1 = -self.weight * ((action - self.target) ** 2).sum(-1, keepdim=True)
        return q1, q1 + self.offset

    def forward(self, features, action):
        return self.heads(self.embed(features), action)


def test_sda_tau_from_given_stds():
    std = torch.tensor([[0.0, 1.0], [2.0, 2.0]])
    expected = torch.tensor([[(0.2 + 0.2 / math.exp(1.5)) / 2], [0.2 / math.exp(3.0)]])
    assert torch.allclose(sda_tau(std), expected)


def test_sda_noise_is_clipped_and_actions_stay_in_bounds():
    b2pd = make_b2pd(target_noise="sda")
    action = torch.full((2000, ACTIONS), 0.9)
    huge = torch.full((2000, ACTIONS), -20.0)   # a tiny predicted std gives a huge tau
    noisy, tau = b2pd.perturb_target_action(action, huge, step=0)
    assert tau.min() > 100
    assert (noisy - action).max() <= 0.1 + 1e-6 and (noisy - action).min() >= -0.5 - 1e-6
    assert noisy.max() <= 1.0 and noisy.min() < 0.5
    small, tau_small = b2pd.perturb_target_action(torch.zeros(2000, ACTIONS), torch.zeros(2000, ACTIONS), step=0)
    assert torch.allclose(tau_small, torch.full((2000, 1), 0.2))
    assert small.std().item() == pytest.approx(0.2, rel=0.1)


def test_target_noise_options():
    action, std = torch.zeros(4000, ACTIONS), torch.zeros(4000, ACTIONS)
    unchanged, tau = make_b2pd(target_noise="none").perturb_target_action(action, std, 0)
    assert unchanged is action and tau is None
    td3_like, tau = make_b2pd(target_noise="sda").perturb_target_action(action, None, 0)
    assert td3_like is action and tau is None, "TD3 predicts no std: it keeps its own smoothing"
    gaussian, tau = make_b2pd(target_noise="gaussian", target_noise_std=0.1).perturb_target_action(action, std, 0)
    assert torch.all(tau == 0.1) and gaussian.std().item() == pytest.approx(0.1, rel=0.1)
    decaying = make_b2pd(target_noise="linear_decay", target_noise_decay_steps=100)
    _, tau_half = decaying.perturb_target_action(action, std, 50)
    _, tau_end = decaying.perturb_target_action(action, std, 200)
    assert torch.allclose(tau_half, torch.full_like(tau_half, 0.1)) and torch.all(tau_end == 0)


def test_prior_loss_is_reconstruction_plus_kl_minus_xi_q():
    b2pd = make_b2pd(xi=0.3, kl_weight=0.7, kl_reduction="sum", q_normalize=False)
    features, action = torch.randn(6, REPR), torch.rand(6, ACTIONS) * 2 - 1
    critic = QuadraticCritic(torch.tensor([0.2, -0.4]))
    replay_generator = torch.Generator().manual_seed(3)   # the component's seed: the same latent noise
    loss, metrics = b2pd.prior_loss(features, action, critic)

    mean, log_std = b2pd.prior.encoder(torch.cat([features, action], -1)).chunk(2, -1)
    log_std = log_std.clamp(-4, 15)
    latent = mean + log_std.exp() * torch.randn(mean.shape, generator=replay_generator)
    decoded = torch.tanh(b2pd.prior.decoder(torch.cat([features, latent], -1)))
    recon = ((action - decoded) ** 2).sum(-1).mean()
    kl = torch.distributions.kl_divergence(
        torch.distributions.Normal(mean, log_std.exp()), torch.distributions.Normal(0.0, 1.0)).sum(-1).mean()
    q = torch.min(*critic(features, decoded)).mean()
    assert metrics["prior_recon"] == pytest.approx(recon.item(), rel=1e-5)
    assert metrics["prior_kl"] == pytest.approx(kl.item(), rel=1e-5)
    assert metrics["prior_q"] == pytest.approx(q.item(), rel=1e-5)
    assert loss.item() == pytest.approx((recon + 0.7 * kl - 0.3 * q).item(), rel=1e-5)


def test_q_guided_term_trains_the_decoder_not_the_critic():
    features, action = torch.randn(6, REPR), torch.zeros(6, ACTIONS)
    critic = QuadraticCritic(torch.tensor([0.9, 0.9]))
    grads = {}
    for xi in (0.0, 1.0):
        b2pd = make_b2pd(xi=xi)
        loss, _ = b2pd.prior_loss(features, action, critic)
        loss.backward()
        grads[xi] = b2pd.prior.decoder[-1].weight.grad.clone()
        assert critic.weight.grad is None
    assert not torch.allclose(grads[0.0], grads[1.0]), "the Q term changes the decoder's gradient"


def test_kl_reduction_mean_averages_the_prior_kl_over_latent_dimensions():
    features, action = torch.randn(6, REPR), torch.rand(6, ACTIONS) * 2 - 1
    critic = QuadraticCritic(torch.tensor([0.2, -0.4]))
    summed, m = make_b2pd(xi=0.0, kl_weight=0.5, kl_reduction="sum").prior_loss(features, action, critic)
    averaged, m_mean = make_b2pd(xi=0.0, kl_weight=0.5, kl_reduction="mean").prior_loss(features, action, critic)
    latent_dim = 2 * ACTIONS
    assert float(m_mean["prior_kl"]) == pytest.approx(float(m["prior_kl"])), "prior_kl logs the sum either way"
    assert summed.item() == pytest.approx(float(m["prior_recon"] + 0.5 * m["prior_kl"]), rel=1e-5)
    assert averaged.item() == pytest.approx(float(m["prior_recon"] + 0.5 * m["prior_kl"] / latent_dim), rel=1e-5)


def test_q_normalize_divides_the_q_term_by_mean_abs_q():
    features, action = torch.randn(6, REPR), torch.zeros(6, ACTIONS)
    critic = QuadraticCritic(torch.tensor([0.9, 0.9]), offset=0.0)
    prior = dict(xi=1.0, kl_weight=1.0, kl_reduction="sum")
    plain, m = make_b2pd(**prior, q_normalize=False).prior_loss(features, action, critic)
    normalised, _ = make_b2pd(**prior, q_normalize=True).prior_loss(features, action, critic)
    m = {name: float(value) for name, value in m.items()}
    elbo = m["prior_recon"] + m["prior_kl"]
    assert plain.item() == pytest.approx(elbo - m["prior_q"], rel=1e-5)
    assert normalised.item() == pytest.approx(elbo - math.copysign(1.0, m["prior_q"]), rel=1e-5)


def spy_latents(b2pd: B2PD) -> list:
    latents = []
    decode = b2pd.prior.decode
    b2pd.prior.decode = lambda embedding, latent: latents.append(latent) or decode(embedding, latent)
    return latents


def test_anchor_is_the_argmax_of_the_target_critic_over_clipped_prior_candidates():
    b2pd = make_b2pd(num_candidates=10, latent_clip=0.5)
    latents = spy_latents(b2pd)
    target = torch.tensor([0.3, -0.6])
    critic_target = QuadraticCritic(target)
    anchors = b2pd.select_anchors(torch.randn(7, REPR), critic_target)
    # One batched pass for all H*B candidates and, for the diagnostics, each state's z = 0.
    assert len(latents) == 1 and latents[0].shape == (77, 2 * ACTIONS)
    per_state = latents[0].view(7, 11, 2 * ACTIONS)
    assert per_state[:, :10].abs().max() <= 0.5 and torch.all(per_state[:, 10] == 0)
    assert anchors.candidates.shape == (7, 10, ACTIONS) and anchors.action.shape == (7, ACTIONS)
    distance = ((anchors.candidates - target) ** 2).sum(-1)
    expected = anchors.candidates[torch.arange(7), distance.argmin(1)]
    assert torch.equal(anchors.action, expected)


def test_unclipped_latents_are_standard_normal():
    b2pd = make_b2pd(num_candidates=500, latent_clip=None)
    latents = spy_latents(b2pd)
    b2pd.select_anchors(torch.randn(4, REPR), QuadraticCritic(torch.zeros(ACTIONS)))
    drawn = latents[0].view(4, 501, -1)[:, :500]
    assert drawn.abs().max() > 2.0
    assert drawn.std().item() == pytest.approx(1.0, rel=0.05)


def test_anchor_diagnostics_measure_the_candidates_spread_and_the_gain_over_z0():
    b2pd = make_b2pd(num_candidates=5)
    anchors = b2pd.select_anchors(torch.randn(64, REPR), QuadraticCritic(torch.tensor([0.1, 0.2])))
    metrics = {name: float(value) for name, value in anchors.metrics().items()}
    assert metrics["candidate_action_std"] == pytest.approx(anchors.candidates.std(dim=1).mean().item())
    assert metrics["candidate_q_std"] == pytest.approx(anchors.scores.std(dim=1).mean().item())
    gain = (anchors.scores.max(1).values > anchors.mode_score).float().mean().item()
    assert metrics["anchor_beats_mode_frac"] == pytest.approx(gain)
    # The z = 0 action is the decoder's at a zero latent, scored by the same critic.
    with torch.no_grad():
        mode = b2pd.prior.decode(b2pd.prior.trunk(torch.zeros(1, REPR)), torch.zeros(1, 2 * ACTIONS))
    copies = make_b2pd(num_candidates=3)
    copies.prior.decode = lambda embedding, latent: mode.expand(latent.shape[0], -1)
    same = copies.select_anchors(torch.randn(8, REPR), QuadraticCritic(torch.tensor([0.1, 0.2]))).metrics()
    assert float(same["candidate_action_std"]) == 0 and float(same["anchor_beats_mode_frac"]) == 0


def test_noisy_prior_study_widens_the_candidate_set():
    b2pd = make_b2pd(num_candidates=4, prior_state_noise=0.3, prior_action_noise=0.1)
    anchors = b2pd.select_anchors(torch.randn(3, REPR), QuadraticCritic(torch.zeros(ACTIONS)))
    assert anchors.candidates.shape == (3, 16, ACTIONS)   # (clean + noisy state) x (clean + noisy action)
    assert anchors.scores.shape == (3, 16) and anchors.mode_score.shape == (3,)
    assert anchors.candidates.abs().max() <= 1.0


def test_zeta_is_rectified_and_normalised_by_its_batch_mean():
    anchor_q = torch.tensor([[3.0], [1.0], [2.0], [0.0]])
    policy_q = torch.tensor([[1.0], [2.0], [1.0], [0.0]])
    zeta = distillation_weight(anchor_q, policy_q, eta=0.5, c=1e-6)
    advantage = torch.tensor([[2.0], [0.0], [1.0], [0.0]])
    assert torch.allclose(zeta, 0.5 * advantage / (0.75 + 1e-6))
    assert not zeta.requires_grad
    assert torch.all(distillation_weight(policy_q, anchor_q + 5, 1.0, 1e-6) == 0)
    positive = distillation_weight(anchor_q, policy_q, eta=0.5, c=1e-6, norm="positive")
    assert torch.allclose(positive, 0.5 * advantage / (1.5 + 1e-6)), "the mean over the two positive states"
    assert torch.allclose(positive, zeta * 2 / 4), "the paper's zeta with eta scaled by the winning fraction, 2/4"
    assert torch.all(distillation_weight(policy_q, anchor_q + 5, 1.0, 1e-6, norm="positive") == 0)


SQUASHED = lambda mean: SquashedNormal(mean, torch.full_like(mean, 0.5))  # noqa: E731
TRUNCATED = lambda mean: TruncatedNormal(torch.tanh(mean), torch.full_like(mean, 0.2))  # noqa: E731


@pytest.mark.parametrize("distill", DISTILLS)
@pytest.mark.parametrize("make_dist", [SQUASHED, TRUNCATED], ids=["squashed", "truncated"])
def test_one_distillation_step_pulls_the_policy_toward_the_anchor(distill, make_dist):
    torch.manual_seed(1)
    actor = nn.Linear(REPR, ACTIONS)
    optimiser = torch.optim.SGD(actor.parameters(), lr=0.02)
    features = torch.randn(8, REPR)
    anchor = torch.rand(8, ACTIONS) * 1.6 - 0.8

    def distance():
        return ((torch.tanh(actor(features)) - anchor) ** 2).sum().item()

    before = distance()
    dist = make_dist(actor(features))
    loss = divergence(distill, dist, anchor, dist.sample(), anchor_std=0.5).mean()
    optimiser.zero_grad()
    loss.backward()
    optimiser.step()
    assert distance() < before


def test_nll_is_the_anchors_negative_log_likelihood_and_finite_at_the_bound():
    dist = SquashedNormal(torch.zeros(3, ACTIONS), torch.ones(3, ACTIONS))
    anchor = torch.tensor([[1.0, -1.0], [0.5, 0.0], [0.0, 0.0]])
    value = divergence("nll", dist, anchor, dist.sample(), 0.5)
    assert torch.isfinite(value).all()
    assert torch.allclose(value, -dist.log_prob(anchor))


def normal_kl(loc_p, scale_p, loc_q, scale_q):
    p, q = torch.distributions.Normal(loc_p, scale_p), torch.distributions.Normal(loc_q, scale_q)
    return torch.distributions.kl_divergence(p, q).sum(-1, keepdim=True)


def test_gaussian_kl_matches_torch():
    loc_p, scale_p = torch.randn(4, 3), torch.rand(4, 3) + 0.1
    loc_q, scale_q = torch.randn(4, 3), torch.rand(4, 3) + 0.1
    assert torch.allclose(gaussian_kl(loc_p, scale_p, loc_q, scale_q), normal_kl(loc_p, scale_p, loc_q, scale_q))
    assert torch.allclose(gaussian_kl(loc_p, scale_p, loc_q, 0.5), normal_kl(loc_p, scale_p, loc_q, 0.5))


def test_kl_sg_moves_the_pre_tanh_mean_and_leaves_the_std_alone():
    loc = torch.tensor([[0.3, -1.0]], requires_grad=True)
    log_std = torch.tensor([[-1.0, 0.5]], requires_grad=True)
    dist = SquashedNormal(loc, log_std.exp())
    anchor = torch.tensor([[0.6, 0.2]])
    value = divergence("kl_sg", dist, anchor, dist.sample(), 0.5)
    u = torch.atanh(anchor)
    assert torch.allclose(value, normal_kl(loc, log_std.exp(), u, log_std.exp()))
    value.sum().backward()
    assert torch.allclose(log_std.grad, torch.zeros_like(log_std), atol=1e-6)
    assert torch.allclose(loc.grad, (loc - u).detach() / log_std.exp().detach() ** 2)


def test_rkl_is_policy_first_and_its_std_optimum_is_anchor_std():
    anchor = torch.tensor([[0.6, -0.2]])
    u = torch.atanh(anchor)
    for std, sign in ((0.2, -1.0), (0.5, 0.0), (1.0, 1.0)):
        log_std = torch.full((1, ACTIONS), math.log(std), requires_grad=True)
        dist = SquashedNormal(u.clone(), log_std.exp())
        value = divergence("rkl", dist, anchor, dist.sample(), anchor_std=0.5)
        assert torch.allclose(value, normal_kl(u, log_std.exp(), u, 0.5))
        value.sum().backward()
        # Below the optimum the loss lowers by widening the std, above it by narrowing it.
        assert torch.all(torch.sign(log_std.grad.round(decimals=6)) == sign)
    truncated = TruncatedNormal(torch.tensor([[0.1, 0.1]]), torch.full((1, ACTIONS), 0.2))
    value = divergence("rkl", truncated, anchor, truncated.sample(), anchor_std=0.5)
    assert torch.allclose(value, normal_kl(truncated.loc, truncated.scale, anchor, 0.5)), "action space for DrQ-v2"


def test_mse_readings_pull_the_mean_or_the_sample():
    loc = torch.zeros(2, ACTIONS, requires_grad=True)
    dist = SquashedNormal(loc, torch.full((2, ACTIONS), 0.5))
    sample, anchor = dist.sample(), torch.full((2, ACTIONS), 0.5)
    assert torch.allclose(divergence("mse", dist, anchor, sample, 0.5),
                          ((dist.mean - anchor) ** 2).sum(-1, keepdim=True))
    assert torch.allclose(divergence("mse_sample", dist, anchor, sample, 0.5),
                          ((sample - anchor) ** 2).sum(-1, keepdim=True))


@pytest.mark.parametrize("distill", ["nll", "kl_sg", "rkl"])
def test_saturated_anchors_are_clipped_before_the_inverse_tanh(distill):
    features = torch.randn(4, REPR)
    critic = QuadraticCritic(torch.tensor([1.0, -1.0]))   # the saturated anchor is the best action: zeta > 0
    loc = torch.zeros(4, ACTIONS, requires_grad=True)
    dist = SquashedNormal(loc, torch.full((4, ACTIONS), 0.3))
    sample = dist.sample()
    anchor = torch.tensor([[1.0, -1.0]]).expand(4, -1)
    loss, metrics = make_b2pd(distill=distill, anchor_eps=1e-3).distillation_loss(features, anchor, dist, sample,
                                                                                  critic)
    loss.backward()
    assert float(metrics["zeta_mean"]) > 0
    assert torch.isfinite(loss) and torch.isfinite(loc.grad).all()
    clipped = torch.tensor([[1 - 1e-3, -1 + 1e-3]]).expand(4, -1)
    zeta = distillation_weight(*torch.min(*critic(features, torch.cat([clipped, sample]))).chunk(2), 1.0, 1e-6)
    expected = (zeta * divergence(distill, dist, clipped, sample, 0.5)).mean()
    assert loss.item() == pytest.approx(expected.item(), rel=1e-5)
    finer, _ = make_b2pd(distill=distill, anchor_eps=1e-6).distillation_loss(features, anchor, dist, sample, critic)
    assert finer.item() > 1.5 * loss.item(), "atanh(1 - 1e-6) = 7.25 against atanh(1 - 1e-3) = 3.8"


def test_distillation_loss_weights_each_state_by_zeta():
    b2pd = make_b2pd(distill="mse", num_candidates=6)
    features = torch.randn(5, REPR)
    critic = Critic(REPR, ACTIONS, feature_dim=None, hidden_dim=8)
    critic_target = Critic(REPR, ACTIONS, feature_dim=None, hidden_dim=8)
    mean = torch.zeros(5, ACTIONS, requires_grad=True)
    dist = TruncatedNormal(mean, torch.full_like(mean, 0.3))
    policy_action = torch.zeros(5, ACTIONS)
    anchors = b2pd.select_anchors(features, critic_target)
    loss, metrics = b2pd.distillation_loss(features, anchors.action, dist, policy_action, critic)
    anchor_q = torch.min(*critic(features, anchors.action))
    policy_q = torch.min(*critic(features, policy_action))
    zeta = distillation_weight(anchor_q, policy_q, 1.0, 1e-6)
    expected = (zeta * ((0 - anchors.action) ** 2).sum(-1, keepdim=True)).mean()
    assert loss.item() == pytest.approx(expected.item(), rel=1e-5)
    assert float(metrics["anchor_positive_frac"]) == pytest.approx(((anchor_q - policy_q) > 0).float().mean().item())
    loss.backward()
    assert mean.grad is not None


def test_policy_action_mean_compares_the_anchor_with_the_mean_action():
    features = torch.randn(64, REPR)
    critic = QuadraticCritic(torch.tensor([0.5, 0.5]), offset=0.0)
    loc = torch.zeros(64, ACTIONS)
    dist = SquashedNormal(loc, torch.full_like(loc, 1.0))
    sample = torch.full((64, ACTIONS), 0.45)   # a lucky sample, close to the critic's optimum
    anchor = torch.full((64, ACTIONS), 0.3)
    _, with_sample = make_b2pd(policy_action="sample").distillation_loss(features, anchor, dist, sample, critic)
    _, with_mean = make_b2pd(policy_action="mean").distillation_loss(features, anchor, dist, sample, critic)
    assert float(with_sample["anchor_positive_frac"]) == 0, "the sample beats the anchor"
    assert float(with_mean["anchor_positive_frac"]) == 1, "the mean action (0) does not"


def trained_like_critic(q_level: float = 300.0) -> Critic:
    """A critic whose values sit near ``q_level`` and vary by a few hundredths across nearby actions."""
    torch.manual_seed(4)
    critic = Critic(REPR, ACTIONS, feature_dim=None, hidden_dim=64)
    with torch.no_grad():
        critic.q_heads.weights[-1].mul_(0.05)
        critic.q_heads.biases[-1].fill_(q_level)
    return critic


def test_anchors_under_bf16_are_the_float32_argmax_of_candidates_closer_than_bf16s_spacing():
    b2pd = make_b2pd(num_candidates=10, latent_clip=None, hidden_dim=32)
    critic = trained_like_critic()
    features = torch.randn(256, REPR)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        anchors = b2pd.select_anchors(features, critic)
    exact = min_q_fp32(critic, features, anchors.candidates)
    spread = exact.max(1).values - exact.min(1).values
    assert spread.median() < 0.5, "the candidates differ by less than bf16's spacing at 300 (2.0)"
    assert torch.equal(anchors.scores, exact)
    assert torch.equal(anchors.action, anchors.candidates[torch.arange(256), exact.argmax(1)])
    critic.q_heads.float_output = False
    with torch.autocast("cpu", dtype=torch.bfloat16):   # what the scores were before: bf16 throughout
        q1, q2 = critic.heads(features.repeat_interleave(10, 0), anchors.candidates.flatten(0, 1))
        rounded = torch.min(q1, q2).view(256, 10)
    assert (rounded.argmax(1) == exact.argmax(1)).float().mean() < 0.5, "bf16 scores scramble the argmax"


def test_zeta_under_bf16_compares_in_float32():
    b2pd = make_b2pd()
    critic = trained_like_critic()
    features = torch.randn(256, REPR)
    anchor, sample = torch.rand(256, ACTIONS) * 2 - 1, torch.rand(256, ACTIONS) * 2 - 1
    dist = TruncatedNormal(torch.zeros(256, ACTIONS), torch.full((256, ACTIONS), 0.2))
    _, exact = b2pd.distillation_loss(features, anchor, dist, sample, critic)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        _, under_bf16 = b2pd.distillation_loss(features, anchor, dist, sample, critic)
    for name in ("anchor_advantage", "anchor_positive_frac", "zeta_mean"):
        assert float(under_bf16[name]) == float(exact[name]), name


# ---------------------------------------------------------------------- composed onto the backbones

from conftest import REPO, assert_same_weights, compose_config  # noqa: E402
from pixel_b2pd.agents.base import Batch  # noqa: E402
from pixel_b2pd.config import make_agent  # noqa: E402

B2PD_AGENTS = sorted(p.stem for p in (REPO / "cfgs" / "agent").glob("b2pd_*.yaml"))
OBS_SHAPES = {"pixels": (9, 36, 36), "state": (7,)}


def build(agent: str, obs: str, *overrides: str, seed: int = 0):
    cfg = compose_config(f"agent={agent}", f"obs={obs}", "image_size=36", *overrides)
    torch.manual_seed(seed)
    return make_agent(cfg, OBS_SHAPES[obs], (2,), torch.device("cpu"))


def batch_for(obs: str, n: int = 8) -> Batch:
    gen = torch.Generator().manual_seed(0)
    if obs == "pixels":
        make = lambda: torch.randint(0, 256, (n, *OBS_SHAPES[obs]), generator=gen, dtype=torch.uint8)  # noqa: E731
    else:
        make = lambda: torch.randn(n, *OBS_SHAPES[obs], generator=gen)  # noqa: E731
    return Batch(make(), torch.rand(n, 2, generator=gen) * 2 - 1, torch.rand(n, 1, generator=gen),
                 torch.full((n, 1), 0.9), make())


def test_every_backbone_has_its_b2pd_agent():
    # A backbone's yaml names itself its backbone; the baselines built on one (ddpg, bac, icm) name it.
    backbones = {p.stem for p in (REPO / "cfgs" / "agent").glob("*.yaml") if f"\nbackbone: {p.stem}\n" in p.read_text()}
    assert {f"b2pd_{b}" for b in backbones} == set(B2PD_AGENTS)


@pytest.mark.slow
@pytest.mark.parametrize("agent", B2PD_AGENTS)
@pytest.mark.parametrize("obs", ["state", "pixels"])
def test_without_its_terms_b2pd_updates_the_critic_and_actor_exactly_as_its_backbone(agent, obs):
    backbone = agent.removeprefix("b2pd_")
    # xi stays at its default: with eta = 0 the prior, Q-guided or not, reaches neither the actor nor the critic.
    ablated = build(agent, obs, "agent.b2pd.eta=0", "agent.b2pd.target_noise=none")
    # b2pd_td3 changes TD3's delay (d = 1); the backbone is compared at the same delay.
    plain = build(backbone, obs, f"agent.actor_update_every={ablated.actor_update_every}",
                  f"agent.target_update_every={ablated.target_update_every}")
    assert type(plain) is type(ablated) and ablated.b2pd is not None
    assert_same_weights(plain, ablated, "encoder", "actor", "critic")
    batch = batch_for(obs)
    step = max(plain.num_expl_steps, ablated.num_expl_steps) + 10
    for _ in range(2):   # two updates, so that delayed actor updates happen too
        for agent_ in (plain, ablated):
            torch.manual_seed(5 + agent_.num_updates)
            agent_.update(batch, step)
    assert_same_weights(plain, ablated, "encoder", "actor", "critic", "critic_target")


def test_b2pd_td3_at_eta_0_alone_is_td3_at_d_1():
    # SDA adds no noise to TD3, which predicts no std, so stage2_100k.txt's td3_delay1 is b2pd_td3's eta = 0 run.
    ablated = build("b2pd_td3", "state", "agent.b2pd.eta=0")
    plain = build("td3", "state", "agent.actor_update_every=1", "agent.target_update_every=1")
    assert ablated.b2pd.target_noise == "sda"
    batch = batch_for("state", n=32)
    for agent in (plain, ablated):
        torch.manual_seed(5)   # one seed for the three updates: TD3's own draws must stay in step too
        for _ in range(3):
            agent.update(batch, agent.num_expl_steps + 10)
    assert_same_weights(plain, ablated, "actor", "critic", "actor_target", "critic_target")


def test_prior_false_is_eta_0_without_the_prior_and_the_anchors():
    # At eta = 0 the prior reaches neither the actor nor the critic, so skipping it leaves the same update: on
    # the first one, whose SDA noise is the component's first draw either way, the very same weights.
    with_prior = build("b2pd_sac", "state", "agent.b2pd.eta=0")
    without = build("b2pd_sac", "state", "agent.b2pd.eta=0", "agent.b2pd.prior=false")
    assert_same_weights(with_prior, without, "actor", "critic", "b2pd.prior")
    initial_prior = {k: v.clone() for k, v in without.b2pd.prior.state_dict().items()}
    without.b2pd.prior_loss = without.b2pd.select_anchors = lambda *a, **k: pytest.fail("the prior was used")
    batch = batch_for("state", n=32)
    for agent in (with_prior, without):
        torch.manual_seed(5)
        metrics = agent.update(batch, agent.num_expl_steps + 10)
    assert_same_weights(with_prior, without, "actor", "critic", "critic_target")
    assert all(torch.equal(v, initial_prior[k]) for k, v in without.b2pd.prior.state_dict().items())
    assert metrics["sda_tau"] > 0 and not {"prior_loss", "anchor_positive_frac", "distill_loss"} & set(metrics)
    with pytest.raises(ValueError, match="set b2pd.eta=0 as well"):
        make_b2pd(prior=False, eta=0.5)


@pytest.mark.parametrize("agent", B2PD_AGENTS)
def test_update_order_follows_algorithm_1(agent):
    model = build(agent, "state", "agent.actor_update_every=1", "agent.target_update_every=1")
    calls = []

    def spy(obj, name, label):
        original = getattr(obj, name)
        setattr(obj, name, lambda *a, **k: calls.append(label) or original(*a, **k))

    spy(model, "critic_loss", "critic")
    spy(model.b2pd, "prior_loss", "prior")
    spy(model.b2pd, "select_anchors", "anchor")
    spy(model, "actor_objective", "actor")
    spy(model, "update_targets", "target")
    model.update(batch_for("state"), step=10_000)
    # The anchors are chosen as the actor's loss is built, before the actor's step: Algorithm 1's order up to
    # the backbone's objective, which draws nothing from B2PD's generator, so the numbers are the same.
    assert calls == ["critic", "prior", "actor", "anchor", "target"]


@pytest.mark.parametrize("agent", B2PD_AGENTS)
def test_b2pd_metrics_are_logged_each_update(agent):
    model = build(agent, "state", "agent.actor_update_every=1")
    metrics = model.update(batch_for("state"), step=10_000)
    assert set(metrics) == set(model.metric_names)
    assert all(math.isfinite(v) for v in metrics.values())


@pytest.mark.slow
def test_prior_updates_encoder_lets_the_prior_train_the_encoder():
    batch = batch_for("pixels")
    changed = {}
    for flag in ("false", "true"):
        model = build("b2pd_drqv2", "pixels", f"agent.b2pd.prior_updates_encoder={flag}")
        torch.manual_seed(1)
        features = model.encoder(model.augment(batch.obs))
        with torch.no_grad():
            next_features = model.encode_next(model.augment(batch.next_obs))
        critic_loss, _ = model.critic_loss(features, batch, next_features, 10)
        critic_grad = torch.autograd.grad(critic_loss, model.encoder.convnet[0].weight, retain_graph=True)[0]
        before = model.encoder.convnet[0].weight.clone()
        model.update_critic(features, batch, next_features, 10)
        changed[flag] = (model.encoder.convnet[0].weight - before, critic_grad)
    # Same critic gradient both ways; only with the flag does the prior's gradient add to the encoder's step.
    assert torch.allclose(changed["false"][1], changed["true"][1])
    assert not torch.allclose(changed["false"][0], changed["true"][0])


def test_sac_target_scores_the_noised_action_but_its_entropy_term_keeps_the_clean_one():
    model = build("b2pd_sac", "state")
    batch = batch_for("state")
    next_features = model.encoder(batch.next_obs)
    generator_state = model.b2pd.generator.get_state()
    torch.manual_seed(3)
    target, metrics = model.critic_target_value(batch.reward, batch.discount, next_features, step=10)

    torch.manual_seed(3)
    model.b2pd.generator.set_state(generator_state)
    with torch.no_grad():
        dist = model.policy(next_features, 10)
        clean = dist.sample()
        log_prob = dist.log_prob(clean)
        expected_tau = sda_tau(dist.std)
        noise = (torch.randn(clean.shape, generator=model.b2pd.generator) * expected_tau).clamp(-0.5, 0.5)
        noisy = (clean + noise).clamp(-1.0, 1.0)
        q = torch.min(*model.critic_target(next_features, noisy))
        expected = batch.reward + batch.discount * (q - model.alpha * log_prob)
        with_noisy_entropy = batch.reward + batch.discount * (q - model.alpha * dist.log_prob(noisy))
    assert metrics["sda_tau"] == pytest.approx(expected_tau.mean().item())
    assert torch.allclose(target, expected, atol=1e-6)
    assert not torch.allclose(target, with_noisy_entropy, atol=1e-4)


# ---------------------------------------------------------------------- inside a training run

COLLAPSING_PRIOR = ("agent.b2pd.latent_clip=0.5", "agent.b2pd.kl_reduction=sum", "agent.b2pd.kl_weight=1.0",
                    "agent.b2pd.q_normalize=false")
DIVERSE_PRIOR = ("agent.b2pd.latent_clip=null", "agent.b2pd.kl_reduction=mean", "agent.b2pd.kl_weight=0.5",
                 "agent.b2pd.q_normalize=true")


@pytest.mark.slow
@pytest.mark.parametrize("prior, diverse", [(COLLAPSING_PRIOR, False), (DIVERSE_PRIOR, True)],
                         ids=["elbo_clipped", "bcq_weighted_unclipped"])
def test_the_priors_candidates_stay_diverse_in_training_only_without_the_collapse(tmp_path, prior, diverse):
    """The ELBO's summed KL at weight 1 with clipped latents collapses the prior within ~1k updates on the toy task."""
    from conftest import read_csv, state_workspace

    workspace = state_workspace(
        tmp_path / "run", "task=toy", "agent=b2pd_sac", "precision=fp32", "agent.b2pd.distill=mse_sample",
        "agent.num_expl_steps=1000", "num_seed_frames=1000", "max_episode_frames=100", "num_train_frames=2500",
        "eval_every_frames=2500", "snapshot_every_frames=5000", "batch_size=64", "replay_capacity=5000", *prior)
    workspace.train()
    last = read_csv(tmp_path / "run" / "train.csv")[-1]
    kl, spread = float(last["prior_kl"]), float(last["candidate_action_std"])
    # Measured on this seed: KL 1.46 and spread 0.42 against 0.0016 and 0.022.
    if diverse:
        assert kl > 0.3 and spread > 0.2
    else:
        assert kl < 0.01 and spread < 0.05
