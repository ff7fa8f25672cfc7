"""The paper's diagnostics: ``python -m pixel_b2pd.analysis diagnostics <sweep_dir> [--smooth N]``.

One figure per task (PNG and PDF) with three panels, a mean-and-95%-band curve
per agent in each, against frames, all read from eval.csv:

1. the critic's estimate ``q_estimate`` (solid) and the discounted return that
   followed ``q_true_return`` (dashed) at the state-action pairs of the
   evaluation episodes (pixel_b2pd/evaluation.py says which pairs);
2. their difference ``q_bias`` (the paper's overestimation figure);
3. the policy's entropy ``actor_entropy`` (the paper's entropy figure),
   averaged over the updates since the previous evaluation, or its std
   ``actor_std`` for runs that did not log an entropy.

``python -m pixel_b2pd.analysis b2pd-diagnostics <sweep_dir>`` draws what each
B2PD component does inside the runs, one panel per column of
:data:`B2PD_PANELS` that some run logged (the temperature, the policy's std,
the prior's KL, the candidates' spread, how often the anchor wins, zeta, Q),
so that a configuration's failure can be told from the others' at a glance.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.lines import Line2D

from pixel_b2pd.analysis.plotting import (
    colours,
    file_stem,
    frames_formatter,
    legend_below,
    mean_band,
    plot_band,
    plot_bands,
    save,
)
from pixel_b2pd.analysis.runs import Run, RunSet

FIGSIZE = (12.0, 4.0)


def _band(runs: list[Run], column: str, window: int):
    curves = [run.eval.set_index("frame")[column].dropna() for run in runs if column in run.eval]
    curves = [curve for curve in curves if not curve.empty]
    return mean_band(curves, window) if curves else None


def task_figure(runset: RunSet, row: str, window: int = 1):
    palette = colours(runset.labels)
    fig, (q_ax, bias_ax, entropy_ax) = plt.subplots(1, 3, figsize=FIGSIZE, constrained_layout=True)
    entropy_columns, agents, biases, entropies = set(), {}, [], []
    for label in runset.labels:
        runs = runset.cell(row, label)
        if not runs:
            continue
        colour = palette[label]
        agents[label] = Line2D([], [], color=colour, label=f"{label} (n={len(runs)})")
        estimate, actual = _band(runs, "q_estimate", window), _band(runs, "q_true_return", window)
        if estimate is not None and actual is not None:
            plot_band(q_ax, estimate, "_", colour)
            plot_band(q_ax, actual, "_", colour, "--")
        bias = _band(runs, "q_bias", window)
        if bias is not None:
            biases.append((bias, colour))
        for column in ("actor_entropy", "actor_std"):
            band = _band(runs, column, window)
            if band is not None:
                entropies.append((band, colour))
                entropy_columns.add(column)
                break
    plot_bands(bias_ax, biases)
    plot_bands(entropy_ax, entropies)
    q_ax.set_title("Q estimate (solid) vs discounted return (dashed)", fontsize="medium")
    bias_ax.set_title("Q bias (estimate - return)", fontsize="medium")
    bias_ax.axhline(0.0, color="0.5", linewidth=0.8)
    entropy_ax.set_title(" / ".join(sorted(entropy_columns)) or "policy entropy", fontsize="medium")
    for ax in (q_ax, bias_ax, entropy_ax):
        frames_formatter(ax)
        ax.grid(alpha=0.3)
        if not ax.collections:
            ax.text(0.5, 0.5, "not logged", transform=ax.transAxes, ha="center", va="center", color="0.5")
    legend_below(fig, list(agents.values()))
    fig.suptitle(row)
    return fig


def _write(figure, runset: RunSet, out_dir: Path, window: int, prefix: str) -> list[Path]:
    paths = []
    for row in runset.rows:
        paths += save(figure(runset, row, window), out_dir, f"{prefix}_{file_stem(row)}")
    return paths


def write_diagnostics(runset: RunSet, out_dir: Path, window: int = 1) -> list[Path]:
    """``diagnostics_<task>.png`` and ``.pdf`` in ``out_dir`` for every task."""
    return _write(task_figure, runset, out_dir, window, "diagnostics")


#: (eval.csv column, panel title) of the B2PD figure, in order.
B2PD_PANELS = (
    ("alpha", "temperature alpha"),
    ("actor_std", "policy std"),
    ("prior_kl", "prior KL (sum over latents)"),
    ("candidate_action_std", "candidates' action std"),
    ("candidate_q_std", "candidates' Q std"),
    ("anchor_positive_frac", "fraction of states the anchor wins"),
    ("zeta_mean", "zeta mean"),
    ("critic_q1", "Q1 on replay batches"),
)


def b2pd_figure(runset: RunSet, row: str, window: int = 1):
    logged = [(column, title) for column, title in B2PD_PANELS
              if any(column in run.eval and run.eval[column].notna().any() for run in runset.runs if run.row == row)]
    palette = colours(runset.labels)
    columns = min(4, max(1, len(logged)))
    nrows = max(1, -(-len(logged) // columns))
    fig, axes = plt.subplots(nrows, columns, figsize=(3.2 * columns, 2.8 * nrows), constrained_layout=True,
                             squeeze=False)
    agents = {}
    for ax, (column, title) in zip(axes.flat, logged):
        bands = []
        for label in runset.labels:
            runs = runset.cell(row, label)
            band = _band(runs, column, window) if runs else None
            if band is not None:
                bands.append((band, palette[label]))
                agents[label] = Line2D([], [], color=palette[label], label=f"{label} (n={len(runs)})")
        plot_bands(ax, bands)
        ax.set_title(title, fontsize="medium")
        frames_formatter(ax)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(logged):]:
        ax.set_visible(False)
    legend_below(fig, list(agents.values()))
    fig.suptitle(row)
    return fig


def write_b2pd_diagnostics(runset: RunSet, out_dir: Path, window: int = 1) -> list[Path]:
    """``b2pd_diagnostics_<task>.png`` and ``.pdf`` in ``out_dir`` for every task."""
    return _write(b2pd_figure, runset, out_dir, window, "b2pd_diagnostics")
