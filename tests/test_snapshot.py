"""Snapshots hold data only, load with weights_only=True, and are never overwritten when they cannot be used."""

import errno
import json
import os
import pickle
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch

from conftest import read_csv, state_workspace
from pixel_b2pd import snapshot as snap
from pixel_b2pd.errors import ConfigError, SnapshotError, SnapshotWriteError


def train(run_dir, *overrides):
    workspace = state_workspace(run_dir, *overrides)
    workspace.train()
    return workspace


@pytest.fixture(scope="module")
def trained_once(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("trained")
    train(run_dir)
    return run_dir


@pytest.fixture
def finished(trained_once, tmp_path):
    """A finished run of its own for each test: a copy of one trained run (a run is a folder of files)."""
    shutil.copytree(trained_once, tmp_path, dirs_exist_ok=True)
    return tmp_path


def leaves(value):
    if isinstance(value, dict):
        for item in value.values():
            yield from leaves(item)
    elif isinstance(value, (list, tuple)):
        for item in value:
            yield from leaves(item)
    else:
        yield value


def test_every_part_is_data_that_loads_with_weights_only(finished):
    payload = torch.load(finished / snap.SNAPSHOT_NAME, weights_only=True)
    assert set(snap.REQUIRED) <= set(payload)
    assert payload["counters"]["frame"] == 90
    allowed = (torch.Tensor, int, float, str, bool, type(None))
    assert all(isinstance(leaf, allowed) for leaf in leaves(payload))
    assert {"python", "numpy", "torch"} <= set(payload["rng"])


class RunsCode:
    def __reduce__(self):
        return (os.system, ("touch pwned",))


def test_a_snapshot_that_would_run_code_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / snap.SNAPSHOT_NAME
    with open(path, "wb") as f:
        pickle.dump({"format": snap.FORMAT_VERSION, "agent": RunsCode()}, f, protocol=2)
    with pytest.raises(SnapshotError, match="only tensors, numbers and strings are loaded, never code"):
        snap.load(path)
    assert not (tmp_path / "pwned").exists()


@pytest.mark.parametrize("resume", ["dir", "auto", None])
def test_a_truncated_snapshot_is_refused_and_left_as_it_is(finished, resume):
    path = finished / snap.SNAPSHOT_NAME
    path.write_bytes(path.read_bytes()[:1000])
    before = path.read_bytes()
    with pytest.raises(SnapshotError, match="cannot be read.*left as it is"):
        train(finished, f"resume={finished if resume == 'dir' else resume}".replace("None", "null"),
              "num_train_frames=150")
    assert path.read_bytes() == before


@pytest.mark.parametrize("override, difference", [
    ("task=cartpole_balance", "task: snapshot 'cartpole_swingup' vs this run 'cartpole_balance'"),
    ("agent=drqv2", "agent: snapshot 'b2pd_drqv2' vs this run 'drqv2'"),
    ("frame_stack=2", "obs_shape: snapshot [5] vs this run [10]"),
])
def test_a_snapshot_of_another_configuration_is_refused_and_kept(finished, override, difference):
    before = (finished / snap.SNAPSHOT_NAME).read_bytes()
    with pytest.raises(SnapshotError, match="another configuration") as error:
        train(finished, override, f"resume={finished}")
    assert difference in str(error.value)
    assert (finished / snap.SNAPSHOT_NAME).read_bytes() == before


def test_networks_that_do_not_fit_are_refused(finished):
    with pytest.raises(SnapshotError, match="do not fit this agent"):
        train(finished, "agent.hidden_dim=16", f"resume={finished}")


def test_a_new_run_never_takes_over_a_directory_with_a_snapshot_or_logs(finished, tmp_path_factory):
    before = (finished / snap.SNAPSHOT_NAME).read_bytes()
    with pytest.raises(ConfigError, match=r"already holds the snapshot of a run .*frame 90.*resume="):
        train(finished)
    assert (finished / snap.SNAPSHOT_NAME).read_bytes() == before
    logs_only = tmp_path_factory.mktemp("logs_only")
    (logs_only / "train.csv").write_text("frame\n30\n")
    with pytest.raises(ConfigError, match="stopped before its first snapshot.*resume=auto"):
        train(logs_only)


@pytest.mark.slow
def test_resume_auto_continues_a_snapshot_or_starts_over(finished, tmp_path_factory):
    workspace = train(finished, "resume=auto", "num_train_frames=150")
    assert workspace.global_frame == 150
    logs_only = tmp_path_factory.mktemp("logs_only")
    (logs_only / "train.csv").write_text("frame,step\n30,30\n")
    train(logs_only, "resume=auto")
    assert [line.split(",")[0] for line in (logs_only / "train.csv").read_text().splitlines()[1:]] == \
        ["30", "60", "90"], "the stale row was dropped"


@pytest.mark.slow
def test_a_requeued_submitit_job_resumes_its_own_snapshot_only(tmp_path, monkeypatch):
    monkeypatch.setattr(snap, "submitit_job_id", lambda: "4242_0")
    train(tmp_path)
    assert snap.load(tmp_path / snap.SNAPSHOT_NAME)["job_id"] == "4242_0"
    assert train(tmp_path, "num_train_frames=150").global_frame == 150   # the requeue of the same job
    monkeypatch.setattr(snap, "submitit_job_id", lambda: "4343_0")
    with pytest.raises(ConfigError, match="already holds the snapshot"):
        train(tmp_path, "num_train_frames=210")   # another job never resumes it silently


def test_claim_rules_without_a_directory_to_take_over(tmp_path):
    assert snap.claim_run_dir(tmp_path, None, None) == (None, False)
    assert snap.claim_run_dir(tmp_path, "auto", None) == (None, False)
    with pytest.raises(SnapshotError, match="No snapshot"):
        snap.claim_run_dir(tmp_path, str(tmp_path), None)


@pytest.mark.slow
def test_a_failed_snapshot_write_warns_and_keeps_the_previous_snapshot(tmp_path, monkeypatch):
    original, calls, kept = snap.atomic_save, [], []

    def disk_full_the_second_time(payload, path):
        calls.append(payload["counters"]["frame"])
        if len(calls) == 2:
            kept.append(snap.load(tmp_path / snap.SNAPSHOT_NAME)["counters"]["frame"])
            raise OSError(errno.ENOSPC, "No space left on device")
        original(payload, path)

    monkeypatch.setattr(snap, "atomic_save", disk_full_the_second_time)
    with pytest.warns(UserWarning, match="snapshot of frame 120 .*No space left.*snapshot of frame 60 is kept"):
        workspace = train(tmp_path, "num_train_frames=150")   # training goes on to the end
    assert calls == [60, 120, 150] and kept == [60] and workspace.failed_snapshots == 1
    assert snap.load(tmp_path / snap.SNAPSHOT_NAME)["counters"]["frame"] == 150
    assert [r["frame"] for r in read_csv(tmp_path / "train.csv")] == ["30", "60", "90", "120", "150"]


@pytest.mark.slow
def test_a_resume_from_a_snapshot_at_an_evaluation_frame_logs_that_evaluation_once(tmp_path, monkeypatch):
    # The run is "killed" right before its final snapshot: the snapshot of frame 60 is the last one.
    kept = tmp_path.parent / f"{tmp_path.name}_kept"
    original = snap.atomic_save

    def keep_the_first(payload, path):
        original(payload, path)
        if payload["counters"]["frame"] == 60:
            shutil.copytree(tmp_path, kept)

    monkeypatch.setattr(snap, "atomic_save", keep_the_first)
    train(tmp_path)   # its logs hold the rows up to frame 90
    shutil.rmtree(tmp_path / "replay")
    shutil.copytree(kept / "replay", tmp_path / "replay")
    shutil.copy(kept / snap.SNAPSHOT_NAME, tmp_path / snap.SNAPSHOT_NAME)
    train(tmp_path, f"resume={tmp_path}", "num_train_frames=150")
    assert [r["frame"] for r in read_csv(tmp_path / "eval.csv")] == ["0", "60", "120"]
    assert [r["frame"] for r in read_csv(tmp_path / "train.csv")] == ["30", "60", "90", "120", "150"]


def test_a_full_disk_inside_torch_save_is_a_write_failure_that_keeps_the_previous_file(tmp_path):
    # A file-size limit makes the zip writer fail the way a full disk does ("unexpected pos", a RuntimeError).
    code = """
import resource, signal, sys, torch
from pathlib import Path
from pixel_b2pd import snapshot as snap
path = Path(sys.argv[1])
snap.atomic_save({"small": torch.zeros(4)}, path)
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 20, 1 << 20))
try:
    snap.atomic_save({"large": torch.zeros(1 << 20)}, path)
except OSError as error:
    print("OSError", error)
"""
    path = tmp_path / snap.SNAPSHOT_NAME
    result = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert result.stdout.startswith("OSError"), result.stderr[-2000:]
    assert set(torch.load(path, weights_only=True)) == {"small"}
    assert [p.name for p in tmp_path.iterdir()] == [snap.SNAPSHOT_NAME]   # no temporary file left


@pytest.mark.slow
def test_a_run_whose_final_snapshot_cannot_be_written_ends_with_exit_code_74(tmp_path, monkeypatch):
    def disk_full(payload, path):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(snap, "atomic_save", disk_full)
    with pytest.warns(UserWarning, match="Could not write the snapshot"):
        with pytest.raises(SnapshotWriteError, match=r"final snapshot could not be written .*No space left.*"
                                                     r"2 snapshot write\(s\).*there is no earlier snapshot"):
            train(tmp_path)
    assert SnapshotWriteError.exit_code == 74
    assert [r["frame"] for r in read_csv(tmp_path / "eval.csv")] == ["0", "60"]   # the logs are complete
    assert json.loads((tmp_path / "meta.json").read_text())["status"] == "failed"


@pytest.mark.parametrize("damage, message", [
    ("empty", r"cannot be read \(EOFError"),
    ("rng", "malformed .*KeyError"),
    ("segment", "fewer entries than its name says"),
])
def test_every_malformed_snapshot_is_the_unreadable_snapshot_error(finished, damage, message):
    path = finished / snap.SNAPSHOT_NAME
    if damage == "empty":
        path.write_bytes(b"")
    elif damage == "rng":
        payload = torch.load(path, weights_only=True)
        del payload["rng"]["numpy"]
        torch.save(payload, path)
    else:
        payload = torch.load(path, weights_only=True)
        name, begin, end = payload["replay"]["segments"][-1]
        with np.load(finished / "replay" / name) as data:
            arrays = {key: data[key][:-1] for key in data.files}
        np.savez(finished / "replay" / name, **arrays)
    before = path.read_bytes()
    with pytest.raises(SnapshotError, match=message):
        train(finished, f"resume={finished}", "num_train_frames=150")
    assert path.read_bytes() == before


def test_the_refusal_of_a_foreign_pickle_never_advises_weights_only_false(tmp_path):
    path = tmp_path / snap.SNAPSHOT_NAME
    torch.save({"format": snap.FORMAT_VERSION, "agent": RunsCode}, path)
    with pytest.raises(SnapshotError) as error:
        snap.load(path)
    message = str(error.value)
    assert "Unsupported global" in message and "will likely succeed" not in message
    assert "never needs more, so do not load it with weights_only=False" in message


def test_the_counters_round_trip_with_the_keys_of_format_3():
    counters = snap.Counters(global_step=30, global_episode=2, total_time=1.5, next_eval_frame=60,
                             next_snapshot_frame=90, started_at="20261215-101500")
    state = counters.state(frame=60)
    assert set(state) == {"frame", "global_step", "global_episode", "total_time", "next_eval_frame",
                          "next_snapshot_frame", "started_at"}   # what snapshots of format 3 hold
    assert snap.Counters.from_state(state) == counters
    with pytest.raises(KeyError):
        snap.Counters.from_state({k: v for k, v in state.items() if k != "total_time"})


def test_config_changes_name_each_changed_option_and_those_one_side_did_not_record():
    before = {"seed": 1, "agent": {"lr": 1e-3, "b2pd": None, "removed": 2}}
    after = {"seed": 1, "agent": {"lr": 3e-4, "b2pd": None, "trunk_tanh": True}, "new": None}
    assert snap.config_changes(before, after) == [
        "agent.lr: 0.001 -> 0.0003", "agent.removed: 2 -> (not recorded)", "agent.trunk_tanh: (not recorded) -> True",
        "new: (not recorded) -> None"]
    assert snap.config_changes(before, before) == []
