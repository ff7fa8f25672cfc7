"""The benchmark in tiny configurations: its JSON fields, replay fill, sweeps, comparison tables and plots.

No timing is asserted: the numbers depend on the machine and its load.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from conftest import REPO
from pixel_b2pd.bench.__main__ import main
from pixel_b2pd.bench.measure import CONFIG_FIELDS, fill_replay, measure, timed_calls
from pixel_b2pd.bench.report import compare_by, compare_files, summarise
from pixel_b2pd.bench.sweep import expand
from pixel_b2pd.envs.base import TimeStep
from pixel_b2pd.replay import ReplayBuffer

STATE = ("task=cartpole_swingup", "obs=state", "agent=sac", "agent.hidden_dim=32", "batch_size=8",
         "max_episode_frames=30", "replay_capacity=500", "torch_threads=1", "bench.seed_frames=60",
         "bench.updates=2", "bench.warmup_updates=1", "bench.train_steps=4", "bench.eval_episodes=1")
MEASUREMENTS = ("seed_fps", "train_fps", "train_steps_per_s", "update_ms_mean", "update_ms_median", "sample_ms",
                "update_gflop",
                "eval_s_per_episode", "eval_act_ms", "eval_env_ms", "peak_rss_mb", "replay_bytes_per_step",
                "replay_mb")


def bench_config(*overrides: str):
    with initialize_config_dir(str(REPO / "cfgs"), version_base="1.3"):
        return compose("bench", overrides=list(overrides))


def test_a_state_measurement_has_every_field(tmp_path):
    line = measure(bench_config(*STATE, "bench.replay_fill=200"), tmp_path)
    assert set(CONFIG_FIELDS) <= line.keys()
    assert (line["task"], line["agent"], line["obs"], line["batch_size"]) == ("cartpole_swingup", "sac", "state", 8)
    assert line["precision"] in ("fp32", "bf16") and line["adam_impl"] == "fused"
    for name in MEASUREMENTS:
        assert isinstance(line[name], (int, float)) and math.isfinite(line[name]) and line[name] > 0, name
    assert line["updates_timed"] == 2
    assert line["replay_steps"] >= 200
    assert line["video_eval_s_per_episode"] is None and line["video_encode_s"] is None
    assert line["huge_pages"] is True, "importing pixel_b2pd turns them on"
    json.dumps(line)


def test_phases_sized_zero_are_skipped_and_reported_as_null(tmp_path):
    line = measure(bench_config(*STATE, "bench.train_steps=0", "bench.eval_episodes=0", "bench.flop_updates=0"),
                   tmp_path)
    for name in ("train_fps", "train_steps_per_s", "eval_s_per_episode", "eval_act_ms", "eval_env_ms", "update_gflop"):
        assert line[name] is None, name
    assert line["update_ms_median"] > 0 and line["seed_fps"] > 0


def test_flops_count_what_b2pd_adds_and_scale_with_the_batch(tmp_path):
    counts = {}
    for agent, batch in (("sac", 8), ("b2pd_sac", 8), ("sac", 16)):
        overrides = [o for o in STATE if not o.startswith(("agent=", "batch_size="))]
        counts[agent, batch] = measure(bench_config(*overrides, f"agent={agent}", f"batch_size={batch}",
                                                    "bench.train_steps=0", "bench.eval_episodes=0"),
                                       tmp_path / f"{agent}{batch}")["update_gflop"]
    # B2PD trains a prior and scores H = 10 candidates per state: several times SAC's products.
    assert counts["b2pd_sac", 8] > 2 * counts["sac", 8]
    # Every product of an update has the batch as a dimension.
    assert counts["sac", 16] == pytest.approx(2 * counts["sac", 8], rel=1e-6)


# bf16 on purpose: the warning that it is emulated on a CPU without native bfloat16 is test_build's to check.
@pytest.mark.filterwarnings("ignore:precision=bf16 on a cpu without native bfloat16")
def test_a_pixel_measurement_in_bf16_with_a_video(tmp_path):
    line = measure(bench_config("task=toy", "obs=pixels", "agent=drqv2", "image_size=32", "agent.hidden_dim=32",
                                "batch_size=8", "replay_capacity=500", "max_episode_frames=20", "torch_threads=1",
                                "precision=bf16", "bench.seed_frames=40", "bench.updates=1",
                                "bench.warmup_updates=1", "bench.train_steps=2", "bench.eval_episodes=1",
                                "bench.video=true", "video_size=32", "bench.tag=tiny"), tmp_path)
    assert (line["obs"], line["precision"], line["channels_last"], line["tag"]) == ("pixels", "bf16", True, "tiny")
    assert line["replay_bytes_per_step"] == 3 * 32 * 32 + 4 * 2 + 4 + 4 + 4 + 1
    assert line["video_eval_s_per_episode"] > 0 and line["video_encode_s"] > 0
    assert list((tmp_path / "video").glob("*.mp4"))


def make_replay(capacity: int = 1000) -> ReplayBuffer:
    replay = ReplayBuffer(capacity, (1, 2, 2), np.uint8, frame_stack=2, action_shape=(1,), nstep=2, discount=0.9)
    for episode in range(3):
        for t in range(6):
            observation = np.full((2, 2, 2), 10 * episode + t, np.uint8)
            replay.add(TimeStep(observation, float(t), 1.0, first=t == 0, last=t == 5),
                       None if t == 0 else np.full(1, t, np.float32))
    replay.add(TimeStep(np.zeros((2, 2, 2), np.uint8), 0.0, 1.0, first=True, last=False))   # cut short by the fill
    return replay


def test_replay_fill_repeats_whole_episodes():
    replay = make_replay()
    fill_replay(replay, 50)
    assert len(replay) == 50
    positions = np.arange(50)
    episode_step = replay.fields["episode_step"][positions]
    assert episode_step[19] == 0 and episode_step[20] == 1, "the copy after the 19 stored entries starts an episode"
    assert replay.fields["last"][49], "the fill ends an episode"
    batch = replay.sample(200)
    # Frame stacks never mix episodes: the older frame is the newer one or one step before it.
    newer, older = batch["obs"][:, 1, 0, 0].astype(int), batch["obs"][:, 0, 0, 0].astype(int)
    assert np.all((newer - older == 1) | (newer == older))
    with pytest.raises(ValueError, match="wrapped"):
        small = make_replay(capacity=10)
        fill_replay(small, 10)


def test_timed_calls_times_each_call_and_restores_the_method():
    class Counter:
        def add(self, x):
            return x + 1

    counter = Counter()
    with timed_calls(counter, "add") as durations:
        assert counter.add(1) == 2 and counter.add(2) == 3
    assert len(durations) == 2 and all(d >= 0 for d in durations)
    assert "add" not in vars(counter)


def test_sweep_expansion_as_hydra_reads_overrides():
    assert expand(["agent=sac", "batch_size=64,128", "precision=fp32,bf16"]) == [
        ["agent=sac", "batch_size=64", "precision=fp32"], ["agent=sac", "batch_size=64", "precision=bf16"],
        ["agent=sac", "batch_size=128", "precision=fp32"], ["agent=sac", "batch_size=128", "precision=bf16"]]
    assert expand(["agent=sac", "batch_size=64,128", "image_size=64,84"], separately=True) == [
        ["agent=sac", "batch_size=64"], ["agent=sac", "batch_size=128"],
        ["agent=sac", "image_size=64"], ["agent=sac", "image_size=84"]]
    assert expand(["agent=sac", "agent.adam_betas=[0.9,0.99]"]) == [["agent=sac", "agent.adam_betas=[0.9,0.99]"]]


def line(**fields) -> dict:
    base = {"task": "walker_walk", "agent": "drqv2", "obs": "pixels", "device": "cpu", "device_name": "cpu",
            "torch_threads": 1, "precision": "fp32", "channels_last": True, "adam_impl": "fused", "batch_size": 256,
            "nstep": 3, "image_size": 84, "action_repeat": 2, "replay_steps": 500, "train_fps": 4.0,
            "update_ms_median": 800.0, "sample_ms": 20.0, "peak_rss_mb": 1000.0, "tag": None}
    return {**base, **fields}


def test_repeats_are_summarised_by_their_median():
    rows = summarise([line(train_fps=1.0), line(train_fps=3.0), line(train_fps=8.0), line(agent="sac")])
    drqv2 = next(row for row in rows.values() if row["agent"] == "drqv2")
    assert drqv2["n"] == 3 and drqv2["train_fps"] == 3.0


def test_comparison_tables_of_two_runs_and_of_two_configurations():
    before = [line(), line(agent="b2pd_drqv2", update_ms_median=900.0)]
    after = [line(update_ms_median=400.0, train_fps=8.0), line(agent="sac")]
    table = compare_files(before, after, ("before", "after"), ("train_fps", "update_ms_median"))
    rows = [row for row in table.splitlines() if row.startswith("| drqv2")]
    assert len(rows) == 1 and "| 2.00 |" in rows[0] and "| 0.50 |" in rows[0], table
    assert "b2pd_drqv2" not in table and "sac" not in table, "only configurations measured in both"
    by = compare_by([line(), line(precision="bf16", update_ms_median=200.0)], "precision", ("update_ms_median",))
    assert "precision=fp32" in by and "precision=bf16" in by and "| 0.25 |" in by
    with pytest.raises(SystemExit, match="nothing to compare"):
        compare_by([line()], "precision")
    with pytest.raises(SystemExit, match="in common"):
        compare_files([line()], [line(task="cheetah_run")], ("a", "b"))


def test_compare_and_plot_commands_on_files(tmp_path, capsys):
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    a.write_text("\n".join(json.dumps(line(batch_size=size, update_ms_median=size * 2.0)) for size in (64, 128, 256)))
    b.write_text("\n".join(json.dumps(line(batch_size=size, update_ms_median=size * 1.0)) for size in (64, 128, 256)))
    assert main(["compare", str(a), str(b), "--metrics", "update_ms_median"]) == 0
    table = capsys.readouterr().out
    assert table.count("| 0.50 |") == 3 and "batch_size" in table
    assert main(["plot", str(a), "--output", str(tmp_path / "curves.png")]) == 0
    assert (tmp_path / "curves.png").stat().st_size > 0
    (tmp_path / "bad.jsonl").write_text("{not json\n")
    with pytest.raises(SystemExit, match="line 1 is not a JSON line"):
        main(["compare", str(tmp_path / "bad.jsonl"), "--by", "precision"])


@pytest.mark.slow
def test_sweep_command_measures_each_configuration_in_its_own_process(tmp_path):
    output = tmp_path / "sweep.jsonl"
    result = subprocess.run([sys.executable, "-m", "pixel_b2pd.bench", "sweep", "--output", str(output), *STATE,
                             "bench.eval_episodes=0", "bench.train_steps=2", f"hydra.run.dir={tmp_path}/run",
                             "batch_size=4,8"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = [json.loads(text) for text in output.read_text().splitlines()]
    assert [entry["batch_size"] for entry in lines] == [4, 8]
    assert lines[0]["tag"].endswith("batch_size=4") and lines[0]["eval_s_per_episode"] is None


def test_the_sb3_comparison_explains_how_to_install_sb3(monkeypatch):
    from pixel_b2pd.bench import sb3

    monkeypatch.setitem(sys.modules, "stable_baselines3", None)   # importing it raises ImportError
    with pytest.raises(SystemExit, match="throwaway"):
        sb3._sb3_model(256, 256, 100, 0)
