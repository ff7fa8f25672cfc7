"""The toy figure from saved trajectories: panel grid, image size, density where the states are."""

import matplotlib.image as mpimg
import numpy as np
import pytest

from pixel_b2pd.analysis.__main__ import main
from pixel_b2pd.analysis.runs import find_runs
from pixel_b2pd.analysis.toy_heatmap import NoTrajectoriesError, density, heatmap_figure, write_toy_heatmap
from pixel_b2pd.envs import toy
from synthetic_runs import make_run

CHECKPOINTS = (30_000, 50_000, 100_000, 150_000, 200_000)


def save_trajectories(run_dir, frame, centre, seed):
    rng = np.random.default_rng(seed)
    states = np.clip(rng.normal(centre, 0.2, size=(500, 2)), 0, 6).astype(np.float32)
    (run_dir / "trajectories").mkdir(exist_ok=True)
    np.savez(run_dir / "trajectories" / f"frame_{frame}.npz", states=states, episode=np.repeat(np.arange(5), 100),
             rewards=np.zeros(5), frame=frame, step=frame, policy="explore")


@pytest.fixture
def toy_runs(tmp_path):
    for seed in (1, 2):
        sac = make_run(tmp_path, "toy", "sac", seed, [0.0], suite="toy")
        b2pd = make_run(tmp_path, "toy", "b2pd_sac", seed, [0.0], suite="toy")
        for frame in CHECKPOINTS:
            save_trajectories(sac, frame, (1.0, 1.0), seed)
            if frame != 30_000:
                save_trajectories(b2pd, frame, (5.0, 5.0), seed)
    return tmp_path


def test_density_peaks_where_the_states_are():
    states = np.random.default_rng(0).normal((4.5, 1.5), 0.1, size=(2000, 2))
    grid = density(states, 0.0, 6.0, resolution=60)
    row, col = np.unravel_index(grid.argmax(), grid.shape)
    assert grid.max() == 1.0 and abs((col + 0.5) * 0.1 - 4.5) < 0.2 and abs((row + 0.5) * 0.1 - 1.5) < 0.2
    assert grid[:, :20].max() < 1e-3, "nothing where no state was"


def test_heatmap_grid_rows_agents_columns_checkpoints(toy_runs, tmp_path):
    out = tmp_path / "figs"
    assert main(["toy-heatmap", str(toy_runs), "--out", str(out), "--agents", "b2pd_sac,sac"]) == 0
    height, width, _ = mpimg.imread(out / "toy_heatmap.png").shape
    assert (width, height) == (1800, 765)   # 5 x 2.4 in wide, 2 x 2.4 + 0.3 in high, 150 dpi
    assert (out / "toy_heatmap.pdf").stat().st_size > 0

    from pixel_b2pd.analysis.toy_heatmap import trajectory_states

    states = trajectory_states(find_runs([toy_runs]), CHECKPOINTS)
    assert states["sac"][30_000].shape == (1000, 2), "two seeds pooled"
    _, _, reward = toy.reward_grid(100)
    fig = heatmap_figure(reward, toy.LOW, toy.HIGH, states, ["b2pd_sac", "sac"], CHECKPOINTS)
    assert len(fig.axes) == 10
    first = fig.axes[0]
    assert first.get_ylabel() == "b2pd_sac" and first.get_title() == "30k frames"
    assert len(first.images) == 1 and "no trajectories" in first.texts[0].get_text()
    assert len(fig.axes[1].images) == 2, "reward map and visitation density"
    assert fig.axes[1].images[0].get_cmap().name == "Blues"


def test_heatmap_without_trajectories_says_how_to_record_them(tmp_path):
    make_run(tmp_path, "toy", "sac", 1, [0.0], suite="toy")
    with pytest.raises(NoTrajectoriesError, match="trajectory_checkpoints="):
        write_toy_heatmap(find_runs([tmp_path]), tmp_path / "figs")


def test_bump_at_names_the_bump_within_two_widths():
    points = np.array([[1.0, 1.0], [5.0, 5.0], [5.9, 5.0], [4.1, 4.6], [0.0, 6.0]])
    assert toy.bump_at(points).tolist() == [toy.TRAP, toy.GOAL, toy.GOAL, toy.GOAL, -1]
    assert toy.BUMPS[toy.GOAL].height == max(b.height for b in toy.BUMPS)


def test_endings_table_fraction_of_each_seeds_episodes_at_goal_and_trap(tmp_path, capsys):
    for seed, goal_episodes in ((1, 2), (2, 4)):
        run = make_run(tmp_path, "toy", "b2pd_sac", seed, [0.0], suite="toy")
        ends = np.array([[5.0, 5.0]] * goal_episodes + [[1.0, 1.0]] * (5 - goal_episodes - 1) + [[3.0, 0.0]])
        states = np.repeat(ends, 3, axis=0).astype(np.float32)   # 5 episodes of 3 states each
        (run / "trajectories").mkdir()
        np.savez(run / "trajectories" / "frame_30000.npz", states=states, episode=np.repeat(np.arange(5), 3),
                 rewards=np.zeros(5), frame=30000, step=30000, policy="explore")
    from pixel_b2pd.analysis.toy_heatmap import endings_table

    lines = endings_table(find_runs([tmp_path]), [30_000, 50_000]).splitlines()
    assert lines[0] == "| configuration | goal at 30k | trap at 30k | goal at 50k | trap at 50k |"
    goal, trap = lines[2].split(" | ")[1:3]
    assert goal.startswith("0.60 ± ") and goal.endswith("(n=2)")   # seeds 0.4 and 0.8
    assert trap.startswith("0.20 ± "), "seeds 0.4 and 0.0"
    assert lines[2].endswith("| missing | missing |")
    assert main(["toy-heatmap", str(tmp_path), "--checkpoints", "30000", "--endings",
                 "--out", str(tmp_path / "f")]) == 0
    assert "| b2pd_sac | 0.60" in capsys.readouterr().out
    assert main(["toy-heatmap", str(tmp_path), "--checkpoints", "30000", "--endings-only",
                 "--out", str(tmp_path / "none")]) == 0
    assert "| b2pd_sac | 0.60" in capsys.readouterr().out and not (tmp_path / "none").exists()
