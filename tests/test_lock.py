"""A run directory belongs to one process at a time, and a crashed holder never blocks its resume."""

import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from conftest import REPO, STATE_TINY, read_csv, run_train, state_workspace
from pixel_b2pd.errors import RunDirInUse
from pixel_b2pd.lock import LOCK_NAME, RunLock


def test_a_second_holder_is_refused_naming_the_first_until_it_releases(tmp_path):
    first, second = RunLock(tmp_path), RunLock(tmp_path)
    first.acquire()
    with pytest.raises(RunDirInUse, match=f"PID {os.getpid()} on host {socket.gethostname()}"):
        second.acquire()
    assert not second.held and RunDirInUse.exit_code == 73
    first.release()
    second.acquire()
    assert second.held
    second.release()


def test_the_lock_of_a_killed_process_does_not_block(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pixel_b2pd.lock import RunLock; "
                               "lock = RunLock(sys.argv[1]); lock.acquire(); "
                               "print('held', flush=True); time.sleep(600)", str(tmp_path)],
        cwd=REPO, stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(RunDirInUse, match=f"PID {holder.pid}"):
        RunLock(tmp_path).acquire()
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    assert (tmp_path / LOCK_NAME).exists()   # left behind, as after any crash
    lock = RunLock(tmp_path)
    lock.acquire()
    lock.release()


@pytest.mark.slow
def test_a_workspace_holds_its_directory_from_construction_to_the_end_of_training(tmp_path):
    workspace = state_workspace(tmp_path)
    with pytest.raises(RunDirInUse):
        state_workspace(tmp_path, "resume=auto")
    workspace.train()
    assert not workspace.lock.held
    resumed = state_workspace(tmp_path, "resume=auto", "num_train_frames=120")
    assert resumed.lock.held
    resumed.lock.release()


@pytest.mark.slow
def test_a_second_train_py_on_a_busy_run_exits_73_and_changes_nothing(tmp_path):
    first = subprocess.Popen([sys.executable, str(REPO / "train.py"), *STATE_TINY, "num_train_frames=100000",
                              f"hydra.run.dir={tmp_path}"], cwd=REPO, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while not (tmp_path / "train.csv").exists() or len(read_csv(tmp_path / "train.csv")) < 2:
            assert time.time() < deadline and first.poll() is None
            time.sleep(0.2)
        second = run_train(tmp_path, *STATE_TINY, "num_train_frames=100000", "resume=auto", check=False)
        assert second.returncode == 73, second.stderr
        assert f"PID {first.pid}" in second.stderr and "Traceback" not in second.stderr
        assert first.poll() is None   # the holder trains on
    finally:
        first.send_signal(signal.SIGTERM)
        assert first.wait(timeout=120) == 75
    frames = [int(row["frame"]) for row in read_csv(tmp_path / "train.csv")]
    assert frames == sorted(set(frames))   # one writer: no duplicated rows, never backwards
