"""Action distributions with one interface: ``mean``, ``std``, ``sample``, ``log_prob``, ``entropy``.

Every action lives in [-1, 1]. ``std`` is the per-dimension standard deviation
the actor predicts (pre-tanh for the squashed Gaussian), which B2PD's SDA noise
schedule reads. ``loc`` and ``scale`` are the Gaussian the policy is built on
(pre-tanh for the squashed one) and ``to_gaussian`` maps an action into that
Gaussian's space, for B2PD's Gaussian distillation readings.
"""

from __future__ import annotations

import math
from typing import Protocol

import torch
import torch.nn.functional as F
from torch import distributions as pyd

# Keeps atanh finite when an action outside the policy's samples (a B2PD anchor) is scored.
ACTION_EPS = 1e-6


class PolicyDistribution(Protocol):
    """The interface of the distribution an actor's policy returns: :class:`TruncatedNormal`, :class:`SquashedNormal`.

    ``mean``, ``std``, ``loc``, ``scale`` and actions are (B, A); ``log_prob`` and ``entropy`` are (B, 1).
    """

    @property
    def mean(self) -> torch.Tensor: ...

    @property
    def std(self) -> torch.Tensor: ...

    @property
    def loc(self) -> torch.Tensor: ...

    @property
    def scale(self) -> torch.Tensor: ...

    def to_gaussian(self, action: torch.Tensor) -> torch.Tensor: ...

    def sample(self, clip: float | None = None) -> torch.Tensor: ...

    def log_prob(self, action: torch.Tensor) -> torch.Tensor: ...

    def entropy(self) -> torch.Tensor: ...


class TruncatedNormal(pyd.Normal):
    """DrQ-v2's policy: N(mean, std) with samples clamped into (-1, 1) by a straight-through estimator."""

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor, low: float = -1.0, high: float = 1.0,
                 eps: float = ACTION_EPS):
        super().__init__(loc, scale, validate_args=False)
        self.low, self.high, self.eps = low, high, eps

    @property
    def std(self) -> torch.Tensor:
        return self.scale

    def to_gaussian(self, action: torch.Tensor) -> torch.Tensor:
        """The Gaussian lives in action space: the action itself."""
        return action

    def _clamp(self, x: torch.Tensor) -> torch.Tensor:
        clamped = torch.clamp(x, self.low + self.eps, self.high - self.eps)
        return x - x.detach() + clamped.detach()

    def sample(  # type: ignore[override]  # clip first, as DrQ-v2's; torch's takes sample_shape first
            self, clip: float | None = None, sample_shape: torch.Size = torch.Size()) -> torch.Tensor:
        shape = self._extended_shape(sample_shape)
        noise = torch.randn(shape, dtype=self.loc.dtype, device=self.loc.device) * self.scale
        if clip is not None:
            noise = torch.clamp(noise, -clip, clip)
        return self._clamp(self.loc + noise)

    def log_prob(self, action: torch.Tensor) -> torch.Tensor:
        """Summed over action dimensions, shape (B, 1); the truncation's normaliser is ignored, as in DrQ-v2."""
        return super().log_prob(action).sum(-1, keepdim=True)

    def entropy(self) -> torch.Tensor:
        return super().entropy().sum(-1, keepdim=True)


class SquashedNormal:
    """SAC's policy: tanh(u), u ~ N(mean, std); log-probabilities include the tanh Jacobian."""

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor):
        self.base = pyd.Normal(loc, scale, validate_args=False)
        self._last_pre_tanh: torch.Tensor | None = None
        self._last_action: torch.Tensor | None = None

    @property
    def mean(self) -> torch.Tensor:
        return torch.tanh(self.base.loc)

    @property
    def std(self) -> torch.Tensor:
        return self.base.scale

    @property
    def loc(self) -> torch.Tensor:
        return self.base.loc

    @property
    def scale(self) -> torch.Tensor:
        return self.base.scale

    @staticmethod
    def to_gaussian(action: torch.Tensor) -> torch.Tensor:
        """atanh(action), the action clipped inside (-1, 1) first."""
        return torch.atanh(action.clamp(-1.0 + ACTION_EPS, 1.0 - ACTION_EPS))

    def sample(self, clip: float | None = None) -> torch.Tensor:
        """A reparameterised sample; ``clip`` bounds the pre-tanh noise, in standard deviations' units of ``std``."""
        noise = torch.randn_like(self.base.loc) * self.base.scale
        if clip is not None:
            noise = torch.clamp(noise, -clip, clip)
        pre_tanh = self.base.loc + noise
        action = torch.tanh(pre_tanh)
        self._last_pre_tanh, self._last_action = pre_tanh, action
        return action

    @staticmethod
    def _log_det_jacobian(pre_tanh: torch.Tensor) -> torch.Tensor:
        # log(1 - tanh(u)^2), written stably (as in SAC's and TD-MPC2's code)
        return 2.0 * (math.log(2.0) - pre_tanh - F.softplus(-2.0 * pre_tanh))

    def log_prob(self, action: torch.Tensor) -> torch.Tensor:
        """log pi(action), summed over dimensions, shape (B, 1).

        The pre-tanh value of the latest sample is reused when ``action`` is that
        sample; any other action is clipped inside (-1, 1) before ``atanh``.
        """
        # Set together with the action it belongs to: None only before the first sample, which ``action`` cannot be.
        pre_tanh = self._last_pre_tanh if action is self._last_action else None
        if pre_tanh is None:
            pre_tanh = self.to_gaussian(action)
        log_prob = self.base.log_prob(pre_tanh) - self._log_det_jacobian(pre_tanh)
        return log_prob.sum(-1, keepdim=True)

    def entropy(self) -> torch.Tensor:
        """A one-sample estimate of the squashed distribution's entropy, shape (B, 1)."""
        return -self.log_prob(self.sample()).detach()
