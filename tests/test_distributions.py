import math

import torch

from pixel_b2pd.distributions import SquashedNormal, TruncatedNormal


def test_truncated_normal_samples_stay_inside_and_noise_is_clipped():
    torch.manual_seed(0)
    mean = torch.tensor([[0.99, -0.99, 0.0]]).repeat(1000, 1)
    dist = TruncatedNormal(mean, torch.full_like(mean, 1.0))
    sample = dist.sample()
    assert sample.abs().max() < 1.0
    clipped = TruncatedNormal(torch.zeros(1000, 3), torch.full((1000, 3), 5.0)).sample(clip=0.3)
    assert clipped.abs().max() <= 0.3 + 1e-6


def test_truncated_normal_clamp_passes_gradients_straight_through():
    mean = torch.full((4, 2), 0.999, requires_grad=True)
    TruncatedNormal(mean, torch.full((4, 2), 0.5)).sample().sum().backward()
    assert torch.allclose(mean.grad, torch.ones_like(mean))


def test_truncated_normal_log_prob_is_the_gaussian_density_summed():
    dist = TruncatedNormal(torch.zeros(1, 2), torch.ones(1, 2))
    expected = 2 * (-0.5 * math.log(2 * math.pi))
    assert torch.allclose(dist.log_prob(torch.zeros(1, 2)), torch.tensor([[expected]]))


def test_squashed_normal_log_prob_includes_tanh_jacobian():
    torch.manual_seed(0)
    loc, scale = torch.randn(5, 3), torch.rand(5, 3) + 0.1
    dist = SquashedNormal(loc, scale)
    action = dist.sample()
    pre_tanh = torch.atanh(action)
    manual = (torch.distributions.Normal(loc, scale).log_prob(pre_tanh)
              - torch.log(1 - action**2)).sum(-1, keepdim=True)
    assert torch.allclose(dist.log_prob(action), manual, atol=1e-4)
    # The same formula for an action the distribution did not sample (e.g. a B2PD anchor).
    other = torch.full((5, 3), 0.3)
    manual_other = (torch.distributions.Normal(loc, scale).log_prob(torch.atanh(other))
                    - torch.log(1 - other**2)).sum(-1, keepdim=True)
    assert torch.allclose(dist.log_prob(other), manual_other, atol=1e-5)
    assert torch.isfinite(dist.log_prob(torch.ones(5, 3))).all(), "actions at the bound are clipped inside"
