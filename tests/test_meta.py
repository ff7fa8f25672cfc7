"""meta.json: code version, configuration, packages, machine and times, across a resume."""

import datetime
import json

import pytest
import torch

from conftest import TINY, run_train
from pixel_b2pd.meta import git_state

pytestmark = pytest.mark.slow   # end-to-end: trains through train.py or the Workspace


def test_meta_json_fields_and_a_resume_appending_a_session(tmp_path):
    run_train(tmp_path, *TINY, "obs=state", "task=cartpole_swingup", "seed=4", "num_train_frames=90")
    first = json.loads((tmp_path / "meta.json").read_text())
    assert first["status"] == "finished" and first["frame"] == 90
    assert ((first["task"], first["agent"], first["obs"], first["seed"])
            == ("cartpole_swingup", "b2pd_drqv2", "state", 4))
    assert first["config"]["seed"] == 4 and first["config"]["batch_size"] == 8, "the resolved config"
    assert "num_train_frames=90" in first["variant"] and not any(v.startswith("seed=") for v in first["variant"])
    assert len(first["git"]["commit"]) == 40 and isinstance(first["git"]["dirty"], bool)
    assert first["packages"]["torch"] and first["packages"]["python"]
    assert first["device"]["type"] == "cpu" and first["device"]["name"].startswith("CPU: ")
    assert first["device"]["cpu_capability"] == torch.backends.cpu.get_cpu_capability(), "the ISA a seed repeats on"
    assert first["host"]
    started = datetime.datetime.fromisoformat(first["started_at"])
    assert started <= datetime.datetime.fromisoformat(first["ended_at"])

    run_train(tmp_path, *TINY, "obs=state", "task=cartpole_swingup", "seed=4", "num_train_frames=180",
              f"resume={tmp_path}")
    second = json.loads((tmp_path / "meta.json").read_text())
    assert second["started_at"] == first["started_at"], "the run started when its first session did"
    assert second["status"] == "finished" and second["frame"] == 180
    assert [(s["start_frame"], s["end_frame"], s["status"]) for s in second["sessions"]] == [
        (0, 90, "finished"), (90, 180, "finished")]
    assert second["ended_at"] == second["sessions"][1]["ended_at"]


def test_git_state_outside_a_checkout(tmp_path):
    assert git_state(tmp_path) == {"commit": None, "dirty": None, "modified": []}
