"""Non-finite checks, update rollback and stop signals."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest
import torch
import torch.nn as nn

from conftest import REPO, STATE_TINY, read_csv, run_train, state_workspace
from pixel_b2pd import snapshot as snap
from pixel_b2pd.errors import NonFiniteError, Preempted
from pixel_b2pd.faults import log_problems
from pixel_b2pd.guard import (
    STOP_SIGNALS,
    NonFiniteGuard,
    StopSignals,
    UpdateRollback,
    check_env_output,
    first_nonfinite,
    nonfinite_parameters,
)

pytestmark = pytest.mark.slow   # end-to-end: trains through train.py or the Workspace


class TinyAgent(nn.Module):
    """The parts of an agent the guard touches: modules with a buffer, and optimizers()."""

    def __init__(self):
        super().__init__()
        self.net = nn.Linear(3, 2)
        self.register_buffer("count", torch.zeros(()))
        self.opt = torch.optim.Adam(self.net.parameters(), lr=0.1)

    def optimizers(self):
        return {"net": self.opt}

    def step(self, poison: bool = False) -> dict:
        loss = self.net(torch.ones(4, 3)).pow(2).mean() * (float("nan") if poison else 1.0)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        self.count += 1
        return {"loss": loss.item()}


def state_of(agent: TinyAgent) -> list[torch.Tensor]:
    tensors = [t.clone() for t in agent.state_dict().values()]
    for state in agent.opt.state.values():
        tensors += [v.clone() for v in state.values()]
    return tensors


def test_first_nonfinite_names_the_metric():
    assert first_nonfinite({"critic_loss": 1.0, "actor_loss": 2.0}) is None
    name, value = first_nonfinite({"critic_loss": 1.0, "actor_loss": float("inf")})
    assert name == "actor_loss" and value == float("inf")


def test_nonfinite_parameters_lists_the_bad_ones():
    agent = TinyAgent()
    assert nonfinite_parameters(agent) == []
    with torch.no_grad():
        agent.net.bias[1] = float("nan")
    assert nonfinite_parameters(agent) == ["net.bias"]


@pytest.mark.parametrize("steps_before", [0, 3])
def test_rollback_restores_parameters_buffers_and_optimizer_state_exactly(steps_before):
    agent = TinyAgent()
    for _ in range(steps_before):
        agent.step()
    before = state_of(agent)
    rollback = UpdateRollback(agent)
    rollback.save()
    agent.step(poison=True)
    assert nonfinite_parameters(agent)
    rollback.restore()
    after = state_of(agent)
    assert len(after) == len(before)   # the first step's optimiser state is gone again
    assert all(torch.equal(a, b) for a, b in zip(after, before))
    agent.step()   # and training goes on from there
    assert nonfinite_parameters(agent) == []


def test_stop_mode_raises_naming_the_loss_and_frame():
    agent = TinyAgent()
    guard = NonFiniteGuard(agent, "stop")
    guard.before_update()
    with pytest.raises(NonFiniteError, match="frame 1,234: loss = nan.*on_nonfinite=skip.*nothing to resume"):
        guard.after_update(agent.step(poison=True), 1234)


def test_skip_mode_rolls_back_and_gives_up_after_many_in_a_row(monkeypatch):
    agent = TinyAgent()
    guard = NonFiniteGuard(agent, "skip")
    before = state_of(agent)
    guard.before_update()
    assert guard.after_update(agent.step(poison=True), 10) == "loss = nan"
    assert all(torch.equal(a, b) for a, b in zip(state_of(agent), before))
    monkeypatch.setattr("pixel_b2pd.guard.MAX_CONSECUTIVE_SKIPS", 3)
    guard.before_update()
    guard.after_update(agent.step(poison=True), 11)
    guard.before_update()
    with pytest.raises(NonFiniteError, match="in 3 updates in a row"):
        guard.after_update(agent.step(poison=True), 12)


def test_environment_output_is_checked():
    check_env_output(1.0, np.zeros(3, np.float32), 5)
    check_env_output(1.0, np.zeros((3, 4, 4), np.uint8), 5)
    with pytest.raises(NonFiniteError, match="reward nan at frame 5"):
        check_env_output(float("nan"), np.zeros(3, np.float32), 5)
    with pytest.raises(NonFiniteError, match="observation with NaN"):
        check_env_output(0.0, np.array([0.0, np.inf], np.float32), 5)


def test_stop_signals_are_recorded_and_handed_to_the_previous_handler():
    calls = []
    previous = signal.signal(signal.SIGUSR1, lambda signum, frame: calls.append(signum))
    try:
        with StopSignals() as signals:
            os.kill(os.getpid(), signal.SIGUSR1)
            assert signals.pending and calls == [], "recorded, not acted on, until the step boundary"
            assert signals.hand_over() is True and calls == [signal.SIGUSR1]
            assert not signals.pending
            os.kill(os.getpid(), signal.SIGTERM)   # no handler before ours: the default is to stop
            assert signals.name(signals.received[0]) == "SIGTERM"
            assert signals.hand_over() is False
        assert signal.getsignal(signal.SIGUSR1) is not signals._record
    finally:
        signal.signal(signal.SIGUSR1, previous)


def test_the_previous_handlers_are_back_when_training_ends_without_a_stop():
    previous = {signum: signal.getsignal(signum) for signum in STOP_SIGNALS}
    with StopSignals():
        pass
    assert {signum: signal.getsignal(signum) for signum in STOP_SIGNALS} == previous


def test_ctrl_c_is_a_stop_signal_and_later_signals_are_ignored_once_stopping():
    signal.signal(signal.SIGINT, signal.default_int_handler)   # as a foreground Python process starts
    with StopSignals() as signals:
        os.kill(os.getpid(), signal.SIGINT)   # recorded: no KeyboardInterrupt in the middle of a step
        assert signals.name(signals.received[0]) == "SIGINT"
        assert signals.hand_over() is False   # Python's KeyboardInterrupt handler is the default: stop
    for signum in STOP_SIGNALS:   # the process is on its way out with the stop's exit code
        assert signal.getsignal(signum) == signal.SIG_IGN
    os.kill(os.getpid(), signal.SIGTERM)   # would end the test process (143) otherwise


def test_nonfinite_messages_say_whether_there_is_a_snapshot_to_resume():
    agent = TinyAgent()
    assert "nothing to resume" in NonFiniteGuard(agent, "stop")._message("critic_loss = nan", 64)
    kept = NonFiniteGuard(agent, "stop", lambda: 60)._message("critic_loss = nan", 64)
    assert "last snapshot (frame 60)" in kept and "resume=<run dir>" in kept
    with pytest.raises(NonFiniteError, match="nothing to resume"):
        check_env_output(float("nan"), np.zeros(3, np.float32), 5)
    with pytest.raises(NonFiniteError, match="frame 30"):
        check_env_output(float("nan"), np.zeros(3, np.float32), 5, snapshot_frame=30)


def start_long_run(run_dir, sigint: object = signal.SIG_DFL) -> subprocess.Popen:
    """A STATE_TINY train.py that trains on for minutes, started with SIGINT's disposition set to ``sigint``
    (a test run in the background inherits SIG_IGN), once it has logged three episodes."""
    process = subprocess.Popen([sys.executable, str(REPO / "train.py"), *STATE_TINY, "num_train_frames=100000",
                                f"hydra.run.dir={run_dir}"], cwd=REPO, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, sigint))
    deadline = time.time() + 120
    while not (run_dir / "train.csv").exists() or len(read_csv(run_dir / "train.csv")) < 3:
        assert time.time() < deadline and process.poll() is None
        time.sleep(0.1)
    return process


@pytest.mark.parametrize("stop", ["SIGTERM", "SIGINT"])
def test_repeated_stop_signals_still_end_with_a_snapshot_and_exit_75(tmp_path, stop):
    process = start_long_run(tmp_path)
    while process.poll() is None:   # a burst, as an impatient user or a scheduler sends them
        process.send_signal(getattr(signal, stop))
        time.sleep(0.01)
    assert process.wait() == 75, process.stderr.read()[-3000:]
    stderr = process.stderr.read()
    assert f"Stopped by {stop}" in stderr and "Traceback" not in stderr
    assert snap.load(tmp_path / snap.SNAPSHOT_NAME)["counters"]["frame"] >= 90


def test_a_run_started_ignoring_sigint_trains_through_it_and_still_stops_on_sigterm(tmp_path):
    process = start_long_run(tmp_path, sigint=signal.SIG_IGN)   # as `python train.py ... &` or nohup starts it
    episodes = len(read_csv(tmp_path / "train.csv"))
    for _ in range(20):
        process.send_signal(signal.SIGINT)
        time.sleep(0.01)
    deadline = time.time() + 120
    while len(read_csv(tmp_path / "train.csv")) < episodes + 3:   # trains on
        assert time.time() < deadline and process.poll() is None
        time.sleep(0.1)
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=120) == 75
    stderr = process.stderr.read()
    assert "Stopped by SIGTERM" in stderr and "SIGINT" not in stderr   # no snapshot or message for each SIGINT


# ---------------------------------------------------------------------- in a training run
def poison_critic_target(workspace, at_update: int) -> None:
    """Make the critic's TD target NaN in one update, as a diverging critic would."""
    original, calls = workspace.agent.critic_target_value, []

    def poisoned(*args, **kwargs):
        target, *rest = original(*args, **kwargs)
        calls.append(1)
        return (target * float("nan") if len(calls) == at_update else target, *rest)

    workspace.agent.critic_target_value = poisoned


def snapshot_is_finite(run_dir) -> bool:
    modules = snap.load(run_dir / snap.SNAPSHOT_NAME)["agent"]["modules"]
    return all(bool(t.isfinite().all()) for t in modules.values() if t.is_floating_point())


def test_a_nan_loss_stops_the_run_naming_it_and_keeps_the_last_good_snapshot(tmp_path):
    workspace = state_workspace(tmp_path)
    poison_critic_target(workspace, at_update=18)   # updates every 2 steps from frame 30: frame 64
    with pytest.raises(NonFiniteError, match="at frame 64: critic_loss = nan"):
        workspace.train()
    payload = snap.load(tmp_path / snap.SNAPSHOT_NAME)
    assert payload["counters"]["frame"] == 60 and snapshot_is_finite(tmp_path)


@pytest.mark.parametrize("agent", ["drqv2", "b2pd_drqv2"])
def test_on_nonfinite_skip_rolls_the_bad_update_back_and_trains_on(tmp_path, capsys, agent):
    workspace = state_workspace(tmp_path, f"agent={agent}", "on_nonfinite=skip")
    poison_critic_target(workspace, at_update=18)
    workspace.train()
    assert "skipped the update at frame 64: critic_loss = nan (1 skipped so far" in capsys.readouterr().out
    assert workspace.global_frame == 90 and snapshot_is_finite(tmp_path)
    assert nonfinite_parameters(workspace.agent) == []


def test_a_nan_reward_from_the_environment_stops_before_reaching_the_replay(tmp_path):
    workspace = state_workspace(tmp_path)
    original, calls = workspace.train_env.step, []

    def nan_reward(action):
        time_step = original(action)
        calls.append(1)
        if len(calls) == 40:
            time_step.reward = float("nan")
        return time_step

    workspace.train_env.step = nan_reward
    with pytest.raises(NonFiniteError, match="environment returned reward nan at frame 40"):
        workspace.train()
    assert workspace.replay.total_added == 39 + 2   # 39 steps and two episodes' first observations, not the 40th


def test_a_signal_during_an_evaluation_snapshots_and_the_evaluation_is_redone_once(tmp_path):
    workspace = state_workspace(tmp_path)
    original, calls = workspace.eval_env.step, []

    def signal_in_second_evaluation(action):
        calls.append(1)
        if len(calls) == 30 + 5:   # the first evaluation (frame 0) is 30 steps long
            os.kill(os.getpid(), signal.SIGUSR1)
        return original(action)

    workspace.eval_env.step = signal_in_second_evaluation
    with pytest.raises(Preempted, match="Stopped by SIGUSR1 at frame 60: snapshot written.*resume="):
        workspace.train()
    assert [r["frame"] for r in read_csv(tmp_path / "eval.csv")] == ["0"]
    assert snap.load(tmp_path / snap.SNAPSHOT_NAME)["counters"]["next_eval_frame"] == 60
    state_workspace(tmp_path, f"resume={tmp_path}").train()
    assert [r["frame"] for r in read_csv(tmp_path / "eval.csv")] == ["0", "60"]
    assert [r["frame"] for r in read_csv(tmp_path / "train.csv")] == ["30", "60", "90"]


def test_sigterm_writes_a_snapshot_at_the_next_step_and_exits_75(tmp_path):
    process = subprocess.Popen([sys.executable, str(REPO / "train.py"), f"hydra.run.dir={tmp_path}", *STATE_TINY,
                                "num_train_frames=100000"], cwd=REPO, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while not (tmp_path / snap.SNAPSHOT_NAME).exists() and time.time() < deadline and process.poll() is None:
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    out, err = process.communicate(timeout=300)
    assert process.returncode == 75, err[-3000:]
    assert "Stopped by SIGTERM at frame" in err and "snapshot written" in err and "Traceback" not in err
    frame = snap.load(tmp_path / snap.SNAPSHOT_NAME)["counters"]["frame"]
    train = read_csv(tmp_path / "train.csv")
    assert int(train[-1]["frame"]) == frame, "the episode in progress was logged where it was cut"
    run_train(tmp_path, *STATE_TINY, f"num_train_frames={frame + 90}", f"resume={tmp_path}")
    problems = log_problems(tmp_path, frame + 90, 60)
    assert problems["train_gaps"] == problems["train_duplicates"] == problems["eval_duplicates"] == 0
    assert problems["train_unfinished"] == problems["eval_missing"] == 0


def test_a_submitit_job_requeued_by_a_preemption_signal_resumes_by_itself(tmp_path):
    sweep = tmp_path / "sweep"
    launcher = subprocess.Popen(
        [sys.executable, str(REPO / "train.py"), "-m", "hydra/launcher=submitit_local",
         "hydra.launcher.timeout_min=60", f"hydra.sweep.dir={sweep}", *STATE_TINY, "num_train_frames=3000"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 300
    while not list(sweep.glob("**/snapshot.pt")) and time.time() < deadline and launcher.poll() is None:
        time.sleep(0.05)
    jobs = [p for p in psutil.Process(launcher.pid).children(recursive=True)
            if "submitit.core._submit" in " ".join(p.cmdline())]
    assert len(jobs) == 1, "one training job is running"
    (job_log,) = sweep.glob(".submitit/*/*_0_log.out")
    jobs[0].send_signal(signal.SIGTERM)   # submitit ignores it: a snapshot, and training goes on
    while "SIGTERM at frame" not in job_log.read_text() and time.time() < deadline and launcher.poll() is None:
        time.sleep(0.05)
    jobs[0].send_signal(signal.SIGUSR2)   # submitit's signal before a time limit or a preemption
    output, _ = launcher.communicate(timeout=600)
    assert launcher.returncode == 0, output[-3000:]
    (run_dir,) = [p.parent for p in sweep.glob("**/snapshot.pt")]
    log = job_log.read_text()
    assert log.index("SIGTERM at frame") < log.index("SIGUSR2 at frame")
    assert log.count(f"resumed {run_dir} at frame") == 1
    assert snap.load(run_dir / snap.SNAPSHOT_NAME)["counters"]["frame"] == 3000
    problems = log_problems(run_dir, 3000, 60)
    assert problems["train_gaps"] == problems["train_duplicates"] == problems["eval_duplicates"] == 0
    assert problems["train_unfinished"] == problems["eval_missing"] == 0
