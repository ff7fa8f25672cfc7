"""Real sweeps through Hydra's joblib and submitit_local launchers, read back by ``table``."""

import json
import subprocess
import sys

import pytest

from conftest import REPO, TINY
from pixel_b2pd.analysis import table
from pixel_b2pd.analysis.runs import find_runs

pytestmark = pytest.mark.slow   # end-to-end: trains through train.py or the Workspace

STATE = ("task=cartpole_swingup", "agent=drqv2", "obs=state", *TINY)


def run_sweep(sweep_dir, *overrides: str) -> str:
    """``python train.py -m ...`` into ``sweep_dir``; its console output."""
    result = subprocess.run([sys.executable, str(REPO / "train.py"), "-m", *STATE, *overrides,
                             f"hydra.sweep.dir={sweep_dir}"], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-5000:]
    return result.stdout + result.stderr


def test_joblib_sweep_runs_both_jobs_in_the_documented_layout(tmp_path):
    output = run_sweep(tmp_path, "seed=1,2", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2")
    assert "Joblib.Parallel(n_jobs=2" in output
    run_dirs = sorted(p.parent for p in tmp_path.glob("*/*/*/eval.csv"))
    assert [p.relative_to(tmp_path).as_posix() for p in run_dirs] == [
        "cartpole_swingup/drqv2_state/s1", "cartpole_swingup/drqv2_state/s2"]
    for run_dir in run_dirs:
        meta = json.loads((run_dir / "meta.json").read_text())
        # Two jobs share the machine: each gets half of its cores (at least one thread).
        assert meta["device"]["torch_threads"] == max(1, meta["device"]["cpu_count"] // 2)
    runs = find_runs([tmp_path])
    assert sorted(r.seed for r in runs.runs) == [1, 2]
    text = table.report(runs, aggregates=False)
    assert "| cartpole_swingup |" in text and "(n=2)" in text


def test_submitit_local_runs_the_same_code_path(tmp_path):
    run_sweep(tmp_path, "seed=3", "hydra/launcher=submitit_local")
    run_dir = tmp_path / "cartpole_swingup" / "drqv2_state" / "s3"
    assert (run_dir / "eval.csv").exists() and (tmp_path / ".submitit").is_dir()
    meta = json.loads((run_dir / "meta.json").read_text())
    assert meta["status"] == "finished" and meta["seed"] == 3
    text = table.report(find_runs([tmp_path]), aggregates=False)
    assert "| cartpole_swingup |" in text and "(n=1)" in text
