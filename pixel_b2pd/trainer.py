"""The training loop: one :class:`Workspace` per run, as in DrQ-v2's train.py.

Counters are environment frames (``frame = step * action_repeat``); the
evaluation and snapshot schedules are kept as the next frame at which each is
due, so they survive a resume unchanged.
"""

from __future__ import annotations

import datetime
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np
import psutil
import torch
from omegaconf import DictConfig, OmegaConf

from pixel_b2pd import provenance
from pixel_b2pd import snapshot as snap
from pixel_b2pd.agents.base import ActorCriticAgent, Batch
from pixel_b2pd.build import EVAL_SEED_OFFSET, build, run_identity
from pixel_b2pd.config import store_options
from pixel_b2pd.envs import TimeStep
from pixel_b2pd.envs.base import Env
from pixel_b2pd.errors import (
    INTERRUPTED_EXIT_CODE,
    LogWriteError,
    Preempted,
    RunError,
    SnapshotError,
    SnapshotWriteError,
    first_line,
)
from pixel_b2pd.evaluation import QBias, TrajectoryRecorder, run_episodes
from pixel_b2pd.guard import NonFiniteGuard, StopSignals, check_env_output
from pixel_b2pd.launch import job_variant
from pixel_b2pd.lock import RunLock
from pixel_b2pd.logger import Logger, MeanMetrics
from pixel_b2pd.meta import RunMeta
from pixel_b2pd.replay import ReplayBuffer
from pixel_b2pd.snapshot import make_run_dir
from pixel_b2pd.validation import validate
from pixel_b2pd.video import VideoRecorder


def _human_bytes(n: float) -> str:
    for unit in ("B", "KB", "MB", "GB"):
        if n < 1024:
            return f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TB"


class Workspace:
    def __init__(self, cfg: DictConfig, run_dir: Path, overrides: list[str] | None = None):
        """Validate ``cfg`` and take ``run_dir``; ``overrides`` (the command line's) are stored for resumes."""
        validate(cfg)   # before the run directory is made or taken: a refused run leaves nothing behind
        self.sources = provenance.sources(cfg, overrides or [], provenance.choices_of(cfg))
        self.cfg = cfg
        # resume=<dir> continues that directory whatever Hydra's output directory is (e.g. under -m).
        self.run_dir = Path(run_dir if cfg.resume in (None, "auto") else cfg.resume)
        make_run_dir(self.run_dir)
        self.lock = RunLock(self.run_dir)
        self.lock.acquire()
        try:
            self._set_up(overrides)
        except BaseException:
            self.lock.release()
            raise

    def _set_up(self, overrides: list[str] | None) -> None:
        cfg = self.cfg
        self.job_id = snap.submitit_job_id()
        resume_payload, restart_logs = snap.claim_run_dir(self.run_dir, cfg.resume, self.job_id)

        self.counters = snap.Counters(next_snapshot_frame=cfg.snapshot_every_frames,
                                      started_at=datetime.datetime.now().strftime("%Y%m%d-%H%M%S"))
        self.last_snapshot_frame: int | None = None
        self.failed_snapshots, self.snapshot_failure = 0, ""   # this session's failed snapshot writes, the last's cause
        self.last_eval_return: float | None = None
        self._frames_since_eval, self._time_at_last_eval = 0, 0.0
        self._eval_metrics = MeanMetrics()
        self._progress = None

        auto_precision = cfg.precision == "auto"
        self.parts = build(cfg, validated=True)
        if auto_precision:
            self.sources["precision"] = f"{self.sources.get('precision')}: auto, resolved for {self.device.type}"
        self._report_replay_memory()

        self.nonfinite = NonFiniteGuard(self.agent, cfg.on_nonfinite, lambda: self.last_snapshot_frame)

        # -1: a restarted attempt drops every row of the one before it, which never reached a snapshot.
        resume_frame = self._load_snapshot(resume_payload) if resume_payload else -1 if restart_logs else None
        self.logger = Logger(self.run_dir, self.agent.metric_names, cfg.use_tb, resume_frame=resume_frame,
                             extra_train=("buffer_size",), extra_eval=("eval_time", *QBias.columns))
        video_dir = Path(cfg.video_dir) / (f"{cfg.task.name}_{cfg.agent.name}_{cfg.obs.type}_s{cfg.seed}_"
                                           f"{self.counters.started_at}")
        self.video = VideoRecorder(video_dir if cfg.save_video else None, size=cfg.video_size)
        self._write_options(overrides)
        self.trajectories = TrajectoryRecorder(
            self.run_dir, cfg.trajectory_checkpoints, cfg.trajectory_episodes, cfg.trajectory_policy,
            self.parts.make_env, cfg.seed, start_frame=self.global_frame, resumed=resume_payload is not None)
        self.meta = RunMeta(self.run_dir, cfg, self.device, start_frame=self.global_frame, variant=job_variant())

    # ------------------------------------------------------------------ set-up
    def _write_options(self, overrides: list[str] | None) -> None:
        """config.yaml (each option with its source), and the command line a plain ``resume=<run dir>`` repeats:
        only once the run is accepted."""
        try:
            (self.run_dir / "config.yaml").write_text(
                provenance.annotate_yaml(OmegaConf.to_yaml(self.cfg, resolve=True), self.sources))
            if overrides is not None:
                store_options(self.run_dir, overrides)
        except OSError as error:
            raise LogWriteError(f"Could not write the options of the run to {self.run_dir} ({first_line(error)}); "
                                "nothing was started. Free some space or pick a writable run directory.") from None

    def _report_replay_memory(self) -> None:
        need = self.replay.max_nbytes
        available = psutil.virtual_memory().available
        print(f"replay: {self.replay.capacity:,} steps x {_human_bytes(self.replay.bytes_per_step)} "
              f"= at most {_human_bytes(need)} when full (memory grows as it fills)")
        if need > available:
            warnings.warn(
                f"The replay buffer will need up to {_human_bytes(need)} when full but only "
                f"{_human_bytes(available)} of memory is available now. Lower replay_capacity= "
                f"(e.g. replay_capacity={int(available * 0.8 // self.replay.bytes_per_step):,}) "
                "to avoid running out of memory mid-run.",
                stacklevel=2,
            )

    # The run's parts, as build() made them (a resume replaces the training environment).
    @property
    def device(self) -> torch.device:
        return self.parts.device

    @property
    def agent(self) -> ActorCriticAgent:
        return self.parts.agent

    @property
    def replay(self) -> ReplayBuffer:
        return self.parts.replay

    @property
    def train_env(self) -> Env:
        return self.parts.train_env

    @property
    def eval_env(self) -> Env:
        return self.parts.eval_env

    @property
    def global_frame(self) -> int:
        return self.counters.global_step * self.cfg.action_repeat

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, signals: StopSignals | None = None) -> bool:
        """Run and log one evaluation; False, with nothing logged, if a stop signal arrived during it."""
        cfg = self.cfg
        self.nonfinite.check_parameters(self.global_frame, "before an evaluation")
        start = time.time()
        q_bias = QBias.of_run(self.agent, cfg)
        totals = run_episodes(
            self.agent, self.eval_env, cfg.num_eval_episodes, self.counters.global_step, video=self.video,
            video_name=f"{self.global_frame}.mp4", q_bias=q_bias,
            check=lambda step: check_env_output(step.reward, step.observation, self.global_frame,
                                                self.last_snapshot_frame),
            interrupted=(lambda: signals.pending) if signals is not None else None,
            on_episode=lambda k: self._show_phase(f"eval {k + 1}/{cfg.num_eval_episodes}"))
        if totals is None:
            return False
        total_reward, total_steps = totals
        episodes = max(cfg.num_eval_episodes, 1)
        row = {
            "frame": self.global_frame, "step": self.counters.global_step, "episode": self.counters.global_episode,
            "episode_reward": total_reward / episodes,
            "episode_length": total_steps * cfg.action_repeat / episodes,
            "fps": self._frames_since_eval / max(self.counters.total_time - self._time_at_last_eval, 1e-9)
            if self._frames_since_eval else None,
            "total_time": self.counters.total_time, "eval_time": time.time() - start,
            **self._eval_metrics.pop(),
            **(q_bias.result() if q_bias is not None else {}),
        }
        self._frames_since_eval, self._time_at_last_eval = 0, self.counters.total_time
        self._log("eval", row)
        self.last_eval_return = row["episode_reward"]
        self._print("eval", row)
        return True

    def _evaluate_if_due(self, signals: StopSignals | None = None) -> bool:
        """Evaluate (and record trajectories) if the schedules say so; False only if a stop signal interrupted."""
        if self.global_frame >= self.counters.next_eval_frame:
            if not self.evaluate(signals):
                return False
            self.counters.next_eval_frame += self.cfg.eval_every_frames
        if self.trajectories.due(self.global_frame):
            self.trajectories.record(self.agent, self.global_frame, self.counters.global_step)
        return True

    def _print(self, kind: str, row: dict) -> None:
        parts = [f"{kind:5s}", f"frame {row['frame']:>9,}", f"episode {row['episode']:>5}",
                 f"return {row['episode_reward']:8.1f}"]
        if row.get("fps"):
            parts.append(f"fps {row['fps']:6.1f}")
        if row.get("critic_loss") is not None:
            parts.append(f"critic_loss {row['critic_loss']:.3g}")
        self._say(" | ".join(parts))

    def _show_phase(self, phase: str) -> None:
        """Name what the run is doing in the progress bar (an evaluation at frame 0 takes minutes on pixels)."""
        if self._progress is not None and self._progress.desc != phase:
            self._progress.set_description_str(phase, refresh=self._progress_is_live)

    def _say(self, message: str) -> None:
        if self._progress is not None:
            self._progress.write(message)
        else:
            print(message, flush=True)

    def _kept_snapshot(self) -> str:
        if self.last_snapshot_frame is None:
            return "there is no earlier snapshot"
        return f"the snapshot of frame {self.last_snapshot_frame:,} is kept"

    def _log(self, kind: str, row: dict) -> None:
        try:
            self.logger.log(kind, row)
        except LogWriteError as error:
            raise LogWriteError(
                f"{error} The run stopped without writing a new snapshot, so that its logs have no gap; "
                f"{self._kept_snapshot()}. Free some space, then continue with resume={self.run_dir}."
            ) from None

    # ------------------------------------------------------------------ snapshots
    def save_snapshot(self) -> bool:
        """Snapshot the run as it is now; if writing fails, warn, keep the previous snapshot and return False."""
        self.nonfinite.check_parameters(self.global_frame, "before a snapshot")
        try:
            replay_state = self.replay.persist(self.run_dir / "replay")
            payload = {
                "format": snap.FORMAT_VERSION,
                "identity": run_identity(self.cfg, self.train_env),
                "counters": self.counters.state(self.global_frame),
                "agent": self.agent.snapshot_state(),
                "replay": replay_state,
                "rng": snap.rng_state(),
                "job_id": self.job_id,
                "config": OmegaConf.to_container(self.cfg, resolve=True),
            }
            snap.atomic_save(payload, self.run_dir / snap.SNAPSHOT_NAME)
        except OSError as error:
            self.failed_snapshots += 1
            self.snapshot_failure = first_line(error)
            warnings.warn(
                f"Could not write the snapshot of frame {self.global_frame:,} to {self.run_dir} "
                f"({self.snapshot_failure}); {self._kept_snapshot()} and training goes on. Free some disk "
                "space: the next snapshot is tried at the next interval.", stacklevel=2)
            return False
        self.replay.prune(self.run_dir / "replay", replay_state)
        self.last_snapshot_frame = self.global_frame
        return True

    def _load_snapshot(self, payload: dict) -> int:
        snap.check_compatible(payload, run_identity(self.cfg, self.train_env), self.run_dir)
        snap.restore_agent_state(self.agent, payload, self.run_dir)
        try:
            self.replay.restore(self.run_dir / "replay", payload["replay"])
            self.counters = snap.Counters.from_state(payload["counters"])
            snap.set_rng_state(payload["rng"])
        except SnapshotError:
            raise
        except Exception as error:   # a malformed payload can fail in many ways; each is the same answer
            raise SnapshotError(
                f"The snapshot of {self.run_dir} is malformed ({type(error).__name__}: {first_line(error)}); it "
                "has been left as it is. Resume from another copy, or start a new run in another directory."
            ) from None
        self.replay.prune(self.run_dir / "replay", payload["replay"])
        self.last_snapshot_frame = self.global_frame
        # The simulators' own states are not in the snapshot: both environments restart from fresh seeds, so
        # that a resumed run does not replay its first episodes, training's from the episode count and
        # evaluation's from the frame it resumes at.
        self.parts.train_env = self._reseeded(self.train_env, self.cfg.seed, self.counters.global_episode)
        self.parts.eval_env = self._reseeded(self.eval_env, self.cfg.seed + EVAL_SEED_OFFSET, self.global_frame)
        resolved = cast(dict, OmegaConf.to_container(self.cfg, resolve=True))   # a DictConfig's container: a dict
        changes = [c for c in snap.config_changes(payload["config"], resolved) if not c.startswith("resume:")]
        print(f"resumed {self.run_dir} at frame {self.global_frame:,} (episode {self.counters.global_episode})"
              + (f" with changed options: {'; '.join(changes)}" if changes else ""))
        return self.global_frame

    def _reseeded(self, env: Env, seed: int, count: int) -> Env:
        env.close()
        return self.parts.make_env(int(np.random.SeedSequence([seed, count]).generate_state(1)[0]))

    # ------------------------------------------------------------------ training
    def _start_episode(self) -> _Episode:
        self.agent.start_episode(evaluation=False)
        time_step = self.train_env.reset()
        self.replay.add(time_step)
        return _Episode(time_step)

    def _end_episode(self, episode: _Episode, train_metrics: MeanMetrics) -> None:
        """Log the episode; one cut short (by the budget or a stop signal) ends in the replay where it was cut."""
        if not episode.time_step.last:
            self.replay.end_episode()
        self.counters.global_episode += 1
        repeat = self.cfg.action_repeat
        learning = self.counters.global_step >= self.cfg.num_seed_frames // repeat
        episode_metrics = self.agent.end_of_episode(self.replay, self.counters.global_step, learning)
        train_metrics.add(episode_metrics)
        self._eval_metrics.add(episode_metrics)
        row = {"frame": self.global_frame, "step": self.counters.global_step, "episode": self.counters.global_episode,
               "episode_reward": episode.reward, "episode_length": episode.steps * repeat,
               "fps": episode.steps * repeat / max(time.time() - episode.start, 1e-9),
               "total_time": self.counters.total_time, "buffer_size": len(self.replay), **train_metrics.pop()}
        self._log("train", row)
        self._print("train", row)

    def _update(self, metrics: MeanMetrics) -> None:
        batch = Batch.from_numpy(self.replay.sample(self.cfg.batch_size), self.device)
        self.nonfinite.before_update()
        update_metrics = self.agent.update(batch, self.counters.global_step)
        skipped = self.nonfinite.after_update(update_metrics, self.global_frame)
        if skipped is None:
            metrics.add(update_metrics)
            self._eval_metrics.add(update_metrics)
        else:
            self._say(f"skipped the update at frame {self.global_frame:,}: {skipped} "
                      f"({self.nonfinite.skipped} skipped so far; on_nonfinite=skip)")

    def _stop_for_signal(self, signals: StopSignals, episode: _Episode, train_metrics: MeanMetrics) -> _Episode:
        """Snapshot at this step boundary, then hand the signal on; a new episode if training goes on."""
        name = signals.name(signals.received[0])
        if episode.steps:
            self._end_episode(episode, train_metrics)
        saved = self.save_snapshot()
        what = (f"{name} at frame {self.global_frame:,}: "
                + ("snapshot written" if saved else f"the snapshot could not be written, {self._kept_snapshot()}"))
        self._say(what)
        if signals.hand_over():   # a handler installed before ours (submitit's) decided; it may requeue and exit
            return self._start_episode()
        raise Preempted(f"Stopped by {what}. Continue the run with resume={self.run_dir} (a job requeued by "
                        "the submitit launcher does so by itself).")

    def train(self) -> None:
        cfg = self.cfg
        repeat = cfg.action_repeat
        seed_steps = cfg.num_seed_frames // repeat
        snapshot_every = cfg.snapshot_every_frames
        self._time_at_last_eval = self.counters.total_time
        train_metrics = MeanMetrics()
        if cfg.progress_bar:
            from tqdm import tqdm

            self._progress_is_live = sys.stderr.isatty()
            self._progress = tqdm(total=cfg.num_train_frames, initial=self.global_frame, unit="frame",
                                  dynamic_ncols=True, file=sys.stderr, smoothing=0.05,
                                  mininterval=0.5 if self._progress_is_live else 60.0)
        updates_at, updates_clock = self.agent.num_updates, time.time()
        status = "failed"
        try:
            with StopSignals() as signals:
                episode = self._start_episode()
                clock = time.time()
                while self.global_frame < cfg.num_train_frames:
                    if signals.pending:
                        episode = self._stop_for_signal(signals, episode, train_metrics)
                        clock = time.time()
                    if not self._evaluate_if_due(signals):
                        continue   # interrupted: the signal is handled first, the evaluation redone later
                    clock = time.time()   # evaluation time is not training time
                    self._show_phase("seed" if self.counters.global_step < seed_steps else "train")

                    observation = cast(np.ndarray, episode.time_step.observation)   # training steps observe
                    step = self.counters.global_step
                    action = self.agent.act(observation, step, eval_mode=False)
                    if (step >= seed_steps and step % self.agent.update_every_steps == 0
                            and self.agent.updates_each_step):
                        self._update(train_metrics)
                    time_step = self.train_env.step(action)
                    check_env_output(time_step.reward, time_step.observation, self.global_frame + repeat,
                                     self.last_snapshot_frame)
                    self.agent.observe(observation, action, time_step.reward, evaluation=False)
                    self.replay.add(time_step, action)
                    episode.add(time_step)
                    self.counters.global_step += 1
                    self._frames_since_eval += repeat
                    now = time.time()
                    self.counters.total_time += now - clock
                    clock = now
                    if self._progress is not None:
                        self._progress.update(repeat)
                        if self.counters.global_step % 50 == 0:
                            postfix = {}
                            if self.last_eval_return is not None:
                                postfix["eval_return"] = f"{self.last_eval_return:.1f}"
                            if self.agent.num_updates > updates_at:
                                rate = (self.agent.num_updates - updates_at) / max(now - updates_clock, 1e-9)
                                postfix["updates/s"] = f"{rate:.1f}"
                                updates_at, updates_clock = self.agent.num_updates, now
                            self._progress.set_postfix(postfix, refresh=False)

                    if time_step.last:
                        self._end_episode(episode, train_metrics)
                        # Snapshots are taken at episode ends, so that a resumed run starts exactly where an
                        # uninterrupted one would start its next episode, and after this frame's evaluation,
                        # so that the logs hold every row up to the snapshot's frame and none after it.
                        if self.global_frame >= self.counters.next_snapshot_frame and self._evaluate_if_due(signals):
                            self.save_snapshot()
                            next_frame = (self.global_frame // snapshot_every + 1) * snapshot_every
                            self.counters.next_snapshot_frame = next_frame
                        clock = time.time()
                        episode = self._start_episode()

                self._evaluate_if_due()
                if episode.steps:
                    self._end_episode(episode, train_metrics)   # the budget ended mid-episode
                if not self.save_snapshot():
                    raise SnapshotWriteError(
                        f"The run reached its budget of {cfg.num_train_frames:,} frames and its logs are complete, "
                        f"but its final snapshot could not be written ({self.snapshot_failure}; "
                        f"{self.failed_snapshots} snapshot write(s) of this session failed); "
                        f"{self._kept_snapshot()}. Free some space, then resume={self.run_dir} continues from "
                        "the kept snapshot (or resume=auto starts over if there is none).")
            status = "finished"
        except Preempted:
            status = "stopped"
            raise
        finally:
            self._shut_down(status)

    def _shut_down(self, status: str) -> None:
        """Close what the run opened. A failure here is reported, and never hides the error that ended the run."""
        steps = [("the progress bar", self._progress.close if self._progress is not None else None),
                 ("the video", self.video.close), ("the logs", self.logger.close),
                 # PyBullet allows a handful of physics servers per process: a sweep or a test session running
                 # many jobs in one process runs out unless each run releases its own.
                 ("the training environment", self.train_env.close),
                 ("the evaluation environment", self.eval_env.close),
                 ("meta.json", lambda: self.meta.finish(self.global_frame, status)),
                 ("the run directory's lock", self.lock.release)]
        failures = []
        for what, close in steps:
            if close is None:
                continue
            try:
                close()
            except Exception as error:
                failures.append(f"closing {what} failed ({type(error).__name__}: {first_line(error)})")
        if not failures:
            return
        if status != "finished":   # an error is already on its way out: it is the one to report
            for failure in failures:
                warnings.warn(f"While stopping, {failure}.", stacklevel=2)
            return
        raise LogWriteError(f"The run finished its budget and its snapshot is written, but {'; '.join(failures)}. "
                            f"Its CSV logs and snapshot in {self.run_dir} are complete.")


def run(cfg: DictConfig, run_dir: Path, overrides: list[str] | None = None) -> int:
    """Train one run as train.py does; the exit code, after printing why a run stopped (no traceback)."""
    try:
        Workspace(cfg, run_dir, overrides).train()
    except RunError as error:
        print(f"\n{error}", file=sys.stderr, flush=True)
        return error.exit_code
    except KeyboardInterrupt:   # Ctrl-C while the run is being built; once it trains, Ctrl-C stops as SIGTERM does
        print("\nInterrupted before training started: no snapshot was written, and nothing in the run directory "
              "was changed that a later start or resume needs.", file=sys.stderr, flush=True)
        return INTERRUPTED_EXIT_CODE
    return 0


@dataclass
class _Episode:
    """The training episode in progress."""

    time_step: TimeStep
    steps: int = 0
    reward: float = 0.0
    start: float = field(default_factory=time.time)

    def add(self, time_step: TimeStep) -> None:
        self.time_step = time_step
        self.steps += 1
        self.reward += time_step.reward
