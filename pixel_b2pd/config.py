"""Configuration glue: the ``tuned`` and ``run_dir`` resolvers, DMC tasks without a yaml file, and the agent factory.

:func:`with_resumed_options` puts a resumed run's own options back on the command line.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from typing import Any

import hydra
import torch
import yaml
from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from pixel_b2pd.launch import override_key, sweep_variant

CONFIG_DIR = Path(__file__).resolve().parent.parent / "cfgs"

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

# Keys of an agent's yaml that describe it rather than being constructor arguments.
AGENT_META_KEYS = ("name", "backbone", "run_defaults", "run_defaults_pixels", "run_defaults_state")


def _lookup(root: DictConfig, path: str) -> Any:
    return OmegaConf.select(root, path, default=None, throw_on_missing=False)


def tuned(key: str, *, _root_: DictConfig) -> Any:
    """The reference's value of a run setting for this task, agent and observation type.

    First match wins:
      1. ``task.tuned.<obs type>.<agent backbone>.<key>``  (a reference's per-task setting)
      2. ``agent.run_defaults_<obs type>.<key>``           (the agent's setting for this observation type)
      3. ``obs.run_defaults.<key>``                        (the observation type's convention)
      4. ``agent.run_defaults.<key>``                      (the agent's reference default)
      5. ``task.<key>``                                    (the task's own setting, e.g. its frame budget)
    """
    obs_type = _lookup(_root_, "obs.type")
    backbone = _lookup(_root_, "agent.backbone")
    for path in (
        f"task.tuned.{obs_type}.{backbone}.{key}",
        f"agent.run_defaults_{obs_type}.{key}",
        f"obs.run_defaults.{key}",
        f"agent.run_defaults.{key}",
        f"task.{key}",
    ):
        node = OmegaConf.select(_root_, path, default="__missing__", throw_on_missing=False)
        if node != "__missing__":
            return node
    raise KeyError(
        f"No default for {key!r}: set {key}=... on the command line or add it to the agent's run_defaults."
    )


def steps_to_frames(steps: int, *, _root_: DictConfig) -> int:
    """``steps`` agent steps in environment frames (times the run's action repeat), e.g. a seed phase."""
    return int(steps) * int(_root_.action_repeat)


def run_dir(default: str, *, _root_: DictConfig) -> str:
    """Hydra's run directory: the run being resumed, else a fresh one (``resume=auto`` keeps the default)."""
    resume = _lookup(_root_, "resume")
    return str(resume) if resume and resume != "auto" else default


def with_resumed_options(arguments: list[str]) -> list[str]:
    """The command line, preceded by the options of the run that its ``resume=<run dir>`` continues.

    A resumed run is the same experiment, so the options it was started with
    (Hydra's ``.hydra/overrides.yaml`` in the run's directory, which each resume
    rewrites) apply again, and ``python train.py resume=<run dir>`` alone
    continues it; an option on the command line (e.g. a larger
    ``num_train_frames``) takes precedence. Without such a file the command
    line is returned as it is, and the run's own checks say what is missing.
    """
    resumes = [arg.split("=", 1)[1] for arg in arguments if override_key(arg) == "resume" and "=" in arg]
    if not resumes or resumes[-1] in ("", "auto", "null", "None"):
        return list(arguments)
    stored = Path(resumes[-1]).expanduser() / ".hydra" / "overrides.yaml"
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
        node = {"defaults": [f"/task_base/dmc_{task_difficulty(name)}@_here_", "_self_"], "name": name}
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
               device: torch.device):
    """Build ``cfg.agent`` with ``hydra.utils.instantiate``, as DrQ-v2's train.py does."""
    agent_cfg = OmegaConf.to_container(cfg.agent, resolve=True)
    for key in AGENT_META_KEYS:
        agent_cfg.pop(key, None)
    return hydra.utils.instantiate(
        agent_cfg, obs_shape=tuple(obs_shape), action_shape=tuple(action_shape),
        obs_type=cfg.obs.type, image_size=cfg.image_size, device=str(device), _convert_="all",
        precision=resolve_precision(cfg.precision, device), channels_last=cfg.channels_last, adam_impl=cfg.adam_impl,
    )
