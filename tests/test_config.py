import subprocess
import sys

import pytest
from omegaconf import OmegaConf

from conftest import REPO, compose_config
from pixel_b2pd.errors import ConfigError


def test_paper_task_carries_drqv2_per_task_settings():
    cfg = compose_config("task=walker_walk", "agent=drqv2")
    assert (cfg.batch_size, cfg.nstep, cfg.action_repeat, cfg.frame_stack) == (512, 1, 2, 3)
    assert cfg.agent.stddev_schedule == "linear(1.0,0.1,100000)"
    assert cfg.num_train_frames == 1_100_000
    medium = compose_config("task=cheetah_run")
    assert (medium.batch_size, medium.nstep) == (256, 3)
    assert medium.agent.stddev_schedule == "linear(1.0,0.1,500000)"
    assert medium.num_train_frames == 3_100_000


@pytest.mark.parametrize("agent, distill, zeta_norm", [
    ("b2pd_sac", "rkl", "batch"), ("b2pd_rad", "rkl", "batch"), ("b2pd_td3", "mse", "batch"),
    ("b2pd_drqv2", "mse", "positive"),
])
def test_each_b2pd_agent_defaults_to_the_reading_the_study_chose(agent, distill, zeta_norm):
    # docs/results/b2pd_study.md: rkl from stage 1, zeta over the winning states for DrQ-v2 from stage 3.
    cfg = compose_config("task=toy", f"agent={agent}")
    assert (cfg.agent.b2pd.distill, cfg.agent.b2pd.zeta_norm) == (distill, zeta_norm)


def test_command_line_overrides_win_over_tuned_defaults():
    cfg = compose_config("task=walker_walk", "batch_size=64", "nstep=5")
    assert (cfg.batch_size, cfg.nstep) == (64, 5)


@pytest.mark.parametrize("task, difficulty_frames", [
    ("finger_spin", 1_100_000), ("quadruped_walk", 3_100_000), ("humanoid_run", 30_100_000),
    ("cup_catch", 1_100_000),
])
def test_any_dmc_task_resolves_without_a_yaml(task, difficulty_frames):
    assert not (REPO / "cfgs" / "task" / f"{task}.yaml").exists()
    cfg = compose_config(f"task={task}")
    assert cfg.task.name == task and cfg.task.suite == "dmc"
    assert cfg.num_train_frames == difficulty_frames


def test_state_mode_uses_action_repeat_one_and_no_frame_stack():
    cfg = compose_config("task=cheetah_run", "obs=state")
    assert (cfg.action_repeat, cfg.frame_stack) == (1, 1)
    OmegaConf.resolve(cfg)


@pytest.mark.slow
@pytest.mark.parametrize("override, group", [("task=walker_wlak", "task"), ("agent=drq", "agent"),
                                             ("obs=rgb", "obs")])
def test_unknown_names_fail_at_once_listing_valid_ones(override, group):
    result = subprocess.run([sys.executable, str(REPO / "train.py"), override], cwd=REPO,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 64
    assert f"Available options in '{group}'" in result.stderr
    expected = {"task": "walker_walk", "agent": "drqv2", "obs": "pixels"}[group]
    assert expected in result.stderr


def test_resume_restores_the_runs_options_and_the_command_line_wins(tmp_path, capsys):
    from pixel_b2pd.config import with_resumed_options

    (tmp_path / ".hydra").mkdir()
    (tmp_path / ".hydra" / "overrides.yaml").write_text(
        "- task=toy\n- obs=state\n- seed=2\n- +agent.extra=1\n- num_train_frames=1000\n")
    line = ["num_train_frames=5000", f"resume={tmp_path}", "agent.extra=3"]
    assert with_resumed_options(line) == ["task=toy", "obs=state", "seed=2", *line]
    assert with_resumed_options(["resume=auto", "seed=4"]) == ["resume=auto", "seed=4"]
    assert with_resumed_options(["seed=4"]) == ["seed=4"]
    (tmp_path / "elsewhere").mkdir()   # a directory without stored options: the command line as it is
    assert with_resumed_options([f"resume={tmp_path / 'elsewhere'}"]) == [f"resume={tmp_path / 'elsewhere'}"]
    (tmp_path / ".hydra" / "overrides.yaml").write_text("- task=toy\n  - : [\n")
    assert with_resumed_options([f"resume={tmp_path}"]) == [f"resume={tmp_path}"]
    assert "unreadable" in capsys.readouterr().err


def test_the_projects_own_record_of_the_options_wins_over_hydras(tmp_path):
    from pixel_b2pd.config import OPTIONS_NAME, with_resumed_options

    (tmp_path / ".hydra").mkdir()
    (tmp_path / ".hydra" / "overrides.yaml").write_text("- task=hopper\n")   # what a refused command wrote
    (tmp_path / OPTIONS_NAME).write_text("- task=toy\n- seed=2\n")
    assert with_resumed_options([f"resume={tmp_path}"]) == ["task=toy", "seed=2", f"resume={tmp_path}"]


def test_a_resume_that_names_no_run_directory_is_refused_and_creates_nothing(tmp_path):
    from pixel_b2pd.config import with_resumed_options

    missing = tmp_path / "no" / "run"
    with pytest.raises(ConfigError, match="no such directory.*nothing was created"):
        with_resumed_options([f"resume={missing}"])
    assert not (tmp_path / "no").exists()
    (tmp_path / "snapshot.pt").write_bytes(b"")
    with pytest.raises(ConfigError, match=f"is a file.*resume={tmp_path}[.]"):
        with_resumed_options([f"resume={tmp_path / 'snapshot.pt'}"])


def test_a_run_directory_that_cannot_be_written_is_refused_before_hydra_creates_it(tmp_path):
    from pixel_b2pd.config import check_run_dir_writable

    (tmp_path / "file").write_text("")
    for bad in (tmp_path / "file" / "run", "/proc/pixel_b2pd_test/run"):
        with pytest.raises(ConfigError, match="cannot be created or written.*hydra.run.dir="):
            check_run_dir_writable([f"hydra.run.dir={bad}"])
    check_run_dir_writable([f"hydra.run.dir={tmp_path / 'new' / 'run'}"])
    assert (tmp_path / "new" / "run").is_dir()


@pytest.mark.slow
@pytest.mark.parametrize("argument",
                         ["resume={tmp}/missing", "resume={tmp}/snapshot.pt", "hydra.run.dir={tmp}/file/run"])
def test_train_py_refuses_unusable_paths_with_exit_64_and_no_traceback(tmp_path, argument):
    (tmp_path / "snapshot.pt").write_bytes(b"")
    (tmp_path / "file").write_text("")
    result = subprocess.run([sys.executable, str(REPO / "train.py"), argument.format(tmp=tmp_path)], cwd=REPO,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 64 and "Traceback" not in result.stderr, result.stderr[-2000:]
    assert not (tmp_path / "missing").exists()
