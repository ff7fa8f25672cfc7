"""``meta.json``: what produced a run (code, configuration, packages, machine) and when.

One file per run directory, rewritten atomically. Each start of the run, the
first one and every resume, appends a *session* with its own host, device,
code version, start and end time and frame range; the top-level fields say
when the run first started, when it last ended and how it ended
(``running`` while a session is in progress or after a kill that left no
chance to write, ``finished``, ``failed``, or ``stopped`` by a signal after a
snapshot, e.g. a Slurm preemption). ``host``, ``device`` and ``git``
at the top level are the latest session's.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import socket
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

from omegaconf import DictConfig, OmegaConf

if TYPE_CHECKING:
    import torch

META_NAME = "meta.json"
REPO_ROOT = Path(__file__).resolve().parent.parent

# Distributions whose versions decide a run's numbers.
PACKAGES = ("torch", "numpy", "mujoco", "dm-control", "gymnasium", "pybullet", "pybullet-envs-gymnasium",
            "kornia", "hydra-core", "omegaconf", "opencv-python-headless")


def _now() -> str:
    return datetime.datetime.now().astimezone().isoformat(timespec="seconds")


def git_state(root: Path = REPO_ROOT) -> dict:
    """The commit of the code at ``root`` and whether tracked files differ from it; nulls outside a git checkout."""

    def git(*args: str) -> str | None:
        try:
            result = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return result.stdout.strip() if result.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return {"commit": None, "dirty": None, "modified": []}
    status = git("status", "--porcelain", "--untracked-files=no") or ""
    modified = [line[3:] for line in status.splitlines()]
    return {"commit": commit, "dirty": bool(modified), "modified": modified}


def package_versions() -> dict[str, str | None]:
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def device_info(device: torch.device) -> dict:
    """The device a run trains on, named as a runtime table needs it: GPU model or CPU model."""
    import torch  # here, not at the top: the analysis commands read meta.json and need no torch
    # The vector instruction set torch's CPU kernels dispatch to (AVX2, AVX512, ...): a seed's run repeats to the
    # last digit only on the same one, and a VM's CPU name ("AMD EPYC") does not tell them apart.
    info = {"type": device.type, "cpu": _cpu_name(), "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "cpu_count": len(os.sched_getaffinity(0)), "torch_threads": torch.get_num_threads(),
            "cuda": torch.version.cuda}
    if device.type == "cuda":
        info["gpu"] = torch.cuda.get_device_name(device)
        info["name"] = info["gpu"]
    else:
        info["gpu"] = None
        info["name"] = f"CPU: {info['cpu']} ({info['torch_threads']} threads)"
    return info


def _atomic_write_json(data: dict, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
    os.replace(tmp, path)


def read(run_dir: Path) -> dict | None:
    """A run's metadata, or None when it has none (or an unreadable one)."""
    try:
        return json.loads((Path(run_dir) / META_NAME).read_text())
    except (OSError, ValueError):
        return None


class RunMeta:
    """Writes ``meta.json`` at a session's start and updates it when the session ends."""

    def __init__(self, run_dir: Path, cfg: DictConfig, device: torch.device, start_frame: int,
                 variant: list[str] | None = None):
        self.path = Path(run_dir) / META_NAME
        previous = read(run_dir) or {}
        self.session = {
            "started_at": _now(), "ended_at": None, "status": "running",
            "start_frame": start_frame, "end_frame": None,
            "host": socket.gethostname(), "device": device_info(device), "git": git_state(),
            "command": [sys.executable, *sys.argv], "slurm_job_id": os.environ.get("SLURM_JOB_ID"),
        }
        sessions = previous.get("sessions", [])
        # A resume restarts from the snapshot: sessions that had got past it are kept, as history.
        self.data = {
            "task": cfg.task.name, "agent": cfg.agent.name, "obs": cfg.obs.type, "seed": int(cfg.seed),
            "variant": list(variant or []),   # overrides that make this run differ from the defaults
            "started_at": previous.get("started_at", self.session["started_at"]),
            "ended_at": None, "status": "running", "frame": start_frame,
            "host": self.session["host"], "device": self.session["device"], "git": self.session["git"],
            "packages": package_versions(),
            "config": OmegaConf.to_container(cfg, resolve=True),
            "sessions": [*sessions, self.session],
        }
        _atomic_write_json(self.data, self.path)

    def finish(self, frame: int, status: str) -> None:
        """Record the end of this session (``finished``, ``failed`` or ``stopped``) at ``frame``."""
        now = _now()
        self.session.update(ended_at=now, status=status, end_frame=frame)
        self.data.update(ended_at=now, status=status, frame=frame)
        _atomic_write_json(self.data, self.path)
