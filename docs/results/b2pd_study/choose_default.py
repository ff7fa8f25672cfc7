"""Applies the rule the study page fixed for choosing b2pd_sac's default to the 100k runs given, and says
what it picks, or what it still waits for.

Usage: ``python docs/results/b2pd_study/choose_default.py RUN_FOLDERS... --score-range TASK=LOW,HIGH ...``
(one range for each task, required; runs labelled by their folder, as the study's tables label them;
``report.sh 2_100k`` passes its runs and score ranges, and the page shows the output under "How the rule for
b2pd_sac's default reads the runs so far").

The rule (the study page, stage 2 at 100k): once each ablation has ``SEEDS`` seeds on each task, the
default becomes the configuration with the highest IQM at 100k among those whose mean on each task is
inside or above SAC's 95% CI, if a run of the current default scores above a run of it with a probability
whose 95% CI lies below 0.5; otherwise the default stays. The same reading over the last 3 and the last
10 evaluations is reported beside it. If eta = 0 wins, the default drops the prior (``prior=false``) unless
a run of eta = 0 scores above a run of ``b2pd_sac_sda`` with a probability whose CI lies above 0.5.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

from pixel_b2pd.analysis.render import format_interval, render
from pixel_b2pd.analysis.runs import RunSet, find_runs
from pixel_b2pd.analysis.stats import aggregate_metrics, improvement_probabilities
from pixel_b2pd.analysis.table import aggregate_inputs, cell_estimates

BACKBONE, DEFAULT, WITHOUT_PRIOR = "sac", "b2pd_sac", "b2pd_sac_sda"
ETA_ZERO = "b2pd_sac_eta0"
ABLATIONS = (ETA_ZERO, "b2pd_sac_xi0", "b2pd_sac_kl_sg")
TASKS = ("halfcheetah", "hopper")
SEEDS = 5
#: The scores the rule reads: the last evaluation decides, the last 3 and the last 10 are reported beside it.
LASTS = (1, 3, 10)
#: What each choice would make the default, for the reader of the verdict.
MEANING = {DEFAULT: "the default stays", ETA_ZERO: "eta = 0, the prior kept", "b2pd_sac_xi0": "xi = 0",
           "b2pd_sac_kl_sg": "distill=kl_sg", WITHOUT_PRIOR: "eta = 0 and prior=false"}


@dataclass
class Reading:
    """One score's reading of the rule: per configuration its means, whether it qualifies, IQM, P(default > it)."""

    last: int
    means: dict[str, dict[str, float]]
    backbone_low: dict[str, float]
    qualifies: dict[str, bool]
    iqm: dict[str, tuple[float, float, float]]
    default_above: dict[str, tuple[float, float, float]]
    eta_zero_above_without_prior: tuple[float, float, float] | None

    @property
    def best(self) -> str | None:
        """The qualifying configuration (the default among them) with the highest IQM."""
        qualifying = [label for label in (DEFAULT, *ABLATIONS) if self.qualifies.get(label)]
        return max(qualifying, key=lambda label: self.iqm[label][0]) if qualifying else None

    @property
    def choice(self) -> str:
        """The default this score would give: the best qualifying one if the default's P CI lies below 0.5."""
        best = self.best
        if best is None or best == DEFAULT or self.default_above[best][2] >= 0.5:
            return DEFAULT
        if best == ETA_ZERO and not (self.eta_zero_above_without_prior and self.eta_zero_above_without_prior[1] > 0.5):
            return WITHOUT_PRIOR
        return best

    @property
    def reads_prior_clause(self) -> bool:
        """Whether the choice turns on eta = 0 against b2pd_sac_sda (eta = 0 would be chosen)."""
        return self.choice in (ETA_ZERO, WITHOUT_PRIOR)


def named(choice: str) -> str:
    return f"{choice} ({MEANING[choice]})"


def prior_clause(reading: Reading) -> str:
    """How the clause on the prior read: P(eta = 0 > b2pd_sac_sda), or that it has nothing to read yet."""
    if reading.eta_zero_above_without_prior is None:
        return f" (the prior's clause untested: {WITHOUT_PRIOR} has not run on both tasks)"
    return f" (P({ETA_ZERO} > {WITHOUT_PRIOR}) {format_interval(*reading.eta_zero_above_without_prior)})"


def subset(runset: RunSet, labels: tuple[str, ...]) -> RunSet:
    return RunSet(runs=[run for run in runset.runs if run.label in labels and run.row in TASKS])


def read(runset: RunSet, last: int, score_ranges: dict[str, tuple[float, float]], reps: int) -> Reading:
    present = [label for label in (DEFAULT, *ABLATIONS) if all(runset.cell(task, label) for task in TASKS)]
    with_prior_clause = ETA_ZERO in present and all(runset.cell(task, WITHOUT_PRIOR) for task in TASKS)
    estimates = cell_estimates(subset(runset, (BACKBONE, *present)), last)
    means = {label: {task: estimates[task, label].mean for task in TASKS} for label in present}
    backbone_low = {task: estimates[task, BACKBONE].low if estimates[task, BACKBONE].low is not None
                    else estimates[task, BACKBONE].mean for task in TASKS}
    qualifies = {label: all(means[label][task] >= backbone_low[task] for task in TASKS) for label in present}
    pairs = [(DEFAULT, label) for label in present if label != DEFAULT]
    if with_prior_clause:
        pairs.append((ETA_ZERO, WITHOUT_PRIOR))
    # One normalisation for every label; each keeps its own seed count, as in the tables.
    labels = (*present, WITHOUT_PRIOR) if with_prior_clause else tuple(present)
    normalised = aggregate_inputs(subset(runset, labels), last, score_ranges).normalised
    # The intervals are seeded per key, so one call for all labels gives each label's own.
    aggregates = aggregate_metrics({label: normalised[label] for label in present}, reps=reps)
    iqm = {label: aggregates[label]["IQM"] for label in present}
    probabilities = improvement_probabilities({pair: (normalised[pair[0]], normalised[pair[1]]) for pair in pairs},
                                              reps=reps)
    default_above = {y: probabilities[x, y] for x, y in pairs if x == DEFAULT}
    return Reading(last, means, backbone_low, qualifies, iqm, default_above,
                   probabilities.get((ETA_ZERO, WITHOUT_PRIOR)))


def missing_seeds(runset: RunSet, labels: tuple[str, ...]) -> list[str]:
    """What the rule still waits for: each (configuration, task) of ``labels`` with fewer than SEEDS seeds."""
    return [f"{label} on {task} ({len(runset.cell(task, label))} of {SEEDS})" for label in labels for task in TASKS
            if len(runset.cell(task, label)) < SEEDS]


def report(runset: RunSet, score_ranges: dict[str, tuple[float, float]], reps: int = 2000) -> str:
    if not all(runset.cell(task, label) for task in TASKS for label in (BACKBONE, DEFAULT)):
        raise ValueError(f"the rule compares against {BACKBONE} and {DEFAULT}: give runs of both on "
                         f"{' and '.join(TASKS)} (folders labelled by name, as the study's tables are)")
    unranged = [task for task in TASKS if task not in score_ranges]
    if unranged:   # a min-max of each comparison's own runs would normalise every comparison differently
        raise ValueError(f"give --score-range for {' and '.join(unranged)}: the rule reads IQMs of scores "
                         "normalised by fixed ranges, report.sh 2_100k's")
    parts = []
    readings = [read(runset, last, score_ranges, reps) for last in LASTS]
    for reading in readings:
        score = ("the last evaluation (the rule's score)" if reading.last == 1
                 else f"the last {reading.last} evaluations")
        body = []
        for label, means in reading.means.items():
            seeds = ", ".join(str(len(runset.cell(task, label))) for task in TASKS)
            body.append([label, seeds, *(f"{means[task]:.1f}" for task in TASKS), "yes" if reading.qualifies[label]
                         else "no", format_interval(*reading.iqm[label]),
                         format_interval(*reading.default_above[label]) if label in reading.default_above else ""])
        lows = ", ".join(f"{task} {reading.backbone_low[task]:.1f}" for task in TASKS)
        parts.append(render(["configuration", "seeds per task", *(f"{task} mean" for task in TASKS),
                             "inside or above SAC's CI on both", "IQM", f"P({DEFAULT} > it)"], body, False, caption=(
            f"Scored by {score}; SAC's 95% CI starts at {lows}. The rule picks: {named(reading.choice)}"
            + (prior_clause(reading) if reading.reads_prior_clause else "") + ".")))
    choices = {reading.last: reading.choice for reading in readings}
    waiting = missing_seeds(runset, (BACKBONE, DEFAULT, *ABLATIONS))
    if readings[0].reads_prior_clause:
        waiting += missing_seeds(runset, (WITHOUT_PRIOR,))
    verdict = (f"Not decided: the rule waits for {', '.join(waiting)}; by the runs so far it would pick "
               f"{named(choices[1])}." if waiting else f"Decided: {named(choices[1])}.")
    disagreeing = [f"the last {last} would pick {named(choice)}" for last, choice in choices.items()
                   if choice != choices[1]]
    parts.append(verdict + (f" Beside it, {'; '.join(disagreeing)}." if disagreeing
                            else " The last 3 and the last 10 evaluations agree."))
    return "\n\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    from pixel_b2pd.analysis.__main__ import score_range_argument

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="+", help="run folders (<task>/<configuration>/s<seed> below them)")
    parser.add_argument("--score-range", type=score_range_argument, action="append", default=[],
                        metavar="TASK=LOW,HIGH", help="each task's normalising range, as the study's tables use")
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap resamples (the tables' 2000)")
    args = parser.parse_args(argv)
    try:
        print(report(find_runs(args.paths, labels="folder"), dict(args.score_range), args.reps))
    except ValueError as error:
        print(f"choose_default.py: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
