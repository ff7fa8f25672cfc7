"""End to end: train.py with tiny budgets, its logs, videos, TensorBoard events, snapshots and resume."""

import csv

import imageio.v3 as iio
import pytest
import yaml
from omegaconf import OmegaConf

from conftest import STATE_TINY, TINY, compose_config, read_csv, run_train, state_workspace
from pixel_b2pd.config import OPTIONS_NAME
from pixel_b2pd.errors import LogWriteError, SnapshotError

pytestmark = pytest.mark.slow   # end-to-end: trains through train.py or the Workspace

TIMING = {"fps", "total_time", "eval_time"}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("run")
    result = run_train(run_dir, *TINY, "save_video=true", "seed=3")
    return run_dir, result


def test_eval_rows_at_frame_zero_and_every_eval_interval(tiny_run):
    run_dir, _ = tiny_run
    rows = read_csv(run_dir / "eval.csv")
    assert [int(r["frame"]) for r in rows] == [0, 90, 180]
    assert [int(r["step"]) for r in rows] == [0, 45, 90]
    for column in ("episode", "episode_reward", "episode_length", "fps", "total_time", "critic_loss",
                   "critic_q1", "critic_target_q", "actor_loss", "actor_std"):
        assert column in rows[0]
    assert rows[-1]["critic_loss"] != "", "updates happened after the seed frames"
    assert float(rows[0]["episode_length"]) == 60.0


def test_train_rows_one_per_episode_with_counters(tiny_run):
    run_dir, result = tiny_run
    rows = read_csv(run_dir / "train.csv")
    assert [int(r["frame"]) for r in rows] == [60, 120, 180]
    assert [int(r["episode"]) for r in rows] == [1, 2, 3]
    assert "train | frame" in result.stdout, "a console line per episode"


def test_one_video_per_evaluation_that_decodes(tiny_run):
    run_dir, _ = tiny_run
    folders = list((run_dir / "video").iterdir())
    assert len(folders) == 1 and folders[0].name.startswith("walker_walk_b2pd_drqv2_pixels_s3_")
    videos = sorted(folders[0].glob("*.mp4"), key=lambda p: int(p.stem))
    assert [p.stem for p in videos] == ["0", "90", "180"]
    frames = iio.imread(videos[0])
    assert frames.shape == (31, 64, 64, 3)  # the initial frame and 30 agent steps


def test_tensorboard_events_hold_the_logged_scalars(tiny_run):
    run_dir, _ = tiny_run
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run_dir / "tb"))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert {"eval/episode_reward", "train/episode_reward", "eval/critic_loss"} <= tags
    assert [e.step for e in events.Scalars("eval/episode_reward")] == [0, 90, 180]


def test_same_seed_gives_identical_losses(tiny_run, tmp_path):
    run_dir, _ = tiny_run
    run_train(tmp_path, *TINY, "save_video=false", "seed=3", "num_train_frames=90")
    first = read_csv(run_dir / "eval.csv")[1]
    again = read_csv(tmp_path / "eval.csv")[1]
    # The frame-90 evaluation row averages the updates so far: identical, timing aside.
    assert {k: v for k, v in first.items() if k not in TIMING} == {k: v for k, v in again.items() if k not in TIMING}


def test_resume_continues_counters_without_duplicated_or_missing_rows(tmp_path):
    run_train(tmp_path, *TINY, "num_train_frames=120")
    # A killed run may have logged rows after its last snapshot: resume must drop them.
    with open(tmp_path / "eval.csv", "a", newline="") as f:
        csv.writer(f).writerow([150, 75, 2, 1.0] + [""] * 11)
    result = run_train(tmp_path, *TINY, "num_train_frames=240", f"resume={tmp_path}")
    assert "resumed" in result.stdout
    eval_frames = [int(r["frame"]) for r in read_csv(tmp_path / "eval.csv")]
    assert eval_frames == [0, 90, 180]
    train = read_csv(tmp_path / "train.csv")
    frames = [int(r["frame"]) for r in train]
    assert frames == sorted(set(frames)) and frames[0] == 60 and frames[-1] == 240
    episodes = [int(r["episode"]) for r in train]
    assert episodes == list(range(1, len(episodes) + 1))


def test_a_resumed_run_evaluates_on_new_episodes_not_its_first_ones(tmp_path):
    # No update within the budget: the policy stays the initial one, so each evaluation's return is set by the
    # episodes' start states alone, and a resumed evaluation environment seeded as at the start would replay them.
    fixed_policy = ("task=toy", "agent=sac", "num_seed_frames=1000", "eval_every_frames=60", "num_eval_episodes=2")
    state_workspace(tmp_path / "resumed", *fixed_policy, "num_train_frames=120").train()
    state_workspace(tmp_path / "resumed", *fixed_policy, "num_train_frames=240", "resume=auto").train()
    returns = [float(r["episode_reward"]) for r in read_csv(tmp_path / "resumed" / "eval.csv")]
    assert len(returns) == 5 and len(set(returns)) == 5
    # Reseeded from the frame it resumes at, a resume is reproducible.
    state_workspace(tmp_path / "again", *fixed_policy, "num_train_frames=120").train()
    state_workspace(tmp_path / "again", *fixed_policy, "num_train_frames=240", "resume=auto").train()
    assert [float(r["episode_reward"]) for r in read_csv(tmp_path / "again" / "eval.csv")] == returns


def test_resume_without_a_snapshot_says_what_to_do(tmp_path):
    result = run_train(tmp_path, *TINY, f"resume={tmp_path}", check=False)
    assert result.returncode != 0 and "No snapshot" in result.stderr and "without resume=" in result.stderr


@pytest.mark.parametrize("fails", [False, True])
def test_a_run_closes_its_environments_whether_it_finishes_or_fails(tmp_path, fails):
    workspace = state_workspace(tmp_path)
    closed = []
    for name in ("train_env", "eval_env"):
        env = getattr(workspace, name)
        env.close = lambda name=name: closed.append(name)
    if fails:
        def broken_step(action):
            raise RuntimeError("simulator crashed")
        workspace.train_env.step = broken_step
        with pytest.raises(RuntimeError, match="simulator crashed"):
            workspace.train()
    else:
        workspace.train()
    assert sorted(closed) == ["eval_env", "train_env"]


def test_resume_alone_continues_the_run_with_the_options_it_was_started_with(tmp_path):
    run_train(tmp_path, *STATE_TINY)
    result = run_train(tmp_path, f"resume={tmp_path}", "num_train_frames=150")
    assert "changed options: num_train_frames: 90 -> 150" in result.stdout
    config = OmegaConf.load(tmp_path / "config.yaml")
    assert (config.task.name, config.obs.type, config.batch_size) == ("cartpole_swingup", "state", 8)
    assert [int(r["frame"]) for r in read_csv(tmp_path / "eval.csv")] == [0, 60, 120]


def test_the_progress_bar_names_each_phase_and_shows_updates_per_second(tmp_path, monkeypatch):
    import tqdm

    phases, postfixes = [], []

    class Recording(tqdm.tqdm):
        def set_description_str(self, desc=None, refresh=True):
            phases.append(desc)
            super().set_description_str(desc, refresh)

        def set_postfix(self, ordered_dict=None, refresh=True, **kwargs):
            postfixes.append(dict(ordered_dict or {}))
            super().set_postfix(ordered_dict, refresh, **kwargs)

    monkeypatch.setattr(tqdm, "tqdm", Recording)
    workspace = state_workspace(tmp_path / "run", "progress_bar=true", "num_eval_episodes=2", "num_train_frames=120",
                                "eval_every_frames=120")
    workspace.train()
    assert phases[:4] == ["eval 1/2", "eval 2/2", "seed", "train"]
    assert phases[-2:] == ["eval 1/2", "eval 2/2"], "the evaluation at the end of the budget"
    assert any("updates/s" in p and float(p["updates/s"]) > 0 for p in postfixes)
    assert any("eval_return" in p for p in postfixes)


def test_an_error_while_shutting_down_never_hides_the_one_that_ended_the_run(tmp_path, monkeypatch):
    workspace = state_workspace(tmp_path)

    def disk_full(kind, row):
        raise LogWriteError("Could not write train.csv (No space left on device).")

    def meta_fails(frame, status):
        raise OSError(28, "No space left on device")

    workspace.logger.log = disk_full
    monkeypatch.setattr(workspace.meta, "finish", meta_fails)
    with pytest.warns(UserWarning, match="While stopping, closing meta.json failed"):
        with pytest.raises(LogWriteError, match="train.csv"):
            workspace.train()
    assert not workspace.lock.held   # released after the failing step


def test_a_shutdown_failure_after_a_finished_run_is_a_log_write_error(tmp_path, monkeypatch):
    workspace = state_workspace(tmp_path)
    monkeypatch.setattr(workspace.meta, "finish", lambda frame, status: (_ for _ in ()).throw(OSError("read-only")))
    with pytest.raises(LogWriteError, match="closing meta.json failed .*snapshot in .* are complete"):
        workspace.train()


def test_the_options_a_resume_repeats_are_stored_only_once_a_run_is_accepted(tmp_path):
    state_workspace(tmp_path, overrides=["task=cartpole_swingup", "seed=1"]).train()
    assert yaml.safe_load((tmp_path / OPTIONS_NAME).read_text()) == ["task=cartpole_swingup", "seed=1"]
    with pytest.raises(SnapshotError, match="another configuration"):
        state_workspace(tmp_path, f"resume={tmp_path}", "seed=5", overrides=["seed=5", f"resume={tmp_path}"])
    assert yaml.safe_load((tmp_path / OPTIONS_NAME).read_text()) == ["task=cartpole_swingup", "seed=1"]


def test_a_refused_resume_changes_nothing_a_later_resume_does(tmp_path):
    run_train(tmp_path, *STATE_TINY)
    refused = run_train(tmp_path, f"resume={tmp_path}", "task=cartpole_balance", "seed=9", check=False)
    assert refused.returncode == 65 and "another configuration" in refused.stderr
    # It names what differs and the options that would resume the snapshot.
    assert "seed: snapshot 1 vs this run 9" in refused.stderr
    assert "task=cartpole_swingup" in refused.stderr and "seed=1" in refused.stderr
    result = run_train(tmp_path, f"resume={tmp_path}", "num_train_frames=150")
    assert "changed options: num_train_frames: 90 -> 150" in result.stdout
    assert OmegaConf.load(tmp_path / "config.yaml").task.name == "cartpole_swingup"


def test_run_returns_each_stops_exit_code_and_prints_its_message(tmp_path, monkeypatch, capsys):
    from pixel_b2pd import trainer
    from pixel_b2pd.errors import INTERRUPTED_EXIT_CODE

    cfg = compose_config(*STATE_TINY)
    assert trainer.run(cfg.copy(), tmp_path / "ok") == 0
    assert trainer.run(compose_config(*STATE_TINY, "batch_size=0"), tmp_path / "bad") == 64
    assert "batch_size=0 is not valid" in capsys.readouterr().err

    def interrupted(self, cfg, run_dir, overrides=None):
        raise KeyboardInterrupt

    monkeypatch.setattr(trainer.Workspace, "__init__", interrupted)
    assert trainer.run(cfg.copy(), tmp_path / "interrupted") == INTERRUPTED_EXIT_CODE == 130
    assert "Interrupted before training started" in capsys.readouterr().err


def _stop_by_signal(workspace, monkeypatch):
    import os
    import signal

    original = workspace.train_env.step

    def step(action):
        os.kill(os.getpid(), signal.SIGTERM)
        return original(action)

    workspace.train_env.step = step


def _nan_loss(workspace, monkeypatch):
    original = workspace.agent.update
    workspace.agent.update = lambda batch, step: {**original(batch, step), "critic_loss": float("nan")}


def _csv_fails(workspace, monkeypatch):
    def disk_full(kind, row):
        raise LogWriteError("Could not write eval.csv (No space left on device).")

    workspace.logger.log = disk_full


@pytest.mark.parametrize("cause, exit_code, expected", [
    (None, 0, ""),
    (_nan_loss, 70, "Non-finite value"),
    (_csv_fails, 74, "eval.csv"),
    (_stop_by_signal, 75, "Stopped by SIGTERM"),
])
def test_each_row_of_the_exit_table_once_training_runs(tmp_path, monkeypatch, capsys, cause, exit_code, expected):
    from pixel_b2pd import trainer

    built = trainer.Workspace.__init__

    def with_cause(self, *args, **kwargs):
        built(self, *args, **kwargs)
        if cause is not None:
            cause(self, monkeypatch)

    monkeypatch.setattr(trainer.Workspace, "__init__", with_cause)
    assert trainer.run(compose_config(*STATE_TINY), tmp_path) == exit_code
    assert expected in capsys.readouterr().err


def test_each_row_of_the_exit_table_before_training(tmp_path, monkeypatch):
    from pixel_b2pd import trainer
    from pixel_b2pd.lock import RunLock

    run = trainer.run
    assert run(compose_config(*STATE_TINY, "discount=2"), tmp_path / "bad") == 64
    assert run(compose_config(*STATE_TINY), tmp_path / "done") == 0
    assert run(compose_config(*STATE_TINY, "seed=2", f"resume={tmp_path / 'done'}"), tmp_path / "x") == 65
    holder = RunLock(tmp_path / "done")
    holder.acquire()
    assert run(compose_config(*STATE_TINY, f"resume={tmp_path / 'done'}"), tmp_path / "x") == 73
    holder.release()
    monkeypatch.setattr(trainer.Workspace, "_set_up", lambda self, overrides: (_ for _ in ()).throw(ValueError("bug")))
    with pytest.raises(ValueError, match="bug"):   # a bug keeps its traceback (Hydra prints it, exit 1)
        run(compose_config(*STATE_TINY), tmp_path / "bug")
