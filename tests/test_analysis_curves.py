"""Learning curves and diagnostics figures from hand-written runs: files, sizes, axes, bands."""

import math

import matplotlib
import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest

from pixel_b2pd.analysis import curves, diagnostics
from pixel_b2pd.analysis.__main__ import main
from pixel_b2pd.analysis.plotting import mean_band
from pixel_b2pd.analysis.runs import find_runs
from synthetic_runs import make_run

T_975_DF1 = math.tan(math.pi * 0.475)   # Student t, one degree of freedom (Cauchy) at 0.975


@pytest.fixture
def sweep(tmp_path):
    for task in ("walker_walk", "cheetah_run"):
        for agent, slope in (("drqv2", 1.0), ("b2pd_drqv2", 2.0)):
            for seed in (1, 2, 3):
                returns = [slope * i + seed for i in range(6)]
                make_run(tmp_path, task, agent, seed, returns,
                         eval_columns={"q_estimate": [10.0 + i for i in range(6)],
                                       "q_true_return": [8.0 + i for i in range(6)],
                                       "q_bias": [2.0] * 6, "actor_entropy": [1.0 - 0.1 * i for i in range(6)]})
    return tmp_path


def test_mean_band_is_the_mean_and_t_interval_of_the_smoothed_curves():
    first = pd.Series([1.0, 2.0, 3.0], index=[0, 10, 20])
    second = pd.Series([3.0, 4.0, 5.0], index=[0, 10, 20])
    band = mean_band([first, second])
    np.testing.assert_allclose(band["mean"], [2.0, 3.0, 4.0])
    # std of {1, 3} = sqrt(2); half-width = t * sqrt(2) / sqrt(2)
    np.testing.assert_allclose(band["high"] - band["mean"], [T_975_DF1] * 3)
    smoothed = mean_band([first, second], window=2)
    np.testing.assert_allclose(smoothed["mean"], [2.0, 2.5, 3.5])   # trailing means: [1, 1.5, 2.5], [3, 3.5, 4.5]
    one = mean_band([first, pd.Series([7.0], index=[30])])
    assert one.loc[30, "mean"] == 7.0 and np.isnan(one.loc[30, "high"]), "one curve at x: no band"


def test_curves_one_png_and_pdf_per_task_with_a_band_per_agent_and_the_reference(sweep, tmp_path):
    reference = tmp_path / "reference.csv"
    pd.DataFrame({"agent": "DrQ-v2", "task": "walker_walk", "seed": [1, 1, 2, 2, 1],
                  "frame": [0, 1000, 0, 1000, 999_000], "episode_reward": [0.0, 5.0, 1.0, 6.0, 900.0],
                  "hour": 0.0}).to_csv(reference)
    out = tmp_path / "figs"
    assert main(["curves", str(sweep), "--out", str(out), "--smooth", "2", "--reference", str(reference)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["curves_cheetah_run.pdf", "curves_cheetah_run.png",
                                                      "curves_walker_walk.pdf", "curves_walker_walk.png"]
    height, width, _ = mpimg.imread(out / "curves_walker_walk.png").shape
    assert (width, height) == (750, 600)   # 5 x 4 inches at 150 dpi

    runs = find_runs([sweep])
    fig = curves.task_figure(runs, "walker_walk", references=[curves.read_reference(reference)])
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.lines]
    assert labels == ["b2pd_drqv2 (n=3)", "drqv2 (n=3)", "DrQ-v2 (reference, n=2)"]
    # x in frames; the reference is cut to the frames the runs cover (its 999k point is left out).
    np.testing.assert_allclose(ax.lines[1].get_xdata(), [0, 1000, 2000, 3000, 4000, 5000])
    np.testing.assert_allclose(ax.lines[1].get_ydata(), [2.0 + i for i in range(6)])   # seeds 1..3 + i
    np.testing.assert_allclose(ax.lines[2].get_ydata(), [0.5, 5.5])
    assert len(ax.collections) == 3, "a band per curve"


def test_a_reference_named_after_a_run_label_takes_its_colour_and_a_style_of_its_own(sweep):
    reference = pd.DataFrame({"agent": ["drqv2 [paper]"] * 2 + ["drqv2 [rerun]"] * 2 + ["other"] * 2,
                              "task": "walker_walk", "seed": 1, "frame": [0, 1000] * 3,
                              "episode_reward": [0.0, 1.0] * 3})
    runs = find_runs([sweep])
    ax = curves.task_figure(runs, "walker_walk", references=[reference]).axes[0]
    by_label = {line.get_label(): line for line in ax.lines}
    run_colour = by_label["drqv2 (n=3)"].get_color()
    paper, rerun = by_label["drqv2 [paper] (reference, n=1)"], by_label["drqv2 [rerun] (reference, n=1)"]
    assert paper.get_color() == rerun.get_color() == run_colour
    assert paper.get_linestyle() != rerun.get_linestyle() and "-" != paper.get_linestyle()
    assert by_label["other (reference, n=1)"].get_color() == "0.3"


def test_reference_without_the_drqv2_columns_is_refused(tmp_path, sweep, capsys):
    bad = tmp_path / "bad.csv"
    pd.DataFrame({"step": [0], "return": [1.0]}).to_csv(bad)
    assert main(["curves", str(sweep), "--reference", str(bad)]) == 2
    assert "agent, task, seed, frame, episode_reward" in capsys.readouterr().err


def test_diagnostics_three_panels_per_task(sweep, tmp_path):
    out = tmp_path / "diag"
    paths = diagnostics.write_diagnostics(find_runs([sweep]), out)
    assert sorted(p.name for p in paths) == ["diagnostics_cheetah_run.pdf", "diagnostics_cheetah_run.png",
                                             "diagnostics_walker_walk.pdf", "diagnostics_walker_walk.png"]
    height, width, _ = mpimg.imread(out / "diagnostics_walker_walk.png").shape
    assert (width, height) == (1800, 600)
    fig = diagnostics.task_figure(find_runs([sweep]), "walker_walk")
    q_ax, bias_ax, entropy_ax = fig.axes
    assert len(q_ax.lines) == 4, "estimate and return per agent"
    np.testing.assert_allclose(bias_ax.lines[0].get_ydata(), [2.0] * 6)
    np.testing.assert_allclose(entropy_ax.lines[0].get_ydata(), [1.0 - 0.1 * i for i in range(6)])
    assert entropy_ax.get_title() == "actor_entropy"


def test_b2pd_diagnostics_a_panel_per_logged_column(tmp_path):
    for agent, kl in (("sac", None), ("b2pd_sac", 1.5)):
        for seed in (1, 2):
            columns = {"alpha": [0.5, 0.2, 0.1], "actor_std": [0.5, 0.4, 0.3]}
            if kl is not None:
                columns.update(prior_kl=[kl, kl, kl + seed], candidate_action_std=[0.3, 0.3, 0.3])
            make_run(tmp_path, "toy", agent, seed, [1.0, 2.0, 3.0], eval_columns=columns)
    runset = find_runs([tmp_path])
    fig = diagnostics.b2pd_figure(runset, "toy")
    visible = [ax for ax in fig.axes if ax.get_visible() and ax.get_title()]
    assert [ax.get_title() for ax in visible] == ["temperature alpha", "policy std", "prior KL (sum over latents)",
                                                  "candidates' action std"], "only what some run logged"
    kl_ax = visible[2]
    assert len(kl_ax.lines) == 1, "only b2pd_sac logs the prior"
    np.testing.assert_allclose(kl_ax.lines[0].get_ydata(), [1.5, 1.5, 3.0])
    assert len(visible[0].lines) == 2
    assert main(["b2pd-diagnostics", str(tmp_path), "--out", str(tmp_path / "fig")]) == 0
    assert (tmp_path / "fig" / "b2pd_diagnostics_toy.png").exists()


def test_the_axis_follows_the_runs_not_a_band_wider_than_them(tmp_path):
    # Two seeds 100 apart: their 95% band is about 12.7 x 50 either side of the mean, far beyond both runs.
    for seed, offset in ((1, 0.0), (2, 100.0)):
        make_run(tmp_path, "walker_walk", "drqv2", seed, [offset + i for i in range(6)],
                 eval_columns={"q_estimate": [offset] * 6, "q_true_return": [offset] * 6,
                               "q_bias": [offset] * 6, "actor_entropy": [offset] * 6, "alpha": [offset] * 6})
    runs = find_runs([tmp_path])
    band = mean_band([run.eval.set_index("frame")["episode_reward"] for run in runs.runs])
    np.testing.assert_allclose(band["lowest"], range(6))
    np.testing.assert_allclose(band["highest"], [100.0 + i for i in range(6)])
    assert band["high"].max() > 500.0
    axes = (curves.task_figure(runs, "walker_walk").axes + diagnostics.task_figure(runs, "walker_walk").axes
            + [ax for ax in diagnostics.b2pd_figure(runs, "walker_walk").axes if ax.get_visible()])
    assert len(axes) == 5
    for ax in axes:
        low, high = ax.get_ylim()
        assert -6.0 <= low <= 0.0 and 100.0 <= high <= 111.0, (ax.get_title(), low, high)


def test_curves_that_coincide_take_turns_so_every_agent_shows(tmp_path):
    # td3 and b2pd_td3 both log their fixed exploration std, 0.1 (averaged over updates: to float noise, as in
    # their real logs); drawn solid, one line would hide the other.
    fixed, noisy = [0.1] * 4, [0.1, 0.100000000000009, 0.1000000000000158, 0.1000000000000158]
    for agent, std in (("td3", fixed), ("b2pd_td3", noisy), ("sac", [0.5, 0.4, 0.3, 0.2])):
        for seed in (1, 2):
            make_run(tmp_path, "hopper", agent, seed, [1.0, 2.0, 3.0, 4.0], eval_columns={"actor_std": std})
    fig = diagnostics.b2pd_figure(find_runs([tmp_path]), "hopper")
    ax = next(ax for ax in fig.axes if ax.get_title() == "policy std")
    shared = [line for line in ax.lines if np.allclose(line.get_ydata(), 0.1)]
    assert len(shared) == 2 and len(ax.lines) == 3
    for line in shared:
        visible = pixels_of(fig, ax, line.get_color())
        assert visible > 100, f"{line.get_color()} shows on {visible} pixels of the shared line"


def test_curves_that_meet_part_way_take_turns_from_there_and_stay_solid_before(tmp_path):
    # zeta saturates near 1 once almost every anchor wins: two agents that differ early share the line from 2k
    # frames on, 3e-6 apart (as in their real logs), which no figure can show.
    zetas = {"b2pd_sac": [0.98, 0.99, 0.999997, 0.999997, 0.999996],
             "b2pd_td3": [0.90, 0.95, 0.999994, 0.999993, 0.999994]}
    for agent, zeta in zetas.items():
        for seed in (1, 2):
            make_run(tmp_path, "hopper", agent, seed, [1.0] * 5, eval_columns={"zeta_mean": zeta})
    fig = diagnostics.b2pd_figure(find_runs([tmp_path]), "hopper")
    ax = next(ax for ax in fig.axes if ax.get_title() == "zeta mean")
    for colour in {line.get_color() for line in ax.lines}:
        lines = sorted((line for line in ax.lines if line.get_color() == colour), key=lambda line: line.get_xdata()[0])
        assert [(list(line.get_xdata()), line.get_linestyle()) for line in lines] == [
            ([0.0, 1000.0, 2000.0], "-"), ([2000.0, 3000.0, 4000.0], "--")]
        assert pixels_of(fig, ax, colour, x_range=(2300.0, 3700.0)) > 20, f"{colour} hidden where the curves meet"


def pixels_of(fig, ax, colour, x_range: tuple[float, float] | None = None) -> int:
    """How many pixels of ``ax`` (between two data x, if given) are drawn in ``colour``."""
    fig.canvas.draw()
    pixels = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float)
    box = ax.get_window_extent()
    left, right = (box.x0, box.x1) if x_range is None else (ax.transData.transform((x, 0))[0] for x in x_range)
    height = pixels.shape[0]
    panel = pixels[int(height - box.y1):int(height - box.y0), int(left):int(right)]
    target = 255.0 * np.asarray(matplotlib.colors.to_rgb(colour))
    return int((np.abs(panel - target).max(axis=-1) < 30).sum())
