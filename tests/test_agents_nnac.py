"""NNAC's nearest-neighbour module on hand-built inputs: the search, the value chain, delta, its terms, its schedule."""

import math

import numpy as np
import pytest
import torch

from conftest import assert_same_weights, compose_config, fixed_batch
from pixel_b2pd.agents.base import Batch
from pixel_b2pd.agents.nnac import InvertedFileIndex, Transitions, nearest
from pixel_b2pd.config import make_agent
from pixel_b2pd.envs.base import TimeStep
from pixel_b2pd.replay import ReplayBuffer


def build(*overrides: str, agent: str = "nnac"):
    cfg = compose_config(f"agent={agent}", "obs=state", "task=toy", "agent.hidden_dim=16", "precision=fp32",
                         *overrides)
    return make_agent(cfg, (1,), (1,), torch.device("cpu"))


def test_the_search_finds_each_querys_nearest_key_across_blocks(monkeypatch):
    monkeypatch.setattr("pixel_b2pd.agents.nnac.BLOCK_ELEMENTS", 7)   # several blocks of keys per query batch
    generator = torch.Generator().manual_seed(0)
    keys, queries = torch.randn(50, 3, generator=generator), torch.randn(4, 3, generator=generator)
    index, distance = nearest(queries, keys)
    brute = torch.cdist(queries, keys)
    assert torch.equal(index, brute.argmin(dim=1))
    assert torch.allclose(distance, brute.min(dim=1).values)


def clustered_keys(count: int, generator: torch.Generator) -> torch.Tensor:
    """Keys around 50 centres, as a replay's [s; a] gather around the states an agent visits."""
    centres = 3 * torch.randn(50, 23, generator=generator)
    return centres[torch.randint(50, (count,), generator=generator)] + torch.randn(count, 23, generator=generator)


def test_the_inverted_file_index_searching_every_bucket_finds_what_the_exact_search_finds():
    generator = torch.Generator().manual_seed(1)
    keys = clustered_keys(5000, generator)
    queries = keys[:40] + 0.3 * torch.randn(40, 23, generator=generator)
    index, distance = InvertedFileIndex(keys, lists=32, probes=32).search(queries)
    exact_index, exact_distance = nearest(queries, keys)
    assert torch.equal(index, exact_index)
    assert torch.allclose(distance, exact_distance, atol=1e-4)


def test_the_inverted_file_index_probing_a_few_buckets_finds_most_nearest_keys_and_reports_true_distances():
    generator = torch.Generator().manual_seed(2)
    keys = clustered_keys(20_000, generator)
    queries = keys[torch.randint(20_000, (200,), generator=generator)] + 0.3 * torch.randn(200, 23,
                                                                                            generator=generator)
    ivf = InvertedFileIndex(keys, lists=128, probes=4)
    index, distance = ivf.search(queries)
    exact_index, exact_distance = nearest(queries, keys)
    assert (index == exact_index).float().mean() >= 0.95
    assert torch.allclose(distance, (queries - keys[index]).norm(dim=1), atol=1e-4), "the distance of the key found"
    assert (distance >= exact_distance - 1e-3).all(), "never nearer than the nearest"
    assert sum(ivf.counts) == 20_000 and max(ivf.counts) < 20_000 / 4, "every key in one bucket, none holds most"


def test_transitions_search_exactly_up_to_the_limit_and_by_the_index_beyond_it():
    replay = filled_replay(60)
    exact = Transitions(replay, 1.0, torch.device("cpu"), exact_limit=60, ivf_lists=4, ivf_probes=4)
    indexed = Transitions(replay, 1.0, torch.device("cpu"), exact_limit=59, ivf_lists=4, ivf_probes=4)
    assert exact.index is None and isinstance(indexed.index, InvertedFileIndex)
    queries = torch.randn(8, 2, generator=torch.Generator().manual_seed(3))
    assert torch.equal(exact.nearest(queries)[0], nearest(queries, exact.keys)[0])
    assert torch.equal(indexed.nearest(queries)[0], exact.nearest(queries)[0]), "all 4 buckets probed: exact"


class Chain:
    """Stored transitions of a 1-D walk: state k, action 0, reward k, to state k + 1; the last one terminal."""

    def __init__(self, length: int):
        self.keys = torch.tensor([[float(k), 0.0] for k in range(length)])
        self.reward = torch.arange(length, dtype=torch.float32)
        self.discount = torch.ones(length)
        self.discount[-1] = 0.0
        self.next_obs = torch.arange(1, length + 1, dtype=torch.float32).unsqueeze(1)

    def nearest(self, queries: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return nearest(queries, self.keys)


def test_the_value_chains_stored_rewards_and_the_lipschitz_bonus_of_each_neighbours_distance():
    agent = build("agent.nnac.horizon=3", "agent.nnac.lipschitz=2", "agent.nnac.probe_noise=0", "discount=0.5")
    nnac, chain = agent.nnac, Chain(10)
    policy = lambda states: torch.zeros(states.shape[0], 1)   # noqa: E731  the stored action: distance 0 in a
    # From 0.25: the neighbours are states 0, 1, 2 at distances 0.25 then 0 (the chain follows stored next states).
    value, _ = nnac.value(torch.tensor([[0.25]]), 0, chain, policy)
    assert value.item() == pytest.approx((0 + 2 * 0.25) + 0.5 * 1 + 0.25 * 2)
    # depth 1 is one step shorter; a terminal transition ends the chain.
    assert nnac.value(torch.tensor([[3.0]]), 1, chain, policy)[0].item() == pytest.approx(3 + 0.5 * 4)
    assert nnac.value(torch.tensor([[9.0]]), 0, chain, policy)[0].item() == pytest.approx(9.0)


def test_delta_is_the_nearest_neighbour_td_error_with_its_negative_part_scaled():
    agent = build("agent.nnac.horizon=2", "agent.nnac.lipschitz=0", "agent.nnac.probe_noise=0", "discount=0.5",
                  "agent.nnac.negative_scale=0.3")
    chain = Chain(10)
    policy = lambda states: torch.zeros(states.shape[0], 1)   # noqa: E731
    batch = Batch(obs=torch.tensor([[2.0], [2.0]]), action=torch.zeros(2, 1), reward=torch.tensor([[10.0], [0.0]]),
                  discount=torch.tensor([[0.5], [0.5]]), next_obs=torch.tensor([[3.0], [3.0]]))
    delta, _ = agent.nnac.td_error(batch, chain, policy)
    # V_0(2) = 2 + 0.5 * 3; V_1(3) = 3.
    raw = batch.reward[:, 0] + 0.5 * 3 - (2 + 0.5 * 3)
    assert delta[:, 0].tolist() == pytest.approx([raw[0].item(), 0.3 * raw[1].item()])


def test_during_a_block_delta_weights_the_critics_residual_and_the_actors_pull_towards_the_replayed_action():
    torch.manual_seed(0)
    agent = build("agent.nnac.critic_weight=2", "agent.nnac.actor_weight=3", "agent.nnac.anchor_std=0.5")
    nnac = agent.nnac
    q_values, target_q = (torch.tensor([[1.0], [2.0]]), torch.tensor([[1.5], [0.5]])), torch.tensor([[3.0], [1.0]])
    assert nnac.critic_term(q_values, target_q, 0) is None, "outside a block it adds nothing"
    nnac._delta, nnac._anchor_action = torch.tensor([[1.0], [-0.5]]), torch.tensor([[0.2], [-0.4]])
    term, _ = nnac.critic_term(q_values, target_q, 0)
    assert term.item() == pytest.approx(2 * ((3 - 1 - 1) ** 2 + (1 - 0.5 + 0.5) ** 2) / 2)
    features = fixed_batch((1,), n=2).obs
    actor_step = agent.actor_objective(features, agent.critic.embed(features), 0)
    mean = actor_step.action
    log_density = -0.5 * ((nnac._anchor_action - mean) / 0.5) ** 2 - math.log(0.5) - 0.5 * math.log(2 * math.pi)
    expected = -3 * (nnac._delta * log_density).mean()
    assert nnac.actor_loss(features, actor_step, agent.critic, agent.critic_target)[0].item() == pytest.approx(
        expected.item(), rel=1e-5)


def filled_replay(steps: int) -> ReplayBuffer:
    replay = ReplayBuffer(1000, (1,), np.float32, 1, (1,), 1, 0.99, seed=0)
    rng = np.random.default_rng(0)
    replay.add(TimeStep(np.zeros(1, np.float32), 0.0, 1.0, first=True, last=False))
    for t in range(steps):
        replay.add(TimeStep(rng.standard_normal(1).astype(np.float32), float(rng.random()), 1.0, first=False,
                            last=t == steps - 1), action=rng.uniform(-1, 1, 1).astype(np.float32))
    return replay


def test_the_module_replaces_per_step_updates_by_a_block_at_each_episode_end_for_its_first_episodes():
    torch.manual_seed(0)
    agent = build("agent.nnac.episodes=2", "agent.nnac.minibatches=3", "agent.nnac.replay_batches=2")
    replay = filled_replay(30)
    assert not agent.updates_each_step
    assert agent.end_of_episode(replay, step=5, learning=False) == {}, "the seed phase's episode: no block"
    assert agent.nnac.episodes_seen == 0, "the module's episodes start after the seed phase"
    agent.end_of_episode(replay, step=20, learning=True)
    assert not agent.updates_each_step
    before = [p.clone() for p in agent.actor.parameters()]
    target_before = [p.clone() for p in agent.critic_target.parameters()]
    metrics = agent.end_of_episode(replay, step=40, learning=True)
    assert {"nnac_delta", "nnac_positive_frac", "nnac_distance", "critic_loss", "actor_loss"} <= set(metrics)
    assert any(not torch.equal(a, b) for a, b in zip(before, agent.actor.parameters()))
    # The targets moved once, at 0.2.
    for old, online, new in zip(target_before, agent.critic.parameters(), agent.critic_target.parameters()):
        assert torch.allclose(new, 0.8 * old + 0.2 * online, atol=1e-6)
    assert agent.updates_each_step, "after its two episodes it hands over to the backbone"
    assert agent.end_of_episode(replay, step=80, learning=True) == {}


def test_after_its_episodes_the_agent_updates_exactly_as_td3():
    batch = fixed_batch((1,), action_dim=1)
    agents = []
    for name in ("td3", "nnac"):
        torch.manual_seed(3)
        agents.append(build(agent=name))
    td3, nnac = agents
    nnac.nnac.episodes_seen = nnac.nnac.episodes
    for _ in range(2):
        for agent in agents:
            torch.manual_seed(7 + agent.num_updates)
            agent.update(batch, step=10_000)
    assert_same_weights(td3, nnac, "actor", "actor_target", "critic", "critic_target")


def test_the_episode_count_and_kept_transitions_survive_a_snapshot():
    torch.manual_seed(0)
    agent = build("agent.nnac.minibatches=4")
    agent.end_of_episode(filled_replay(30), step=40, learning=True)
    state = agent.snapshot_state()
    restored = build("agent.nnac.minibatches=4")
    restored.load_snapshot_state(state)
    assert restored.nnac.episodes_seen == 1
    for name, value in agent.nnac.td_buffer.items():
        assert torch.equal(restored.nnac.td_buffer[name], value)
