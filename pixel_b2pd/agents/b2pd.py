"""B2PD: Bidirectional Behavior Prior Distillation, one component composed onto any backbone.

The backbone's skeleton (agents/base.py) calls this component at three points of
its update (Algorithm 1: critic -> CVAE -> anchor -> actor -> target EMA):

* :meth:`B2PD.perturb_target_action` - SDA noise on the action the target
  critic scores in the TD target (eqs. target_q_loss, noise_schedule);
* :meth:`B2PD.prior_loss` - the CVAE behaviour prior's loss, after the critic
  step (eqs. Rec, cvae_q, CVAE);
* :meth:`B2PD.select_anchors` then :meth:`B2PD.distillation_loss` - before the
  actor step, the anchor (eq. optimal_a), its weight zeta (eq.
  overall_eta_weight) and the term added to the actor's loss (eqs. heu,
  overall_actor).

With ``prior=false`` (at eta = 0 only) the last two are skipped and SDA's
noise is all the component does.

Every network here reads the encoder's features ``f``; they are detached unless
``prior_updates_encoder`` is set, so by default the encoder keeps learning from
the critic alone and B2PD adds no convolution passes. Every comparison between
Q values (the anchors' argmax, the advantage in zeta) is computed in float32
whatever the update's autocast precision: bf16's spacing (2.0 at Q ~ 300) is
wider than the differences between candidates. B2PD draws its random numbers
from its own generator, so the backbone's random stream is the same with or
without it. See docs/algorithm.md for every reading of an ambiguous equation;
each is a named option.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import torch
import torch.nn as nn

from pixel_b2pd.agents.extension import Extension
from pixel_b2pd.distributions import PolicyDistribution
from pixel_b2pd.nets import Critic, Trunk, mlp, smallest, weight_init
from pixel_b2pd.utils import Schedule, adam, frozen, full_precision

if TYPE_CHECKING:
    from pixel_b2pd.agents.base import ActorStep, Batch, Metrics

TARGET_NOISES = ("sda", "gaussian", "linear_decay", "none")
DISTILLS = ("nll", "kl_sg", "rkl", "mse", "mse_sample")
KL_REDUCTIONS = ("sum", "mean")
ZETA_NORMS = ("batch", "positive")
POLICY_ACTIONS = ("sample", "mean")


class BehaviourPrior(nn.Module):
    """The CVAE G = {p, q} of BCQ's shape: p(f, a) -> (mu_z, log sigma_z), q(f, z) -> tanh action.

    On pixels it has its own trunk (Linear -> LayerNorm -> Tanh) on the shared
    CNN features, as the actor and critic do.
    """

    LOG_STD_MIN, LOG_STD_MAX = -4.0, 15.0   # BCQ's clamp of the latent log-std

    def __init__(self, repr_dim: int, action_dim: int, feature_dim: int | None, hidden_dim: int,
                 latent_dim: int | None = None):
        super().__init__()
        self.latent_dim = latent_dim or 2 * action_dim   # 2|A|, as in BCQ
        self.trunk = Trunk(repr_dim, feature_dim)
        self.encoder = mlp(self.trunk.output_dim + action_dim, hidden_dim, 2 * self.latent_dim)
        self.decoder = mlp(self.trunk.output_dim + self.latent_dim, hidden_dim, action_dim)
        self.apply(weight_init)

    def encode(self, embedding: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mu_z, log sigma_z), float32 under autocast."""
        mean, log_std = self.encoder(torch.cat([embedding, action], dim=-1)).float().chunk(2, dim=-1)
        return mean, log_std.clamp(self.LOG_STD_MIN, self.LOG_STD_MAX)

    def decode(self, embedding: torch.Tensor, latent: torch.Tensor) -> torch.Tensor:
        """The prior's action, float32 under autocast."""
        return torch.tanh(self.decoder(torch.cat([embedding, latent], dim=-1)).float())


class Anchors(NamedTuple):
    action: torch.Tensor       # the anchor a~ per state, (B, A)
    candidates: torch.Tensor   # every candidate a_h, (B, K, A)
    scores: torch.Tensor       # the target critic's min-twin value of each candidate, float32, (B, K)
    # that value of the prior's action at z = 0, (B,): what sampling H latents is measured against
    mode_score: torch.Tensor

    def metrics(self) -> dict[str, torch.Tensor]:
        """How much the H candidates differ: if they are copies, the argmax over them does nothing."""
        best = self.scores.max(dim=1).values
        return {"candidate_action_std": self.candidates.std(dim=1).mean(),
                "candidate_q_std": self.scores.std(dim=1).mean(),
                "anchor_beats_mode_frac": (best > self.mode_score).float().mean()}


def sda_tau(policy_std: torch.Tensor, max_std: float = 0.2) -> torch.Tensor:
    """tau(f') = mean_i 0.2 / exp(sigma_i(f'))^1.5, per state, shape (B, 1)  (eq. noise_schedule)."""
    return (max_std / torch.exp(policy_std) ** 1.5).mean(dim=-1, keepdim=True)


def distillation_weight(anchor_q: torch.Tensor, policy_q: torch.Tensor, eta: float, c: float,
                        norm: str = "batch") -> torch.Tensor:
    """zeta = eta * A / (mean(A) + c), A = max(Q(f, a~) - Q(f, a_pi), 0)  (eq. overall_eta_weight).

    ``norm="batch"`` takes the mean over the whole batch, as the paper writes
    it (zeta then averages eta over the batch); ``"positive"`` over the states
    whose advantage is positive only (zeta then averages eta over those).
    """
    advantage = torch.clamp(anchor_q - policy_q, min=0.0)
    if norm == "positive":
        scale = advantage.sum() / (advantage > 0).sum().clamp(min=1)
    else:
        scale = advantage.mean()
    return (eta * advantage / (scale + c)).detach()


def gaussian_kl(loc_p: torch.Tensor, scale_p: torch.Tensor, loc_q: torch.Tensor,
                scale_q: torch.Tensor | float) -> torch.Tensor:
    """KL(N(loc_p, scale_p^2) || N(loc_q, scale_q^2)) of diagonal Gaussians, summed over dimensions, (B, 1)."""
    scale_q = torch.as_tensor(scale_q, dtype=scale_p.dtype, device=scale_p.device)
    kl = torch.log(scale_q / scale_p) + (scale_p**2 + (loc_p - loc_q) ** 2) / (2.0 * scale_q**2) - 0.5
    return kl.sum(-1, keepdim=True)


def divergence(distill: str, dist: PolicyDistribution, anchor: torch.Tensor, policy_sample: torch.Tensor,
               anchor_std: float) -> torch.Tensor:
    """D(pi(.|f), a~) per state, (B, 1), for each reading of eq. heu's KL(pi || a~).

    A point anchor makes the paper's KL infinite, so each reading names what it
    puts in its place (docs/algorithm.md). The Gaussian readings live in the
    policy's Gaussian space (pre-tanh for SAC's squashed policy, where a KL
    between the squashed distributions equals the KL between their Gaussians;
    the action itself for DrQ-v2's and TD3's) and need ``anchor`` strictly inside (-1, 1).

    * ``nll``: -log pi(a~|f), the KL from the anchor's point mass to pi up to a constant;
    * ``kl_sg``: KL(pi || N(u~, sg(sigma)^2)), u~ the anchor in Gaussian space, sigma
      pi's own std, detached: it moves the mean and leaves the std alone;
    * ``rkl``: KL(pi || N(u~, anchor_std^2)), policy first: with its entropy term the
      std has a finite optimum, anchor_std;
    * ``mse``: ||mean action - a~||^2;  ``mse_sample``: ||a - a~||^2 for the reparameterised sample a.
    """
    if distill == "nll":
        return -dist.log_prob(anchor)
    if distill == "mse":
        return ((dist.mean - anchor) ** 2).sum(-1, keepdim=True)
    if distill == "mse_sample":
        return ((policy_sample - anchor) ** 2).sum(-1, keepdim=True)
    anchor_loc = dist.to_gaussian(anchor)
    target_scale = dist.scale.detach() if distill == "kl_sg" else anchor_std
    return gaussian_kl(dist.loc, dist.scale, anchor_loc, target_scale)


def min_q_fp32(critic: Critic, features: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """min(Q1, Q2)(f, a) in float32 whatever the autocast, for B2PD's comparisons; ``actions`` is (B, K, A), out (B, K).

    The critic's trunk runs once per state and every candidate of the batch
    goes through the heads as one batch.
    """
    batch, count = actions.shape[:2]
    with torch.no_grad(), full_precision(features.device):
        embedding = critic.embed(features.float()).repeat_interleave(count, dim=0)
        q_values = critic.heads(embedding, actions.reshape(batch * count, -1).float())
    return smallest(q_values).view(batch, count)


class B2PD(Extension):
    """The B2PD component; its options are the agent's ``b2pd:`` block, declared by pixel_b2pd.options.B2PDOptions.

    As an :class:`~pixel_b2pd.agents.extension.Extension`: SDA noise is its
    target action, the behaviour prior its auxiliary loss, and the anchor's
    distillation its actor loss.
    """

    optimizer_name = "prior"

    def __init__(
        self,
        repr_dim: int,
        action_dim: int,
        device: torch.device,
        feature_dim: int | None,
        *,
        hidden_dim: int,
        lr: float,
        distill: str,
        prior: bool,
        xi: float,
        kl_weight: float,
        kl_reduction: str,
        q_normalize: bool,
        num_candidates: int,
        latent_clip: float | None,
        eta: float,
        zeta_eps: float,
        zeta_norm: str,
        policy_action: str,
        anchor_std: float,
        anchor_eps: float,
        target_noise: str,
        target_noise_std: float,
        target_noise_clip: float,
        target_noise_decay_steps: int,
        prior_state_noise: float,
        prior_action_noise: float,
        prior_updates_encoder: bool,
        seed: int,
        adam_impl: str,
    ):
        super().__init__()
        for name, value, choices in (("distill", distill, DISTILLS), ("target_noise", target_noise, TARGET_NOISES),
                                     ("kl_reduction", kl_reduction, KL_REDUCTIONS),
                                     ("zeta_norm", zeta_norm, ZETA_NORMS),
                                     ("policy_action", policy_action, POLICY_ACTIONS)):
            if value not in choices:
                raise ValueError(f"b2pd.{name} must be one of {', '.join(choices)}; got {value!r}.")
        if not prior and eta > 0:
            raise ValueError(f"b2pd.prior=false leaves no anchors to distil, but b2pd.eta is {eta}: set "
                             "b2pd.eta=0 as well (SDA's target noise alone), or b2pd.prior=true.")
        # Built even when it is not trained, so that the run draws the same initial weights from the global
        # generator as with the prior on, and the backbone's random stream starts as eta = 0's does.
        self.prior = BehaviourPrior(repr_dim, action_dim, feature_dim, hidden_dim).to(device)
        self.optimizer = adam(self.prior.parameters(), lr, impl=adam_impl)
        self.train_prior = prior
        self.xi, self.kl_weight, self.kl_reduction, self.q_normalize = xi, kl_weight, kl_reduction, q_normalize
        self.num_candidates, self.latent_clip = num_candidates, latent_clip
        self.eta, self.zeta_eps, self.zeta_norm, self.policy_action = eta, zeta_eps, zeta_norm, policy_action
        self.distill, self.anchor_std, self.anchor_eps = distill, anchor_std, anchor_eps
        self.target_noise, self.target_noise_std = target_noise, target_noise_std
        self.target_noise_clip = target_noise_clip
        self.noise_decay = Schedule(f"linear({target_noise_std},0.0,{target_noise_decay_steps})")
        self.prior_state_noise, self.prior_action_noise = prior_state_noise, prior_action_noise
        self.updates_encoder = prior_updates_encoder
        self.generator = torch.Generator(device=device)
        self.generator.manual_seed(seed)

    # ------------------------------------------------------------------ the extension's hooks
    def target_action(self, next_action: torch.Tensor, policy_std: torch.Tensor | None,
                      step: int) -> tuple[torch.Tensor, Metrics]:
        action, tau = self.perturb_target_action(next_action, policy_std, step)
        return action, {"sda_tau": 0.0 if tau is None else tau.mean()}

    def auxiliary_loss(self, features: torch.Tensor, next_features: torch.Tensor, batch: Batch, critic: Critic,
                       critic_target: Critic, critic_embedding: torch.Tensor | None,
                       ) -> tuple[torch.Tensor, Metrics] | None:
        if not self.train_prior:
            return None
        return self.prior_loss(features, batch.action, critic, critic_embedding)

    def actor_loss(self, features: torch.Tensor, actor_step: ActorStep, critic: Critic,
                   critic_target: Critic) -> tuple[torch.Tensor, Metrics] | None:
        if not self.train_prior:
            return None
        anchors = self.select_anchors(features, critic_target)
        loss, metrics = self.distillation_loss(features, anchors.action, actor_step.dist, actor_step.action, critic)
        return loss, {**metrics, **anchors.metrics()}

    def extra_state(self) -> dict:
        return {"b2pd_generator": self.generator.get_state()}

    def load_extra_state(self, state: dict) -> None:
        self.generator.set_state(state["b2pd_generator"])

    metric_names = ("prior_loss", "prior_recon", "prior_kl", "prior_q", "candidate_action_std", "candidate_q_std",
                    "anchor_beats_mode_frac", "anchor_advantage", "anchor_positive_frac", "zeta_mean",
                    "distill_loss", "sda_tau")

    def _randn(self, *shape: int, like: torch.Tensor) -> torch.Tensor:
        # float32 whatever the autocast precision of ``like``: the noise keeps its precision, as the parameters do.
        return torch.randn(*shape, generator=self.generator, device=like.device, dtype=torch.float32)

    # ------------------------------------------------------------------ SDA noise
    def perturb_target_action(self, next_action: torch.Tensor, policy_std: torch.Tensor | None,
                              step: int) -> tuple[torch.Tensor, torch.Tensor | None]:
        """a' + eps, eps ~ N(0, tau^2) clipped, for the target critic only  (eq. target_q_loss).

        Returns the perturbed action and tau (None when no noise is added).
        ``policy_std`` is the std the actor predicts at s' (None for TD3, which
        keeps its own target smoothing).
        """
        if self.target_noise == "none" or (self.target_noise == "sda" and policy_std is None):
            return next_action, None
        if self.target_noise == "sda" and policy_std is not None:   # not None: returned above
            tau = sda_tau(policy_std, self.target_noise_std)
        else:
            std = self.target_noise_std if self.target_noise == "gaussian" else self.noise_decay(step)
            tau = torch.full_like(next_action[:, :1], std)
        noise = (self._randn(*next_action.shape, like=next_action) * tau).clamp(
            -self.target_noise_clip, self.target_noise_clip)
        return (next_action + noise).clamp(-1.0, 1.0), tau

    # ------------------------------------------------------------------ behaviour prior
    def prior_loss(self, features: torch.Tensor, action: torch.Tensor, critic: Critic,
                   critic_embedding: torch.Tensor | None = None) -> tuple[torch.Tensor, dict]:
        """V_G = ||a - q(f, z)||^2 + kl_weight * KL(p(f, a) || N(0, I)) - xi * Q(f, q(f, z))  (eq. CVAE).

        z ~ p(f, a) by reparameterisation; Q is the online critic's min-twin
        value with the critic's parameters frozen, so the Q-guided term
        (eq. cvae_q) trains the prior only. ``kl_reduction`` sums the KL over
        the latent dimensions (the ELBO's) or averages it (BCQ's); ``prior_kl``
        logs the sum either way. ``critic_embedding`` is
        ``critic.embed(features)`` when the caller has it (detached features).
        """
        embedding = self.prior.trunk(features)
        mean, log_std = self.prior.encode(embedding, action)
        std = log_std.exp()
        latent = mean + std * self._randn(*mean.shape, like=mean)
        reconstruction = self.prior.decode(embedding, latent)
        recon = ((action - reconstruction) ** 2).sum(-1).mean()                                # eq. Rec
        kl_per_dim = 0.5 * (mean**2 + std**2 - 1.0) - log_std                                 # eq. Rec
        kl = kl_per_dim.sum(-1).mean()
        kl_term = kl if self.kl_reduction == "sum" else kl_per_dim.mean()
        with frozen(critic):
            if critic_embedding is None:
                critic_embedding = critic.embed(features)
            q = smallest(critic.heads(critic_embedding, reconstruction))
        q_term = q.mean() / q.abs().mean().detach().clamp(min=1e-6) if self.q_normalize else q.mean()
        loss = recon + self.kl_weight * kl_term - self.xi * q_term                            # eq. CVAE
        return loss, {"prior_loss": loss.detach(), "prior_recon": recon.detach(), "prior_kl": kl.detach(),
                      "prior_q": q.detach().mean()}

    # ------------------------------------------------------------------ anchors
    @torch.no_grad()
    def select_anchors(self, features: torch.Tensor, critic_target: Critic) -> Anchors:
        """a~ = argmax_h Q'(f, a_h) over H decoded priors per state  (eq. optimal_a).

        Latents z ~ N(0, I), clipped to +-latent_clip when it is set (BCQ's
        0.5; the paper samples them unclipped). With ``prior_state_noise`` the
        priors decoded from f + N(0, eps_s^2) join the candidates, and with
        ``prior_action_noise`` every candidate's copy a_h + N(0, eps_a^2) does
        too (the paper's noisy-prior study). The prior's action at z = 0 is
        decoded and scored alongside, for the diagnostics only.
        """
        batch = features.shape[0]
        noisy_features = None
        if self.prior_state_noise > 0:
            noisy_features = features + self.prior_state_noise * self._randn(*features.shape, like=features)
        # The clean features' H latents and z = 0 in one pass of the decoder.
        zero = torch.zeros(batch, 1, self.prior.latent_dim, device=features.device)
        decoded = self.decode(features, torch.cat([self._candidate_latents(batch, features), zero], dim=1))
        candidates, mode = decoded[:, :-1], decoded[:, -1:]
        if noisy_features is not None:
            noisy = self.decode(noisy_features, self._candidate_latents(batch, features))
            candidates = torch.cat([candidates, noisy], dim=1)
        if self.prior_action_noise > 0:
            noisy = candidates + self.prior_action_noise * self._randn(*candidates.shape, like=candidates)
            candidates = torch.cat([candidates, noisy.clamp(-1.0, 1.0)], dim=1)
        scores = min_q_fp32(critic_target, features, torch.cat([candidates, mode], dim=1))
        scores, mode_score = scores[:, :-1], scores[:, -1]
        best = scores.argmax(dim=1)
        return Anchors(candidates[torch.arange(batch, device=features.device), best], candidates, scores,
                       mode_score)

    def _candidate_latents(self, batch: int, like: torch.Tensor) -> torch.Tensor:
        """H latents per state, (B, H, latent_dim): z ~ N(0, I), clipped when ``latent_clip`` is set."""
        latent = self._randn(batch, self.num_candidates, self.prior.latent_dim, like=like)
        return latent if self.latent_clip is None else latent.clamp(-self.latent_clip, self.latent_clip)

    def decode(self, features: torch.Tensor, latent: torch.Tensor) -> torch.Tensor:
        """The prior's actions at ``features`` for latents (B, K, latent_dim), (B, K, A).

        Its trunk runs once per state.
        """
        batch, count = latent.shape[:2]
        embedding = self.prior.trunk(features).repeat_interleave(count, dim=0)
        return self.prior.decode(embedding, latent.flatten(0, 1)).view(batch, count, -1)

    # ------------------------------------------------------------------ actor distillation
    def distillation_loss(self, features: torch.Tensor, anchor: torch.Tensor, dist: PolicyDistribution,
                          policy_sample: torch.Tensor, critic: Critic) -> tuple[torch.Tensor, dict]:
        """mean(zeta * D(pi, a~)), the term B2PD adds to the backbone's actor loss  (eqs. heu, overall_actor).

        ``policy_sample`` is the action the backbone's actor loss evaluates;
        a_pi of eq. overall_eta_weight is that sample or, with
        ``policy_action="mean"``, the policy's mean action. zeta compares both
        under the online critic at the batch's (detached) features. The anchor
        is clipped to +-(1 - anchor_eps) first, so that its inverse tanh stays finite.
        """
        anchor = anchor.clamp(-1.0 + self.anchor_eps, 1.0 - self.anchor_eps)
        policy_action = policy_sample if self.policy_action == "sample" else dist.mean
        both = min_q_fp32(critic, features, torch.stack([anchor, policy_action.detach()], dim=1))
        anchor_q, policy_q = both[:, :1], both[:, 1:]
        zeta = distillation_weight(anchor_q, policy_q, self.eta, self.zeta_eps, self.zeta_norm)
        loss = (zeta * divergence(self.distill, dist, anchor, policy_sample, self.anchor_std)).mean()
        advantage = anchor_q - policy_q
        return loss, {"anchor_advantage": advantage.mean(), "anchor_positive_frac": (advantage > 0).float().mean(),
                      "zeta_mean": zeta.mean(), "distill_loss": loss.detach()}
