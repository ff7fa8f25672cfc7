"""ICM (Pathak et al. 2017, "Curiosity-driven Exploration by Self-supervised Prediction") as an extension of the
skeleton: ``agent=icm`` is SAC with its curiosity bonus.

A feature map phi of its own, an inverse model g (phi(s), phi(s')) -> a and a
forward model f (phi(s), a) -> phi(s') are trained together on each replay
batch (eqs. 2-5 and 7 of the ICM paper; continuous actions: a tanh output and
a squared error for the inverse model):

    L = (1 - beta) * ||g(phi(s), phi(s')) - a||^2 / |A|  +  beta * 1/2 ||f(phi(s), a) - phi(s')||^2

and the TD target's reward is the environment's plus the forward model's error
(eq. 6), computed with the current models whenever a transition is sampled:

    r = r_e + eta / 2 * ||f(phi(s), a) - phi(s')||^2

eta = 0 gives back the backbone. The transition is one step (``nstep=1``).
Each training episode's intrinsic return (the sum of its bonuses, by the models
at the episode's end) is logged beside its extrinsic one, ``episode_reward``.
docs/algorithm.md records each reading made here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
import torch.nn as nn

from pixel_b2pd.agents.extension import Extension
from pixel_b2pd.nets import Critic, mlp, weight_init
from pixel_b2pd.utils import adam

if TYPE_CHECKING:
    from pixel_b2pd.agents.base import ActorCriticAgent, Batch, Metrics
    from pixel_b2pd.replay import ReplayBuffer


class CuriosityModels(nn.Module):
    """phi (an MLP to ``feature_dim``), the inverse model and the forward model (one hidden layer each)."""

    def __init__(self, repr_dim: int, action_dim: int, feature_dim: int, hidden_dim: int):
        super().__init__()
        self.phi = mlp(repr_dim, hidden_dim, feature_dim)
        self.inverse = mlp(2 * feature_dim, hidden_dim, action_dim, depth=1)
        self.forward_model = mlp(feature_dim + action_dim, hidden_dim, feature_dim, depth=1)
        self.apply(weight_init)

    def prediction_error(self, features: torch.Tensor, action: torch.Tensor,
                         next_features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(1/2 ||f(phi(s), a) - phi(s')||^2 per state (B, 1), phi(s), phi(s')), float32 under autocast."""
        embedding, next_embedding = self.phi(features).float(), self.phi(next_features).float()
        predicted = self.forward_model(torch.cat([embedding, action], dim=-1)).float()
        error = 0.5 * ((predicted - next_embedding) ** 2).sum(-1, keepdim=True)
        return error, embedding, next_embedding


class ICM(Extension):
    """The curiosity bonus and its models; options: ``agent.icm`` (ICMOptions)."""

    optimizer_name = "icm"
    metric_names = ("icm_intrinsic_reward", "icm_forward_loss", "icm_inverse_loss", "icm_intrinsic_return")
    #: Transitions scored at once for an episode's intrinsic return (bounds its memory with pixels).
    return_chunk = 1024

    def __init__(self, repr_dim: int, action_dim: int, device: torch.device, feature_dim: int | None, *,
                 eta: float, beta: float, embedding_dim: int, hidden_dim: int, lr: float, adam_impl: str):
        super().__init__()
        if eta < 0 or not 0.0 <= beta <= 1.0:
            raise ValueError(f"icm.eta must be >= 0 and icm.beta in [0, 1]; got {eta}, {beta}.")
        self.eta, self.beta = eta, beta
        self.models = CuriosityModels(repr_dim, action_dim, embedding_dim, hidden_dim).to(device)
        self.optimizer = adam(self.models.parameters(), lr, impl=adam_impl)

    def reward(self, batch: Batch, features: torch.Tensor, next_features: torch.Tensor) -> tuple[torch.Tensor, Metrics]:
        """r_e + eta * 1/2 ||f(phi(s), a) - phi(s')||^2  (ICM eq. 6)."""
        error, _, _ = self.models.prediction_error(features, batch.action, next_features)
        intrinsic = self.eta * error
        return batch.reward + intrinsic, {"icm_intrinsic_reward": intrinsic.mean()}

    def auxiliary_loss(self, features: torch.Tensor, next_features: torch.Tensor, batch: Batch, critic: Critic,
                       critic_target: Critic, critic_embedding: torch.Tensor | None) -> tuple[torch.Tensor, Metrics]:
        """(1 - beta) * inverse loss + beta * forward loss  (ICM eq. 7); both train phi."""
        forward_error, embedding, next_embedding = self.models.prediction_error(features, batch.action, next_features)
        predicted_action = torch.tanh(self.models.inverse(torch.cat([embedding, next_embedding], dim=-1)).float())
        inverse_loss = ((predicted_action - batch.action) ** 2).mean()
        forward_loss = forward_error.mean()
        loss = (1.0 - self.beta) * inverse_loss + self.beta * forward_loss
        return loss, {"icm_forward_loss": forward_loss.detach(), "icm_inverse_loss": inverse_loss.detach()}

    @torch.no_grad()
    def end_of_episode(self, agent: ActorCriticAgent, replay: ReplayBuffer, step: int, learning: bool) -> Metrics:
        """The episode's intrinsic return, eta * sum_t 1/2 ||f(phi(s_t), a_t) - phi(s_t+1)||^2 (ICM eq. 6 summed).

        Scored by the models as they are at the episode's end, on the encoder's
        features of the stored (unaugmented) observations.
        """
        transitions = replay.one_step_transitions(newest_episode=True)
        device = next(self.models.parameters()).device
        total = torch.zeros((), device=device)
        for start in range(0, len(transitions["action"]), self.return_chunk):
            obs, action, next_obs = (torch.as_tensor(transitions[name][start:start + self.return_chunk], device=device)
                                     for name in ("obs", "action", "next_obs"))
            with agent.autocast():
                error, _, _ = self.models.prediction_error(agent.encoder(obs), action, agent.encode_next(next_obs))
            total += error.sum()
        return {"icm_intrinsic_return": self.eta * total}
