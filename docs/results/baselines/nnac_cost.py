"""What NNAC's episode-end block and its nearest-neighbour search cost as the replay grows (one thread, CPU).

Usage, from the repository's root: ``python docs/results/baselines/nnac_cost.py``. Synthetic halfcheetah-shaped
transitions (17-dimensional states, 6-dimensional actions, 1,000-step episodes); prints one line per size, then
the search's cost exact and with the inverted-file index (its default buckets and probes) beyond the exact limit,
on keys clustered as a replay's are, with the index's build time and the fraction of queries it answers exactly.
"""

import time
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

from pixel_b2pd.agents.nnac import InvertedFileIndex, nearest
from pixel_b2pd.config import install, make_agent
from pixel_b2pd.envs.base import TimeStep
from pixel_b2pd.replay import ReplayBuffer

STATE, ACTION, EPISODE = 17, 6, 1000


def filled_replay(steps: int) -> ReplayBuffer:
    replay = ReplayBuffer(steps + steps // EPISODE + 2, (STATE,), np.float32, 1, (ACTION,), 1, 0.99, seed=0)
    rng = np.random.default_rng(0)
    for t in range(steps):
        if t % EPISODE == 0:
            replay.add(TimeStep(np.zeros(STATE, np.float32), 0.0, 1.0, first=True, last=False))
        replay.add(TimeStep(rng.standard_normal(STATE).astype(np.float32), float(rng.random()), 1.0, first=False,
                            last=(t + 1) % EPISODE == 0 or t == steps - 1),
                   action=rng.uniform(-1, 1, ACTION).astype(np.float32))
    return replay


def main() -> None:
    torch.set_num_threads(1)
    install()
    with initialize_config_dir(str(Path("cfgs").resolve()), version_base="1.3"):
        cfg = compose("config", overrides=["agent=nnac", "obs=state", "task=halfcheetah", "precision=fp32"])
    agent = make_agent(cfg, (STATE,), (ACTION,), torch.device("cpu"))
    for stored in (5_000, 20_000, 100_000):
        replay = filled_replay(stored)
        agent.nnac.episodes_seen = 0
        start = time.perf_counter()
        agent.end_of_episode(replay, step=10_000, learning=True)
        print(f"{stored:>9,} stored transitions: one episode-end block {time.perf_counter() - start:6.2f} s")
    options = cfg.agent.nnac
    generator = torch.Generator().manual_seed(0)
    centres = 3 * torch.randn(1000, STATE + ACTION, generator=generator)
    for keys in (100_000, 1_000_000):
        table = centres[torch.randint(1000, (keys,), generator=generator)] + torch.randn(keys, STATE + ACTION,
                                                                                         generator=generator)
        queries = table[torch.randint(keys, (4,), generator=generator)] + 0.3 * torch.randn(4, STATE + ACTION,
                                                                                           generator=generator)
        start = time.perf_counter()
        for _ in range(23):   # one minibatch's delta: V_0 (12 steps) and V_1 (11 steps) of 4 transitions
            exact, _ = nearest(queries, table)
        exact_s = time.perf_counter() - start
        start = time.perf_counter()
        index = InvertedFileIndex(table, options.ivf_lists, options.ivf_probes)
        build_s = time.perf_counter() - start
        start = time.perf_counter()
        for _ in range(23):
            found, _ = index.search(queries)
        ivf_s = time.perf_counter() - start
        many = table[torch.randint(keys, (400,), generator=generator)] + 0.3 * torch.randn(400, STATE + ACTION,
                                                                                          generator=generator)
        recall = (index.search(many)[0] == nearest(many, table)[0]).float().mean().item()
        print(f"{keys:>9,} keys: one minibatch's delta, its searches alone: exact {exact_s:6.2f} s, "
              f"index {ivf_s:6.3f} s ({exact_s / ivf_s:5.1f}x less; built in {build_s:5.2f} s once per block, "
              f"exact for {recall:.0%} of queries)")


if __name__ == "__main__":
    main()
