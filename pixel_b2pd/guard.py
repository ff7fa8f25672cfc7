"""What protects a run while it trains: non-finite checks, update rollback and preemption signals.

Non-finite values. Every update's metrics (its losses, already Python floats)
are checked for NaN/inf, which costs nothing more; the parameters are checked
with one fused max-norm (one device sync) before every snapshot and after every
evaluation, and after every update under ``on_nonfinite=skip``. With ``stop``
the run ends with :class:`NonFiniteError` and its last snapshot, written before
the bad update, stays as it is. With ``skip`` an :class:`UpdateRollback` puts
back the parameters, buffers and optimiser state of before the bad update.

Preemption. :class:`StopSignals` turns SIGTERM, SIGUSR1 and SIGUSR2 (Slurm's
and submitit's warnings before a time limit or a preemption) and SIGINT (Ctrl-C)
into a flag that the training loop reads at each step; the loop writes a
snapshot and then hands the signal to the handler that was installed before
(submitit's requeues the job), or stops with :class:`Preempted` when there was
none. Signals that arrive while it does so are ignored: a second SIGTERM or
Ctrl-C neither interrupts the snapshot nor changes the exit code.
"""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Callable, Iterable
from types import FrameType
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
import torch.nn as nn

from pixel_b2pd.errors import NonFiniteError

if TYPE_CHECKING:
    from pixel_b2pd.agents.base import ActorCriticAgent

# What signal.signal installs and returns (typeshed's private signal._HANDLER).
SignalHandler = Callable[[int, FrameType | None], Any] | int | signal.Handlers | None

# Consecutive skipped updates after which on_nonfinite=skip gives up: the cause is not one bad batch.
MAX_CONSECUTIVE_SKIPS = 100
STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGUSR1, signal.SIGUSR2)


def what_is_kept(snapshot_frame: int | None) -> str:
    """The end of a stop message: what the run keeps and how to go on from it."""
    if snapshot_frame is None:
        return ("The run had not written its first snapshot yet, so there is nothing to resume: fix the cause, "
                "then start it again in the same directory with resume=auto (its logged rows are dropped).")
    return (f"Its last snapshot (frame {snapshot_frame:,}), written before this happened, is kept as it was: "
            "fix the cause, then continue with resume=<run dir>.")


def first_nonfinite(metrics: dict[str, float]) -> tuple[str, float] | None:
    """The first metric (loss, Q value, ...) that is NaN or infinite, with its value."""
    for name, value in metrics.items():
        if not math.isfinite(float(value)):
            return name, float(value)
    return None


def all_finite(tensors: list[torch.Tensor]) -> bool:
    """Whether every element of every tensor is finite, with one device sync (a fused max-abs norm)."""
    if not tensors:
        return True
    norms = torch._foreach_norm(tensors, float("inf"))
    return bool(torch.stack(norms).isfinite().all())


def nonfinite_parameters(module: nn.Module) -> list[str]:
    """Names of the parameters holding a NaN or inf; empty (after one sync) when all are finite."""
    named = [(name, p.detach()) for name, p in module.named_parameters()]
    if all_finite([p for _, p in named]):
        return []
    return [name for name, p in named if not bool(p.isfinite().all())]


class UpdateRollback:
    """A copy of every tensor an update changes (parameters, buffers, optimiser state), restored in place.

    The copies are allocated once and refreshed with one fused copy per update.
    """

    def __init__(self, agent: ActorCriticAgent):
        self.agent = agent
        self._copies: list[torch.Tensor] | None = None
        self._had_state: dict[int, set[int]] = {}

    def _tensors(self) -> list[torch.Tensor]:
        tensors = [t.detach() for t in self.agent.state_dict(keep_vars=True).values()]
        for optimizer in self.agent.optimizers().values():
            for state in optimizer.state.values():
                tensors += [v for v in state.values() if torch.is_tensor(v)]
        return tensors

    @torch.no_grad()
    def save(self) -> None:
        tensors = self._tensors()
        self._had_state = {id(opt): {id(p) for p in opt.state} for opt in self.agent.optimizers().values()}
        if self._copies is None or [c.shape for c in self._copies] != [t.shape for t in tensors]:
            self._copies = [t.clone() for t in tensors]
        else:
            torch._foreach_copy_(self._copies, tensors)

    @torch.no_grad()
    def restore(self) -> None:
        # State that the bad update created (an optimiser's first step) did not exist before it.
        for optimizer in self.agent.optimizers().values():
            had = self._had_state.get(id(optimizer), set())
            for param in [p for p in optimizer.state if id(p) not in had]:
                del optimizer.state[param]
        assert self._copies is not None, "restore() follows save()"
        torch._foreach_copy_(self._tensors(), self._copies)


class NonFiniteGuard:
    """Applies ``on_nonfinite`` around each update; see the module docstring."""

    def __init__(self, agent: ActorCriticAgent, mode: str, snapshot_frame: Callable[[], int | None] = lambda: None):
        self.agent = agent
        self.mode = mode
        self.snapshot_frame = snapshot_frame   # the frame of the run's last snapshot, for the messages
        self.rollback = UpdateRollback(agent) if mode == "skip" else None
        self.skipped = 0
        self.consecutive = 0

    def before_update(self) -> None:
        if self.rollback is not None:
            self.rollback.save()

    def after_update(self, metrics: dict[str, float], frame: int) -> str | None:
        """None if the update is kept; what was wrong if it was rolled back (skip). Raises under stop."""
        bad = first_nonfinite(metrics)
        bad_params = [] if bad or self.rollback is None else nonfinite_parameters(self.agent)
        if bad is None and not bad_params:
            self.consecutive = 0
            return None
        what = f"{bad[0]} = {bad[1]}" if bad else f"parameter {bad_params[0]} is not finite"
        if self.rollback is None:
            raise NonFiniteError(self._message(what, frame))
        self.rollback.restore()
        self.skipped += 1
        self.consecutive += 1
        if self.consecutive >= MAX_CONSECUTIVE_SKIPS:
            raise NonFiniteError(self._message(f"{what}, in {self.consecutive} updates in a row", frame))
        return what

    def check_parameters(self, frame: int, when: str) -> None:
        bad = nonfinite_parameters(self.agent)
        if bad:
            listed = ", ".join(bad[:5]) + (f" and {len(bad) - 5} more" if len(bad) > 5 else "")
            raise NonFiniteError(self._message(f"parameters {listed} are not finite ({when})", frame))

    def _message(self, what: str, frame: int) -> str:
        return (f"Non-finite value at frame {frame:,}: {what}. The run stopped. A learning rate that is too "
                "high, a reward of extreme scale or a bad observation are the usual causes: lower the learning "
                "rate (agent.lr=...) or set on_nonfinite=skip to skip such updates. "
                + what_is_kept(self.snapshot_frame()))


def check_env_output(reward: float, observation, frame: int, snapshot_frame: int | None = None) -> None:
    """Stop on a NaN/inf reward or (float) observation from the simulator, before it reaches the replay."""
    problem = None
    if not math.isfinite(reward):
        problem = f"reward {reward}"
    elif observation.dtype.kind == "f" and not np.isfinite(observation).all():
        problem = "an observation with NaN/inf entries"
    if problem:
        raise NonFiniteError(
            f"The environment returned {problem} at frame {frame:,}. The run stopped before storing it. Check "
            "the simulator and its task (a physics blow-up, or a wrapper dividing by zero). "
            + what_is_kept(snapshot_frame)
        )


class StopSignals:
    """Records SIGTERM, SIGINT, SIGUSR1 and SIGUSR2 while training; :meth:`hand_over` passes one on after the snapshot.

    Handlers can only be installed from the main thread; elsewhere (a thread
    pool) the signals keep their previous behaviour. A signal the process was
    started ignoring (SIGINT of a job started in the background with ``&`` or
    ``nohup``) stays ignored: whoever started it asked that it not stop the
    run, and a snapshot for each would be wasted. Once :meth:`hand_over` has
    decided to stop, leaving the ``with`` block ignores these signals instead of
    restoring their default action, so that the process ends with the stop's
    exit code whatever arrives while it shuts down.
    """

    def __init__(self, signals: Iterable[signal.Signals] = STOP_SIGNALS):
        self.signals = tuple(signals)
        self.received: list[int] = []
        self.stopping = False
        self._previous: dict[int, SignalHandler] = {}

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in self.signals:
                if signal.getsignal(signum) != signal.SIG_IGN:
                    self._previous[signum] = signal.signal(signum, self._record)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, signal.SIG_IGN if self.stopping else handler)
        self._previous.clear()

    def _record(self, signum: int, frame) -> None:
        self.received.append(signum)

    @property
    def pending(self) -> bool:
        return bool(self.received)

    def hand_over(self) -> bool:
        """Pass the received signal to its previous handler; True if training should go on after it.

        A Python handler (submitit's) is called: it may requeue the job and exit.
        With the default action (terminate, or Python's KeyboardInterrupt for
        SIGINT) the caller stops instead.
        """
        signum = self.received.pop(0)
        self.received.clear()
        previous = self._previous.get(signum, signal.SIG_DFL)
        if callable(previous) and previous is not signal.default_int_handler:
            previous(signum, None)
            return True
        self.stopping = True
        return False

    @staticmethod
    def name(signum: int) -> str:
        return signal.Signals(signum).name
