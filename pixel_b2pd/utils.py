"""Small helpers: schedules, seeding, target-network updates, freezing parameters, optimisers."""

from __future__ import annotations

import contextlib
import os
import random
import re
from collections.abc import Iterator
from typing import cast

import numpy as np
import torch
import torch.nn as nn


class Schedule:
    """A value that depends on the agent step, from DrQ-v2's schedule strings.

    ``"0.2"`` is constant; ``"linear(init,final,duration)"`` goes linearly from
    ``init`` to ``final`` over ``duration`` steps;
    ``"step_linear(init,final1,duration1,final2,duration2)"`` chains two such
    segments.
    """

    _NUMBER = r"\s*([-+0-9.eE]+)\s*"

    def __init__(self, spec: str | float):
        self.spec = str(spec)
        try:
            value = float(spec)
            self._segments = [(value, value, 1.0)]
            return
        except ValueError:
            pass
        linear = re.fullmatch(rf"linear\({self._NUMBER},{self._NUMBER},{self._NUMBER}\)", self.spec.strip())
        step_linear = re.fullmatch(
            rf"step_linear\({self._NUMBER},{self._NUMBER},{self._NUMBER},{self._NUMBER},{self._NUMBER}\)",
            self.spec.strip(),
        )
        if linear:
            init, final, duration = (float(g) for g in linear.groups())
            self._segments = [(init, final, duration)]
        elif step_linear:
            init, final1, duration1, final2, duration2 = (float(g) for g in step_linear.groups())
            self._segments = [(init, final1, duration1), (final1, final2, duration2)]
        else:
            raise ValueError(
                f"Cannot parse schedule {self.spec!r}: expected a number, 'linear(init,final,duration)' "
                "or 'step_linear(init,final1,duration1,final2,duration2)'."
            )
        if any(duration <= 0 for _, _, duration in self._segments):
            raise ValueError(f"Schedule {self.spec!r}: durations must be positive.")

    def __call__(self, step: float) -> float:
        *earlier, last = self._segments
        for init, final, duration in earlier:
            if step <= duration:
                return self._interpolate(init, final, duration, step)
            step -= duration
        return self._interpolate(*last, step)

    @staticmethod
    def _interpolate(init: float, final: float, duration: float, step: float) -> float:
        mix = float(np.clip(step / duration, 0.0, 1.0))
        return (1.0 - mix) * init + mix * final


def huge_pages() -> bool:
    """Whether PyTorch's CPU allocator backs large tensors with transparent huge pages here (pixel_b2pd/__init__.py)."""
    value = os.environ.get("THP_MEM_ALLOC_ENABLE", "0").strip()
    return value.lstrip("-").isdigit() and int(value) != 0


def set_seed_everywhere(seed: int) -> None:
    torch.manual_seed(seed)
    if torch.cuda.is_available():
        torch.cuda.manual_seed_all(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


PRECISIONS = ("fp32", "bf16")
ADAM_IMPLS = ("fused", "foreach", "for_loop")


def adam(params, lr: float, betas: tuple[float, float] = (0.9, 0.999), impl: str = "fused") -> torch.optim.Adam:
    """``torch.optim.Adam`` with the implementation ``impl``, the same update up to floating-point rounding.

    ``fused``: one kernel per step for all parameters; ``foreach``: one kernel
    per operation over all parameters; ``for_loop``: one per operation and
    parameter (PyTorch's choice on the CPU when none is given).
    """
    if impl not in ADAM_IMPLS:
        raise ValueError(f"adam_impl must be one of {', '.join(ADAM_IMPLS)}; got {impl!r}.")
    pair = cast(tuple[float, float], tuple(betas))   # tuple(): Hydra passes a list
    return torch.optim.Adam(params, lr=lr, betas=pair, fused=impl == "fused", foreach=impl == "foreach")


@torch.no_grad()
def soft_update(net: nn.Module, target: nn.Module, tau: float) -> None:
    """target <- tau * net + (1 - tau) * target, for every parameter."""
    net_params: list[torch.Tensor] = list(net.parameters())
    target_params: list[torch.Tensor] = list(target.parameters())
    if net_params:   # parameter-free modules (the identity encoder and trunk of obs=state) have nothing to move
        torch._foreach_lerp_(target_params, net_params, tau)


def full_precision(device: torch.device) -> contextlib.AbstractContextManager:
    """A region where autocast is off: what runs inside computes in the dtype of its inputs (float32)."""
    return torch.autocast(device.type, enabled=False)


@contextlib.contextmanager
def frozen(*modules: nn.Module) -> Iterator[None]:
    """Let gradients flow through ``modules`` without computing gradients for their parameters."""
    params = [p for m in modules for p in m.parameters() if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)
