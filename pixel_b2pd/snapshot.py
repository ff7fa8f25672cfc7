"""Snapshots: data only (state dicts, tensors, numbers), written atomically, loaded with ``weights_only=True``.

A snapshot is ``<run dir>/snapshot.pt`` plus the replay's segment files in
``<run dir>/replay/`` that ``snapshot.pt`` lists. Loading never unpickles
arbitrary objects, so a snapshot from someone else cannot run code; a snapshot
that cannot be used raises :class:`SnapshotError` and is left as it is.

:func:`claim_run_dir` holds the rules for starting a run in a directory that
already has a snapshot or logs (docs/robustness.md, "Which directory a run takes").
"""

from __future__ import annotations

import errno
import os
import random
import re
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import cast

import numpy as np
import torch

from pixel_b2pd.errors import ConfigError, SnapshotError, first_line
from pixel_b2pd.files import atomic_write

# 3: the conv encoder's features are flattened in (H, W, C) order (a trunk trained on format 2's would misread
# them) and the critic's stacked head weights are stored (in, out).
FORMAT_VERSION = 3
SNAPSHOT_NAME = "snapshot.pt"
LOG_NAMES = ("train.csv", "eval.csv")
REQUIRED = ("identity", "counters", "agent", "replay", "rng", "config")

__all__ = ["FORMAT_VERSION", "SNAPSHOT_NAME", "Counters", "SnapshotError", "atomic_save", "load", "claim_run_dir",
           "check_compatible", "config_changes", "make_run_dir", "restore_agent_state", "rng_state", "set_rng_state",
           "submitit_job_id"]


@dataclass
class Counters:
    """How far a run has come; a snapshot saves it as one dict (``state``) and a resume restores it."""

    global_step: int = 0
    global_episode: int = 0
    total_time: float = 0.0          # wall-clock seconds of training, summed over resumes
    next_eval_frame: int = 0         # the evaluation and snapshot schedules, as the next frame each is due
    next_snapshot_frame: int = 0
    started_at: str = ""             # the first session's start, which names the run's video folder

    def state(self, frame: int) -> dict:
        return {"frame": frame, **asdict(self)}

    @classmethod
    def from_state(cls, state: dict) -> Counters:
        """From a snapshot's counters (a KeyError or ValueError if they are malformed)."""
        return cls(int(state["global_step"]), int(state["global_episode"]), float(state["total_time"]),
                   int(state["next_eval_frame"]), int(state["next_snapshot_frame"]), str(state["started_at"]))


def atomic_save(payload: dict, path: Path) -> None:
    """Write ``payload`` to ``path`` through a temporary file; a failure at any point keeps the previous one.

    Raises OSError for every failed write: PyTorch's zip writer reports a full disk (or a file-size
    limit) as a RuntimeError ("unexpected pos"), which becomes an OSError here.
    """
    def write(f) -> None:
        try:
            torch.save(payload, f)
        except RuntimeError as error:
            raise OSError(errno.EIO, f"torch.save could not write the file: {first_line(error)}") from error

    atomic_write(path, write)


def load(path: Path) -> dict:
    if not path.exists():
        raise SnapshotError(
            f"No snapshot at {path}: the path is mistyped, or the run stopped before its first snapshot "
            "(one is written at the first episode end past every snapshot_every_frames). Start the run "
            "again without resume= (or with resume=auto to reuse its directory)."
        )
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:
        raise SnapshotError(
            f"The snapshot {path} cannot be read ({type(error).__name__}: {_load_failure(error)}). "
            "It is truncated, corrupt, or not a pixel_b2pd snapshot (only tensors, numbers and strings are "
            "loaded, never code; a snapshot written by pixel_b2pd never needs more, so do not load it with "
            "weights_only=False, which would run any code it holds); it has been left as it is. Resume from "
            "another copy, or start a new run in another directory."
        ) from None
    found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
    if found != FORMAT_VERSION:
        raise SnapshotError(
            f"{path} is not a pixel_b2pd snapshot of format {FORMAT_VERSION} (found {found!r}); it has been "
            "left as it is. Resume it with the pixel_b2pd version that wrote it, or start a new run in "
            "another directory."
        )
    missing = [key for key in REQUIRED if key not in payload]
    if missing:
        raise SnapshotError(f"The snapshot {path} lacks {', '.join(missing)}; it has been left as it is.")
    return payload


def _load_failure(error: Exception) -> str:
    """What went wrong, without PyTorch's advice to retry with weights_only=False (unsafe for a foreign file)."""
    found = re.search(r"WeightsUnpickler error:\s*(.+?)(?: Please use|\n|$)", str(error), re.S)
    if found:
        return f"it holds something other than tensors, numbers and strings: {found.group(1).strip()}"
    return first_line(error)


def make_run_dir(run_dir: Path) -> None:
    """Create ``run_dir`` (and its parents) and check that it can be written, or say why not (ConfigError).

    A file is written and removed in it, because only trying tells a read-only mount or a pseudo file
    system from a writable place.
    """
    if run_dir.exists() and not run_dir.is_dir():
        raise ConfigError(f"The run directory {run_dir} is a file, not a directory. Pick another run directory "
                          "(hydra.run.dir=...), or resume=<the run's directory> if you meant to continue a run.")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=run_dir).close()
    except OSError as error:
        raise ConfigError(f"The run directory {run_dir} cannot be created or written ({first_line(error)}). Pick a "
                          "writable place for it with hydra.run.dir=... (or run from a writable directory); "
                          "nothing was started.") from None


def submitit_job_id() -> str | None:
    """The submitit job this process runs in (Slurm or submitit_local), which a requeue keeps; else None."""
    if not os.environ.get("SUBMITIT_EXECUTOR"):
        return None
    try:
        import submitit

        return str(submitit.JobEnvironment().job_id)
    except Exception:
        return None


def claim_run_dir(run_dir: Path, resume: str | None, job_id: str | None) -> tuple[dict | None, bool]:
    """How a run starts in ``run_dir``: ``(snapshot payload to resume or None, whether earlier logs are dropped)``.

    - ``resume=<dir>``: that directory's snapshot is resumed; without one, an error.
    - ``resume=auto``: the snapshot is resumed if there is one; else the run starts, dropping the rows of
      an attempt that stopped before its first snapshot.
    - ``resume=null``: a new run. It never takes over a directory that holds a snapshot or logs, except
      its own: a submitit job requeued after preemption resumes the snapshot written under its job id,
      or starts over if it was stopped before its first one.

    A snapshot that cannot be read is an error in every case, so it is never overwritten.
    """
    path = run_dir / SNAPSHOT_NAME
    if resume not in (None, "auto"):
        return load(path), False
    if path.exists():
        payload = load(path)
        if resume == "auto" or (job_id is not None and payload.get("job_id") == job_id):
            return payload, False
        identity, frame = payload["identity"], payload["counters"]["frame"]
        raise ConfigError(
            f"{run_dir} already holds the snapshot of a run ({identity.get('task')}, {identity.get('agent')}, "
            f"obs={identity.get('obs')}, seed {identity.get('seed')}, at frame {frame:,}). A new run never "
            f"overwrites it: continue it with resume={run_dir} (or resume=auto), or start the new run in "
            "another directory (hydra.run.dir=...)."
        )
    if any((run_dir / name).exists() for name in LOG_NAMES):
        if resume == "auto" or job_id is not None:
            return None, True
        raise ConfigError(
            f"{run_dir} holds the logs (train.csv, eval.csv) of a run that stopped before its first snapshot, "
            "so there is nothing to resume. Start over in that directory with resume=auto (its rows are "
            "dropped), or start the new run in another directory (hydra.run.dir=...)."
        )
    return None, False


def check_compatible(payload: dict, identity: dict, run_dir: Path) -> None:
    """Refuse a snapshot of another task, agent, observation type or shape, seed or action repeat."""
    found = payload["identity"]
    differences = [f"{key}: snapshot {found.get(key)!r} vs this run {value!r}"
                   for key, value in identity.items() if found.get(key) != value]
    if differences:
        raise SnapshotError(
            f"The snapshot in {run_dir} belongs to another configuration ({'; '.join(differences)}); it has "
            f"been left as it is. Resume it with task={found.get('task')} agent={found.get('agent')} "
            f"obs={found.get('obs')} seed={found.get('seed')} action_repeat={found.get('action_repeat')}, "
            "or start a new run in another directory."
        )


def restore_agent_state(agent, payload: dict, run_dir: Path) -> None:
    """Load the snapshot's networks and optimisers into ``agent``; a :class:`SnapshotError` if they do not fit it."""
    try:
        agent.load_snapshot_state(payload["agent"])
    except (KeyError, RuntimeError, ValueError) as error:
        raise SnapshotError(
            f"The networks in the snapshot of {run_dir} do not fit this agent ({first_line(error)}); it has been "
            "left as it is. Load it with the agent options it was written with (its config.yaml), or start a new "
            "run in another directory."
        ) from None


def config_changes(before: dict, after: dict, prefix: str = "") -> list[str]:
    """``key: old -> new`` for every option that differs between two resolved configurations.

    A key only one of them has shows as ``(not recorded)`` on the other side: a snapshot written before an
    option was declared (its constructor default then applied) or after one was removed.
    """
    changes = []
    for key in sorted(set(before) | set(after)):
        old, new = before.get(key), after.get(key)
        if isinstance(old, dict) and isinstance(new, dict):
            changes += config_changes(old, new, f"{prefix}{key}.")
        elif old != new or (key in before) != (key in after):
            shown = [repr(value) if key in side else "(not recorded)" for value, side in ((old, before), (new, after))]
            changes.append(f"{prefix}{key}: {shown[0]} -> {shown[1]}")
    return changes


def rng_state() -> dict:
    # The legacy tuple (the default): NumPy's stubs say a dict.
    numpy_state = cast(tuple[str, np.ndarray, int, int, float], np.random.get_state())
    state = {
        "python": random.getstate(),
        "numpy": {"keys": torch.from_numpy(numpy_state[1].astype(np.int64)), "pos": int(numpy_state[2]),
                  "has_gauss": int(numpy_state[3]), "cached_gaussian": float(numpy_state[4])},
        "torch": torch.get_rng_state(),
    }
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    numpy_state = state["numpy"]
    np.random.set_state(("MT19937", numpy_state["keys"].numpy().astype(np.uint32), numpy_state["pos"],
                         numpy_state["has_gauss"], numpy_state["cached_gaussian"]))
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])
