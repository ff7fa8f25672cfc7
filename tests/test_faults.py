"""Kill -9 at random moments and resume: no duplicated or missing log rows, at most one snapshot interval lost."""

import threading
import time

import numpy as np
import pytest

from conftest import read_csv
from pixel_b2pd import snapshot as snap
from pixel_b2pd.faults import (
    concurrent_starts,
    full_disk,
    kill_and_resume,
    log_problems,
    logged_frames,
    replay_from_snapshot,
    signal_bursts,
)

# 50-frame episodes and a snapshot every 100 frames: snapshots land on episode ends, every 100 frames exactly.
RUN = ("task=cartpole_swingup", "obs=state", "agent.hidden_dim=32", "batch_size=16", "max_episode_frames=50",
       "num_seed_frames=100", "eval_every_frames=250", "num_eval_episodes=1", "snapshot_every_frames=100",
       "replay_capacity=300", "num_train_frames=1500", "use_tb=false", "progress_bar=false")


@pytest.mark.slow   # end-to-end: trains through train.py or the Workspace
def test_a_run_killed_three_times_resumes_each_time_and_logs_every_frame_once(tmp_path):
    run_dir = tmp_path / "run"
    report = kill_and_resume(run_dir, list(RUN), kills=3, seed=1)

    assert report["kills_survived"] == 3 and not report["finished_before_all_kills"]
    assert report["final_exit_code"] == 0, report.get("last_error")
    assert report["corrupt_snapshots"] == 0 and report["replay_mismatches"] == 0
    assert max(report["frames_lost"]) <= 100, "at most one snapshot interval of logged progress per kill"

    eval_frames = [int(r["frame"]) for r in read_csv(run_dir / "eval.csv")]
    assert eval_frames == list(range(0, 1501, 250))
    train = read_csv(run_dir / "train.csv")
    assert [int(r["frame"]) for r in train] == list(range(50, 1501, 50)), "one row per episode, each once"
    assert [int(r["episode"]) for r in train] == list(range(1, 31))
    assert all(v == {k: 0 for k in v} for v in [log_problems(run_dir, 1500, 250)])

    payload = snap.load(run_dir / snap.SNAPSHOT_NAME)
    assert payload["counters"]["frame"] == 1500
    replay = replay_from_snapshot(run_dir, payload)
    assert replay.total_added == 1500 + 31   # a step per frame, each episode's first observation and the next one's
    assert np.isfinite(replay.fields["reward"][np.arange(300)]).all()


@pytest.mark.slow
def test_bursts_of_sigterm_always_end_with_75_and_a_snapshot_and_lose_nothing(tmp_path):
    report = signal_bursts(tmp_path / "run", list(RUN), bursts=2, seed=3)
    assert report["survived"] == 2 and report["exit_codes"] == [75, 75], report
    assert report["final_exit_code"] == 0 and report["data_lost"] == 0


@pytest.mark.slow
def test_a_second_process_is_refused_while_the_first_trains_on(tmp_path):
    report = concurrent_starts(tmp_path / "run", list(RUN), attempts=1)
    assert report["survived"] == 1 and report["exit_codes"] == [73], report
    assert report["final_exit_code"] == 0 and report["data_lost"] == 0


@pytest.mark.slow
def test_a_full_disk_keeps_the_last_snapshot_exits_74_and_the_run_completes_later(tmp_path):
    report = full_disk(tmp_path / "run", list(RUN))
    assert report["exit_codes"] == [0, 74, 0] and report["kept_snapshot_frame"] == 750, report
    assert report["snapshot_frame_after_the_fault"] == 750 and report["survived"] == 1
    assert report["data_lost"] == 0


def test_logged_frames_sees_only_whole_rows_of_a_log_being_written(tmp_path):
    """The faults' progress poll reads train.csv while the run appends to it, a byte at a time here."""
    frames = [(50 * episode, 50) for episode in range(1, 31)]
    text = "frame,episode_length,episode_reward\n" + "".join(f"{frame},{length},1.5\n" for frame, length in frames)
    (tmp_path / "train.csv").write_text("")
    written = threading.Event()

    def append() -> None:
        with open(tmp_path / "train.csv", "a") as f:
            for char in text:
                f.write(char)
                f.flush()
                time.sleep(1e-4)
        written.set()

    writer = threading.Thread(target=append)
    writer.start()
    seen = []
    while not written.is_set():
        seen.append(logged_frames(tmp_path)["train"])
    writer.join()
    assert logged_frames(tmp_path)["train"] == frames
    assert any(0 < len(rows) < len(frames) for rows in seen)   # the polls did overlap the writing
    assert all(rows == frames[:len(rows)] for rows in seen)
