"""Configuration glue: the ``tuned`` and ``run_dir`` resolvers, DMC tasks without a yaml file, and the agent factory.

:func:`with_resumed_options` puts a resumed run's own options back on the command line.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import hydra
import torch
import yaml
from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from pixel_b2pd import options
from pixel_b2pd.errors import ConfigError
from pixel_b2pd.files import atomic_write
from pixel_b2pd.launch import override_key, sweep_variant

if TYPE_CHECKING:
    from pixel_b2pd.agents.base import ActorCriticAgent

CONFIG_DIR = Path(__file__).resolve().parent.parent / "cfgs"
# The command line of a run, kept in its directory so that a plain resume=<run dir> repeats it.
OPTIONS_NAME = "options.yaml"

# DrQ-v2's difficulty of each DMC task (its paper's Table 1 and cfgs/task/*.yaml);
# a DMC task listed in neither set is "medium".
EASY_TASKS = {
    "cartpole_balance", "cartpole_balance_sparse", "cartpole_swingup", "cup_catch", "ball_in_cup_catch",
    "finger_spin", "hopper_stand", "pendulum_swingup", "walker_stand", "walker_walk",
}
HARD_TASKS = {"humanoid_stand", "humanoid_walk", "humanoid_run"}

# RAD's action repeat by domain (Laskin et al. 2020, appendix table of DMC settings: 8 cartpole, 2 finger
# and walker, 4 otherwise, which is rad.yaml's default), for DMC tasks without a yaml of their own.
RAD_ACTION_REPEAT = {"cartpole": 8, "finger": 2, "walker": 2}


def _lookup(root: DictConfig, path: str) -> Any:
    return OmegaConf.select(root, path, default=None, throw_on_missing=False)


def tuned_path(key: str, root: DictConfig) -> str | None:
    """Where ``${tuned:KEY}`` finds its value for this task, agent and observation type; None if nowhere.

    First match wins:
      1. ``task.tuned.<obs type>.<agent backbone>.<key>``  (a reference's per-task setting)
      2. ``agent.run_defaults_<obs type>.<key>``           (the agent's setting for this observation type)
      3. ``obs.run_defaults.<key>``                        (the observation type's convention)
      4. ``agent.run_defaults.<key>``                      (the agent's reference default)
      5. ``task.<key>``                                    (the task's own setting, e.g. its frame budget)
    """
    obs_type = _lookup(root, "obs.type")
    backbone = _lookup(root, "agent.backbone")
    for path in (
        f"task.tuned.{obs_type}.{backbone}.{key}",
        f"agent.run_defaults_{obs_type}.{key}",
        f"obs.run_defaults.{key}",
        f"agent.run_defaults.{key}",
        f"task.{key}",
    ):
        if OmegaConf.select(root, path, default="__missing__", throw_on_missing=False) != "__missing__":
            return path
    return None


def tuned(key: str, *, _root_: DictConfig) -> Any:
    """The reference's value of a run setting for this task, agent and observation type (:func:`tuned_path`)."""
    path = tuned_path(key, _root_)
    if path is None:
        raise KeyError(
            f"No default for {key!r}: set {key}=... on the command line or add it to the agent's run_defaults."
        )
    return OmegaConf.select(_root_, path)


def steps_to_frames(steps: int, *, _root_: DictConfig) -> int:
    """``steps`` agent steps in environment frames (times the run's action repeat), e.g. a seed phase."""
    return int(steps) * int(_root_.action_repeat)


def run_dir(default: str, *, _root_: DictConfig) -> str:
    """Hydra's run directory: the run being resumed, else a fresh one (``resume=auto`` keeps the default)."""
    resume = _lookup(_root_, "resume")
    return str(resume) if resume and resume != "auto" else default


# Values of resume= (and of a path option) that name no directory.
NO_DIRECTORY = (None, "", "auto", "null", "None")


def _last_value(arguments: list[str], key: str) -> str | None:
    """The value of the last ``key=value`` of ``arguments`` (``+key=`` and ``++key=`` included), or None."""
    values = [arg.split("=", 1)[1] for arg in arguments if override_key(arg) == key and "=" in arg]
    return values[-1] if values else None


def store_options(run_dir: Path, overrides: list[str]) -> None:
    """Record the command line of an accepted run in ``<run dir>/options.yaml``, for :func:`with_resumed_options`."""
    atomic_write(run_dir / OPTIONS_NAME, lambda f: yaml.safe_dump([str(o) for o in overrides], f), mode="w")


def with_resumed_options(arguments: list[str]) -> list[str]:
    """The command line, preceded by the options of the run that its ``resume=<run dir>`` continues.

    A resumed run is the same experiment, so the options it was started with
    (``<run dir>/options.yaml``, which the trainer writes once it has accepted
    a run, and so never holds a refused command) apply again, and
    ``python train.py resume=<run dir>`` alone continues it; an option on the
    command line (e.g. a larger ``num_train_frames``) takes precedence. A run
    written before options.yaml existed is read from Hydra's
    ``.hydra/overrides.yaml``. A ``resume=`` that names no run directory is
    refused here, before Hydra creates anything at that path.
    """
    resume = _last_value(arguments, "resume")
    if resume in NO_DIRECTORY:
        return list(arguments)
    run = Path(str(resume)).expanduser()
    _check_resumable(run)
    stored = run / OPTIONS_NAME
    if not stored.is_file():
        stored = run / ".hydra" / "overrides.yaml"
    if not stored.is_file():
        return list(arguments)
    try:
        previous = OmegaConf.to_container(OmegaConf.load(stored))
    except (OSError, ValueError, yaml.YAMLError) as error:
        previous = None
        print(f"{stored} is unreadable ({error}); resuming with the command line's options only.", file=sys.stderr)
    if not isinstance(previous, list):
        return list(arguments)
    given = {override_key(arg) for arg in arguments if "=" in arg}
    restored = [str(arg) for arg in previous if "=" in str(arg) and override_key(str(arg)) not in given]
    return restored + list(arguments)


def check_run_dir_writable(arguments: list[str]) -> None:
    """Refuse a run directory that cannot be created or written, before Hydra tries (its failure is a traceback).

    The directory is ``hydra.run.dir=`` when given literally, else the run that ``resume=`` names, else
    the default's top folder under the current directory (``hydra.sweep.dir=`` and ``multirun`` under
    ``-m``); :func:`pixel_b2pd.snapshot.make_run_dir` creates and checks it, as the trainer does again.
    """
    from pixel_b2pd.snapshot import make_run_dir

    def literal(key: str) -> str | None:
        value = _last_value(arguments, key)
        return None if value in NO_DIRECTORY or "${" in str(value) else value

    if "-m" in arguments or "--multirun" in arguments:
        given, default = literal("hydra.sweep.dir"), "multirun"
    else:
        given, default = literal("hydra.run.dir") or literal("resume"), "runs"
    make_run_dir(Path(given).expanduser() if given else Path.cwd() / default)


def _check_resumable(run: Path) -> None:
    """Refuse a ``resume=`` path that is not a readable directory, with what was probably meant."""
    if run.is_file():
        hint = (f" It is a snapshot file: resume its run directory, resume={run.parent}." if run.name == "snapshot.pt"
                else " Give the run's directory, the one that holds snapshot.pt.")
        raise ConfigError(f"resume={run} is a file, not a run directory.{hint} Nothing was started.")
    if not run.exists():
        raise ConfigError(
            f"resume={run}: there is no such directory, so there is no run to continue (nothing was created "
            "there). Check the path (a run directory holds snapshot.pt and eval.csv), or start a new run "
            "without resume= (resume=auto continues a run directory only if it has a snapshot).")
    if not run.is_dir() or not os.access(run, os.R_OK | os.X_OK):
        raise ConfigError(f"resume={run} cannot be read (not a directory, or no permission to read it). Check "
                          "the path and its permissions; nothing was started.")


def task_difficulty(name: str) -> str:
    if name in EASY_TASKS:
        return "easy"
    if name in HARD_TASKS:
        return "hard"
    return "medium"


def register_dmc_tasks() -> None:
    """Make every DMC ``domain_task`` a valid ``task=`` choice; a yaml in cfgs/task takes precedence.

    Without dm_control installed there is nothing to register; a DMC task then
    fails validation with the package to install.
    """
    if importlib.util.find_spec("dm_control") is None:
        return
    from pixel_b2pd.envs.dmc import all_tasks

    with_yaml = {p.stem for p in (CONFIG_DIR / "task").glob("*.yaml")}
    store = ConfigStore.instance()
    for name, (domain, _) in sorted(all_tasks().items()):
        if name in with_yaml:
            continue
        node: dict[str, Any] = {"defaults": [f"/task_base/dmc_{task_difficulty(name)}@_here_", "_self_"], "name": name}
        if domain in RAD_ACTION_REPEAT:
            node["tuned"] = {"pixels": {"rad": {"action_repeat": RAD_ACTION_REPEAT[domain]}}}
        store.store(group="task", name=name, node=node)


_installed = False


def install() -> None:
    """Register resolvers and generated task configs; call before Hydra composes a config."""
    global _installed
    if _installed:
        return
    OmegaConf.register_new_resolver("tuned", tuned)
    OmegaConf.register_new_resolver("run_dir", run_dir)
    OmegaConf.register_new_resolver("sweep_variant", sweep_variant)
    OmegaConf.register_new_resolver("steps_to_frames", steps_to_frames)
    options.register()
    register_dmc_tasks()
    _installed = True


def resolve_device(device: str) -> torch.device:
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def native_bf16(device: torch.device) -> bool:
    """Whether ``device`` multiplies bfloat16 natively: a CUDA GPU with bf16 support, a CPU with AMX or AVX512-BF16."""
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    if device.type == "cpu":
        return any(getattr(torch.cpu, check, lambda: False)()
                   for check in ("_is_amx_tile_supported", "_is_avx512_bf16_supported"))
    return False


def resolve_precision(precision: str, device: torch.device) -> str:
    """``precision=auto``: bf16 where the device multiplies bfloat16 natively (:func:`native_bf16`), else fp32."""
    if precision == "auto":
        return "bf16" if native_bf16(device) else "fp32"
    return precision


def make_agent(cfg: DictConfig, obs_shape: tuple[int, ...], action_shape: tuple[int, ...],
               device: torch.device) -> ActorCriticAgent:
    """Build ``cfg.agent`` with ``hydra.utils.instantiate``, as DrQ-v2's train.py does."""
    agent_cfg = cast(dict, OmegaConf.to_container(cfg.agent, resolve=True))   # a DictConfig's container: a dict
    for key in options.AGENT_META_KEYS:
        agent_cfg.pop(key, None)
    return hydra.utils.instantiate(
        agent_cfg, obs_shape=tuple(obs_shape), action_shape=tuple(action_shape),
        obs_type=cfg.obs.type, image_size=cfg.image_size, device=str(device), _convert_="all",
        precision=resolve_precision(cfg.precision, device), channels_last=cfg.channels_last, adam_impl=cfg.adam_impl,
    )
