"""Fault injection and memory benchmarks for training runs (scripts, not CI tests).

``python -m pixel_b2pd.faults kill --kills 20 [--seed 0] [--run-dir DIR] [-- OVERRIDES...]``
    starts ``train.py``, SIGKILLs it at a random moment, checks that its
    snapshot loads, resumes it with ``resume=<run dir>``, and again, ``--kills``
    times; then lets it finish and checks its logs. Prints one JSON report:
    kills survived, frames lost per kill, corrupt snapshots, replay mismatches,
    duplicated or missing rows in train.csv and eval.csv.

``python -m pixel_b2pd.faults signals --kills 10 [-- OVERRIDES...]``
    the same with a burst of 2-5 SIGTERMs a few milliseconds apart instead of
    a kill: each must end with exit code 75 and a snapshot that resumes.

``python -m pixel_b2pd.faults concurrent --kills 3 [-- OVERRIDES...]``
    starts a second ``train.py`` on the run directory of one that is
    training, ``--kills`` times: each must be refused with exit code 73
    while the first trains on and finishes with logs intact.

``python -m pixel_b2pd.faults disk [-- OVERRIDES...]``
    a full disk: trains half the budget, resumes under a file-size limit
    (``RLIMIT_FSIZE``) below the snapshot's size, so that every snapshot
    write fails as on a full disk, which must keep the snapshot of the first
    half intact and end with exit code 74; then resumes without the limit to
    the end. The limit stands in for a full disk where mounting a small
    tmpfs is impossible (no root).

``python -m pixel_b2pd.faults memory [--interval 10] [-- OVERRIDES...]``
    runs ``train.py`` once and samples its resident memory (RSS) every
    ``--interval`` seconds; prints the series and its growth once the replay
    is full as JSON.

Every report counts, for its fault kind, the runs, those that survived (the
expected exit code, a snapshot that loads) and the data lost (duplicated or
missing log rows). Without OVERRIDES every mode uses :data:`SMALL_RUN`: a state-based DrQ-v2 on
cartpole_swingup with small networks and budgets.
"""

from __future__ import annotations

import argparse
import json
import random
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import cast

import numpy as np
import psutil
from omegaconf import OmegaConf

from pixel_b2pd import snapshot as snap
from pixel_b2pd.build import make_replay
from pixel_b2pd.replay import ReplayBuffer

TRAIN = Path(__file__).resolve().parent.parent / "train.py"
# Printed by the trainer once its workspace is built, before a snapshot is restored.
STARTED_MARK = "replay:"

SMALL_RUN = (
    "task=cartpole_swingup", "obs=state", "agent.hidden_dim=64", "batch_size=32", "max_episode_frames=100",
    "num_seed_frames=200", "eval_every_frames=500", "num_eval_episodes=1", "snapshot_every_frames=200",
    "replay_capacity=1000", "num_train_frames=10000", "use_tb=false", "progress_bar=false",
)


def replay_from_snapshot(run_dir: Path, payload: dict) -> ReplayBuffer:
    """The replay buffer a resume of ``run_dir`` would start with (raises SnapshotError if it cannot be read)."""
    cfg, identity = OmegaConf.create(payload["config"]), payload["identity"]
    dtype = np.dtype(np.uint8 if cfg.obs.type == "pixels" else np.float32)
    buffer = make_replay(cfg, tuple(identity["obs_shape"]), dtype, tuple(identity["action_shape"]))
    buffer.restore(run_dir / "replay", payload["replay"])
    return buffer


def window(buffer: ReplayBuffer, begin: int, end: int) -> dict[str, np.ndarray]:
    """Every field of the entries ``begin..end-1`` (in ``total_added`` numbering)."""
    positions = np.arange(begin, end) % buffer.capacity
    return {name: field[positions] for name, field in buffer.fields.items()}


def logged_frames(run_dir: Path) -> dict[str, list[tuple[int, int]]]:
    """(frame, episode_length) of every complete row of train.csv and eval.csv."""
    import csv

    rows: dict[str, list[tuple[int, int]]] = {}
    for kind in ("train", "eval"):
        path = run_dir / f"{kind}.csv"
        rows[kind] = []
        if path.exists():
            # One read, then whole lines only: read lazily while the run appends, the header's first part and
            # its rest could arrive in two reads and the rest be taken for a row.
            with open(path, newline="") as f:
                lines = [line for line in f.read().splitlines(keepends=True) if line.endswith("\n")]
            for row in csv.DictReader(lines):
                try:
                    rows[kind].append((int(float(row["frame"])), int(float(row["episode_length"]))))
                except (TypeError, ValueError):
                    continue   # a line that is not a row of numbers
    return rows


def log_problems(run_dir: Path, num_train_frames: int, eval_every: int) -> dict[str, int]:
    """Duplicated and missing frames of a finished run's logs.

    eval.csv must hold exactly the frames 0, eval_every, 2 eval_every, ...;
    train.csv one row per episode whose frames tile the run: each row's frame
    is the previous one plus its episode_length, ending at the budget.
    """
    rows = logged_frames(run_dir)
    eval_frames = [frame for frame, _ in rows["eval"]]
    expected = list(range(0, num_train_frames + 1, eval_every))
    train = rows["train"]
    train_frames = [frame for frame, _ in train]
    gaps = sum(1 for (prev, _), (frame, length) in zip([(0, 0), *train], train) if frame - prev != length)
    return {
        "eval_duplicates": len(eval_frames) - len(set(eval_frames)),
        "eval_missing": len(set(expected) - set(eval_frames)),
        "eval_unexpected": len(set(eval_frames) - set(expected)),
        "train_duplicates": len(train_frames) - len(set(train_frames)),
        "train_gaps": gaps,
        "train_unfinished": int(not train_frames or train_frames[-1] != num_train_frames),
    }


def _option(overrides: list[str], key: str, default: str | None = None) -> str:
    values = [o.split("=", 1)[1] for o in overrides if o.split("=", 1)[0] == key]
    if values:
        return values[-1]
    if default is None:
        raise ValueError(f"the fault benchmarks need {key}=... among the train.py overrides")
    return default


def _train_py(run_dir: Path, overrides: list[str], kind: str = "faults") -> tuple[Path, list[str]]:
    """The log beside ``run_dir`` (``<run>.<kind>.log``) and the train.py command line that runs it."""
    return (run_dir.parent / f"{run_dir.name}.{kind}.log",
            [sys.executable, str(TRAIN), f"hydra.run.dir={run_dir}", *overrides])


def _start(command: list[str], log: Path, file_size_limit: int | None = None) -> subprocess.Popen:
    def limit_file_size() -> None:
        # Past the limit a write fails with EFBIG (with SIGXFSZ ignored) exactly where a full disk gives ENOSPC.
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        limit = cast(int, file_size_limit)   # installed only with a limit
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    with open(log, "ab") as out:
        return subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT,
                                preexec_fn=limit_file_size if file_size_limit else None)


def _wait_for_mark(process: subprocess.Popen, log: Path, offset: int, timeout: float) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline and process.poll() is None:
        if STARTED_MARK in log.read_text(errors="replace")[offset:]:
            return True
        time.sleep(0.05)
    return False


def _progress(run_dir: Path) -> int:
    return max((frame for rows in logged_frames(run_dir).values() for frame, _ in rows), default=0)


def _wait_for_progress(process: subprocess.Popen, run_dir: Path, frame: float, timeout: float) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline and process.poll() is None and _progress(run_dir) < frame:
        time.sleep(0.02)


def kill_and_resume(run_dir: Path, overrides: list[str], kills: int, seed: int = 0, jitter: float = 0.5,
                    timeout: float = 1200.0) -> dict:
    """SIGKILL a run ``kills`` times at random moments, resuming it each time, then let it finish; a report.

    Each kill falls a random number of frames (up to two snapshot intervals) after the resumed frame, then a
    random ``0..jitter`` seconds later: kills land in start-up, restore, training, logging and snapshot
    writes alike, however fast the machine is.
    """
    run_dir = Path(run_dir)
    rng = random.Random(seed)
    log, base = _train_py(run_dir, overrides)
    log.unlink(missing_ok=True)
    num_train_frames = int(_option(overrides, "num_train_frames"))
    snapshot_every = int(_option(overrides, "snapshot_every_frames"))
    report: dict = {"kills": kills, "kills_survived": 0, "frames_lost": [], "resume_frames": [],
                    "restarts_without_snapshot": 0, "corrupt_snapshots": 0, "replay_mismatches": 0,
                    "finished_before_all_kills": False, "kill_moments": []}
    previous: tuple[int, dict] | None = None   # (total_added, entries) of the replay at the last snapshot
    resume: list[str] = []
    while True:
        offset = log.stat().st_size if log.exists() else 0
        process = _start(base + resume, log)
        if report["kills_survived"] == kills:
            report["final_exit_code"] = process.wait(timeout=timeout)
            break
        if _wait_for_mark(process, log, offset, timeout):
            resumed = report["resume_frames"][-1] if report["resume_frames"] and resume else 0
            target = resumed + rng.uniform(0.0, 2 * snapshot_every)
            _wait_for_progress(process, run_dir, target, timeout)
            delay = rng.uniform(0.0, jitter)
            report["kill_moments"].append({"after_frame": round(target), "then_seconds": round(delay, 3)})
            time.sleep(delay)
        if process.poll() is not None:   # it ended by itself: finished, or failed
            report["final_exit_code"] = process.returncode
            report["finished_before_all_kills"] = True
            break
        process.kill()
        process.wait()
        progress = _progress(run_dir)
        if not (run_dir / snap.SNAPSHOT_NAME).exists():
            report["restarts_without_snapshot"] += 1
            report["kills_survived"] += 1
            resume = ["resume=auto"]   # killed before its first snapshot: start over in the same directory
            continue
        try:
            payload = snap.load(run_dir / snap.SNAPSHOT_NAME)
            buffer = replay_from_snapshot(run_dir, payload)
        except snap.SnapshotError as error:
            report["corrupt_snapshots"] += 1
            report["last_error"] = str(error)
            break
        frame = int(payload["counters"]["frame"])
        report["resume_frames"].append(frame)
        report["frames_lost"].append(max(progress - frame, 0))
        # What this snapshot holds of the previous one's entries must equal them: nothing rewritten or lost.
        if previous is not None:
            total, old = previous
            old_begin = max(total - buffer.capacity, 0)
            begin = max(old_begin, buffer.total_added - buffer.capacity)
            if begin < total <= buffer.total_added:
                new = window(buffer, begin, total)
                if any(not np.array_equal(new[name], old[name][begin - old_begin:]) for name in new):
                    report["replay_mismatches"] += 1
        previous = (buffer.total_added, window(buffer, max(buffer.total_added - buffer.capacity, 0),
                                                buffer.total_added))
        report["kills_survived"] += 1
        resume = [f"resume={run_dir}"]
    if report.get("final_exit_code"):
        report["last_error"] = log.read_text(errors="replace")[offset:][-2000:]
    lost = report["frames_lost"]
    report.update({
        "max_frames_lost": max(lost, default=0), "mean_frames_lost": float(np.mean(lost)) if lost else 0.0,
        "snapshot_every_frames": snapshot_every,
        "max_episode_frames": _option(overrides, "max_episode_frames", "null"),
        **log_problems(run_dir, num_train_frames, int(_option(overrides, "eval_every_frames"))),
    })
    return report


def _snapshot_frame(run_dir: Path) -> int | None:
    """The frame of the run's snapshot, or None when there is none or it cannot be resumed."""
    try:
        payload = snap.load(run_dir / snap.SNAPSHOT_NAME)
        replay_from_snapshot(run_dir, payload)
    except snap.SnapshotError:
        return None
    return int(payload["counters"]["frame"])


def _data_lost(run_dir: Path, overrides: list[str]) -> int:
    problems = log_problems(run_dir, int(_option(overrides, "num_train_frames")),
                            int(_option(overrides, "eval_every_frames")))
    return sum(problems.values())


def signal_bursts(run_dir: Path, overrides: list[str], bursts: int, seed: int = 0, timeout: float = 1200.0) -> dict:
    """Stop a run ``bursts`` times with 2-5 SIGTERMs in a row, resuming it each time, then let it finish."""
    run_dir, rng = Path(run_dir), random.Random(seed)
    log, base = _train_py(run_dir, overrides)
    snapshot_every = int(_option(overrides, "snapshot_every_frames"))
    report: dict = {"fault": "repeated SIGTERM", "runs": bursts, "survived": 0, "exit_codes": []}
    resume: list[str] = []
    for _ in range(bursts):
        offset = log.stat().st_size if log.exists() else 0
        process = _start(base + resume, log)
        if _wait_for_mark(process, log, offset, timeout):
            _wait_for_progress(process, run_dir, _progress(run_dir) + rng.uniform(0.5, 2) * snapshot_every, timeout)
        for _ in range(rng.randint(2, 5)):
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
            time.sleep(rng.uniform(0.0, 0.02))
        code = process.wait(timeout=timeout)
        report["exit_codes"].append(code)
        report["survived"] += int(code == 75 and _snapshot_frame(run_dir) is not None)
        resume = [f"resume={run_dir}"]
    report["final_exit_code"] = _start(base + resume, log).wait(timeout=timeout)
    report["data_lost"] = _data_lost(run_dir, overrides)
    return report


def concurrent_starts(run_dir: Path, overrides: list[str], attempts: int, timeout: float = 1200.0) -> dict:
    """Start a second train.py on a training run's directory ``attempts`` times; each must be refused (73)."""
    run_dir = Path(run_dir)
    log, command = _train_py(run_dir, overrides)
    first = _start(command, log)
    report: dict = {"fault": "a second process on the run directory", "runs": attempts, "survived": 0,
                    "exit_codes": []}
    _wait_for_mark(first, log, 0, timeout)
    for attempt in range(attempts):
        _wait_for_progress(first, run_dir, (attempt + 1) * int(_option(overrides, "snapshot_every_frames")), timeout)
        second = subprocess.run(command + ["resume=auto"], capture_output=True, text=True, timeout=timeout)
        report["exit_codes"].append(second.returncode)
        report["survived"] += int(second.returncode == 73 and first.poll() is None)
    report["final_exit_code"] = first.wait(timeout=timeout)
    report["data_lost"] = _data_lost(run_dir, overrides)
    return report


def full_disk(run_dir: Path, overrides: list[str], timeout: float = 1200.0) -> dict:
    """Train half the budget, resume it with every snapshot write failing (exit 74, the first half's snapshot
    kept), then resume it to the end; a report."""
    run_dir = Path(run_dir)
    log, base = _train_py(run_dir, overrides)
    budget = int(_option(overrides, "num_train_frames"))
    half = _start(base + [f"num_train_frames={budget // 2}"], log).wait(timeout=timeout)
    kept = _snapshot_frame(run_dir)
    limit = (run_dir / snap.SNAPSHOT_NAME).stat().st_size // 2 if kept is not None else 1 << 16
    full = _start(base + [f"resume={run_dir}"], log, file_size_limit=limit).wait(timeout=timeout)
    after = _snapshot_frame(run_dir)
    final = _start(base + [f"resume={run_dir}"], log).wait(timeout=timeout)
    return {"fault": "a full disk (file-size limit) while writing snapshots", "runs": 1,
            "survived": int(half == 0 and full == 74 and after == kept and final == 0),
            "exit_codes": [half, full, final], "kept_snapshot_frame": kept, "snapshot_frame_after_the_fault": after,
            "file_size_limit_bytes": limit, "data_lost": _data_lost(run_dir, overrides)}


def memory_series(run_dir: Path, overrides: list[str], interval: float = 10.0) -> dict:
    """Run once, sampling RSS every ``interval`` seconds with the frame reached; growth once the replay is full."""
    run_dir = Path(run_dir)
    log, command = _train_py(run_dir, overrides, "memory")
    process = _start(command, log)
    watched = psutil.Process(process.pid)
    samples = []
    start = time.time()
    while process.poll() is None:
        try:
            rss = watched.memory_info().rss
        except psutil.NoSuchProcess:
            break
        samples.append({"seconds": round(time.time() - start, 1), "frame": _progress(run_dir),
                        "rss_mb": round(rss / 2**20, 1)})
        time.sleep(interval)
    capacity_frames = int(_option(overrides, "replay_capacity")) * int(_option(overrides, "action_repeat", "1"))
    return {"exit_code": process.returncode, "replay_full_after_frame": capacity_frames,
            **rss_growth(samples, 2 * capacity_frames, int(_option(overrides, "num_train_frames"))),
            "samples": samples}


def rss_growth(samples: list[dict], start_frame: int, end_frame: int) -> dict:
    """RSS statistics of the samples taken while training between two frames (start-up and shutdown left out)."""
    values = [s["rss_mb"] for s in samples if start_frame <= s["frame"] < end_frame]
    if len(values) < 2:
        return {}
    return {"rss_from_frame": start_frame, "rss_first_mb": values[0], "rss_last_mb": values[-1],
            "rss_min_mb": min(values), "rss_max_mb": max(values), "rss_samples": len(values),
            "growth_percent": round(100 * (values[-1] - values[0]) / values[0], 2),
            "spread_percent": round(100 * (max(values) - min(values)) / min(values), 2)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m pixel_b2pd.faults", description=__doc__.split("\n\n")[0])
    parser.add_argument("mode", choices=("kill", "signals", "concurrent", "disk", "memory"))
    parser.add_argument("--kills", type=int, default=20, help="kill, signals, concurrent: how many faults")
    parser.add_argument("--seed", type=int, default=0, help="seed of the kill moments")
    parser.add_argument("--jitter", type=float, default=0.5,
                        help="kill: up to this many seconds after the random frame each kill waits for")
    parser.add_argument("--interval", type=float, default=10.0, help="memory: seconds between RSS samples")
    parser.add_argument("--run-dir", type=Path, default=None)
    argv = sys.argv[1:] if argv is None else argv
    split = argv.index("--") if "--" in argv else len(argv)
    args = parser.parse_args(argv[:split])
    overrides = argv[split + 1:] or list(SMALL_RUN)   # train.py overrides, after --
    run_dir = args.run_dir or Path("runs") / f"faults_{args.mode}_{time.strftime('%Y%m%d-%H%M%S')}"
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    if args.mode == "kill":
        report = kill_and_resume(run_dir, overrides, args.kills, args.seed, args.jitter)
    elif args.mode == "signals":
        report = signal_bursts(run_dir, overrides, args.kills, args.seed)
    elif args.mode == "concurrent":
        report = concurrent_starts(run_dir, overrides, args.kills)
    elif args.mode == "disk":
        report = full_disk(run_dir, overrides)
    else:
        report = memory_series(run_dir, overrides, args.interval)
    print(json.dumps({"mode": args.mode, "run_dir": str(run_dir), "overrides": overrides, **report}))


if __name__ == "__main__":
    main()
