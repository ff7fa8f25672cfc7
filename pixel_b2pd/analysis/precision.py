"""How finely a trained critic's values are resolved under bf16 autocast.

Usage: ``python -m pixel_b2pd.analysis precision RUN``.

Loads a run's snapshot and replay, samples states, and compares three ways of
computing the same values with the same weights and inputs:

* ``bf16``: everything under autocast, the critic's output layer included (the
  code before B2PD's comparisons and the critic's output layer moved to float32);
* ``bf16 now``: what an update computes today under ``precision=bf16``;
* ``fp32``: no autocast, the reference.

For the TD target ``y = r + gamma^n (min Q'(s', a') - alpha log pi(a'|s'))`` it
reports the error against fp32 and how many distinct values a batch holds. For
a B2PD agent it also scores the same H candidates per state (decoded once, in
float32) with the target critic, and reports how often the best candidate is
tied, how often the argmax agrees with fp32's, and how many distinct values
zeta takes. ``shift`` adds a constant to both Q heads' output biases (which
changes no comparison in exact arithmetic) to see the values at the scale of a
long-horizon task's returns.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import torch

from pixel_b2pd.agents.b2pd import distillation_weight, min_q_fp32
from pixel_b2pd.agents.base import Batch
from pixel_b2pd.build import make_replay, restore_agent
from pixel_b2pd.nets import Critic, smallest
from pixel_b2pd.replay import ReplayBuffer
from pixel_b2pd.utils import full_precision

MODES = ("bf16", "bf16 now", "fp32")


def load_run(run_dir: Path):
    """The agent of ``run_dir``'s snapshot (on the CPU) and its replay."""
    restored = restore_agent(run_dir)
    env, cfg = restored.env, restored.cfg
    replay = make_replay(cfg, env.observation_shape, env.observation_dtype, env.action_shape)
    replay.restore(run_dir / "replay", restored.payload["replay"])
    env.close()
    return restored.agent, replay


@contextlib.contextmanager
def _computed(mode: str, *critics: Critic):
    """A region computing as ``mode`` says; ``bf16`` also rounds the critics' outputs to bf16."""
    previous = [critic.q_heads.float_output for critic in critics]
    for critic in critics:
        critic.q_heads.float_output = mode != "bf16"
    try:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=mode != "fp32"), torch.no_grad():
            yield
    finally:
        for critic, flag in zip(critics, previous):
            critic.q_heads.float_output = flag


@contextlib.contextmanager
def _shifted(agent, shift: float):
    """Both critics' output biases moved by ``shift`` inside the region, restored after it."""
    biases = [critic.q_heads.biases[-1] for critic in (agent.critic, agent.critic_target)]
    saved = [bias.detach().clone() for bias in biases]
    with torch.no_grad():
        for bias in biases:
            bias.add_(shift)
    try:
        yield
    finally:
        with torch.no_grad():
            for bias, value in zip(biases, saved):
                bias.copy_(value)


def _td_targets(agent, batch: Batch, mode: str) -> torch.Tensor:
    torch.manual_seed(0)   # the same a' in every mode
    with _computed(mode, agent.critic_target):
        next_obs = agent.augment.centre_view(batch.next_obs)
        next_features = agent.encoder(next_obs)
        nxt = agent.next_action(next_features, step=10**9)
        target_v = smallest(agent.critic_target(agent.target_features(next_obs, next_features), nxt.action))
        if nxt.log_prob is not None:
            target_v = target_v - agent.alpha * nxt.log_prob
        return (batch.reward + batch.discount * target_v).float()


def _scores(agent, features: torch.Tensor, candidates: torch.Tensor, mode: str) -> torch.Tensor:
    if mode == "bf16 now":
        with torch.autocast("cpu", dtype=torch.bfloat16):
            return min_q_fp32(agent.critic_target, features, candidates)
    batch, count = candidates.shape[:2]
    with _computed(mode, agent.critic_target):
        embedding = agent.critic_target.embed(features).repeat_interleave(count, dim=0)
        q = smallest(agent.critic_target.heads(embedding, candidates.flatten(0, 1)))
    return q.float().view(batch, count)


def _zeta(agent, features: torch.Tensor, anchor: torch.Tensor, policy_action: torch.Tensor, mode: str):
    pair = torch.stack([anchor, policy_action], dim=1)
    if mode == "bf16 now":
        with torch.autocast("cpu", dtype=torch.bfloat16):
            q = min_q_fp32(agent.critic, features, pair)
    else:
        with _computed(mode, agent.critic):
            embedding = agent.critic.embed(features).repeat_interleave(2, dim=0)
            q = smallest(agent.critic.heads(embedding, pair.flatten(0, 1))).float().view(-1, 2)
    b2pd = agent.b2pd
    return distillation_weight(q[:, :1], q[:, 1:], b2pd.eta, b2pd.zeta_eps, b2pd.zeta_norm)


def sample_states(replay: ReplayBuffer, states: int = 2048) -> Batch:
    """``states`` transitions from the replay, on the CPU: what :func:`measure` scores."""
    return Batch.from_numpy(replay.sample(states), torch.device("cpu"))


def measure(agent, batch: Batch, shift: float = 0.0, seed: int = 0) -> dict:
    """The figures of the module docstring on ``batch``, per mode, as a dict of dicts; the agent is left unchanged."""
    with _shifted(agent, shift):
        return _measure(agent, batch, shift, seed)


def _measure(agent, batch: Batch, shift: float, seed: int) -> dict:
    states = batch.obs.shape[0]
    targets = {mode: _td_targets(agent, batch, mode) for mode in MODES}
    report: dict = {"states": states, "shift": shift, "target_mean": targets["fp32"].mean().item()}
    for mode in MODES:
        error = targets[mode] - targets["fp32"]
        report[mode] = {"target_rms_error": error.pow(2).mean().sqrt().item(),
                        "target_max_error": error.abs().max().item(),
                        "target_distinct": int(targets[mode].unique().numel())}
    if agent.b2pd is None:
        return report
    with torch.no_grad(), full_precision(torch.device("cpu")):
        features = agent.encoder(agent.augment.centre_view(batch.obs))
        generator = torch.Generator().manual_seed(seed)
        latent = torch.randn(states, agent.b2pd.num_candidates, agent.b2pd.prior.latent_dim, generator=generator)
        if agent.b2pd.latent_clip is not None:
            latent = latent.clamp(-agent.b2pd.latent_clip, agent.b2pd.latent_clip)
        candidates = agent.b2pd.decode(features, latent)
        torch.manual_seed(seed)
        policy_action = agent.policy(features, step=10**9).sample()
    exact = _scores(agent, features, candidates, "fp32")
    best_exact = exact.argmax(1)
    anchor = candidates[torch.arange(states), best_exact]
    zeta_exact = _zeta(agent, features, anchor, policy_action, "fp32")
    report["candidate_q_spread"] = (exact.max(1).values - exact.min(1).values).median().item()
    for mode in MODES:
        scores = _scores(agent, features, candidates, mode)
        tied = (scores == scores.max(1, keepdim=True).values).sum(1) > 1
        zeta = _zeta(agent, features, anchor, policy_action, mode)
        report[mode].update({
            "best_tied_frac": tied.float().mean().item(),
            "argmax_agrees_frac": (scores.argmax(1) == best_exact).float().mean().item(),
            "zeta_distinct": int(zeta.unique().numel()),
            "zeta_max_error": (zeta - zeta_exact).abs().max().item(),
        })
    return report


def format_report(report: dict) -> str:
    """The report as a Markdown table, one column per mode."""
    rows = [name for name in report["fp32"]]
    lines = [f"{report['states']} replay states, Q heads shifted by {report['shift']:g}, "
             f"mean fp32 TD target {report['target_mean']:.2f}"
             + (f", median candidate Q spread (fp32) {report['candidate_q_spread']:.4f}"
                if "candidate_q_spread" in report else ""),
             "", "| | " + " | ".join(MODES) + " |", "|---|" + "---:|" * len(MODES)]
    for name in rows:
        values = [report[mode][name] for mode in MODES]
        lines.append(f"| {name} | " + " | ".join(f"{v:,}" if isinstance(v, int) else f"{v:.4g}" for v in values)
                     + " |")
    return "\n".join(lines) + "\n"
