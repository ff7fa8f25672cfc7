"""NNAC's nearest-neighbour update module (Shen and Yang 2021, "Theoretically Principled Deep RL Acceleration via
Nearest Neighbor Function Approximation") as an extension of the skeleton: ``agent=nnac`` is TD3 with it.

For its first ``episodes`` episodes the agent learns only at each episode's end,
from an optimistic nearest-neighbour estimate of the TD error; then it is the
backbone. The estimate, over every stored one-step transition (s_i, a_i, r_i,
d_i, s'_i) keyed by [s_i; a_i]:

    V_H(x) = 0,    V_h(x) = r_j + L * dist_j + gamma * d_j * V_{h+1}(s'_j)

with j the stored key nearest to [x; a~], a~ the current actor's action at x
with clipped Gaussian noise, and dist_j its distance (a Lipschitz bonus: the
value of an unvisited pair is bounded by its nearest visited one's plus L per
unit of distance). The TD error of a replayed (s, a, r, d, s') is
delta = r + gamma * d * V_1(s') - V_0(s), its negative part scaled down. At an
episode's end, in ``minibatches`` minibatches of ``minibatch_size``
transitions, it weights (detached) a pull of the actor towards the replayed
action and a term that pushes the critic's TD residual towards it:

    actor:  -Q_1(s, mu(s)) - w_pi * delta * mean_j log N(a_j; mu_j(s), sigma^2)
    critic: the backbone's loss + w_Q * (y - min_i Q_i(s, a) - delta)^2

The transitions with delta > 0 are kept and replayed after each block, then the
targets move once at the rate ``target_tau``. docs/algorithm.md records each
reading of the authors' code made here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import torch

from pixel_b2pd.agents.extension import Extension
from pixel_b2pd.nets import Critic, smallest

if TYPE_CHECKING:
    from pixel_b2pd.agents.base import ActorCriticAgent, ActorStep, Batch, Metrics
    from pixel_b2pd.replay import ReplayBuffer

# Queries x keys compared at once by the nearest-neighbour search (64 MB of float32 distances).
BLOCK_ELEMENTS = 1 << 24


def nearest(queries: torch.Tensor, keys: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(index, Euclidean distance) of each query's nearest key, exact, a block of keys at a time."""
    best_distance = torch.full((queries.shape[0],), math.inf, device=queries.device)
    best_index = torch.zeros(queries.shape[0], dtype=torch.long, device=queries.device)
    block = max(1, BLOCK_ELEMENTS // max(queries.shape[0], 1))
    for start in range(0, keys.shape[0], block):
        distance, index = torch.cdist(queries, keys[start:start + block]).min(dim=1)
        closer = distance < best_distance
        best_distance = torch.where(closer, distance, best_distance)
        best_index = torch.where(closer, index + start, best_index)
    return best_index, best_distance


class InvertedFileIndex:
    """An approximate nearest-neighbour index: the keys bucketed by the nearest of ``lists`` k-means centroids.

    A query is compared exactly with the keys of its ``probes`` nearest buckets only, so its answer is the true
    nearest key unless that key sits in a bucket it did not probe; the cost per query falls from every key to
    about ``probes / lists`` of them. With ``probes >= lists`` the search is exact.
    """

    def __init__(self, keys: torch.Tensor, lists: int, probes: int, iterations: int = 10, seed: int = 0):
        generator = torch.Generator().manual_seed(seed)
        lists = min(lists, keys.shape[0])
        # Lloyd's k-means on a sample: 64 keys per centroid place the centroids as well as all of them would.
        sample = keys[torch.randperm(keys.shape[0], generator=generator)[:64 * lists].to(keys.device)]
        centroids = sample[:lists].clone()
        for _ in range(iterations):
            assignment, _ = nearest(sample, centroids)
            counts = torch.bincount(assignment, minlength=lists)
            sums = torch.zeros_like(centroids).index_add_(0, assignment, sample)
            filled = counts > 0
            centroids[filled] = sums[filled] / counts[filled].unsqueeze(1).to(sums.dtype)
        assignment, _ = nearest(keys, centroids)
        self.order = torch.argsort(assignment, stable=True)   # position in the bucketed keys -> index in keys
        self.bucketed = keys[self.order]
        self.positions = torch.arange(keys.shape[0], device=keys.device)
        self.counts = torch.bincount(assignment, minlength=lists).tolist()
        self.starts = [0]
        for count in self.counts[:-1]:
            self.starts.append(self.starts[-1] + count)
        self.centroids, self.probes = centroids, min(probes, lists)

    def search(self, queries: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(index, Euclidean distance) of each query's nearest key among its probed buckets."""
        probed = torch.cdist(queries, self.centroids).topk(self.probes, dim=1, largest=False).indices.tolist()
        indices, distances = [], []
        for query, buckets in zip(queries, probed):
            rows = torch.cat([self.positions[self.starts[b]:self.starts[b] + self.counts[b]] for b in buckets])
            index, distance = nearest(query.unsqueeze(0), self.bucketed[rows])
            indices.append(self.order[rows[index]])
            distances.append(distance)
        return torch.cat(indices), torch.cat(distances)


class Transitions:
    """The replay's one-step transitions as tensors, keyed by [s; a] for the nearest-neighbour search.

    The search is exact over every key while there are at most ``exact_limit`` of them, and an inverted-file
    index (approximate, ``ivf_lists`` buckets of which ``ivf_probes`` are searched) beyond.
    """

    def __init__(self, replay: ReplayBuffer, reward_scale: float, device: torch.device, exact_limit: int,
                 ivf_lists: int, ivf_probes: int):
        arrays = replay.one_step_transitions()

        def tensor(name: str) -> torch.Tensor:
            return torch.as_tensor(np.asarray(arrays[name], np.float32), device=device)

        self.keys = torch.cat([tensor("obs").flatten(1), tensor("action")], dim=1)
        self.reward = reward_scale * tensor("reward")
        self.discount = tensor("discount")
        self.next_obs = tensor("next_obs").flatten(1)
        self.index = (InvertedFileIndex(self.keys, ivf_lists, ivf_probes) if len(self) > exact_limit else None)

    def nearest(self, queries: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(index, distance) of each query's nearest stored key (exact, or by the index beyond ``exact_limit``)."""
        if self.index is None:
            return nearest(queries, self.keys)
        return self.index.search(queries)

    def __len__(self) -> int:
        return self.keys.shape[0]


class NNAC(Extension):
    """The nearest-neighbour update module; options: ``agent.nnac`` (NNACOptions)."""

    metric_names = ("nnac_delta", "nnac_positive_frac", "nnac_distance", "nnac_td_buffer")

    def __init__(self, repr_dim: int, action_dim: int, device: torch.device, feature_dim: int | None, *,
                 episodes: int, horizon: int, lipschitz: float, reward_scale: float, negative_scale: float,
                 actor_weight: float, critic_weight: float, anchor_std: float, probe_noise: float,
                 probe_noise_clip: float, minibatches: int, minibatch_size: int, replay_batches: int,
                 target_tau: float, grad_clip: float, discount: float, exact_limit: int, ivf_lists: int,
                 ivf_probes: int, adam_impl: str):
        super().__init__()
        if feature_dim is not None:
            raise ValueError("NNAC searches the states themselves: use it with obs=state.")
        self.episodes, self.horizon, self.lipschitz = episodes, horizon, lipschitz
        self.reward_scale, self.negative_scale = reward_scale, negative_scale
        self.actor_weight, self.critic_weight, self.anchor_std = actor_weight, critic_weight, anchor_std
        self.probe_noise, self.probe_noise_clip = probe_noise, probe_noise_clip
        self.minibatches, self.minibatch_size, self.replay_batches = minibatches, minibatch_size, replay_batches
        self.target_tau, self.grad_clip, self.discount = target_tau, grad_clip, discount
        self.exact_limit, self.ivf_lists, self.ivf_probes = exact_limit, ivf_lists, ivf_probes
        self.device = device
        self.episodes_seen = 0
        self.td_buffer: dict[str, torch.Tensor] = {}   # the transitions whose delta was positive, with it
        self._delta: torch.Tensor | None = None        # the current minibatch's, while a block runs
        self._anchor_action = torch.empty(0)             # and its replayed actions

    @property
    def pauses_updates(self) -> bool:
        """While the module is active the agent learns at episode ends only."""
        return self.episodes_seen < self.episodes

    # ------------------------------------------------------------------ the nearest-neighbour TD error
    def value(self, states: torch.Tensor, depth: int, transitions: Transitions,
              policy: Callable[[torch.Tensor], torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """V_depth at ``states``, (B,), and the mean distance of the neighbours it went through."""
        value = torch.zeros(states.shape[0], device=self.device)
        scale = torch.ones_like(value)   # gamma^k times the product of the discounts so far
        distances = []
        for _ in range(depth, self.horizon):
            mean = policy(states)
            noise = (torch.randn_like(mean) * self.probe_noise).clamp(-self.probe_noise_clip, self.probe_noise_clip)
            probe = torch.cat([states, (mean + noise).clamp(-1.0, 1.0)], dim=1)
            index, distance = transitions.nearest(probe)
            value = value + scale * (transitions.reward[index] + self.lipschitz * distance)
            scale = scale * self.discount * transitions.discount[index]
            states = transitions.next_obs[index]
            distances.append(distance.mean())
        return value, torch.stack(distances).mean() if distances else torch.zeros((), device=self.device)

    @torch.no_grad()
    def td_error(self, batch: Batch, transitions: Transitions,
                 policy: Callable[[torch.Tensor], torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """delta = r + gamma * d * V_1(s') - V_0(s), its negative part times ``negative_scale``, (B, 1)."""
        value, distance = self.value(batch.obs.flatten(1).float(), 0, transitions, policy)
        next_value, _ = self.value(batch.next_obs.flatten(1).float(), 1, transitions, policy)
        delta = self.reward_scale * batch.reward[:, 0] + batch.discount[:, 0] * next_value - value
        delta = torch.where(delta < 0, self.negative_scale * delta, delta)
        return delta.unsqueeze(1), distance

    # ------------------------------------------------------------------ the terms it adds, during a block
    def critic_term(self, q_values: tuple[torch.Tensor, ...], target_q: torch.Tensor,
                    step: int) -> tuple[torch.Tensor, Metrics] | None:
        if self._delta is None:
            return None
        return self.residual_loss(q_values, target_q, self.critic_weight), {}

    def residual_loss(self, q_values: tuple[torch.Tensor, ...], target_q: torch.Tensor,
                      weight: float) -> torch.Tensor:
        """weight * mean((y - min_i Q_i - delta)^2): the critic's TD residual pushed towards delta."""
        assert self._delta is not None, "set while a block runs"
        return weight * ((target_q - smallest(q_values) - self._delta) ** 2).mean()

    def actor_loss(self, features: torch.Tensor, actor_step: ActorStep, critic: Critic,
                   critic_target: Critic) -> tuple[torch.Tensor, Metrics] | None:
        if self._delta is None:
            return None
        return -self.actor_weight * (self._delta * self._log_likelihood(actor_step.action)).mean(), {}

    def _log_likelihood(self, mean: torch.Tensor) -> torch.Tensor:
        """mean_j log N(a_j; mean_j, anchor_std^2) of the replayed actions of the current minibatch, (B, 1)."""
        action = self._anchor_action
        log_density = (-0.5 * ((action - mean) / self.anchor_std) ** 2 - math.log(self.anchor_std)
                       - 0.5 * math.log(2 * math.pi))
        return log_density.mean(dim=1, keepdim=True)

    # ------------------------------------------------------------------ the episode-end block
    def end_of_episode(self, agent: ActorCriticAgent, replay: ReplayBuffer, step: int, learning: bool) -> Metrics:
        from pixel_b2pd.agents.base import Batch  # base builds this module's class

        # Its episodes are counted from the end of the seed phase: on a task whose random episodes are short
        # (hopper's last tens of steps) the first 20 would otherwise all be random and the module never run.
        if not learning or self.episodes_seen >= self.episodes:
            return {}
        self.episodes_seen += 1
        transitions = Transitions(replay, self.reward_scale, self.device, self.exact_limit, self.ivf_lists,
                                  self.ivf_probes)

        def policy(states: torch.Tensor) -> torch.Tensor:
            return agent.policy(states, step).mean

        deltas, distances, learned = [], [], []
        for _ in range(self.minibatches):
            batch = Batch.from_numpy(replay.sample(self.minibatch_size), self.device)
            delta, distance = self.td_error(batch, transitions, policy)
            deltas.append(delta)
            distances.append(distance)
            self._keep_positive(batch, delta)
            learned.append(self._learn(agent, batch, delta, step))
        self._replay_positive(agent, step)
        agent.update_targets(self.target_tau)
        delta = torch.cat(deltas)
        # The block's critic and actor metrics, averaged, stand for the per-step updates it replaces.
        means = {name: torch.stack([torch.as_tensor(m[name]) for m in learned]).float().mean() for name in learned[0]}
        return {**means, "nnac_delta": delta.mean(), "nnac_positive_frac": (delta > 0).float().mean(),
                "nnac_distance": torch.stack(distances).mean(),
                "nnac_td_buffer": float(len(self.td_buffer.get("delta", ())))}

    def _learn(self, agent: ActorCriticAgent, batch: Batch, delta: torch.Tensor, step: int) -> Metrics:
        """One critic and one actor step on ``batch`` with the nearest-neighbour terms weighted by ``delta``."""
        self._delta, self._anchor_action = delta, batch.action
        try:
            with agent.autocast():
                features = agent.encoder(batch.obs)
                next_features = agent.encode_next(batch.next_obs)
                metrics = agent.update_critic(features, batch, next_features, step)
                metrics.update(agent.update_actor(features.detach(), step))
        finally:
            self._delta = None
        return metrics

    def _keep_positive(self, batch: Batch, delta: torch.Tensor) -> None:
        positive = delta[:, 0] > 0
        kept = {"obs": batch.obs, "action": batch.action, "reward": batch.reward, "discount": batch.discount,
                "next_obs": batch.next_obs, "delta": delta}
        for name, value in kept.items():
            previous = self.td_buffer.get(name, value[:0])
            self.td_buffer[name] = torch.cat([previous, value[positive]])

    def _replay_positive(self, agent: ActorCriticAgent, step: int) -> None:
        """``replay_batches`` minibatches of the kept transitions (as many as there are), their terms only."""
        from pixel_b2pd.agents.base import Batch

        kept = len(self.td_buffer.get("delta", ()))
        for _ in range(min(self.replay_batches, kept // self.minibatch_size)):
            index = torch.randint(kept, (self.minibatch_size,), device=self.device)
            batch = Batch(*(self.td_buffer[name][index] for name in Batch._fields))
            self._delta, self._anchor_action = self.td_buffer["delta"][index], batch.action
            try:
                with agent.autocast():
                    features = agent.encoder(batch.obs)
                    target_q, _ = agent.critic_target_value(batch.reward, batch.discount,
                                                            agent.encode_next(batch.next_obs), step)
                    residual = self.residual_loss(agent.critic(features, batch.action), target_q, self.actor_weight)
                    self._clipped_step(agent.critic_opt, residual)
                    actor_step = agent.actor_objective(features.detach(), agent.critic.embed(features.detach()),
                                                       step)
                    anchor = self.actor_loss(features, actor_step, agent.critic, agent.critic_target)
                    assert anchor is not None, "self._delta is set"
                    self._clipped_step(agent.actor_opt, anchor[0])
            finally:
                self._delta = None

    def _clipped_step(self, optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
        """A step with each gradient element clamped to +-grad_clip, as the authors' replay of kept transitions."""
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        for group in optimizer.param_groups:
            for param in group["params"]:
                if param.grad is not None:
                    param.grad.clamp_(-self.grad_clip, self.grad_clip)
        optimizer.step()
        torch.clear_autocast_cache()

    # ------------------------------------------------------------------ snapshots
    def extra_state(self) -> dict:
        return {"nnac_episodes_seen": self.episodes_seen, "nnac_td_buffer": dict(self.td_buffer)}

    def load_extra_state(self, state: dict) -> None:
        self.episodes_seen = int(state["nnac_episodes_seen"])
        self.td_buffer = {name: value.to(self.device) for name, value in state["nnac_td_buffer"].items()}
