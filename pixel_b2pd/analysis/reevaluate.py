"""Runs' snapshots scored again on episodes they have not seen: ``python -m pixel_b2pd.analysis reevaluate``.

A logged evaluation is the mean return of ``num_eval_episodes`` episodes (10
in the studies), so a run's score at one frame carries those episodes' luck,
and a jump at a run's last evaluation may be its policy or its episodes. This
plays each snapshot's policy (its mean action, as evaluation does) for more
episodes, in an environment seeded apart from the run's training, evaluation
and trajectory environments, and sets the result beside the evaluation the
run logged at the snapshot's frame. A finished run's snapshot is its final
agent; a running or stopped run's is its last snapshot, and its frame says so.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pixel_b2pd.analysis.render import format_estimate, note, render
from pixel_b2pd.analysis.runs import Run, RunSet
from pixel_b2pd.analysis.stats import Estimate, mean_ci
from pixel_b2pd.build import restore_agent
from pixel_b2pd.envs import rendering
from pixel_b2pd.evaluation import run_episodes
from pixel_b2pd.files import atomic_write
from pixel_b2pd.launch import configure_torch_threads
from pixel_b2pd.utils import set_seed_everywhere
from pixel_b2pd.video import VideoRecorder

# Apart from training's seed, evaluation's (+100,000) and the toy trajectories' (+200,000).
REEVALUATION_SEED_OFFSET = 300_000


@dataclass(frozen=True)
class Reevaluation:
    """One run's snapshot played for ``len(returns)`` episodes, and what its run logged at that frame."""

    run: Run
    frame: int
    returns: tuple[float, ...]
    logged: float | None   # eval.csv's return at the snapshot's frame; None if it logged none there

    @property
    def estimate(self) -> Estimate:
        return mean_ci(self.returns)


def environment_seed(run_seed: int, seed: int) -> int:
    """The re-evaluation environment's seed: a run's own, apart from its others, and one per ``seed``."""
    return int(np.random.SeedSequence([run_seed + REEVALUATION_SEED_OFFSET, seed]).generate_state(1)[0])


def reevaluate(run: Run, episodes: int, seed: int = 0, device: str = "cpu",
               video_dir: Path | None = None) -> Reevaluation:
    """Play ``run``'s snapshot for ``episodes`` episodes; ``video_dir`` also records the first one as an mp4."""
    env_seed = environment_seed(run.seed, seed)
    set_seed_everywhere(env_seed)
    restored = restore_agent(run.path, device, env_seed)
    env, cfg = restored.env, restored.cfg
    configure_torch_threads(cfg.torch_threads)
    video = VideoRecorder(video_dir, size=cfg.video_size) if video_dir is not None else None
    returns = []
    try:
        if video is not None and env.requires_gl:
            rendering.require()
        for episode in range(episodes):
            totals = run_episodes(restored.agent, env, 1, restored.step, video=video if episode == 0 else None,
                                  video_name=f"{run.task}_{run.agent}_s{run.seed}_{restored.frame}.mp4")
            assert totals is not None   # only an interrupted() callback stops episodes early
            returns.append(totals[0])
    finally:
        env.close()
        if video is not None:
            video.close()
    return Reevaluation(run, restored.frame, tuple(returns), _logged_return(run, restored.frame))


def _logged_return(run: Run, frame: int) -> float | None:
    evals = run.logged_evals
    if "frame" not in evals or "episode_reward" not in evals:
        return None
    at_frame = evals.loc[evals["frame"] == frame, "episode_reward"]
    return float(at_frame.iloc[-1]) if len(at_frame) else None


def format_report(results: list[Reevaluation], runset: RunSet, decimals: int = 1, latex: bool = False) -> str:
    """A table with a row per run (its re-evaluated mean ± 95% CI over episodes), then one per configuration.

    A configuration's row gives the mean ± 95% CI over its seeds of the logged
    return and of the re-evaluated mean, and in how many seeds the second is
    the higher: where a jump in the logged return was the episodes' luck, the
    re-evaluated mean falls back. Markdown, or LaTeX with ``latex``.
    """
    per_run = []
    cells: dict[tuple[str, str], list[Reevaluation]] = {}
    for result in results:
        run = result.run
        logged = None if result.logged is None else Estimate(result.logged, None, 1)
        per_run.append([run.row, run.label, str(run.seed), str(result.frame),
                        format_estimate(logged, decimals, latex), format_estimate(result.estimate, decimals, latex)])
        cells.setdefault((run.row, run.label), []).append(result)
    per_configuration = []
    for (row, label), cell in sorted(cells.items()):
        paired = [(r.estimate.mean, r.logged) for r in cell if r.logged is not None]
        higher = sum(again > value for again, value in paired)
        per_configuration.append([row, label, format_estimate(mean_ci([value for _, value in paired]), decimals, latex),
                                  format_estimate(mean_ci([r.estimate.mean for r in cell]), decimals, latex),
                                  f"{higher}/{len(paired)}"])
    tables = [render(["task", "configuration", "seed", "frame", "logged", "re-evaluated"], per_run, latex,
                     caption="Each run: the return it logged at the snapshot's frame, and its snapshot's mean "
                             "return ± 95% CI over n episodes"),
              render(["task", "configuration", "logged", "re-evaluated", "re-evaluated higher"], per_configuration,
                     latex, caption="Each configuration: mean ± 95% CI over n seeds")]
    notes = runset.notes()
    missing = [r for r in results if r.logged is None]
    if missing:
        notes.append(f"{len(missing)} run(s) logged no evaluation at their snapshot's frame (a snapshot between "
                     "evaluations): their logged column says missing and they are left out of the count of seeds "
                     "re-evaluated higher.")
    return "\n\n".join([*tables, *(note(text, latex) for text in notes)]) + "\n"


def write_episodes(results: list[Reevaluation], path: Path) -> None:
    """Every episode's return, a row each: run directory, task, configuration, seed, frame, episode, return."""
    def write(f) -> None:
        writer = csv.writer(f)
        writer.writerow(["run", "task", "configuration", "seed", "frame", "episode", "episode_reward"])
        for result in results:
            run = result.run
            writer.writerows([str(run.path), run.row, run.label, run.seed, result.frame, episode, value]
                             for episode, value in enumerate(result.returns))

    atomic_write(path, write, mode="w", newline="")
