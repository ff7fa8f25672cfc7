"""What a run learns from the Hydra launcher that started it: its variant and its share of the CPU.

Under ``hydra/launcher=joblib`` several runs share one machine, and each
PyTorch process would otherwise start one thread per core: ``torch_threads:
auto`` gives each job ``cores // n_jobs`` threads instead. Under the submitit
launchers a job gets ``cpus_per_task`` threads when that is set.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import cast

import torch
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig, OmegaConf


def available_cores() -> int:
    return len(os.sched_getaffinity(0))


def launcher_config() -> dict | None:
    """``hydra.launcher`` of the current job, or None outside a Hydra job."""
    if not HydraConfig.initialized():
        return None
    return cast(dict, OmegaConf.to_container(HydraConfig.get().launcher, resolve=True))   # a DictConfig's: a dict


def override_key(override: str) -> str:
    """The key a command-line override sets: ``agent.lr`` for ``agent.lr=1``, ``+agent.lr=1`` or ``~agent.lr``."""
    return override.split("=", 1)[0].lstrip("+~")


def sweep_variant(*, _root_: DictConfig) -> str:
    """``,option=value`` for each option this job's sweep varies, outside the excluded keys; else nothing.

    Only swept options can make two jobs of one sweep collide in one folder, so
    options set to one value for the whole sweep stay out of the folder name.
    The sweep's own overrides are in the ``multirun.yaml`` Hydra writes to the
    sweep folder before it launches any job.
    """
    hydra_cfg = _root_.hydra
    try:
        sweep_overrides = OmegaConf.load(Path(hydra_cfg.sweep.dir) / "multirun.yaml").hydra.overrides.task
    except FileNotFoundError:
        return ""
    swept = {override_key(str(o.input_line)) for o in OverridesParser.create().parse_overrides(list(sweep_overrides))
             if o.is_sweep_override()}
    excluded = set(hydra_cfg.job.config.override_dirname.exclude_keys)
    return "".join(f",{override}" for override in hydra_cfg.overrides.task
                   if override_key(override) in swept - excluded)


def job_variant() -> list[str]:
    """The job's command-line overrides that change the experiment, e.g. ``["agent.b2pd.xi=0"]``.

    Those are the overrides Hydra's ``override_dirname`` keeps: the keys in
    ``hydra.job.config.override_dirname.exclude_keys`` (cfgs/config.yaml:
    task, agent, obs, seed and settings that do not change learning) are
    left out, as they are from the sweep's directory names.
    """
    if not HydraConfig.initialized():
        return []
    hydra_cfg = HydraConfig.get()
    excluded = set(hydra_cfg.job.config.override_dirname.exclude_keys)
    return [override for override in hydra_cfg.overrides.task if override_key(override) not in excluded]


def torch_threads_for(setting: int | str, launcher: dict | None, cores: int) -> int | None:
    """The number of threads a job should use, or None to keep PyTorch's default."""
    if setting != "auto":
        threads = int(setting)
        if threads < 1:
            raise ValueError(f"torch_threads={setting} must be a positive integer or 'auto'.")
        return threads
    if not launcher:
        return None
    target = str(launcher.get("_target_", ""))
    if target.endswith("JoblibLauncher"):
        n_jobs = int(launcher.get("n_jobs", -1))
        # joblib's convention: -1 = every core, -2 = all but one, ...
        concurrent = cores + 1 + n_jobs if n_jobs < 0 else n_jobs
        return max(1, cores // max(1, concurrent))
    if "submitit" in target and launcher.get("cpus_per_task"):
        return int(launcher["cpus_per_task"])
    return None


def configure_torch_threads(setting: int | str) -> int:
    """Apply ``torch_threads`` (see :func:`torch_threads_for`) and return the thread count in force."""
    threads = torch_threads_for(setting, launcher_config(), available_cores())
    if threads is not None:
        torch.set_num_threads(threads)
    return torch.get_num_threads()
