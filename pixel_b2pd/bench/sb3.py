"""``python -m pixel_b2pd.bench sb3``: SAC's training steps/s against Stable-Baselines3's, side by side.

Both train SAC on MuJoCo's HalfCheetah-v5 (states) in this process, with the
same batch size, 256x256 MLPs, one update per environment step and the same
number of PyTorch threads; after each one's random-action warm-up, rounds of
``--steps`` training steps alternate between the two, so that a shared
machine's load falls on both alike. The result is one JSON line with each
round's steps/s and the median ratio.

Stable-Baselines3 is not a dependency of pixel_b2pd: install it in a throwaway
environment that sees this one's packages and run the command from there::

    python -m venv --system-site-packages /tmp/sb3 && /tmp/sb3/bin/pip install stable-baselines3
    /tmp/sb3/bin/python -m pixel_b2pd.bench sb3 --rounds 3 --steps 500
"""

from __future__ import annotations

import statistics
import time

import torch


def _sb3_model(batch_size: int, hidden_dim: int, learning_starts: int, seed: int):
    try:
        import gymnasium as gym
        from stable_baselines3 import SAC
    except ImportError:
        raise SystemExit("bench sb3 needs Stable-Baselines3, which pixel_b2pd does not install: create a throwaway "
                         "environment (python -m venv --system-site-packages /tmp/sb3 && /tmp/sb3/bin/pip install "
                         "stable-baselines3) and run /tmp/sb3/bin/python -m pixel_b2pd.bench sb3.") from None
    return SAC("MlpPolicy", gym.make("HalfCheetah-v5"), batch_size=batch_size, learning_starts=learning_starts,
               buffer_size=1_000_000, policy_kwargs={"net_arch": [hidden_dim, hidden_dim]}, train_freq=1,
               gradient_steps=1, device="cpu", seed=seed, verbose=0)


def compare(rounds: int, steps: int, overrides: list[str], threads: int = 1) -> dict:
    """Alternate ``rounds`` rounds of ``steps`` training steps of each; steps/s per round and the median ratio.

    ``overrides`` change pixel_b2pd's side (e.g. ``precision=fp32``); the
    task, agent, batch size (256), hidden width (256) and ``threads`` are
    fixed here and given to both.
    """
    from hydra import compose, initialize_config_dir

    from pixel_b2pd.bench.measure import TrainingLoop
    from pixel_b2pd.build import build
    from pixel_b2pd.config import CONFIG_DIR, install

    install()
    fixed = ["task=halfcheetah", "obs=state", "agent=sac", f"torch_threads={threads}", "batch_size=256",
             "agent.hidden_dim=256"]
    with initialize_config_dir(str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("bench", overrides=[*fixed, *overrides])
    parts = build(cfg)   # sets the thread count
    warmup = parts.agent.num_expl_steps   # uniform actions, no updates: the same for SB3's learning_starts
    model = _sb3_model(cfg.batch_size, cfg.agent.hidden_dim, warmup, cfg.seed)
    model.learn(total_timesteps=warmup + 1)
    loop = TrainingLoop(parts)
    loop.run(warmup, update=False)
    loop.run(1, update=True)
    ours, theirs = [], []
    for _ in range(rounds):
        start = time.perf_counter()
        model.learn(total_timesteps=steps, reset_num_timesteps=False)
        theirs.append(steps / (time.perf_counter() - start))
        ours.append(steps / loop.run(steps, update=True))
    ratios = [a / b for a, b in zip(ours, theirs)]
    import stable_baselines3

    return {"task": cfg.task.name, "agent": cfg.agent.name, "precision": parts.agent.precision,
            "batch_size": cfg.batch_size, "hidden_dim": cfg.agent.hidden_dim, "torch_threads": torch.get_num_threads(),
            "steps_per_round": steps, "pixel_b2pd_steps_per_s": ours, "sb3_steps_per_s": theirs,
            "ratio_per_round": ratios, "median_ratio": statistics.median(ratios),
            "sb3": stable_baselines3.__version__, "torch": torch.__version__, "overrides": overrides}
