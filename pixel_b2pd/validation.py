"""A run's configuration checked before anything is built: :func:`validate`, and :func:`override_message`.

Every problem found becomes one paragraph of a single :class:`ConfigError`
that says what to change. The options and their ranges are declared in
:mod:`pixel_b2pd.options`: Hydra refuses a wrongly typed value or a key
that is not declared as it composes (:func:`override_message` then says
which option was meant, with its range), and :func:`validate` checks each
declared range, keys added with ``+`` that nothing declares, and what needs
several options or the outside world (``replay_capacity >= batch_size``, an
image large enough for the encoder, the simulator's Python package, the
device).
"""

from __future__ import annotations

import difflib
import importlib.util
import re
from collections.abc import Iterable, Sequence
from dataclasses import fields, is_dataclass
from typing import Any, cast

import torch
from omegaconf import DictConfig, OmegaConf

from pixel_b2pd.envs import simulator_packages
from pixel_b2pd.errors import ConfigError
from pixel_b2pd.options import Rule, declared

# libx264 encodes only even frame sides; below this a video shows nothing useful.
MIN_VIDEO_SIZE = 16
NOTHING_STARTED = "Nothing was started."


def validate(cfg: DictConfig, overrides: Sequence[str] | None = None) -> None:
    """Raise one :class:`ConfigError` listing every problem of ``cfg``; return quietly when there is none.

    ``overrides`` are the command-line overrides (by default Hydra's, when it
    is running), quoted in the message about a key they added with ``+``.
    """
    if overrides is None:
        overrides = _hydra_overrides()
    try:
        values = cast(dict, OmegaConf.to_container(cfg, resolve=True))   # a DictConfig's container is a dict
    except Exception as error:  # an interpolation or resolver that fails, e.g. ${tuned:KEY} without a default
        raise ConfigError(f"The configuration cannot be resolved: {error}") from None
    problems = [
        *_undeclared_key_problems(cfg, values, overrides),
        *_range_problems(cfg, values),
        *_cross_option_problems(values),
        *_simulator_problems(values.get("task", {})),
        *_device_problems(values.get("device", "auto")),
        *_resume_problems(values.get("resume")),
    ]
    if problems:
        header = "Invalid configuration; nothing was started." if len(problems) == 1 else \
            f"Invalid configuration ({len(problems)} problems); nothing was started."
        raise ConfigError("\n\n".join([header, *problems]))


def _hydra_overrides() -> list[str]:
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return []
    return list(HydraConfig.get().overrides.task)


def _closest(name: str, candidates: Iterable[str]) -> str | None:
    matches = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return matches[0] if matches else None


def _shown(value: Any) -> str:
    return "null" if value is None else repr(value) if isinstance(value, str) else str(value)


def _meaning(doc: str) -> str:
    """A declaration's meaning up to its first ';' outside parentheses (what follows qualifies it), for a message."""
    depth = 0
    for index, char in enumerate(doc):
        depth += {"(": 1, ")": -1}.get(char, 0)
        if char == ";" and depth == 0:
            return doc[:index]
    return doc


def _not_valid(key: str, value: Any, rule: Rule, doc: str) -> str:
    """The sentence that says what a value of a declared option must be."""
    return f"{key}={_shown(value)} is not valid: {key} ({_meaning(doc)}) must be {rule.describe()}."


def _problem(key: str, value: Any, rule: Rule, doc: str) -> str | None:
    if rule.accepts(value):
        return None
    return (f"{_not_valid(key, value, rule, doc)} "
            f"Set it on the command line (e.g. {key}=...) or in the yaml file that sets it.")


# ---------------------------------------------------------------------- declarations
def _schema(node: Any) -> type | None:
    """The declaration (pixel_b2pd.options) a composed node was built from, or None for a plain dict."""
    if not isinstance(node, DictConfig):
        return None
    schema = OmegaConf.get_type(node)
    return schema if is_dataclass(schema) and isinstance(schema, type) else None


def _declared_nodes(node: DictConfig, values: dict, prefix: str = "") -> Iterable[tuple[str, type, dict]]:
    """(dotted prefix, declaration, resolved values) of ``node`` and of every declared node inside it."""
    schema = _schema(node)
    if schema is None:
        return
    yield prefix, schema, values
    for name in (spec.name for spec in fields(schema)):
        child = node._get_node(name) if name in node else None
        if isinstance(child, DictConfig) and isinstance(values.get(name), dict):
            yield from _declared_nodes(child, values[name], f"{prefix}{name}.")


def _owner(prefix: str, schema: type, values: dict) -> str:
    if prefix == "agent.":
        return f"agent {values.get('name')!r} ({schema.__name__} in pixel_b2pd/options.py)"
    return f"{schema.__name__} (pixel_b2pd/options.py)"


def _undeclared_key_problems(cfg: DictConfig, values: dict, overrides: Sequence[str]) -> list[str]:
    """Keys that no declaration has (Hydra's ``+key=value`` adds them): nothing would read them."""
    given = {override.lstrip("+").split("=", 1)[0]: override.split("=", 1)[1]
             for override in overrides if override.startswith("+") and "=" in override}
    problems = []
    for prefix, schema, node_values in _declared_nodes(cfg, values):
        names = [spec.name for spec in fields(schema)]
        for key in node_values:
            if key in names or key == "hydra":
                continue
            path = f"{prefix}{key}"
            value = given.get(path, _shown(node_values[key]))
            suggestion = _closest(key, names)
            problems.append(
                f"Unknown option {'+' if path in given else ''}{path}={value}: {_owner(prefix, schema, node_values)} "
                f"has no option {key!r}, so nothing would read it."
                + (f" Did you mean {prefix}{suggestion}? Set it without '+': {prefix}{suggestion}={value}."
                   if suggestion else f" Its options: {', '.join(n for n in names if not n.startswith('_'))}."))
    return problems


def _range_problems(cfg: DictConfig, values: dict) -> list[str]:
    """Each declared option's value against its declared range."""
    problems = []
    for prefix, schema, node_values in _declared_nodes(cfg, values):
        for name, _, doc, rule in declared(schema):
            if rule is not None and name in node_values and \
                    (problem := _problem(f"{prefix}{name}", node_values[name], rule, doc)):
                problems.append(problem)
    return problems


# ---------------------------------------------------------------------- what Hydra refuses
def override_message(overrides: Sequence[str]) -> str | None:
    """What to do about the override Hydra refused while composing: a key it lacks, or a value of the wrong type.

    Hydra itself only says "Key '...' is not in struct" or "could not be
    converted to Integer". This composes the configuration (a sweep's first
    values) and names the closest keys, or the option's meaning and range
    from its declaration; None means the overrides compose, or fail for
    another reason, which Hydra then reports.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import ConfigCompositionException, OverrideParseException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

    from pixel_b2pd.config import CONFIG_DIR

    try:
        parsed = [o for o in OverridesParser.create().parse_overrides(list(overrides))
                  if not o.key_or_group.startswith("hydra")]
    except OverrideParseException:
        return None
    single = [f"{o.get_key_element()}={next(iter(o.sweep_string_iterator()))}" if o.is_sweep_override()
              else cast(str, o.input_line)   # set for every override the parser read
              for o in parsed]
    with initialize_config_dir(str(CONFIG_DIR), version_base="1.3"):
        try:
            compose("config", overrides=single)
            return None
        except ConfigCompositionException as error:
            cause = error.__cause__
            if not isinstance(cause, (ConfigAttributeError, ConfigKeyError, ValidationError)) or not cause.full_key:
                return None
            key = re.sub(r"\[\d+\]$", "", cause.full_key)   # a list's element: the list
        index = next((i for i, o in enumerate(parsed) if o.key_or_group.lstrip("+") == key), None)
        if index is None:
            return None
        try:
            rest = compose("config", overrides=[o for i, o in enumerate(single) if i != index])
        except Exception:
            return None
    value = single[index].split("=", 1)[1]
    if isinstance(cause, ValidationError):
        parent_key, _, leaf = key.rpartition(".")
        parent = OmegaConf.select(rest, parent_key) if parent_key else rest
        schema = _schema(parent)
        ruled: dict[str, tuple[str, Rule]] = {name: (doc, rule) for name, _, doc, rule in
                                              (declared(schema) if schema else ()) if rule is not None}
        if leaf not in ruled:
            return None
        doc, rule = ruled[leaf]
        shown = parsed[index].value() if not parsed[index].is_sweep_override() else value
        return f"{_not_valid(key, shown, rule, doc)} {NOTHING_STARTED}"
    paths = list(_key_paths(OmegaConf.to_container(rest)))
    leaf = key.rsplit(".", 1)[-1]
    suggestions = [path for path in paths if path.rsplit(".", 1)[-1] == leaf] or \
        difflib.get_close_matches(key, paths, n=2, cutoff=0.8)
    return (f"Unknown option {key}={value}: the configuration has no key {key!r}."
            + (f" Did you mean {' or '.join(f'{path}={value}' for path in suggestions)}?" if suggestions else
               " The options are declared in pixel_b2pd/options.py.")
            + f" {NOTHING_STARTED}")


def _key_paths(values: Any, prefix: str = "") -> Iterable[str]:
    """Every dotted key path of a nested dict."""
    if isinstance(values, dict):
        for name, value in values.items():
            path = f"{prefix}.{name}" if prefix else str(name)
            yield path
            yield from _key_paths(value, path)


# ---------------------------------------------------------------------- values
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
    for name, why in (("icm", "ICM's curiosity bonus predicts one step (from s and a to s')"),
                      ("nnac", "NNAC's nearest-neighbour values chain one-step transitions")):
        if values.get("agent", {}).get(name) and _ints(values, "nstep") and values["nstep"] != 1:
            problems.append(f"nstep={values['nstep']} gives the agent n-step transitions, but {why}: use nstep=1 "
                            f"with agent.{name}, or an agent without it.")
    b2pd = values.get("agent", {}).get("b2pd") or {}
    if b2pd.get("prior") is False and isinstance(b2pd.get("eta"), (int, float)) and b2pd["eta"] > 0:
        problems.append(f"agent.b2pd.prior=false trains no prior and so selects no anchors to distil, but "
                        f"agent.b2pd.eta={b2pd['eta']} asks for a distillation: add agent.b2pd.eta=0 (SDA's "
                        "target noise alone), or leave agent.b2pd.prior at true.")
    for name, why in (("nnac", "NNAC searches the stored states and actions themselves"),
                      ("alh", "ALH's hypotheses embed the states, actions and rewards themselves")):
        if values.get("agent", {}).get(name) and values.get("obs", {}).get("type") != "state":
            problems.append(f"{why}, which pixels are not: run agent.{name} with obs=state.")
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
