"""Every run list under docs/results (the study's stages, the baselines' runs) expands, through the runner's
dry run, into train.py commands whose configurations compose and validate: a typo there would otherwise show
only once a queue of CPU-hours reaches that line."""

import shlex
import subprocess
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from conftest import REPO
from pixel_b2pd.validation import validate

RUNNER = REPO / "docs" / "results" / "b2pd_study" / "study.sh"
RUN_LISTS = sorted(path for path in (REPO / "docs" / "results").rglob("*.txt")
                   if any(line.startswith("frames:") for line in path.read_text().splitlines()))


def dry_run(run_list: Path, out: Path, *seeds: str) -> list[list[str]]:
    """The overrides of each command the runner would start, in its order."""
    printed = subprocess.run(["bash", str(RUNNER), str(run_list), str(out), *seeds],
                             env={"DRY_RUN": "1", "PATH": "/usr/bin:/bin"}, capture_output=True, text=True,
                             check=True).stdout.splitlines()
    commands = [shlex.split(line.split("python train.py ", 1)[1].split(" >> ", 1)[0]) for line in printed]
    return [[arg for arg in command if not arg.startswith("hydra.")] for command in commands]


def test_the_run_lists_are_found():
    names = {path.relative_to(REPO / "docs" / "results").as_posix() for path in RUN_LISTS}
    assert {"baselines/runs.txt", "b2pd_study/stage1.txt", "b2pd_study/stage2.txt"} <= names


@pytest.mark.slow   # Hydra composes each configuration in about 0.2 s
@pytest.mark.parametrize("run_list", RUN_LISTS, ids=lambda path: path.relative_to(REPO).as_posix())
def test_every_run_of_a_run_list_composes_and_validates(run_list, tmp_path):
    configurations = [line.split()[0] for line in run_list.read_text().splitlines()
                      if line.strip() and not line.startswith(("#", "common:", "frames:", "set "))]
    commands = dry_run(run_list, tmp_path / "out", "1")
    assert len(commands) == len(configurations), "one command per configuration and seed"
    assert not (tmp_path / "out").exists(), "a dry run creates nothing"
    with initialize_config_dir(str(REPO / "cfgs"), version_base="1.3"):
        for overrides in commands:
            assert not any("$" in arg for arg in overrides), f"an undefined variable in {overrides}"
            validate(compose("config", overrides=overrides), overrides)


def test_the_runner_skips_a_finished_run_and_gives_each_seed_its_own_folder(tmp_path):
    run_list = tmp_path / "runs.txt"
    run_list.write_text("common: obs=state\nframes: 2000\nset small agent.hidden_dim=32\n"
                        "toy/sac task=toy agent=sac $small\ntoy/td3 task=toy agent=td3\n")
    finished = tmp_path / "out" / "toy" / "sac" / "s1"
    finished.mkdir(parents=True)
    (finished / "eval.csv").write_text("frame,episode_reward\n0,1.0\n2000,3.0\n")
    commands = dry_run(run_list, tmp_path / "out", "1", "2")
    assert commands == [["obs=state", "num_train_frames=2000", "seed=1", "task=toy", "agent=td3", "resume=auto"],
                        ["obs=state", "num_train_frames=2000", "seed=2", "task=toy", "agent=sac",
                         "agent.hidden_dim=32", "resume=auto"],
                        ["obs=state", "num_train_frames=2000", "seed=2", "task=toy", "agent=td3", "resume=auto"]]


def test_the_runners_status_shows_each_runs_last_evaluation(tmp_path):
    run_list = tmp_path / "runs.txt"
    run_list.write_text("common: obs=state\nframes: 2000\ntoy/sac task=toy agent=sac\ntoy/td3 task=toy agent=td3\n")
    header = "frame,step,episode,episode_reward,episode_length\n"
    for name, rows in (("sac", "0,0,0,1.25,60\n2000,2000,3,7.5,60\n"), ("td3", "0,0,0,2.0,60\n1000,1000,1,3.0,60\n")):
        (tmp_path / "out" / "toy" / name / "s1").mkdir(parents=True)
        (tmp_path / "out" / "toy" / name / "s1" / "eval.csv").write_text(header + rows)
    printed = subprocess.run(["bash", str(RUNNER), str(run_list), str(tmp_path / "out"), "1", "2"],
                             env={"STATUS": "1", "PATH": "/usr/bin:/bin"}, capture_output=True, text=True,
                             check=True).stdout.splitlines()
    assert printed == ["toy/sac s1 2000 7.5 done", "toy/td3 s1 1000 3.0 partial", "toy/sac s2 - - not started",
                       "toy/td3 s2 - - not started"]


def test_the_runner_hands_train_py_quoted_overrides_intact(tmp_path):
    # A stand-in for python on PATH records the arguments each run is started with.
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "python").write_text('#!/bin/sh\nprintf "%s\\n" "$@"\n')
    (bin_dir / "python").chmod(0o755)
    run_list = tmp_path / "runs.txt"
    run_list.write_text("common: obs=pixels \"agent.stddev_schedule='linear(1.0,0.1,10000)'\"\nframes: 2000\n"
                        "toy/drqv2 task=toy agent=drqv2\n")
    out = tmp_path / "out"
    subprocess.run(["bash", str(RUNNER), str(run_list), str(out), "1"], env={"PATH": f"{bin_dir}:/usr/bin:/bin"},
                   check=True, capture_output=True, text=True)
    started = (out / "toy" / "drqv2" / "s1.log").read_text().splitlines()
    assert started[1:] == dry_run(run_list, tmp_path / "dry", "1")[0] + [f"hydra.run.dir={out}/toy/drqv2/s1"]
    assert "agent.stddev_schedule='linear(1.0,0.1,10000)'" in started


@pytest.mark.skipif(not (REPO / ".git").exists(), reason="needs the repository's git checkout")
@pytest.mark.parametrize("path", ["baselines/runs/hopper/td3/s1/eval.csv", "b2pd_study/stage2/hopper/sac/s1/train.csv",
                                  "any_study/runs/toy/sac/s3/config.yaml"])
def test_the_logs_behind_the_results_are_not_ignored_by_git(path):
    # "runs/" is ignored everywhere else (train.py's default output); a log left out here is a table no one can
    # regenerate from a clone.
    ignored = subprocess.run(["git", "check-ignore", "-q", f"docs/results/{path}"], cwd=REPO)
    assert ignored.returncode == 1, f"git ignores docs/results/{path}"
