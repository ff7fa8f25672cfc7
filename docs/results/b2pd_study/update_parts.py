"""Where b2pd_sac's update goes: milliseconds per part, against SAC's whole update, in one process.

Usage, from the repository's root: ``python docs/results/b2pd_study/update_parts.py [task]`` (default
halfcheetah). One thread, fp32, batch 256, a fixed random batch of the task's shapes; interleaved rounds of
ten calls each, medians. The parts are B2PD's own calls (pixel_b2pd/agents/b2pd.py), timed alone:

* the behaviour prior's step (its loss, backward and Adam step);
* the anchors' selection: decoding H + 1 candidates per state and scoring them with the target critic;
* that scoring alone (``min_q_fp32`` over (H + 1) * 256 rows) and that decoding alone.

What is left of b2pd_sac's update beyond SAC's and these is the distillation term and the SDA noise; the
update of ``agent.b2pd.eta=0 agent.b2pd.prior=false`` (SDA's noise alone) is timed beside them.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

from pixel_b2pd.agents.b2pd import min_q_fp32
from pixel_b2pd.agents.base import Batch
from pixel_b2pd.build import build
from pixel_b2pd.config import install

BATCH, ROUNDS, CALLS = 256, 7, 10


def parts(agent: str, task: str, *overrides: str):
    with initialize_config_dir(str(Path("cfgs").resolve()), version_base="1.3"):
        cfg = compose("config", overrides=[f"task={task}", "obs=state", f"agent={agent}", "precision=fp32",
                                           "torch_threads=1", f"batch_size={BATCH}", *overrides])
    return build(cfg)


def main(task: str) -> None:
    install()
    b2pd_parts, sac_parts = parts("b2pd_sac", task), parts("sac", task)
    sda_alone = parts("b2pd_sac", task, "agent.b2pd.eta=0", "agent.b2pd.prior=false").agent
    agent, b2pd = b2pd_parts.agent, b2pd_parts.agent.extensions[0]
    rng = np.random.default_rng(0)
    obs_dim, action_dim = b2pd_parts.train_env.observation_shape[0], agent.action_dim
    arrays = {"obs": rng.standard_normal((BATCH, obs_dim)), "action": rng.uniform(-1, 1, (BATCH, action_dim)),
              "reward": rng.standard_normal((BATCH, 1)), "discount": np.full((BATCH, 1), 0.99),
              "next_obs": rng.standard_normal((BATCH, obs_dim))}
    batch = Batch.from_numpy({k: v.astype(np.float32) for k, v in arrays.items()}, torch.device("cpu"))
    count = b2pd.num_candidates + 1
    candidates = torch.rand(BATCH, count, action_dim) * 2 - 1
    latents = torch.randn(BATCH, count, b2pd.prior.latent_dim)

    def prior_step() -> None:
        loss, _ = b2pd.prior_loss(batch.obs, batch.action, agent.critic)
        b2pd.optimizer.zero_grad()
        loss.backward()
        b2pd.optimizer.step()

    calls = {"sac: update": lambda: sac_parts.agent.update(batch, 10_000),
             "b2pd_sac: update": lambda: agent.update(batch, 10_000),
             "b2pd_sac, SDA alone: update": lambda: sda_alone.update(batch, 10_000),
             "b2pd: prior step": prior_step,
             "b2pd: select anchors": lambda: b2pd.select_anchors(batch.obs, agent.critic_target),
             f"b2pd: score {BATCH * count} rows": lambda: min_q_fp32(agent.critic_target, batch.obs, candidates),
             f"b2pd: decode {BATCH * count} rows": lambda: b2pd.decode(batch.obs, latents)}
    times: dict[str, list[float]] = {name: [] for name in calls}
    for call in calls.values():
        for _ in range(3):
            call()
    for _ in range(ROUNDS):
        for name, call in calls.items():
            start = time.perf_counter()
            for _ in range(CALLS):
                call()
            times[name].append((time.perf_counter() - start) / CALLS * 1e3)
    whole = statistics.median(times["b2pd_sac: update"])
    print(f"{task}, batch {BATCH}, one thread, fp32; medians of {ROUNDS} rounds of {CALLS} calls")
    print("| part | ms | share of b2pd_sac's update |\n|---|---:|---:|")
    for name, values in times.items():
        print(f"| {name} | {statistics.median(values):.2f} | {statistics.median(values) / whole:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "halfcheetah")
