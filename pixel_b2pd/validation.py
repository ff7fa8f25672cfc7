"""A run's configuration checked before anything is built: :func:`validate`.

Every problem found becomes one paragraph of a single :class:`ConfigError`
that says what to change: option types and ranges, cross-option constraints
(``replay_capacity >= batch_size``, an image large enough for the encoder,
...), keys that nothing reads (``+batchsize=8``, ``+agent.lrr=...``), schedule
strings, the simulator's Python package and the device.

Rules are tables. A run option gets an entry in :data:`RUN_OPTIONS`; an agent
option is checked by :data:`AGENT_OPTIONS` (exact name, at any depth of the
agent's yaml, e.g. ``agent.b2pd.eta``) or else by the first matching name
pattern of :data:`AGENT_PATTERNS` (``*_lr``, ``*_tau``, ``*_every``,
``*_schedule``, ...), so a new agent's options are checked as soon as they
follow the naming of the existing ones.
"""

from __future__ import annotations

import difflib
import importlib.util
import inspect
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import torch
from omegaconf import DictConfig, OmegaConf

from pixel_b2pd.agents.b2pd import DISTILLS, KL_REDUCTIONS, POLICY_ACTIONS, TARGET_NOISES, ZETA_NORMS
from pixel_b2pd.config import AGENT_META_KEYS
from pixel_b2pd.envs import simulator_packages
from pixel_b2pd.errors import ConfigError
from pixel_b2pd.utils import ADAM_IMPLS, PRECISIONS, Schedule

# Constructor arguments that make_agent passes itself.
AGENT_RUNTIME_ARGS = ("obs_shape", "action_shape", "obs_type", "device", "precision", "channels_last", "adam_impl")
# Blocks of an agent's yaml that configure a component, checked against that component's constructor.
AGENT_COMPONENTS = {"b2pd": "pixel_b2pd.agents.b2pd.B2PD"}
# Arguments of those components that the agent passes itself.
COMPONENT_RUNTIME_ARGS = ("repr_dim", "action_dim", "device", "feature_dim", "adam_impl")


@dataclass(frozen=True)
class Integer:
    min: int | None = None
    max: int | None = None
    nullable: bool = False
    words: tuple[str, ...] = ()   # strings accepted besides integers, e.g. "auto"

    def describe(self) -> str:
        text = "an integer"
        if self.min is not None and self.max is not None:
            text += f" from {self.min} to {self.max}"
        elif self.min is not None:
            text += f" >= {self.min}"
        elif self.max is not None:
            text += f" <= {self.max}"
        alternatives = [repr(w) for w in self.words] + (["null"] if self.nullable else [])
        return " or ".join([*alternatives, text])

    def accepts(self, value: Any) -> bool:
        if value is None:
            return self.nullable
        if isinstance(value, str):
            return value in self.words
        if isinstance(value, bool) or not isinstance(value, int):
            return False
        return (self.min is None or value >= self.min) and (self.max is None or value <= self.max)


@dataclass(frozen=True)
class Real:
    min: float | None = None   # inclusive
    gt: float | None = None    # exclusive lower bound
    max: float | None = None   # inclusive
    nullable: bool = False

    def describe(self) -> str:
        bounds = []
        if self.gt is not None:
            bounds.append(f"> {self.gt:g}")
        if self.min is not None:
            bounds.append(f">= {self.min:g}")
        if self.max is not None:
            bounds.append(f"<= {self.max:g}")
        text = "a number" + (f" {' and '.join(bounds)}" if bounds else "")
        return f"null or {text}" if self.nullable else text

    def accepts(self, value: Any) -> bool:
        if value is None:
            return self.nullable
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return False
        return ((self.gt is None or value > self.gt) and (self.min is None or value >= self.min)
                and (self.max is None or value <= self.max))


@dataclass(frozen=True)
class Flag:
    def describe(self) -> str:
        return "true or false"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, bool)


@dataclass(frozen=True)
class Choice:
    options: tuple[str, ...]

    def describe(self) -> str:
        return "one of " + ", ".join(self.options)

    def accepts(self, value: Any) -> bool:
        return value in self.options


@dataclass(frozen=True)
class Text:
    def describe(self) -> str:
        return "a non-empty string"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, str) and bool(value.strip())


@dataclass(frozen=True)
class ScheduleSpec:
    def describe(self) -> str:
        return "a number, 'linear(init,final,duration)' or 'step_linear(init,final1,duration1,final2,duration2)'"

    def accepts(self, value: Any) -> bool:
        if isinstance(value, bool):
            return False
        try:
            Schedule(value)
        except ValueError:
            return False
        return True


@dataclass(frozen=True)
class FrameList:
    def describe(self) -> str:
        return "a list of frames (integers >= 0), e.g. [30000,50000,100000], or []"

    def accepts(self, value: Any) -> bool:
        return value is None or isinstance(value, list) and all(Integer(min=0).accepts(v) for v in value)


@dataclass(frozen=True)
class Bounds:
    def describe(self) -> str:
        return "a pair [low, high] of numbers with low < high"

    def accepts(self, value: Any) -> bool:
        return (isinstance(value, list) and len(value) == 2 and all(Real().accepts(v) for v in value)
                and value[0] < value[1])


Rule = Integer | Real | Flag | Choice | Text | ScheduleSpec | FrameList | Bounds

# libx264 encodes only even frame sides; below this a video shows nothing useful.
MIN_VIDEO_SIZE = 16

# Top-level run options (cfgs/config.yaml). Each line: the rule, and what the option is, for the message.
RUN_OPTIONS: dict[str, tuple[Rule, str]] = {
    "seed": (Integer(min=0, max=2**32 - 1), "the seed of Python, NumPy, PyTorch and the environments"),
    "action_repeat": (Integer(min=1), "simulator steps per agent step"),
    "frame_stack": (Integer(min=1), "observations stacked into one"),
    "image_size": (Integer(min=1), "the side of the images the agent sees"),
    "render_size": (Integer(min=1), "the side of the images the environment renders"),
    "batch_size": (Integer(min=1), "transitions per update"),
    "nstep": (Integer(min=1), "steps of the n-step return"),
    "discount": (Real(gt=0, max=1), "the discount factor gamma"),
    "num_seed_frames": (Integer(min=0), "frames collected before the first update"),
    "num_train_frames": (Integer(min=0), "the run's budget in environment frames"),
    "replay_capacity": (Integer(min=2), "agent steps kept in replay"),
    "max_episode_frames": (Integer(min=1, nullable=True), "a shorter episode time limit, in frames"),
    "eval_every_frames": (Integer(min=1), "frames between evaluations"),
    "num_eval_episodes": (Integer(min=1), "episodes per evaluation"),
    "snapshot_every_frames": (Integer(min=1), "frames between snapshots"),
    "save_video": (Flag(), "whether evaluations write a video"),
    "video_dir": (Text(), "where videos are written"),
    "video_size": (Integer(min=1), "the side of video frames"),
    "use_tb": (Flag(), "whether TensorBoard events are written"),
    "progress_bar": (Flag(), "whether a progress bar is shown"),
    "on_nonfinite": (Choice(("stop", "skip")), "what a NaN/inf loss or parameter does"),
    "torch_threads": (Integer(min=1, words=("auto",)), "PyTorch's CPU threads"),
    "precision": (Choice(("auto", *PRECISIONS)), "the autocast precision of convolutions and linear layers"),
    "channels_last": (Flag(), "whether convolutions use the NHWC memory layout"),
    "adam_impl": (Choice(ADAM_IMPLS), "the implementation of Adam"),
    "q_bias": (Flag(), "whether evaluations measure the critic's bias"),
    "q_bias_tail_weight": (Real(gt=0, max=1), "the largest weight of a truncated episode's unseen return"),
    "trajectory_checkpoints": (FrameList(), "the frames at which the exploring policy's trajectories are recorded"),
    "trajectory_episodes": (Integer(min=1), "episodes recorded at each trajectory checkpoint"),
    "trajectory_policy": (Choice(("explore", "eval")), "the policy of the recorded trajectories"),
}

# Agent options by exact name, at any depth of the agent's yaml (B2PD's sit under ``agent.b2pd``).
AGENT_OPTIONS: dict[str, tuple[Rule, str]] = {
    "num_candidates": (Integer(min=1), "H, the behaviour-prior candidates decoded per state"),
    "xi": (Real(min=0), "the weight of the Q-guided prior term"),
    "eta": (Real(min=0), "the distillation strength"),
    "kl_weight": (Real(min=0), "the CVAE's KL weight"),
    "zeta_eps": (Real(gt=0), "the constant c of the distillation weight"),
    "latent_clip": (Real(gt=0, nullable=True), "the clip of the prior's latents"),
    "anchor_std": (Real(gt=0), "the std of the Gaussian put on the anchor (distill=rkl)"),
    "anchor_eps": (Real(gt=0, max=0.5), "the margin that keeps anchors inside (-1, 1)"),
    "distill": (Choice(DISTILLS), "B2PD's distillation reading"),
    "kl_reduction": (Choice(KL_REDUCTIONS), "how the prior's KL reduces over latent dimensions"),
    "zeta_norm": (Choice(ZETA_NORMS), "what zeta's advantage is normalised over"),
    "policy_action": (Choice(POLICY_ACTIONS), "the policy action zeta compares the anchor with"),
    "target_noise": (Choice(TARGET_NOISES), "the TD target's action noise"),
    "learn_temperature": (Flag(), "whether SAC's temperature is tuned"),
    "prior_state_noise": (Real(min=0), "the noisy-prior study's state noise"),
    "prior_action_noise": (Real(min=0), "the noisy-prior study's action noise"),
    "init_temperature": (Real(gt=0), "the initial entropy temperature"),
    "log_std_bounds": (Bounds(), "the range of the policy's log standard deviation"),
}

# Agent options by name pattern, first match wins.
AGENT_PATTERNS: list[tuple[str, Rule, str]] = [
    (r"(^|_)lr$", Real(gt=0, nullable=True), "a learning rate"),
    (r"(^|_)tau$", Real(gt=0, max=1, nullable=True), "an exponential-moving-average rate"),
    (r"_dim$", Integer(min=1, nullable=True), "a layer width"),
    (r"_every(_steps)?$", Integer(min=1), "a period in agent steps or updates"),
    (r"^num_\w+_steps$", Integer(min=0), "a number of agent steps"),
    (r"_schedule$", ScheduleSpec(), "a schedule over agent steps"),
    (r"(^|_)(clip|std)$", Real(min=0), "a standard deviation or its clip"),
]


def validate(cfg: DictConfig, overrides: Sequence[str] | None = None) -> None:
    """Raise one :class:`ConfigError` listing every problem of ``cfg``; return quietly when there is none.

    ``overrides`` are the command-line overrides (by default Hydra's, when it
    is running); keys they add with ``+`` that nothing reads are reported.
    """
    if overrides is None:
        overrides = _hydra_overrides()
    try:
        values = cast(dict, OmegaConf.to_container(cfg, resolve=True))   # a DictConfig's container is a dict
    except Exception as error:  # an interpolation or resolver that fails, e.g. ${tuned:KEY} without a default
        raise ConfigError(f"The configuration cannot be resolved: {error}") from None
    problems = [
        *_added_key_problems(values, overrides),
        *_agent_key_problems(values.get("agent", {})),
        *_run_option_problems(values),
        *_agent_option_problems(values.get("agent", {})),
        *_cross_option_problems(values),
        *_simulator_problems(values.get("task", {})),
        *_device_problems(values.get("device", "auto")),
        *_resume_problems(values.get("resume")),
    ]
    if problems:
        header = "Invalid configuration; nothing was started." if len(problems) == 1 else \
            f"Invalid configuration ({len(problems)} problems); nothing was started."
        raise ConfigError("\n\n".join([header, *problems]))


# ---------------------------------------------------------------------- keys
def _hydra_overrides() -> list[str]:
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return []
    return list(HydraConfig.get().overrides.task)


def _closest(name: str, candidates: Iterable[str]) -> str | None:
    matches = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return matches[0] if matches else None


def missing_key_message(overrides: Sequence[str]) -> str | None:
    """The message for a ``key=value`` override of a key the configuration lacks, naming the closest keys.

    Hydra itself only says "Key '...' is not in struct". This composes the
    configuration (a sweep's first values), and None means every key exists
    or the overrides fail for another reason, which Hydra then reports.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import ConfigCompositionException, OverrideParseException

    from pixel_b2pd.config import CONFIG_DIR

    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
    except OverrideParseException:
        return None
    single = [f"{o.get_key_element()}={next(iter(o.sweep_string_iterator()))}" if o.is_sweep_override()
              else cast(str, o.input_line)   # set for every override the parser read
              for o in parsed if not o.key_or_group.startswith("hydra")]
    with initialize_config_dir(str(CONFIG_DIR), version_base="1.3"):
        try:
            compose("config", overrides=single)
            return None
        except ConfigCompositionException as error:
            found = re.search(r"Could not override '([^']+)'", str(error))
            if not found or "not in struct" not in str(error.__cause__ or error):
                return None
            key = found.group(1)
        try:
            values = OmegaConf.to_container(compose("config", overrides=[o for o in single
                                                                         if o.split("=", 1)[0] != key]))
        except Exception:
            return None
    paths = list(_key_paths(values))
    leaf = key.rsplit(".", 1)[-1]
    suggestions = [path for path in paths if path.rsplit(".", 1)[-1] == leaf] or \
        difflib.get_close_matches(key, paths, n=2, cutoff=0.8)
    value = next(o for o in single if o.split("=", 1)[0] == key).split("=", 1)[1]
    return (f"Unknown option {key}={value}: the configuration has no key {key!r}."
            + (f" Did you mean {' or '.join(f'{path}={value}' for path in suggestions)}?" if suggestions else
               " The options are in cfgs/config.yaml and the task, agent and obs yaml files.")
            + f" (+{key}=... would add a key that nothing reads.)")


def _key_paths(values: Any, prefix: str = "") -> Iterable[str]:
    """Every dotted key path of a nested dict."""
    if isinstance(values, dict):
        for name, value in values.items():
            path = f"{prefix}.{name}" if prefix else str(name)
            yield path
            yield from _key_paths(value, path)


def _agent_parameters(target: str) -> set[str] | None:
    """Keyword arguments the agent's ``_target_`` accepts, following ``**kwargs`` up its classes; None if open-ended."""
    from hydra.utils import get_object

    obj = get_object(target)
    if not inspect.isclass(obj):
        params = inspect.signature(obj).parameters.values()
        if any(p.kind is p.VAR_KEYWORD for p in params):
            return None
        return {p.name for p in params}
    accepted: set[str] = set()
    for cls in obj.__mro__:
        if "__init__" not in vars(cls):
            continue
        params = inspect.signature(vars(cls)["__init__"]).parameters.values()
        accepted |= {p.name for p in params if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)} - {"self"}
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            return accepted
    return None


def _unknown_keys(options: dict, accepted: set[str], where: str, owner: str, reserved: Iterable[str]) -> list[str]:
    reserved = set(reserved)
    problems = []
    for key in options:
        if key == "_target_" or key in AGENT_META_KEYS:
            continue
        if key in reserved:
            problems.append(f"{where}.{key} is set by the trainer, not by the configuration: remove it.")
        elif key not in accepted:
            suggestion = _closest(key, accepted - reserved)
            problems.append(
                f"{where}.{key} is not an option of {owner}."
                + (f" Did you mean {where}.{suggestion}?" if suggestion else "")
                + f" Its options: {', '.join(sorted(accepted - reserved))}."
            )
    return problems


def _agent_key_problems(agent: dict) -> list[str]:
    target = agent.get("_target_")
    if not target:
        return [f"agent {agent.get('name', '?')!r} has no _target_: its yaml in cfgs/agent/ must name the class "
                "to build (e.g. _target_: pixel_b2pd.agents.drqv2.DrQV2Agent)."]
    try:
        accepted = _agent_parameters(target)
    except Exception as error:
        return [f"agent._target_={target!r} cannot be imported ({type(error).__name__}: {error}). Check the "
                f"_target_ line of cfgs/agent/{agent.get('name', '<agent>')}.yaml."]
    if accepted is None:
        return []
    problems = _unknown_keys(agent, accepted, "agent", f"agent {agent.get('name')!r} ({target} does not take it)",
                             AGENT_RUNTIME_ARGS)
    for block, component in AGENT_COMPONENTS.items():
        if isinstance(agent.get(block), dict) and block in accepted:
            problems += _unknown_keys(agent[block], _agent_parameters(component) or set(), f"agent.{block}",
                                      f"{component} (agent.{block})", COMPONENT_RUNTIME_ARGS)
    return problems


def _added_key_problems(values: dict, overrides: Sequence[str]) -> list[str]:
    """``+key=value`` overrides that add a key nothing reads (Hydra itself rejects ``key=value`` for unknown keys)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    problems = []
    for override in OverridesParser.create().parse_overrides(list(overrides)):
        if not override.is_add() or override.package is not None:
            continue
        path = override.key_or_group.split(".")
        if path[0] == "agent" and (len(path) == 2 or len(path) == 3 and path[1] in AGENT_COMPONENTS):
            continue   # checked against the constructor by _agent_key_problems
        parent = values
        for part in path[:-1]:
            parent = parent.get(part, {}) if isinstance(parent, dict) else {}
        if isinstance(parent.get(path[-1]), dict):
            continue   # a config group added with +group=option
        siblings = [k for k in parent if k != path[-1]] if isinstance(parent, dict) else []
        suggestion = _closest(path[-1], siblings)
        prefix = ".".join(path[:-1])
        where = f"{prefix}.{suggestion}" if prefix and suggestion else suggestion
        text = cast(str, override.input_line)   # set for every override the parser read
        problems.append(
            f"Unknown option {text}: there is no key {override.key_or_group!r}, so '+' added one that nothing "
            "reads." + (f" Did you mean {where}? Set it without '+': {where}={text.split('=', 1)[1]}."
                        if suggestion
                        else " The options are in cfgs/config.yaml and the task, agent and obs yaml files.")
        )
    return problems


# ---------------------------------------------------------------------- values
def _problem(key: str, value: Any, rule: Rule, meaning: str) -> str | None:
    if rule.accepts(value):
        return None
    shown = "null" if value is None else repr(value) if isinstance(value, str) else value
    return (f"{key}={shown} is not valid: {key} ({meaning}) must be {rule.describe()}. "
            f"Set it on the command line (e.g. {key}=...) or in the yaml file that sets it.")


def _run_option_problems(values: dict) -> list[str]:
    return [p for key, (rule, meaning) in RUN_OPTIONS.items() if key in values
            if (p := _problem(key, values[key], rule, meaning))]


def _agent_rule(name: str) -> tuple[Rule, str] | None:
    if name in AGENT_OPTIONS:
        return AGENT_OPTIONS[name]
    for pattern, rule, meaning in AGENT_PATTERNS:
        if re.search(pattern, name):
            return rule, meaning
    return None


def _agent_option_problems(options: dict, prefix: str = "agent") -> list[str]:
    problems = []
    for name, value in options.items():
        if name in AGENT_META_KEYS or name == "_target_":
            continue
        if isinstance(value, dict):
            problems += _agent_option_problems(value, f"{prefix}.{name}")
        elif (found := _agent_rule(name)) and (p := _problem(f"{prefix}.{name}", value, *found)):
            problems.append(p)
    return problems


def _ints(values: dict, *keys: str) -> bool:
    return all(isinstance(values.get(k), int) and not isinstance(values.get(k), bool) for k in keys)


def _cross_option_problems(values: dict) -> list[str]:
    problems = []
    if _ints(values, "replay_capacity", "batch_size") and values["replay_capacity"] < values["batch_size"]:
        problems.append(
            f"replay_capacity={values['replay_capacity']} is smaller than batch_size={values['batch_size']}: "
            f"the replay must hold at least one batch. Raise replay_capacity (e.g. "
            f"replay_capacity={max(100 * values['batch_size'], 1000)}) or lower batch_size."
        )
    if _ints(values, "num_seed_frames", "action_repeat") and values["num_seed_frames"] < values["action_repeat"]:
        problems.append(
            f"num_seed_frames={values['num_seed_frames']} is less than one agent step "
            f"(action_repeat={values['action_repeat']} frames): the first update would find an empty replay. "
            f"Use num_seed_frames >= {values['action_repeat']}."
        )
    if _ints(values, "max_episode_frames", "action_repeat") and values["max_episode_frames"] < values["action_repeat"]:
        problems.append(
            f"max_episode_frames={values['max_episode_frames']} is shorter than one agent step "
            f"(action_repeat={values['action_repeat']}); use max_episode_frames >= {values['action_repeat']} or null."
        )
    if _ints(values, "video_size") and values.get("save_video") and (
            values["video_size"] % 2 or values["video_size"] < MIN_VIDEO_SIZE):
        problems.append(
            f"video_size={values['video_size']} cannot be encoded: the mp4 encoder (libx264) needs an even frame "
            f"side, and below {MIN_VIDEO_SIZE} pixels a video shows nothing. Use an even video_size >= "
            f"{MIN_VIDEO_SIZE} (e.g. "
            f"video_size={max(MIN_VIDEO_SIZE, values['video_size'] + values['video_size'] % 2)}).")
    if values.get("trajectory_checkpoints") and values.get("obs", {}).get("type") != "state":
        problems.append(
            "trajectory_checkpoints records the states visited, which are the observations only with obs=state: "
            "run the toy figure's agents with obs=state, or set trajectory_checkpoints=[].")
    problems += _augmentation_problems(values)
    if values.get("obs", {}).get("type") == "pixels" and _ints(values, "image_size", "render_size", "frame_stack"):
        if values["render_size"] < values["image_size"]:
            problems.append(
                f"render_size={values['render_size']} is smaller than image_size={values['image_size']}: the agent "
                "crops its images from the rendered frame. Use render_size >= image_size (or leave it unset)."
            )
        problems += _encoder_problems(values["image_size"], 3 * values["frame_stack"])
    return problems


def _augmentation_problems(values: dict) -> list[str]:
    """The agent's augmentation built as the agent builds it (rendered frames to image_size), to name its errors.

    With obs=state nothing is augmented, but a misspelt name is still reported.
    """
    from pixel_b2pd.augment import make_augmentation

    spec = values.get("agent", {}).get("augmentation")
    if spec is None or not _ints(values, "render_size", "image_size"):
        return []
    pixels = values.get("obs", {}).get("type") == "pixels"
    try:
        make_augmentation(spec, "pixels", values["render_size"] if pixels else None,
                          values["image_size"] if pixels else None)
    except ValueError as error:
        return [f"agent.augmentation={spec!r}: {error}"]
    return []


def _encoder_problems(image_size: int, channels: int) -> list[str]:
    """The pixel encoder built on a blank image of this size, so that the check follows the encoder's definition."""
    from pixel_b2pd.nets import make_encoder

    def fits(size: int) -> bool:
        try:
            make_encoder("pixels", (channels, size, size))
        except RuntimeError:
            return False
        return True

    if image_size < 1 or fits(image_size):
        return []
    smallest = next((size for size in range(image_size + 1, 257) if fits(size)), None)
    return [f"image_size={image_size} is too small for the pixel encoder, whose convolutions leave no pixel "
            f"of a {image_size}x{image_size} image. Use image_size >= {smallest} (DrQ-v2 uses 84)."]


def _simulator_problems(task: dict) -> list[str]:
    suite, packages = task.get("suite"), simulator_packages()
    if suite not in packages:
        return [f"Task {task.get('name')!r} names the simulator suite {suite!r}, which pixel_b2pd does not know "
                f"(known: {', '.join(packages)}). Fix `suite:` in its yaml under cfgs/task/."]
    modules, package = packages[suite]
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        return [f"Task {task.get('name')!r} runs on the {suite} simulator, which needs the Python package "
                f"{package} (module {', '.join(missing)} is not installed). Install it with "
                f"`pip install \"{package}\"`, or pick a task of another simulator."]
    return []


def _device_problems(device: Any) -> list[str]:
    if device == "auto":
        return []
    try:
        parsed = torch.device(device)
    except (RuntimeError, TypeError):
        return [f"device={device!r} is not a PyTorch device. Use device=auto (a GPU when there is one), "
                "device=cpu, device=cuda or device=cuda:N."]
    if parsed.type == "cpu":
        return []
    if parsed.type == "cuda":
        if not torch.cuda.is_available():
            return [f"device={device} was asked for, but this PyTorch ({torch.__version__}) sees no CUDA GPU. "
                    "Use device=cpu or device=auto, or install PyTorch's CUDA build and check that nvidia-smi "
                    "lists a GPU (see the README's quick start)."]
        count = torch.cuda.device_count()
        if parsed.index is not None and parsed.index >= count:
            return [f"device={device} does not exist: this machine has {count} CUDA GPU(s), "
                    f"cuda:0 to cuda:{count - 1}. Pick one of them or use device=cuda."]
        return []
    if parsed.type == "mps" and torch.backends.mps.is_available():
        return []
    return [f"device={device} is not available here. Use device=auto, device=cpu or device=cuda."]


def _resume_problems(resume: Any) -> list[str]:
    if resume is None or resume == "auto" or (isinstance(resume, str) and resume.strip()):
        return []
    return [f"resume={resume!r} is not valid: resume must be null (a new run), auto (continue this run "
            "directory's snapshot if it has one) or the path of a run directory to continue."]
