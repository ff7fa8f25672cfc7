"""The paper's results table and rliable's aggregates across tasks.

``python -m pixel_b2pd.analysis table <sweep_dir> [--latex]``: a row per task,
a column per agent; each cell is the mean across seeds of the runs' scores
(a run's score = the mean return of its last 10 evaluations, the paper's protocol)
± the 95% Student-t interval (stats.py), with the seed count; the best mean
of each row in bold, a one-seed cell contending only if every cell has one
seed (with ``--paired-with LABEL``, each cell is instead the mean difference
to LABEL's run of the same seed). Below it: IQM, mean and
optimality gap of normalised scores with stratified-bootstrap 95% intervals,
and the probability that each ``b2pd_X`` improves on ``X`` (and any X on Y
given by ``--improvement X Y``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from pixel_b2pd.analysis.render import format_estimate, format_interval, note, render
from pixel_b2pd.analysis.runs import RunSet
from pixel_b2pd.analysis.stats import (
    AGGREGATE_NAMES,
    Estimate,
    aggregate_metrics,
    improvement_probabilities,
    mean_ci,
    normalise,
    score_range,
)

LAST_EVALUATIONS = 10


def cell_estimates(runset: RunSet, last: int = LAST_EVALUATIONS,
                   column: str = "episode_reward") -> dict[tuple[str, str], Estimate]:
    """(row, label) -> mean and CI of the run scores; absent when the cell has no run."""
    estimates = {}
    for row in runset.rows:
        for label in runset.labels:
            runs = runset.cell(row, label)
            if runs:
                estimates[row, label] = mean_ci([run.score(last, column) for run in runs])
    return estimates


def best_per_row(estimates: dict[tuple[str, str], Estimate], rows: list[str],
                 labels: list[str]) -> set[tuple[int, int]]:
    """(row index, column index) of each row's highest mean, columns counted from 1 (0 is the task).

    A one-seed cell does not contend when the row has a cell of more seeds:
    one lucky seed, without an interval, would otherwise outrank a mean of three.
    """
    bold = set()
    for i, row in enumerate(rows):
        cells = {j: estimates[row, label] for j, label in enumerate(labels, start=1) if (row, label) in estimates}
        if cells:
            fewest_contending = min(2, max(estimate.n for estimate in cells.values()))
            means = {j: estimate.mean for j, estimate in cells.items() if estimate.n >= fewest_contending}
            best = max(means.values())
            bold |= {(i, j) for j, mean in means.items() if mean == best}
    return bold


def score_table(runset: RunSet, last: int = LAST_EVALUATIONS, decimals: int = 1, latex: bool = False,
                column: str = "episode_reward", transpose: bool = False) -> str:
    """A row per task and a column per label, or with ``transpose`` a row per label and a column per task.

    ``column`` is the eval.csv column scored (the return by default; any
    logged diagnostic, e.g. ``actor_std``, averaged over the same evaluations).
    """
    rows, labels = runset.rows, runset.labels
    estimates = cell_estimates(runset, last, column)
    what = "return" if column == "episode_reward" else f"{column}"
    caption = (f"Score = mean {what} of each run's last {last} evaluations; mean ± 95% CI across seeds "
               "(Student t, n-1 degrees of freedom), (n) = seeds" +
               ("; best mean per {} in bold, a one-seed mean contending only against one-seed means."
                if column == "episode_reward" else "."))

    def cell(row: str, label: str) -> str:
        return format_estimate(estimates.get((row, label)), decimals, latex)

    header, body = _grid(rows, labels, cell, transpose)
    bold = best_per_row(estimates, rows, labels) if column == "episode_reward" else set()
    if transpose:   # each task's best, as in the untransposed table: its (task, label column) pairs swapped
        bold = {(j - 1, i + 1) for i, j in bold}
    return render(header, body, latex, bold, caption.format("task" if transpose else "row"))


def _grid(rows: list[str], labels: list[str], cell: Callable[[str, str], str],
          transpose: bool) -> tuple[list[str], list[list[str]]]:
    """Header and body of a table of ``cell(row, label)``: a row per task, or with ``transpose`` per label."""
    if transpose:
        return ["configuration", *rows], [[label] + [cell(row, label) for row in rows] for label in labels]
    return ["task", *labels], [[row] + [cell(row, label) for label in labels] for row in rows]


def columns_table(runset: RunSet, columns: list[str], last: int = LAST_EVALUATIONS, decimals: int = 3,
                  latex: bool = False) -> str:
    """Several logged columns side by side: a row per label, a column per (task, column) pair."""
    rows, labels = runset.rows, runset.labels
    estimates = {column: cell_estimates(runset, last, column) for column in columns}
    header = ["configuration"] + [column if len(rows) == 1 else f"{row}: {column}" for row in rows
                                  for column in columns]
    body = [[label] + [format_estimate(estimates[column].get((row, label)), decimals, latex) for row in rows
                       for column in columns] for label in labels]
    caption = (f"Each cell: the column's mean over each run's last {last} evaluations, then mean ± 95% CI "
               "across seeds (Student t), (n) = seeds" + (f"; task {rows[0]}." if len(rows) == 1 else "."))
    return render(header, body, latex, set(), caption)


class UnknownLabelError(ValueError):
    """A label asked for is not among the runs' labels."""


def paired_differences(runset: RunSet, reference: str, last: int = LAST_EVALUATIONS,
                       column: str = "episode_reward") -> dict[tuple[str, str], tuple[Estimate, int]]:
    """(row, label) -> (mean and CI of its score minus ``reference``'s, seed by seed; how many are positive).

    Only the seeds both ran count. Runs of one seed share their first steps
    (the same seed draws the same exploration), so a paired difference removes
    the seed's luck that an unpaired comparison of two means carries in both
    intervals.
    """
    if reference not in runset.labels:
        raise UnknownLabelError(f"--paired-with {reference!r} names no configuration of these runs; their labels "
                                f"are: {', '.join(runset.labels)}.")
    differences = {}
    others = [label for label in runset.labels if label != reference]
    for row in runset.rows:
        base = {run.seed: run.score(last, column) for run in runset.cell(row, reference)}
        for label in others:
            paired = [run.score(last, column) - base[run.seed] for run in runset.cell(row, label) if run.seed in base]
            if paired:
                differences[row, label] = mean_ci(paired), sum(difference > 0 for difference in paired)
    return differences


def paired_table(runset: RunSet, reference: str, last: int = LAST_EVALUATIONS, decimals: int = 1,
                 latex: bool = False, column: str = "episode_reward", transpose: bool = False) -> str:
    """Each label's score minus ``reference``'s, seed by seed: a row per task, a column per label (or transposed)."""
    differences = paired_differences(runset, reference, last, column)
    rows, labels = runset.rows, [label for label in runset.labels if label != reference]

    def cell(row: str, label: str) -> str:
        if (row, label) not in differences:
            return format_estimate(None, decimals, latex)
        estimate, above = differences[row, label]
        return f"{format_estimate(estimate, decimals, latex, signed=True)}, {above}/{estimate.n} above"

    what = "return" if column == "episode_reward" else column
    caption = (f"Each cell: a configuration's score (mean {what} of a run's last {last} evaluations) minus "
               f"{reference}'s on the same seed; mean ± 95% CI of those differences (Student t, n-1 degrees of "
               "freedom), (n) = the seeds both ran, then how many of them are above.")
    return render(*_grid(rows, labels, cell, transpose), latex, caption=caption)


@dataclass
class AggregateInputs:
    tasks: list[str]
    normalised: dict[str, np.ndarray]        # label -> (runs x tasks)
    ranges: dict[str, tuple[float, float, str]]
    notes: list[str]


def aggregate_inputs(runset: RunSet, last: int = LAST_EVALUATIONS,
                     score_ranges: dict[str, tuple[float, float]] | None = None) -> AggregateInputs:
    """Normalised (runs x tasks) score matrices over the rows where every agent has runs.

    rliable's stratified bootstrap needs the same number of runs in every task
    of an agent: an agent with more seeds on some task keeps its lowest seeds.
    """
    labels, notes = runset.labels, []
    tasks = [row for row in runset.rows if all(runset.cell(row, label) for label in labels)]
    left_out = [row for row in runset.rows if row not in tasks]
    if left_out:
        notes.append(f"Left out of the aggregates (not every agent has runs): {', '.join(left_out)}")
    if not tasks:
        return AggregateInputs(tasks, {}, {}, notes)
    ranges = {}
    for row in tasks:
        runs = [run for label in labels for run in runset.cell(row, label)]
        observed = np.array([run.score(last) for run in runs])
        ranges[row] = score_range(runs[0].task, runs[0].suite, observed, score_ranges or {})
    normalised = {}
    for label in labels:
        cells = [runset.cell(row, label) for row in tasks]
        count = min(len(cell) for cell in cells)
        if any(len(cell) > count for cell in cells):
            notes.append(f"{label}: {count} seed(s) per task used (its lowest seeds), as some tasks have fewer")
        normalised[label] = np.array([[normalise(run.score(last), *ranges[row][:2]) for run in cell[:count]]
                                      for row, cell in zip(tasks, cells)]).T
    return AggregateInputs(tasks, normalised, ranges, notes)


def b2pd_pairs(labels: list[str]) -> list[tuple[str, str]]:
    """(``b2pd_X...``, ``X...``) for each B2PD label whose backbone is in the set, same options first."""
    pairs = []
    for label in labels:
        if not label.startswith("b2pd_"):
            continue
        same_options, plain = label[len("b2pd_"):], label[len("b2pd_"):].split(" [")[0]
        backbone = same_options if same_options in labels else plain if plain in labels else None
        if backbone is not None:
            pairs.append((label, backbone))
    return pairs


def aggregates_section(runset: RunSet, last: int = LAST_EVALUATIONS, reps: int = 2000, seed: int = 0,
                       score_ranges: dict[str, tuple[float, float]] | None = None, latex: bool = False,
                       improvements: Sequence[tuple[str, str]] = ()) -> str:
    """rliable's aggregates, and P(X > Y) for each B2PD agent against its backbone and each pair in ``improvements``."""
    for pair in improvements:
        unknown = [label for label in pair if label not in runset.labels]
        if unknown:
            raise UnknownLabelError(f"--improvement {' '.join(pair)}: {', '.join(map(repr, unknown))} names no "
                                    f"configuration of these runs; their labels are: {', '.join(runset.labels)}.")
    inputs = aggregate_inputs(runset, last, score_ranges)
    if not inputs.tasks:
        return note("Aggregates: no task has runs of every agent.", latex)
    ranges = ", ".join(f"{task} [{low:g}, {high:g}] ({source})" for task, (low, high, source) in inputs.ranges.items())
    parts = [note(f"Normalised score = (score - low) / (high - low) per task: {ranges}.", latex)]
    metrics = aggregate_metrics(inputs.normalised, reps=reps, seed=seed)
    body = [[label] + [format_interval(*metrics[label][name]) for name in AGGREGATE_NAMES]
            + [str(inputs.normalised[label].shape[0])] for label in inputs.normalised]
    parts.append(render(["agent", *AGGREGATE_NAMES, "runs per task"], body, latex, caption=(
        f"Aggregates over {len(inputs.tasks)} task(s) of normalised scores, point estimate "
        f"[95% stratified-bootstrap CI, {reps} resamples] (rliable); optimality gap: lower is better.")))
    pairs = b2pd_pairs(list(inputs.normalised))
    pairs += [pair for pair in improvements if pair not in pairs]
    if pairs:
        probabilities = improvement_probabilities(
            {pair: (inputs.normalised[pair[0]], inputs.normalised[pair[1]]) for pair in pairs}, reps=reps, seed=seed)
        body = [[f"P({x} > {y})", format_interval(*probabilities[x, y])] for x, y in pairs]
        parts.append(render(["comparison", "probability of improvement"], body, latex, caption=(
            "Probability that a run of X scores higher than a run of Y on a task, averaged over tasks "
            "[95% stratified-bootstrap CI] (rliable)")))
    parts += [note(line, latex) for line in inputs.notes]
    return "\n\n".join(parts)


def report(runset: RunSet, last: int = LAST_EVALUATIONS, decimals: int = 1, latex: bool = False,
           aggregates: bool = True, reps: int = 2000, seed: int = 0,
           score_ranges: dict[str, tuple[float, float]] | None = None, column: str = "episode_reward",
           transpose: bool = False, improvements: Sequence[tuple[str, str]] = ()) -> str:
    """The score table, the aggregates (of returns only) and the notes on what was left out, as printed by the CLI."""
    parts = [score_table(runset, last, decimals, latex, column, transpose)]
    aggregates = aggregates and column == "episode_reward"
    short = [run for run in runset.runs if len(run.eval) < last]
    if short:
        parts.append(note(f"{len(short)} run(s) have fewer than {last} evaluations; their score averages all "
                          "of them.", latex))
    if aggregates:
        parts.append(aggregates_section(runset, last, reps, seed, score_ranges, latex, improvements))
    parts += [note(line, latex) for line in runset.notes()]
    return "\n\n".join(parts) + "\n"
