"""Finding runs below any folder (a sweep, a ``runs/`` tree, one run) and reading their logs.

A run is a folder with a ``config.yaml`` (the resolved config the trainer
writes) or, for a run that died before writing it, Hydra's
``.hydra/config.yaml``. Its identity (task, agent, observation type, seed)
comes from that config; its *variant* (the command-line options that made it
differ from the defaults, e.g. ``agent.b2pd.xi=0``) from ``meta.json``. Runs are
grouped into table rows by task (and observation type when a set mixes
them) and into columns by *label*: the agent's name, plus the variant
options that not all runs share.
"""

from __future__ import annotations

import functools
import io
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import yaml
from omegaconf import OmegaConf

from pixel_b2pd import meta as run_meta

# libyaml's parser where PyYAML has it: OmegaConf.load's pure-Python one took ~65 ms a config, most of a table's
# time over a study's hundred runs.
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
# Folders inside a run that never hold another run.
_NOT_RUNS = {".hydra", ".submitit", "tb", "replay", "video", "trajectories"}


class NoRunsError(ValueError):
    """No run below the given folders."""


@dataclass
class Run:
    path: Path
    task: str
    agent: str
    obs: str
    seed: int
    suite: str
    discount: float | None
    variant: tuple[str, ...] = ()
    meta: dict | None = None
    label: str = ""
    row: str = ""
    until: int | None = None   # the last frame read from eval.csv (None: every evaluation)

    @functools.cached_property
    def logged_evals(self) -> pd.DataFrame:
        """Every evaluation eval.csv holds, ``until`` or not."""
        return _read_csv(self.path / "eval.csv")

    @functools.cached_property
    def eval(self) -> pd.DataFrame:
        evals = self.logged_evals
        return evals if self.until is None else evals[evals["frame"] <= self.until].reset_index(drop=True)

    @functools.cached_property
    def train(self) -> pd.DataFrame:
        return _read_csv(self.path / "train.csv")

    @property
    def finished(self) -> bool:
        return bool(self.meta and self.meta.get("status") == "finished")

    def score(self, last: int, column: str = "episode_reward") -> float:
        """The run's score (the paper's evaluation protocol): the mean return of its last ``last`` evaluations.

        Another eval.csv ``column`` is averaged over the last ``last`` evaluations that logged it (NaN if none).
        """
        if column not in self.eval:
            return float("nan")
        return float(self.eval[column].dropna().tail(last).mean())


def _read_csv(path: Path) -> pd.DataFrame:
    try:
        text = path.read_text()
        # A run still writing, or killed mid-row, ends in a row cut short, whose last number may be cut too.
        frame = pd.read_csv(io.StringIO(text[:text.rfind("\n") + 1]))
    except (FileNotFoundError, pd.errors.EmptyDataError):
        return pd.DataFrame({"frame": pd.Series(dtype=float), "episode_reward": pd.Series(dtype=float)})
    if "episode_reward" in frame:
        frame = frame.dropna(subset=["episode_reward"])
    return frame.sort_values("frame", kind="stable").reset_index(drop=True)


def _load_run(path: Path) -> Run | None:
    config_path = path / "config.yaml"
    if not config_path.exists():
        config_path = path / ".hydra" / "config.yaml"
    try:
        cfg = OmegaConf.create(yaml.load(config_path.read_text(), Loader=_YAML_LOADER))
        identity = {key: OmegaConf.select(cfg, key, throw_on_resolution_failure=False)
                    for key in ("task.name", "agent.name", "obs.type", "seed", "task.suite", "discount")}
    except Exception:  # not a run's config (or an unreadable one): not a run
        return None
    if any(identity[key] is None for key in ("task.name", "agent.name", "obs.type", "seed")):
        return None
    discount = identity["discount"]
    info = run_meta.read(path)
    return Run(path=path, task=str(identity["task.name"]), agent=str(identity["agent.name"]),
               obs=str(identity["obs.type"]), seed=int(identity["seed"]), suite=str(identity["task.suite"] or ""),
               discount=float(discount) if isinstance(discount, (int, float)) else None,
               variant=tuple((info or {}).get("variant", ())), meta=info)


def _run_dirs(root: Path):
    if (root / "config.yaml").exists() or (root / ".hydra" / "config.yaml").exists():
        yield root
        return
    if root.is_dir():
        for child in sorted(root.iterdir()):
            if child.is_dir() and child.name not in _NOT_RUNS:
                yield from _run_dirs(child)


@dataclass
class RunSet:
    """The runs below some folders, labelled, with what was set aside and why."""

    runs: list[Run]
    without_evals: list[Run] = field(default_factory=list)
    duplicates: list[Run] = field(default_factory=list)
    common_variant: tuple[str, ...] = ()

    @property
    def rows(self) -> list[str]:
        return sorted({run.row for run in self.runs})

    @property
    def labels(self) -> list[str]:
        return sorted({run.label for run in self.runs})

    def cell(self, row: str, label: str) -> list[Run]:
        return sorted((r for r in self.runs if r.row == row and r.label == label), key=lambda r: r.seed)

    def notes(self) -> list[str]:
        """Lines telling the reader what the numbers do not include."""
        lines = []
        checkpoints = {run.until for run in self.runs if run.until is not None}
        if checkpoints:
            lines.append(f"Each run as it stood at frame {', '.join(map(str, sorted(checkpoints)))}: its later "
                         "evaluations are not read.")
        behind = [r for r in self.runs if r.until is not None
                  and (r.logged_evals.empty or r.logged_evals["frame"].iloc[-1] < r.until)]
        if behind:
            lines.append(f"{len(behind)} run(s) end before that frame and are scored at their last evaluation: "
                         + ", ".join(str(r.path) for r in behind))
        if self.common_variant:
            lines.append("All runs set: " + " ".join(self.common_variant))
        unfinished = [r for r in self.runs if not r.finished]
        if unfinished:
            lines.append(f"{len(unfinished)} run(s) not finished (still running, killed, failed, or without "
                         "meta.json): " + ", ".join(str(r.path) for r in unfinished))
        if self.without_evals:
            lines.append(f"{len(self.without_evals)} run(s) without any evaluation, left out: "
                         + ", ".join(str(r.path) for r in self.without_evals))
        if self.duplicates:
            lines.append(f"{len(self.duplicates)} duplicate run(s) of the same task, agent and seed, left out "
                         "(the one with the most evaluations is kept): "
                         + ", ".join(str(r.path) for r in self.duplicates))
        return lines


LABELS = ("variant", "folder")


def find_runs(paths: list[Path] | list[str], require_evals: bool = True, labels: str = "variant",
              until: int | None = None) -> RunSet:
    """Every run below ``paths``, labelled; runs without evaluations are set aside when ``require_evals``.

    ``labels="variant"`` labels a run by its agent and distinguishing options;
    ``"folder"`` by the name of the folder that holds it (a study's
    ``<configuration>/s<seed>`` layout), for options too many to read as a label.
    ``until`` reads each run's evaluations up to that frame only, to score a
    longer run at an earlier checkpoint.
    """
    found: dict[Path, Run] = {}
    for root in map(Path, paths):
        if not root.exists():
            raise NoRunsError(f"{root} does not exist. Give a sweep folder (multirun/<date>/<time>), a runs/ "
                              "folder or a run directory.")
        for path in _run_dirs(root):
            run = _load_run(path)
            if run is not None:
                run.until = until
                found[path.resolve()] = run
    if not found:
        raise NoRunsError(
            f"No runs below {', '.join(map(str, paths))}: a run is a folder with the config.yaml that train.py "
            "writes (or Hydra's .hydra/config.yaml). Point at a sweep folder such as multirun/<date>/<time>."
        )
    runs = list(found.values())
    _label(runs, by_folder=labels == "folder")
    with_evals = [r for r in runs if not r.eval.empty] if require_evals else runs
    without = [r for r in runs if r not in with_evals]
    kept: dict[tuple, Run] = {}
    duplicates = []
    for run in sorted(with_evals, key=lambda r: (len(r.eval), str(r.path)), reverse=True):
        key = (run.row, run.label, run.seed)
        if key in kept:
            duplicates.append(run)
        else:
            kept[key] = run
    common = _common_variant(runs)
    return RunSet(runs=list(kept.values()), without_evals=without, duplicates=duplicates, common_variant=common)


def _common_variant(runs: list[Run]) -> tuple[str, ...]:
    counts = Counter(option for run in runs for option in set(run.variant))
    return tuple(sorted(option for option, n in counts.items() if n == len(runs)))


def _label(runs: list[Run], by_folder: bool = False) -> None:
    """Column labels (agent + distinguishing options, or the parent folder) and row names.

    Row names are the task, + the obs type when mixed.
    """
    common = set(_common_variant(runs))
    several_obs = len({run.obs for run in runs}) > 1
    for run in runs:
        distinguishing = [option for option in run.variant if option not in common]
        run.label = run.path.parent.name if by_folder else \
            run.agent + (f" [{' '.join(distinguishing)}]" if distinguishing else "")
        run.row = f"{run.task} ({run.obs})" if several_obs else run.task
