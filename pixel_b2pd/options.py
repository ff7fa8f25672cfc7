"""Every option, declared once: its type, default, range and meaning.

Each dataclass is a Hydra structured config registered by :func:`register`
(the ``schema`` group of the ConfigStore); the yaml files of cfgs/ start from
it and set the values that differ (an agent's yaml: its reference's values,
with where each comes from). Hydra checks the types and refuses unknown keys
as it composes; :mod:`pixel_b2pd.validation` checks each field's ``rule``
and what needs several options or the outside world. A field without a
default (``MISSING``) must be set by the yaml that uses the class.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Iterator
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from typing import Any

from pixel_b2pd.agents.b2pd import DISTILLS, KL_REDUCTIONS, POLICY_ACTIONS, TARGET_NOISES, ZETA_NORMS
from pixel_b2pd.nets import CONV_INITS
from pixel_b2pd.utils import ADAM_IMPLS, PRECISIONS, Schedule

REQUIRED = "???"   # OmegaConf's mandatory value: the yaml that uses the class sets it


# ---------------------------------------------------------------------- rules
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
    lt: float | None = None    # exclusive upper bound
    nullable: bool = False

    def describe(self) -> str:
        bounds = [f"{word} {bound:g}" for word, bound in
                  ((">", self.gt), (">=", self.min), ("<=", self.max), ("<", self.lt)) if bound is not None]
        text = "a number" + (f" {' and '.join(bounds)}" if bounds else "")
        return f"null or {text}" if self.nullable else text

    def accepts(self, value: Any) -> bool:
        if value is None:
            return self.nullable
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return False
        return ((self.gt is None or value > self.gt) and (self.min is None or value >= self.min)
                and (self.max is None or value <= self.max) and (self.lt is None or value < self.lt))


@dataclass(frozen=True)
class Flag:
    def describe(self) -> str:
        return "true or false"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, bool)


@dataclass(frozen=True)
class Choice:
    options: tuple[str, ...]
    nullable: bool = False

    def describe(self) -> str:
        return ("null or " if self.nullable else "") + "one of " + ", ".join(self.options)

    def accepts(self, value: Any) -> bool:
        return value in self.options or value is None and self.nullable


@dataclass(frozen=True)
class Text:
    nullable: bool = False

    def describe(self) -> str:
        return ("null or " if self.nullable else "") + "a non-empty string"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, str) and bool(value.strip()) or value is None and self.nullable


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
class Pair:
    """Two numbers, each accepted by ``each``; ``increasing``: the first below the second."""

    each: Real = Real()
    increasing: bool = False

    def describe(self) -> str:
        order = " with low < high" if self.increasing else ""
        return f"a pair [low, high] of numbers{order}" if self.each == Real() else \
            f"a pair of numbers, each {self.each.describe().removeprefix('a number ')}{order}"

    def accepts(self, value: Any) -> bool:
        return (isinstance(value, (list, tuple)) and len(value) == 2 and all(self.each.accepts(v) for v in value)
                and (not self.increasing or value[0] < value[1]))


Rule = Integer | Real | Flag | Choice | Text | ScheduleSpec | FrameList | Pair


def option(default: Any, doc: str, rule: Rule | None = None) -> Any:
    """A declared field: its default (``REQUIRED``: set by the yaml), its meaning and its range."""
    metadata = {"doc": doc, "rule": rule}
    if isinstance(default, (list, dict)) or is_dataclass(default):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=metadata)
    return field(default=default, metadata=metadata)


def declared(schema: type) -> Iterator[tuple[str, Any, str, Rule | None]]:
    """(name, default, meaning, rule) of each field of a declaration."""
    for spec in fields(schema):
        default = spec.default_factory() if spec.default_factory is not MISSING else spec.default
        yield spec.name, default, spec.metadata.get("doc", ""), spec.metadata.get("rule")


def defaults(schema: type, **overrides: Any) -> dict[str, Any]:
    """The declaration's concrete defaults as keyword arguments (no ``REQUIRED`` or ``${...}`` values), updated.

    For building a class directly, as the tests do; a run takes every value from its composed configuration.
    """
    values = {name: default for name, default, _, _ in declared(schema)
              if name not in AGENT_META_KEYS and name != "_target_" and default != REQUIRED
              and not (isinstance(default, str) and "${" in default) and not is_dataclass(default)}
    return {**values, **overrides}


# ---------------------------------------------------------------------- the B2PD component
@dataclass
class B2PDOptions:
    """B2PD (pixel_b2pd/agents/b2pd.py), the ``agent.b2pd`` block of every ``b2pd_<backbone>`` agent.

    Defaults: the paper's hyperparameters (xi 0.1, H 10, eta 1.0), and the prior's loss that did not
    collapse in docs/results/b2pd_study.md (BCQ's KL weighting, a normalised Q term, unclipped latents).
    """

    distill: str = option(REQUIRED, "B2PD's distillation reading (eq. heu; docs/algorithm.md), set per backbone",
                          Choice(DISTILLS))
    prior: bool = option(True, "train the behaviour prior and select its anchors; false (with eta = 0) leaves "
                         "SDA's target noise as B2PD's one part, at about the backbone's cost", Flag())
    xi: float = option(0.1, "the weight of the Q-guided prior term (eq. CVAE); 0 = 'w/o AVPD'", Real(min=0))
    kl_weight: float = option(0.5, "the weight of the prior's KL (BCQ's 0.5; the ELBO's 1.0)", Real(min=0))
    kl_reduction: str = option("mean", "how the prior's KL reduces over latent dimensions: sum (the ELBO's) or "
                               "mean (BCQ's)", Choice(KL_REDUCTIONS))
    q_normalize: bool = option(True, "divide the prior's Q term by the batch mean |Q| (TD3+BC); false = the "
                               "paper's plain xi * Q", Flag())
    num_candidates: int = option(10, "H, the behaviour-prior candidates decoded per state (eq. optimal_a)",
                                 Integer(min=1))
    latent_clip: float | None = option(None, "the clip of the prior's latents (BCQ: 0.5); null = unclipped "
                                       "z ~ N(0, I), as the paper samples", Real(gt=0, nullable=True))
    eta: float = option(1.0, "the distillation strength (eq. overall_eta_weight); 0 = 'w/o BPPD'", Real(min=0))
    zeta_eps: float = option(1e-6, "the constant c of the distillation weight zeta (eq. overall_eta_weight)",
                             Real(gt=0))
    zeta_norm: str = option("batch", "what zeta's advantage is normalised over: the batch (the paper's) or its "
                            "positive states", Choice(ZETA_NORMS))
    policy_action: str = option("sample", "the policy action a_pi that zeta compares the anchor with: the actor "
                                "loss's sample or the policy's mean", Choice(POLICY_ACTIONS))
    anchor_std: float = option(0.5, "sigma0 of distill=rkl, the std of the Gaussian put on the anchor", Real(gt=0))
    anchor_eps: float = option(1e-3, "the margin that keeps anchors inside (-1, 1) before any inverse tanh "
                               "(atanh(1 - 1e-3) = 3.8)", Real(gt=0, max=0.5))
    target_noise: str = option("sda", "the TD target's action noise (eqs. target_q_loss, noise_schedule)",
                               Choice(TARGET_NOISES))
    target_noise_std: float = option(0.2, "SDA's maximum noise and TD3's scale; the fixed std of 'gaussian'",
                                     Real(min=0))
    target_noise_clip: float = option(0.5, "the clip of the TD target's noise (TD3's)", Real(min=0))
    target_noise_decay_steps: int = option(500_000, "agent steps over which 'linear_decay' takes the noise to 0",
                                           Integer(min=1))
    prior_state_noise: float = option(0.0, "eps_s, the state noise of the noisy-prior study", Real(min=0))
    prior_action_noise: float = option(0.0, "eps_a, the action noise of the noisy-prior study", Real(min=0))
    prior_updates_encoder: bool = option(False, "whether the prior's loss also trains the pixel encoder", Flag())
    hidden_dim: int = option("${agent.hidden_dim}", "the prior's width: the backbone's (the paper replicates its "
                             "structure; BCQ's VAE uses 750)", Integer(min=1))
    lr: float = option("${agent.lr}", "the prior's learning rate: the backbone's", Real(gt=0))
    seed: int = option("${seed}", "the seed of the prior's latent samples: the run's", Integer(min=0))


@dataclass
class BACOptions:
    """BAC's BEE operator (pixel_b2pd/agents/bac.py), the ``agent.bac`` block of ``agent=bac``."""

    lam: float = option(0.5, "lambda, the exploitation value's share of the TD target's backup (0 = the "
                        "backbone's)", Real(min=0, max=1))
    expectile: float = option(0.7, "tau of the expectile regression that fits V to Q at replay actions (0.5 = "
                              "their mean; towards 1 = their maximum)", Real(gt=0, lt=1))
    hidden_dim: int = option("${agent.hidden_dim}", "the exploitation value's width: the backbone's", Integer(min=1))
    lr: float = option("${agent.lr}", "the exploitation value's learning rate: the backbone's", Real(gt=0))


@dataclass
class ICMOptions:
    """ICM's curiosity bonus (pixel_b2pd/agents/icm.py), the ``agent.icm`` block of ``agent=icm``.

    Defaults: the ICM paper's beta and learning rate, its official code's eta, its 256-wide models.
    """

    eta: float = option(0.01, "the scale of the intrinsic reward eta/2 ||f(phi(s), a) - phi(s')||^2 (0 = none)",
                        Real(min=0))
    beta: float = option(0.2, "the forward model's share of the curiosity loss (the inverse model's: 1 - beta)",
                         Real(min=0, max=1))
    embedding_dim: int = option(128, "the width of the feature map phi the two models read", Integer(min=1))
    hidden_dim: int = option(256, "the width of phi's hidden layers and of the models' one hidden layer",
                             Integer(min=1))
    lr: float = option(1e-3, "the curiosity models' learning rate (their own Adam)", Real(gt=0))


@dataclass
class NNACOptions:
    """NNAC's nearest-neighbour update module (pixel_b2pd/agents/nnac.py), the ``agent.nnac`` block of ``agent=nnac``.

    Defaults: the authors' NNTD3 settings for MuJoCo (sjunhongshen/NNAC, MuJoCo/config.py), HalfCheetah's where
    they differ by task (L 5, reward scale 1; Hopper's are 4 and 0.1).
    """

    episodes: int = option(20, "the episodes during which the agent learns at episode ends from the "
                           "nearest-neighbour TD error (the authors' turning point); then it is the backbone",
                           Integer(min=0))
    horizon: int = option(12, "H, the depth of the nearest-neighbour value's chain of stored transitions",
                          Integer(min=1))
    lipschitz: float = option(5.0, "L, the value bonus per unit of distance to the nearest stored [s; a]",
                              Real(min=0))
    reward_scale: float = option(1.0, "the scale of the rewards in the nearest-neighbour values and delta",
                                 Real(gt=0))
    negative_scale: float = option(0.3, "the factor of a negative delta", Real(min=0))
    actor_weight: float = option(10.0, "the weight of the delta-weighted pull of the actor towards the replayed "
                                 "action (and of the replayed transitions' critic term)", Real(min=0))
    critic_weight: float = option(1.0, "the weight of (y - min Q - delta)^2 in the critic's loss", Real(min=0))
    anchor_std: float = option(0.8, "sigma of the Gaussian log-likelihood of the replayed action under the actor",
                               Real(gt=0))
    probe_noise: float = option(0.2, "the std of the noise on the actor's action at each step of the value's chain",
                                Real(min=0))
    probe_noise_clip: float = option(0.5, "the clip of that noise", Real(min=0))
    minibatches: int = option(64, "the minibatches of each episode-end block", Integer(min=1))
    minibatch_size: int = option(4, "the transitions of each", Integer(min=1))
    replay_batches: int = option(8, "the minibatches of kept positive-delta transitions replayed after a block",
                                 Integer(min=0))
    target_tau: float = option(0.2, "the rate at which the targets move once after each block", Real(gt=0, max=1))
    grad_clip: float = option(10.0, "the clamp of each gradient element in the replayed minibatches", Real(gt=0))
    discount: float = option("${discount}", "gamma of the nearest-neighbour values: the run's", Real(min=0, max=1))
    exact_limit: int = option(50_000, "the stored transitions up to which the search is exact; beyond, an "
                              "inverted-file index (approximate)", Integer(min=0))
    ivf_lists: int = option(1024, "that index's k-means buckets", Integer(min=1))
    ivf_probes: int = option(16, "the buckets nearest to a query that it searches (all of them: exact)",
                             Integer(min=1))


@dataclass
class ALHOptions:
    """ALH's hypothesis (pixel_b2pd/agents/alh.py), the ``agent.alh`` block of ``agent=alh``.

    Defaults: the authors' code (PreferredAI/ALH, code/online/main.py and memTD3.py).
    """

    hypothesis_dim: int = option(64, "the width of the hypothesis h appended to the actor's and critics' input",
                                 Integer(min=1))
    hidden_dim: int = option("${agent.hidden_dim}", "the width of the set encoder M and the decoder D",
                             Integer(min=1))
    lr: float = option("${agent.lr}", "the learning rate of M, D and h0 (their own Adam)", Real(gt=0))
    memory_every: int = option(10, "updates between two steps of the memory (M, D and h0)", Integer(min=1))
    noise: float = option(0.2, "the decoder's input noise, in units of each feature's range over the batch",
                          Real(min=0))
    eps: float = option(0.03, "the smallest norm a hypothesis is divided by when normalised", Real(gt=0))
    variant: str = option("a", "a: training rollouts update h at every step and start each episode from h0 "
                          "(ALH-a); g: they act with h0 (ALH-g). Evaluations update h in both",
                          Choice(("a", "g")))
    seed: int = option("${seed}", "the seed of M, D and the hypotheses' subsets: the run's", Integer(min=0))


# ---------------------------------------------------------------------- agents
# Keys of an agent's declaration that describe it rather than being constructor arguments.
AGENT_META_KEYS = ("name", "backbone", "run_defaults", "run_defaults_pixels", "run_defaults_state")


@dataclass
class AgentOptions:
    """The actor-critic skeleton every agent shares (pixel_b2pd/agents/base.py); its yaml sets the rest."""

    _target_: str = option(REQUIRED, "the agent's class, built by hydra.utils.instantiate")
    name: str = option(REQUIRED, "the agent's name (its cfgs/agent/<name>.yaml); run directories carry it", Text())
    backbone: str = option(REQUIRED, "the reference whose per-task settings ${tuned:KEY} reads "
                           "(task.tuned.<obs>.<backbone>)", Text())
    lr: float = option(REQUIRED, "the learning rate of the actor and the critic", Real(gt=0))
    actor_lr: float | None = option(None, "the actor's learning rate; null = lr", Real(gt=0, nullable=True))
    critic_lr: float | None = option(None, "the critic's (and encoder's) learning rate; null = lr",
                                     Real(gt=0, nullable=True))
    adam_betas: list[float] = option([0.9, 0.999], "Adam's betas for the actor and the critic",
                                     Pair(Real(min=0, lt=1)))
    feature_dim: int | None = option(REQUIRED, "the trunk's output width (pixels); null = the MLPs read the "
                                     "state directly", Integer(min=1, nullable=True))
    hidden_dim: int = option(REQUIRED, "the width of the actor's and the critic's hidden layers", Integer(min=1))
    num_critics: int = option(2, "the critic's Q heads, whose minimum the TD target and the actor read (clipped "
                              "double Q); 1 = DDPG's single critic", Integer(min=1))
    trunk_tanh: bool = option(True, "the trunk ends Linear-LayerNorm-Tanh (DrQ-v2's) instead of Linear-LayerNorm "
                              "(RAD's)", Flag())
    encoder_centre: bool = option(True, "pixels are scaled to [-0.5, 0.5] (DrQ-v2's) instead of [0, 1]", Flag())
    conv_init: str = option("orthogonal", "the convolutions' initialisation", Choice(tuple(CONV_INITS)))
    critic_target_tau: float = option(REQUIRED, "the target critic's exponential-moving-average rate",
                                      Real(gt=0, max=1))
    update_every_steps: int = option(1, "agent steps between updates", Integer(min=1))
    actor_update_every: int = option(1, "critic updates per actor update (TD3's policy delay)", Integer(min=1))
    target_update_every: int = option(1, "critic updates per target update", Integer(min=1))
    num_expl_steps: int = option(0, "agent steps of uniform random actions at the start", Integer(min=0))
    augmentation: str | None = option(None, "the image augmentation (pixels; pixel_b2pd/augment.py), e.g. shift, "
                                      "crop, crop+flip; null = none")
    b2pd: B2PDOptions | None = option(None, "the B2PD component (B2PDOptions); null = the backbone alone")
    bac: BACOptions | None = option(None, "BAC's BEE operator (BACOptions); null = the backbone's TD target")
    icm: ICMOptions | None = option(None, "ICM's curiosity bonus (ICMOptions); null = the environment's reward")
    nnac: NNACOptions | None = option(None, "NNAC's nearest-neighbour update module (NNACOptions); null = none")
    alh: ALHOptions | None = option(None, "ALH's hypothesis, read by the actor and the critics (ALHOptions); "
                                    "null = none")
    run_defaults: dict[str, Any] = option({}, "the agent's reference values of run options (a ${tuned:KEY} level)")
    run_defaults_pixels: dict[str, Any] = option({}, "the same for obs=pixels, before run_defaults")
    run_defaults_state: dict[str, Any] = option({}, "the same for obs=state, before run_defaults")


@dataclass
class DrQV2Options(AgentOptions):
    """DrQ-v2 (pixel_b2pd/agents/drqv2.py): a deterministic actor with scheduled Gaussian exploration."""

    stddev_schedule: Any = option(REQUIRED, "the exploration std over agent steps", ScheduleSpec())
    stddev_clip: float = option(REQUIRED, "the clip of the actor's and the TD target's exploration noise",
                                Real(min=0))


@dataclass
class TD3Options(AgentOptions):
    """TD3 (pixel_b2pd/agents/td3.py): a deterministic actor, target policy smoothing, delayed updates."""

    expl_noise: float = option(REQUIRED, "the std of the exploration noise", Real(min=0))
    policy_noise: float = option(REQUIRED, "the std of the target policy's smoothing noise", Real(min=0))
    noise_clip: float = option(REQUIRED, "the clip of that smoothing noise", Real(min=0))


@dataclass
class SACOptions(AgentOptions):
    """SAC (pixel_b2pd/agents/sac.py): a tanh-squashed Gaussian actor and an entropy temperature."""

    init_temperature: float = option(REQUIRED, "the initial entropy temperature alpha", Real(gt=0))
    learn_temperature: bool = option(True, "tune alpha towards target_entropy; false keeps alpha = "
                                     "init_temperature", Flag())
    target_entropy: float | None = option(None, "the entropy alpha is tuned towards; null = -|A|",
                                          Real(nullable=True))
    alpha_lr: float = option(REQUIRED, "the temperature's learning rate", Real(gt=0))
    alpha_betas: list[float] = option([0.9, 0.999], "Adam's betas for the temperature", Pair(Real(min=0, lt=1)))
    log_std_bounds: list[float] = option(REQUIRED, "the range the actor's log-std is tanh-rescaled into",
                                         Pair(increasing=True))


@dataclass
class RADOptions(SACOptions):
    """RAD (pixel_b2pd/agents/rad.py): SAC with a target encoder of its own rate."""

    encoder_target_tau: float = option(REQUIRED, "the target encoder's exponential-moving-average rate",
                                       Real(gt=0, max=1))


# The declaration of each agent class's options, by the class's import path (its yaml's _target_).
AGENT_SCHEMAS: dict[str, type[AgentOptions]] = {
    "pixel_b2pd.agents.drqv2.DrQV2Agent": DrQV2Options,
    "pixel_b2pd.agents.td3.TD3Agent": TD3Options,
    "pixel_b2pd.agents.sac.SACAgent": SACOptions,
    "pixel_b2pd.agents.rad.RADAgent": RADOptions,
}


# ---------------------------------------------------------------------- tasks, observations, runs
@dataclass
class TaskOptions:
    """A task (cfgs/task/*.yaml, or generated for a DMC domain_task)."""

    name: str = option(REQUIRED, "the task's name (its yaml's, or a DMC domain_task)", Text())
    suite: str = option(REQUIRED, "the simulator: dmc, mujoco, pybullet or toy")
    num_train_frames: int = option(REQUIRED, "the task's frame budget (the reference's)", Integer(min=0))
    stddev_schedule: Any = option(REQUIRED, "the exploration std schedule of DrQ-v2 on this task", ScheduleSpec())
    tuned: dict[str, Any] = option({}, "per-task reference settings, tuned.<obs type>.<backbone>.<option> (the "
                                   "first ${tuned:KEY} level)")


@dataclass
class ObsOptions:
    """The observation type (cfgs/obs/*.yaml)."""

    type: str = option(REQUIRED, "what the agent observes", Choice(("pixels", "state")))
    run_defaults: dict[str, Any] = option({}, "this observation type's conventions for run options (a "
                                          "${tuned:KEY} level)")


def _tuned(key: str) -> str:
    return "${tuned:" + key + "}"


@dataclass
class RunOptions:
    """One run = one (task, agent, obs, seed): cfgs/config.yaml's options.

    Counters are environment frames (agent steps x action_repeat). A ``${tuned:KEY}`` default is the
    reference's value for this task, agent and observation type (:func:`pixel_b2pd.config.tuned_path`).
    """

    task: TaskOptions = option(REQUIRED, "the task (task=<name>)")
    agent: Any = option(REQUIRED, "the agent (agent=<name>), declared by its class's options (AGENT_SCHEMAS)")
    obs: ObsOptions = option(REQUIRED, "the observation type (obs=pixels or obs=state)")
    seed: int = option(1, "the seed of Python, NumPy, PyTorch and the environments", Integer(min=0, max=2**32 - 1))
    device: str = option("auto", "the PyTorch device; auto = cuda when available, else cpu")
    torch_threads: int | str = option(
        "auto", "PyTorch's CPU threads; auto = cores // hydra.launcher.n_jobs under the joblib launcher, "
        "hydra.launcher.cpus_per_task under submitit, else PyTorch's default", Integer(min=1, words=("auto",)))
    precision: str = option("auto", "convolutions and linear layers in bf16 under autocast (parameters, optimiser "
                            "state, losses, TD targets and Q comparisons stay float32), or fp32; auto = bf16 where "
                            "the device multiplies bfloat16 natively", Choice(("auto", *PRECISIONS)))
    channels_last: bool = option(True, "NHWC convolutions (pixels), oneDNN's and cuDNN's fastest layout", Flag())
    adam_impl: str = option("fused", "torch.optim.Adam's implementation (the same update up to rounding)",
                            Choice(ADAM_IMPLS))
    action_repeat: int = option(_tuned("action_repeat"), "simulator steps per agent step", Integer(min=1))
    frame_stack: int = option(_tuned("frame_stack"), "observations stacked into one", Integer(min=1))
    image_size: int = option(_tuned("image_size"), "the side of the images the agent sees (pixels)",
                             Integer(min=1))
    render_size: int = option(_tuned("render_size"), "the side of the images the environment renders (RAD renders "
                              "larger and crops)", Integer(min=1))
    batch_size: int = option(_tuned("batch_size"), "transitions per update", Integer(min=1))
    nstep: int = option(_tuned("nstep"), "steps of the n-step return", Integer(min=1))
    discount: float = option(_tuned("discount"), "the discount factor gamma", Real(gt=0, max=1))
    num_seed_frames: int = option(_tuned("num_seed_frames"), "frames collected before the first update",
                                  Integer(min=0))
    num_train_frames: int = option(_tuned("num_train_frames"), "the run's budget in environment frames",
                                   Integer(min=0))
    replay_capacity: int = option(_tuned("replay_capacity"), "agent steps kept in replay", Integer(min=2))
    max_episode_frames: int | None = option(None, "a shorter episode time limit than the task's own, in frames "
                                            "(a truncation; for quick tests); null = the task's",
                                            Integer(min=1, nullable=True))
    eval_every_frames: int = option(10000, "frames between evaluations", Integer(min=1))
    num_eval_episodes: int = option(10, "episodes per evaluation (the policy's mean action)", Integer(min=1))
    save_video: bool = option(False, "whether evaluations write a video", Flag())
    q_bias: bool = option(True, "evaluations measure the critic's bias: min(Q1, Q2) at the visited pairs against "
                          "the discounted return that followed (eval.csv: q_estimate, q_true_return, q_bias, "
                          "q_pairs)", Flag())
    q_bias_tail_weight: float = option(0.05, "pairs of a time-limited episode whose unseen future weighs more than "
                                       "this (gamma^steps_left) are left out of q_bias", Real(gt=0, max=1))
    trajectory_checkpoints: list[int] = option(
        [], "the frames at which the toy figure's episodes are recorded (the simulator's states, from "
        "pixels too), trajectory_episodes episodes each, to <run dir>/trajectories/frame_<frame>.npz (the paper's: "
        "[30000,50000,100000,150000,200000])", FrameList())
    trajectory_episodes: int = option(100, "episodes recorded at each trajectory checkpoint", Integer(min=1))
    trajectory_policy: str = option("explore", "the recorded episodes' policy: explore (sampling as in training) "
                                    "or eval (the mean action)", Choice(("explore", "eval")))
    video_dir: str = option("video", "where videos are written, one folder per run below it", Text())
    video_size: int = option(256, "the side of video frames (even, >= 16)", Integer(min=1))
    snapshot_every_frames: int = option(10000, "frames between snapshots, taken at the first episode end past "
                                        "each multiple", Integer(min=1))
    resume: str | None = option(None, "null: a new run (a requeued submitit job resumes its own snapshot); auto: "
                                "continue this run directory's snapshot if it has one; <run dir>: continue that run")
    on_nonfinite: str = option("stop", "a NaN/inf loss or parameter: stop (keeping the last good snapshot) or "
                               "skip the update", Choice(("stop", "skip")))
    use_tb: bool = option(True, "whether TensorBoard events are written", Flag())
    progress_bar: bool = option(True, "whether a progress bar is shown", Flag())


@dataclass
class BenchSettings:
    """The benchmark's own settings (python -m pixel_b2pd.bench; phases and fields: pixel_b2pd/bench/measure.py)."""

    seed_frames: int = option(1000, "timed seed-phase frames (uniform actions); they also fill the replay",
                              Integer(min=1))
    replay_fill: int = option(0, "then grow the replay to this many agent steps (repeating the seed phase's "
                              "episodes)", Integer(min=0))
    warmup_updates: int = option(2, "untimed updates, so that one-off allocations are not counted", Integer(min=0))
    updates: int = option(20, "timed agent.update calls (>= 20 for the mean and median)", Integer(min=1))
    flop_updates: int = option(2, "then count the FLOPs of this many updates (update_gflop; 0: skip)",
                               Integer(min=0))
    train_steps: int = option(40, "timed agent steps of the full loop: act, update, env step, store",
                              Integer(min=0))
    eval_episodes: int = option(1, "timed evaluation episodes (deterministic policy)", Integer(min=0))
    video: bool = option(False, "also time one evaluation episode that records a video, and its encoding", Flag())
    output: str | None = option(None, "also append the JSON line to this file", Text(nullable=True))
    tag: str | None = option(None, "a label copied into the line (the sweep command sets it to the swept "
                             "overrides)", Text(nullable=True))


@dataclass
class BenchOptions(RunOptions):
    """A benchmark run (cfgs/bench.yaml): a run's options and the benchmark's."""

    bench: BenchSettings = option(BenchSettings(), "the benchmark's settings")


def _shown_default(default: Any) -> str:
    if default == REQUIRED:
        return "set by the yaml"
    if is_dataclass(default):
        return type(default).__name__
    text = "null" if default is None else str(default).lower() if isinstance(default, bool) else str(default)
    return f"`{text}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def markdown() -> str:
    """docs/options.md: a table per declaration (a subclass lists only the options it adds)."""
    schemas = [RunOptions, TaskOptions, ObsOptions, AgentOptions, *AGENT_SCHEMAS.values(), B2PDOptions,
               BenchSettings]
    parts = ["# Options\n", "Generated from pixel_b2pd/options.py by `python -m pixel_b2pd.options > docs/options.md` "
             "(tests/test_options.py checks that it is current). An agent's own values, with where each comes "
             "from, are in its `cfgs/agent/<name>.yaml`; `python -m pixel_b2pd.provenance OVERRIDES` shows where "
             "each value of a run comes from.\n"]
    for schema in schemas:
        inherited = {spec.name for base in schema.__mro__[1:] if is_dataclass(base) for spec in fields(base)}
        rows = [f"| `{name}` | {_shown_default(default)} | {rule.describe() if rule else ''} | {_cell(doc)} |"
                for name, default, doc, rule in declared(schema) if name not in inherited]
        parents = [base.__name__ for base in schema.__mro__[1:] if is_dataclass(base)]
        doc = re.sub(r":\w+:`", "`", " ".join((schema.__doc__ or "").split())).replace("``", "`")
        parts.append(f"## {schema.__name__}\n\n{doc}" + (f" Also every option of {parents[0]}." if parents else "")
                     + "\n\n| option | default | range | meaning |\n|---|---|---|---|\n" + "\n".join(rows) + "\n")
    return "\n".join(parts)


def register() -> None:
    """Put the declarations in Hydra's ConfigStore: ``schema/run``, ``schema/bench``, ``schema/b2pd``, ...

    cfgs/config.yaml starts from ``schema/run``, each agent's yaml from its class's declaration
    (``/schema/agent/<ClassOptions>``), each task and obs yaml from ``schema/task`` and ``schema/obs``.
    """
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    for name, node in (("run", RunOptions), ("bench", BenchOptions), ("task", TaskOptions), ("obs", ObsOptions),
                       ("b2pd", B2PDOptions), ("bac", BACOptions), ("icm", ICMOptions),
                       ("nnac", NNACOptions), ("alh", ALHOptions)):
        store.store(group="schema", name=name, node=node)
    for schema in AGENT_SCHEMAS.values():
        store.store(group="schema/agent", name=schema.__name__, node=schema)


if __name__ == "__main__":
    print(markdown(), end="")
