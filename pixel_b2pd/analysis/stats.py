"""Confidence intervals across seeds, score normalisation and rliable's aggregate metrics.

Per cell (one task, one agent): the mean across seeds with a two-sided 95%
Student-t interval, ``mean ± t_{0.975, n-1} * s / sqrt(n)`` (``s`` the sample
standard deviation, ddof=1). The t quantile rather than 1.96 because seed
counts are small (t_{0.975, 2} = 4.30, t_{0.975, 9} = 2.26): the normal
approximation would make 3-seed intervals about half as wide as they should
be. One seed gives the mean and no interval.

Across tasks: rliable (Agarwal et al. 2021) on normalised scores, with
stratified-bootstrap percentile intervals (runs resampled within each task).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import cast

import numpy as np

# Student t's quantile from scipy.special: importing scipy.stats took ~1 s of each table command.
from scipy.special import stdtrit

CONFIDENCE = 0.95

# Score ranges used to normalise scores to [0, 1] before aggregating across tasks: returns the task can
# reach at best and at worst. DMC rewards are in [0, 1] per frame over 1000 frames (Tassa et al. 2018);
# InvertedPendulum pays 1 per step for at most 1000 steps.
SUITE_SCORE_RANGES = {"dmc": (0.0, 1000.0)}
TASK_SCORE_RANGES = {"inverted_pendulum": (0.0, 1000.0)}


@dataclass(frozen=True)
class Estimate:
    mean: float
    half_width: float | None   # None with fewer than two values
    n: int

    @property
    def low(self) -> float | None:
        return None if self.half_width is None else self.mean - self.half_width

    @property
    def high(self) -> float | None:
        return None if self.half_width is None else self.mean + self.half_width


def mean_ci(values, confidence: float = CONFIDENCE) -> Estimate:
    """Mean and Student-t confidence half-width of ``values`` (NaNs ignored)."""
    values = np.asarray(values, dtype=float)
    values = values[~np.isnan(values)]
    n = len(values)
    if n == 0:
        return Estimate(math.nan, None, 0)
    if n == 1:
        return Estimate(float(values[0]), None, 1)
    quantile = stdtrit(n - 1, 0.5 + confidence / 2)
    return Estimate(float(values.mean()), float(quantile * values.std(ddof=1) / math.sqrt(n)), n)


def score_range(task: str, suite: str, observed: np.ndarray,
                overrides: dict[str, tuple[float, float]]) -> tuple[float, float, str]:
    """(low, high, where the range comes from) for normalising ``task``'s scores.

    First match: ``overrides`` (``--score-range``), the task's known range, its suite's known range, else
    the min and max of the scores observed in this set of runs (so 0 = the worst run, 1 = the best).
    """
    if task in overrides:
        return (*overrides[task], "given")
    if task in TASK_SCORE_RANGES:
        return (*TASK_SCORE_RANGES[task], "task range")
    if suite in SUITE_SCORE_RANGES:
        return (*SUITE_SCORE_RANGES[suite], f"{suite} range")
    low, high = float(np.min(observed)), float(np.max(observed))
    return low, high, "min-max of these runs"


def normalise(scores: np.ndarray | float, low: float, high: float) -> np.ndarray:
    if high <= low:   # every run scored the same: nothing to scale
        return np.zeros_like(scores, dtype=float)
    return (np.asarray(scores, dtype=float) - low) / (high - low)


def _interval_estimates(score_dict: dict, func, reps: int, seed: int) -> tuple[dict, dict]:
    """rliable's (point estimates, intervals), each key's resamples drawn from a stream seeded anew.

    Seeded once for all keys, a key's interval would depend on the keys drawn
    before it: adding a configuration to a table would move every interval
    after it. Seeded per key, an interval is a function of its own scores.
    """
    from rliable import library as rly

    # rliable's stratified bootstrap draws its resamples from numpy's global generator (np.random.choice),
    # not from the random_state it is given: seeded here, or the same table's CIs change from call to call.
    global_state = np.random.get_state()
    points, intervals = {}, {}
    try:
        with warnings.catch_warnings():
            # rliable passes a RandomState to arch, which warns about its future default.
            warnings.simplefilter("ignore", FutureWarning)
            for key, scores in score_dict.items():
                np.random.seed(seed)
                point, interval = rly.get_interval_estimates({key: scores}, func, reps=reps,
                                                             confidence_interval_size=CONFIDENCE,
                                                             random_state=np.random.RandomState(seed))
                points[key], intervals[key] = point[key], interval[key]
    finally:
        np.random.set_state(global_state)
    return points, intervals


AGGREGATE_NAMES = ("IQM", "Mean", "Optimality gap")


def interquartile_mean(scores: np.ndarray) -> float:
    """The mean of the middle half of every run's score on every task, pooled (rliable's IQM).

    scipy's 25% trimmed mean, which rliable calls, without its per-call
    argument handling: ~0.6 ms of each of thousands of bootstrap resamples.
    """
    pooled = np.ravel(scores)
    cut = int(0.25 * pooled.size)
    return float(np.mean(np.partition(pooled, (cut, pooled.size - cut - 1))[cut:pooled.size - cut]))


def aggregate_metrics(normalised: dict[str, np.ndarray], reps: int = 2000,
                      seed: int = 0) -> dict[str, dict[str, tuple[float, float, float]]]:
    """IQM, mean and optimality gap (gamma = 1) per agent, each as (point, low, high).

    ``normalised[agent]`` is a (runs x tasks) matrix of normalised scores, the
    same tasks in the same order for every agent.
    """
    from rliable import metrics

    def aggregates(scores: np.ndarray) -> np.ndarray:
        return np.array([interquartile_mean(scores), metrics.aggregate_mean(scores),
                         metrics.aggregate_optimality_gap(scores, gamma=1.0)])

    points, intervals = _interval_estimates(normalised, aggregates, reps, seed)
    return {agent: {name: (float(points[agent][i]), float(intervals[agent][0, i]), float(intervals[agent][1, i]))
                    for i, name in enumerate(AGGREGATE_NAMES)} for agent in normalised}


def probability_of_improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """P(X > Y) + P(X = Y) / 2 over the runs of each task, averaged over tasks; (runs x tasks) matrices in.

    rliable's metric, whose Mann-Whitney U is this count of pairs: counted
    here at once, as scipy's U took ~3 ms a task in every bootstrap resample.
    """
    pairs = scores_x[:, None, :] - scores_y[None, :, :]
    u = (pairs > 0).sum(axis=(0, 1)) + 0.5 * (pairs == 0).sum(axis=(0, 1))
    return float(np.mean(u / (scores_x.shape[0] * scores_y.shape[0])))


def improvement_probabilities(pairs: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]], reps: int = 2000,
                              seed: int = 0) -> dict[tuple[str, str], tuple[float, float, float]]:
    """P(X > Y) averaged over tasks (Mann-Whitney U per task), with its interval, for each pair (X, Y)."""
    names = list(pairs)
    keyed = {str(i): pairs[pair] for i, pair in enumerate(names)}
    points, intervals = _interval_estimates(keyed, probability_of_improvement, reps, seed)
    # the point and the interval's two bounds
    return {pair: cast(tuple[float, float, float],
                       (float(points[str(i)]), *(float(bound) for bound in np.ravel(intervals[str(i)]))))
            for i, pair in enumerate(names)}
