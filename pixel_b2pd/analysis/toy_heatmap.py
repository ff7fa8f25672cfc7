"""The paper's toy figure: ``python -m pixel_b2pd.analysis toy-heatmap <run dirs or sweep>``.

A grid of panels, one row per agent and one column per checkpoint (default
30k, 50k, 100k, 150k and 200k frames): the toy task's reward map in blue
(darker is higher) under the density of the states visited in red (more
intense is more frequent; transparent where nothing was visited).

The states come from the runs' ``trajectories/frame_<frame>.npz`` files,
written when training with ``trajectory_checkpoints=[...]`` (cfgs/config.yaml;
100 episodes per checkpoint by default). The seeds of an agent are pooled.
The density is a Gaussian kernel density estimate evaluated on a grid (the
states are binned on the grid, then convolved with the Gaussian kernel), with
Scott's rule per axis (``std * n^(-1/6)``) unless ``--bandwidth`` sets it, in
state units; each panel is scaled to its own maximum.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap
from scipy.ndimage import gaussian_filter

from pixel_b2pd.analysis.plotting import save
from pixel_b2pd.analysis.runs import RunSet

DEFAULT_CHECKPOINTS = (30_000, 50_000, 100_000, 150_000, 200_000)
PANEL_INCHES = 2.4
RESOLUTION = 200


class NoTrajectoriesError(ValueError):
    """No run with saved toy trajectories."""


def _trajectories(runset: RunSet, checkpoints):
    """(run, checkpoint, (states (N, 2), episode index per state)) for every saved trajectories file."""
    for run in runset.runs:
        for checkpoint in checkpoints:
            path = run.path / "trajectories" / f"frame_{checkpoint}.npz"
            if path.exists():
                with np.load(path) as data:
                    yield run, checkpoint, (data["states"][:, :2], data["episode"])


def trajectory_states(runset: RunSet, checkpoints) -> dict[str, dict[int, np.ndarray]]:
    """label -> checkpoint -> the (N, 2) states of every seed's trajectories at that checkpoint."""
    states: dict[str, dict[int, list[np.ndarray]]] = {}
    for run, checkpoint, (visited, _) in _trajectories(runset, checkpoints):
        states.setdefault(run.label, {}).setdefault(checkpoint, []).append(visited)
    return {label: {c: np.concatenate(parts) for c, parts in by_checkpoint.items()}
            for label, by_checkpoint in states.items()}


def episode_endings(runset: RunSet, checkpoints) -> dict[str, dict[int, list[np.ndarray]]]:
    """label -> checkpoint -> per seed, the bump (index into toy.BUMPS, -1 for none) where each episode ended."""
    from pixel_b2pd.envs import toy

    endings: dict[str, dict[int, list[np.ndarray]]] = {}
    for run, checkpoint, (visited, episode) in _trajectories(runset, checkpoints):
        last = np.flatnonzero(np.r_[episode[1:] != episode[:-1], True])
        endings.setdefault(run.label, {}).setdefault(checkpoint, []).append(toy.bump_at(visited[last]))
    return endings


def endings_table(runset: RunSet, checkpoints, decimals: int = 2) -> str:
    """Markdown: per label and checkpoint, the fraction of a seed's episodes ending at the goal and at the trap.

    Mean ± 95% Student-t CI over seeds (n = seeds), each seed's fraction over its recorded episodes.
    """
    from pixel_b2pd.analysis.render import format_estimate
    from pixel_b2pd.analysis.stats import mean_ci
    from pixel_b2pd.envs import toy

    endings = episode_endings(RunSet([run for run in runset.runs if run.task == "toy"]), checkpoints)
    header = ["configuration"] + [f"{where} at {c / 1000:g}k" for c in checkpoints for where in ("goal", "trap")]
    lines = ["| " + " | ".join(header) + " |", "|---|" + "---:|" * (len(header) - 1)]
    for label in sorted(endings):
        cells = []
        for checkpoint in checkpoints:
            seeds = endings[label].get(checkpoint, [])
            for bump in (toy.GOAL, toy.TRAP):
                estimate = mean_ci([float((ends == bump).mean()) for ends in seeds]) if seeds else None
                cells.append(format_estimate(estimate, decimals, latex=False))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def density(states: np.ndarray, low: float, high: float, resolution: int = RESOLUTION,
            bandwidth: float | None = None) -> np.ndarray:
    """Binned Gaussian KDE of 2-D ``states`` on a ``resolution`` x ``resolution`` grid, ``[y, x]``, max 1."""
    counts, _, _ = np.histogram2d(states[:, 1], states[:, 0], bins=resolution, range=[[low, high], [low, high]])
    if bandwidth is None:
        bandwidths = states.std(axis=0)[::-1] * len(states) ** (-1.0 / 6.0)   # Scott's rule, (y, x)
    else:
        bandwidths = np.full(2, bandwidth)
    cell = (high - low) / resolution
    smoothed = gaussian_filter(counts, sigma=np.maximum(bandwidths / cell, 1.0), mode="reflect")
    return smoothed / smoothed.max() if smoothed.max() > 0 else smoothed


def _visitation_colours() -> ListedColormap:
    """Reds whose opacity grows with density, so that rarely visited places show the reward map."""
    colours = plt.get_cmap("Reds")(np.linspace(0.3, 1.0, 256))
    colours[:, 3] = np.linspace(0.0, 0.85, 256)
    return ListedColormap(colours)


def heatmap_figure(reward: np.ndarray, low: float, high: float, states: dict[str, dict[int, np.ndarray]],
                   labels: list[str], checkpoints, bandwidth: float | None = None):
    """The grid of panels; ``reward[i, j]`` is the reward at (x_j, y_i) over [low, high]^2."""
    rows, cols = len(labels), len(checkpoints)
    fig, axes = plt.subplots(rows, cols, figsize=(PANEL_INCHES * cols, PANEL_INCHES * rows + 0.3),
                             squeeze=False, constrained_layout=True)
    extent = (low, high, low, high)
    visits = _visitation_colours()
    for i, label in enumerate(labels):
        for j, checkpoint in enumerate(checkpoints):
            ax = axes[i, j]
            ax.imshow(reward, origin="lower", extent=extent, cmap="Blues")
            found = states.get(label, {}).get(checkpoint)
            if found is not None:
                ax.imshow(density(found, low, high, reward.shape[0], bandwidth), origin="lower", extent=extent,
                          cmap=visits, vmin=0.0, vmax=1.0)
            else:
                ax.text(0.5, 0.5, "no trajectories", transform=ax.transAxes, ha="center", va="center",
                        fontsize="small")
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(f"{checkpoint / 1000:g}k frames")
            if j == 0:
                ax.set_ylabel(label)
    return fig


def write_toy_heatmap(runset: RunSet, out_dir: Path, checkpoints=DEFAULT_CHECKPOINTS,
                      labels: list[str] | None = None, bandwidth: float | None = None) -> list[Path]:
    """``toy_heatmap.png`` and ``.pdf`` in ``out_dir`` from the toy runs' saved trajectories."""
    from pixel_b2pd.envs import toy

    toy_runs = RunSet([run for run in runset.runs if run.task == "toy"])
    states = trajectory_states(toy_runs, checkpoints)
    if not states:
        raise NoTrajectoriesError(
            "No toy run below the given folders has trajectories at the checkpoints "
            f"{', '.join(map(str, checkpoints))}. Train with task=toy (obs=state or obs=pixels) "
            f"trajectory_checkpoints=[{','.join(map(str, checkpoints))}] (or pass --checkpoints with the frames "
            "the runs recorded: their trajectories/frame_<frame>.npz files)."
        )
    unknown = [label for label in labels or () if label not in states]
    if unknown:
        raise NoTrajectoriesError(f"No trajectories for agent(s) {', '.join(unknown)}; found: {', '.join(states)}.")
    _, _, reward = toy.reward_grid(RESOLUTION)
    fig = heatmap_figure(reward, toy.LOW, toy.HIGH, states, labels or sorted(states), checkpoints, bandwidth)
    return save(fig, out_dir, "toy_heatmap")
