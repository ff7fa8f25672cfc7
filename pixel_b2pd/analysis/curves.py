"""Learning curves: ``python -m pixel_b2pd.analysis curves <sweep_dir> [--smooth N] [--reference FILE]``.

One figure per task (PNG and PDF): evaluation return against frames, the mean
across seeds with its 95% Student-t band per agent. ``--smooth N`` averages
each run's last N evaluations before the runs are averaged (uniform, trailing
smoothing: no point sees the future). ``--reference`` overlays published
curves in DrQ-v2's curves CSV format (columns agent, task, seed, frame,
episode_reward), dashed, labelled "<agent> (reference)", cut to the frames the
runs cover; a reference whose agent's first word is a run label's (``td3 [its
paper]``) takes that label's colour, any other is grey.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from pixel_b2pd.analysis.plotting import colours, file_stem, frames_formatter, legend_below, mean_band, plot_band, save
from pixel_b2pd.analysis.runs import RunSet

REFERENCE_COLUMNS = ("agent", "task", "seed", "frame", "episode_reward")
FIGSIZE = (5.0, 4.0)
# A reference is dashed; several in one colour take the next style.
REFERENCE_STYLES = ("--", ":", "-.")


class ReferenceError(ValueError):
    """A reference curve file that cannot be used."""


def read_reference(path: Path) -> pd.DataFrame:
    try:
        frame = pd.read_csv(path)
    except (OSError, pd.errors.ParserError) as error:
        raise ReferenceError(f"Cannot read the reference curves {path}: {error}") from None
    missing = [c for c in REFERENCE_COLUMNS if c not in frame.columns]
    if missing:
        raise ReferenceError(f"{path} lacks the column(s) {', '.join(missing)}: a reference file is in DrQ-v2's "
                             f"curves format, with columns {', '.join(REFERENCE_COLUMNS)} (one row per "
                             "evaluation of one seed).")
    return frame


def reference_colour(agent: str, palette: dict[str, tuple]) -> tuple | str:
    """The colour of the run label a reference names first ("td3 [its paper]" is drawn in td3's), else grey."""
    return palette.get(agent.split(maxsplit=1)[0] if agent.strip() else agent, "0.3")


def task_figure(runset: RunSet, row: str, window: int = 1, references: Sequence[pd.DataFrame] = ()):
    """The learning curves of one table row (task): a band per agent, then the references' bands."""
    palette = colours(runset.labels)
    fig, ax = plt.subplots(figsize=FIGSIZE, constrained_layout=True)
    last_frame, task = 0.0, None
    for label in runset.labels:
        runs = runset.cell(row, label)
        if runs:
            task = runs[0].task
            band = mean_band([run.eval.set_index("frame")["episode_reward"] for run in runs], window)
            plot_band(ax, band, f"{label} (n={len(runs)})", palette[label])
            last_frame = max(last_frame, band.index.max())
    styles: dict[str, int] = {}
    for reference in references:
        rows = reference[(reference["task"] == task) & (reference["frame"] <= last_frame)]
        for agent, curves in rows.groupby("agent", sort=False):
            seeds = [c.set_index("frame")["episode_reward"] for _, c in curves.groupby("seed")]
            colour = reference_colour(str(agent), palette)
            style = REFERENCE_STYLES[styles.setdefault(str(colour), 0) % len(REFERENCE_STYLES)]
            styles[str(colour)] += 1
            plot_band(ax, mean_band(seeds, window), f"{agent} (reference, n={len(seeds)})", colour, style)
    ax.set_title(row)
    ax.set_ylabel("episode return")
    frames_formatter(ax)
    ax.grid(alpha=0.3)
    legend_below(fig)
    return fig


def write_curves(runset: RunSet, out_dir: Path, window: int = 1,
                 references: Sequence[pd.DataFrame] = ()) -> list[Path]:
    """``curves_<task>.png`` and ``.pdf`` in ``out_dir`` for every task."""
    paths = []
    for row in runset.rows:
        paths += save(task_figure(runset, row, window, references), out_dir, f"curves_{file_stem(row)}")
    return paths
