"""The results table on hand-written runs, against numbers computed by hand here; rliable aggregates."""

import math
import subprocess
import sys

import numpy as np
import pytest

from pixel_b2pd.analysis import stats, table
from pixel_b2pd.analysis.__main__ import main
from pixel_b2pd.analysis.runs import NoRunsError, find_runs
from synthetic_runs import make_run

# Student t quantile for 2 degrees of freedom in closed form: t = (2p - 1) / sqrt(2 p (1 - p)), p = 0.975.
T_975_DF2 = 0.95 / math.sqrt(2 * 0.975 * 0.025)


def last_ten(score: float) -> list[float]:
    """12 evaluations whose last 10 average to ``score`` (the first two are far off, so must be ignored)."""
    return [-500.0, 900.0] + [score - 4.5 + i for i in range(10)]


@pytest.fixture
def sweep(tmp_path):
    # walker_walk: drqv2 seeds 10/20/30, b2pd_drqv2 one seed; cheetah_run: drqv2 two seeds, b2pd_drqv2 missing.
    for seed, score in zip((1, 2, 3), (10.0, 20.0, 30.0)):
        make_run(tmp_path, "walker_walk", "drqv2", seed, last_ten(score))
    make_run(tmp_path, "walker_walk", "b2pd_drqv2", 1, last_ten(50.0))
    for seed, score in zip((1, 2), (100.0, 104.0)):
        make_run(tmp_path, "cheetah_run", "drqv2", seed, last_ten(score))
    return tmp_path


def test_score_is_the_mean_of_the_last_ten_evaluations(sweep):
    runs = find_runs([sweep])
    run = next(r for r in runs.runs if r.task == "walker_walk" and r.agent == "drqv2" and r.seed == 2)
    assert run.score(10) == pytest.approx(20.0)


def test_cells_mean_and_student_t_interval(sweep):
    estimates = table.cell_estimates(find_runs([sweep]))
    three = estimates["walker_walk", "drqv2"]
    # mean 20, sample std 10 (ddof=1), n=3
    assert three.n == 3 and three.mean == pytest.approx(20.0)
    assert three.half_width == pytest.approx(T_975_DF2 * 10 / math.sqrt(3))
    two = estimates["cheetah_run", "drqv2"]
    # n=2: t_{0.975,1} = tan(pi * 0.475) (Cauchy), sample std = sqrt(8)
    assert two.half_width == pytest.approx(math.tan(math.pi * 0.475) * math.sqrt(8) / math.sqrt(2))
    one = estimates["walker_walk", "b2pd_drqv2"]
    assert one.n == 1 and one.mean == pytest.approx(50.0) and one.half_width is None
    assert ("cheetah_run", "b2pd_drqv2") not in estimates


def test_markdown_table_layout_bold_seed_counts_and_missing(sweep):
    text = table.score_table(find_runs([sweep]))
    lines = [line for line in text.splitlines() if line.startswith("|")]
    assert lines[0] == "| task | b2pd_drqv2 | drqv2 |"
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]] for line in lines[2:]}
    # b2pd_drqv2's one seed (50) beats drqv2's mean (20) but is not bold: it contends only against one-seed cells
    assert rows["walker_walk"] == ["50.0 (n=1)", f"**20.0 ± {T_975_DF2 * 10 / math.sqrt(3):.1f} (n=3)**"]
    assert rows["cheetah_run"][0] == "missing"
    assert rows["cheetah_run"][1].startswith("**102.0 ± ") and rows["cheetah_run"][1].endswith("(n=2)**")


def test_more_seeds_do_not_outrank_a_higher_mean_and_one_seed_cells_contend_among_themselves(tmp_path):
    for seed in (1, 2, 3, 4):
        make_run(tmp_path, "walker_walk", "drqv2", seed, [10.0])
    for seed in (1, 2, 3):
        make_run(tmp_path, "walker_walk", "b2pd_drqv2", seed, [20.0])
    make_run(tmp_path, "cheetah_run", "drqv2", 1, [5.0])
    make_run(tmp_path, "cheetah_run", "b2pd_drqv2", 1, [6.0])
    runs = find_runs([tmp_path])
    bold = table.best_per_row(table.cell_estimates(runs, last=1), runs.rows, runs.labels)
    # columns: 1 = b2pd_drqv2, 2 = drqv2; 3 seeds at 20 beat 4 seeds at 10; an all-one-seed row has a best too
    assert bold == {(runs.rows.index("walker_walk"), 1), (runs.rows.index("cheetah_run"), 1)}


def test_latex_table(sweep):
    text = table.score_table(find_runs([sweep]), latex=True)
    assert r"\begin{tabular}{lcc}" in text and r"\toprule" in text
    assert r"walker\_walk & 50.0 {\scriptsize (1)} & \textbf{20.0$\pm$24.8 {\scriptsize (3)}} \\" in text
    assert r"cheetah\_run & -- &" in text


def test_cli_prints_table_aggregates_and_notes(sweep, tmp_path, capsys):
    make_run(tmp_path, "walker_walk", "drqv2", 7, last_ten(0.0), status="running")
    (tmp_path / "walker_walk" / "drqv2_state" / "s9").mkdir()
    (tmp_path / "walker_walk" / "drqv2_state" / "s9" / "config.yaml").write_text(
        "task: {name: walker_walk, suite: dmc}\nagent: {name: drqv2}\nobs: {type: state}\nseed: 9\n")
    assert main(["table", str(sweep), "--reps", "200"]) == 0
    out = capsys.readouterr().out
    assert "(n=4)" in out, "the running run counts, and is listed as not finished"
    assert "1 run(s) not finished" in out and "s7" in out
    assert "1 run(s) without any evaluation" in out and "s9" in out
    assert "Left out of the aggregates (not every agent has runs): cheetah_run" in out
    assert "P(b2pd_drqv2 > drqv2)" in out
    assert "walker_walk [0, 1000] (dmc range)" in out


def test_the_table_command_loads_no_torch(sweep):
    # A report runs one command per table; importing torch took ~2 s of each (pixel_b2pd.meta's, once).
    script = ("import sys; from pixel_b2pd.analysis.__main__ import main; "
              f"main(['table', {str(sweep)!r}, '--no-aggregates']); print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True, text=True).stdout
    assert "| walker_walk |" in out and out.splitlines()[-1] == "False"


def test_cli_without_runs_says_what_to_give(tmp_path, capsys):
    assert main(["table", str(tmp_path)]) == 2
    assert "No runs below" in capsys.readouterr().err
    with pytest.raises(NoRunsError, match="does not exist"):
        find_runs([tmp_path / "nowhere"])


def test_variants_become_labels_and_shared_options_are_noted(tmp_path):
    make_run(tmp_path, "toy", "b2pd_sac", 1, [1.0], suite="toy", variant=("num_train_frames=9", "agent.xi=0"))
    make_run(tmp_path, "toy", "b2pd_sac", 1, [2.0], suite="toy", variant=("num_train_frames=9",))
    make_run(tmp_path, "toy", "sac", 1, [3.0], suite="toy", variant=("num_train_frames=9",))
    runs = find_runs([tmp_path])
    assert runs.labels == ["b2pd_sac", "b2pd_sac [agent.xi=0]", "sac"]
    assert runs.common_variant == ("num_train_frames=9",)
    assert table.b2pd_pairs(runs.labels) == [("b2pd_sac", "sac"), ("b2pd_sac [agent.xi=0]", "sac")]


def test_labels_by_folder_name_a_studys_configurations(tmp_path, capsys):
    make_run(tmp_path, "toy", "b2pd_sac", 1, [1.0], suite="toy", variant=("agent.xi=0", "agent.eta=0"))
    make_run(tmp_path, "toy", "b2pd_sac", 2, [3.0], suite="toy", variant=("agent.xi=0", "agent.eta=0"))
    make_run(tmp_path, "toy", "sac", 1, [3.0], suite="toy")
    runs = find_runs([tmp_path], labels="folder")
    assert runs.labels == ["b2pd_sac_state,agent.xi=0,agent.eta=0", "sac_state"]
    assert [r.seed for r in runs.cell("toy", "b2pd_sac_state,agent.xi=0,agent.eta=0")] == [1, 2]
    assert main(["table", str(tmp_path), "--labels", "folder", "--no-aggregates"]) == 0
    assert "| toy | **2.0 ± 12.7 (n=2)** | 3.0 (n=1) |" in capsys.readouterr().out, "sac's one seed does not contend"


def test_transposed_table_of_a_logged_column(tmp_path, capsys):
    for seed, std in ((1, [0.5, 0.3]), (2, [0.5, 0.5])):
        make_run(tmp_path, "toy", "sac", seed, [1.0, 2.0], suite="toy", eval_columns={"actor_std": std})
        make_run(tmp_path, "cartpole_swingup", "sac", seed, [5.0, 9.0], eval_columns={"actor_std": [0.2, 0.2]})
    for seed in (1, 2):
        make_run(tmp_path, "toy", "b2pd_sac", seed, [7.0, 8.0], suite="toy")
    runs = find_runs([tmp_path])
    assert runs.cell("toy", "sac")[0].score(1, "actor_std") == 0.3
    assert math.isnan(runs.cell("toy", "b2pd_sac")[0].score(1, "actor_std")), "a column the run did not log"
    text = table.score_table(runs, last=1, decimals=2, column="actor_std", transpose=True)
    lines = text.splitlines()
    assert lines[2] == "| configuration | cartpole_swingup | toy |"
    assert lines[4] == "| b2pd_sac | missing | missing |"
    assert lines[5].startswith("| sac | 0.20 ± 0.00 (n=2) | 0.40 ± ") and "**" not in "".join(lines[2:]), "no best"
    assert "mean actor_std of each run's last 1" in lines[0]
    returns = table.score_table(runs, last=1, transpose=True).splitlines()
    assert returns[4] == "| b2pd_sac | missing | **8.0 ± 0.0 (n=2)** |" and returns[5].startswith("| sac | **9.0")
    assert main(["table", str(tmp_path), "--column", "actor_std", "--transpose", "--last", "1"]) == 0
    assert "Aggregates" not in capsys.readouterr().out, "aggregates are of returns only"


def test_several_columns_side_by_side(tmp_path, capsys):
    for seed in (1, 2):
        make_run(tmp_path, "toy", "b2pd_sac", seed, [1.0, 2.0], suite="toy",
                 eval_columns={"alpha": [0.5, 0.1 * seed], "prior_kl": [1.0, 2.0]})
    make_run(tmp_path, "toy", "sac", 1, [3.0, 4.0], suite="toy", eval_columns={"alpha": [0.5, 0.05]})
    lines = table.columns_table(find_runs([tmp_path]), ["alpha", "prior_kl"], last=1, decimals=2).splitlines()
    assert "task toy" in lines[0]
    assert lines[2] == "| configuration | alpha | prior_kl |"
    assert lines[4].startswith("| b2pd_sac | 0.15 ± ") and lines[4].endswith("| 2.00 ± 0.00 (n=2) |")
    assert lines[5] == "| sac | 0.05 (n=1) | missing |"
    assert main(["table", str(tmp_path), "--column", "alpha,prior_kl", "--last", "1"]) == 0
    assert "| configuration | alpha | prior_kl |" in capsys.readouterr().out


def test_until_scores_a_longer_run_at_an_earlier_checkpoint(tmp_path, capsys):
    # Evaluations at 0, 1000, ..., 4000; at frame 2000 the last two read are 2.0 and 3.0, those after unread.
    for seed in (1, 2):
        make_run(tmp_path, "toy", "sac", seed, [1.0, 2.0, 3.0, 40.0, 50.0], suite="toy",
                 eval_columns={"alpha": [0.9, 0.8, 0.7, 0.1, 0.1]})
    run = find_runs([tmp_path], until=2000).runs[0]
    assert list(run.eval["frame"]) == [0, 1000, 2000]
    assert run.score(2) == 2.5 and run.score(1, "alpha") == 0.7
    assert find_runs([tmp_path]).runs[0].score(2) == 45.0, "without until, every evaluation"
    assert main(["table", str(tmp_path), "--last", "1", "--until", "2000", "--no-aggregates"]) == 0
    printed = capsys.readouterr().out
    assert "| toy | **3.0 ± 0.0 (n=2)** |" in printed and "as it stood at frame 2000" in printed
    assert main(["table", str(tmp_path), "--column", "alpha,episode_reward", "--last", "1", "--until", "2500"]) == 0
    printed = capsys.readouterr().out
    assert "| sac | 0.7 ± 0.0 (n=2) | 3.0 ± 0.0 (n=2) |" in printed and "as it stood at frame 2500" in printed
    assert "end before that frame" not in printed
    behind = make_run(tmp_path, "toy", "sac", 3, [1.0, 2.0], suite="toy")   # evaluated up to 1000 only
    assert main(["table", str(tmp_path), "--last", "1", "--until", "2000", "--no-aggregates"]) == 0
    assert f"1 run(s) end before that frame and are scored at their last evaluation: {behind}" in \
        capsys.readouterr().out
    (behind / "eval.csv").write_text("frame,episode_reward\n")   # no evaluation yet: behind, not an error
    unevaluated = find_runs([tmp_path], require_evals=False, until=2000)
    assert f"1 run(s) end before that frame and are scored at their last evaluation: {behind}" in unevaluated.notes()


def test_paired_with_differences_each_seed_against_the_references_same_seed(tmp_path, capsys):
    # drqv2 seeds 1-3 score 10, 20, 30; b2pd_drqv2 15, 22, 41 (differences 5, 2, 11); rad seeds 1 and 4, and
    # rad's seed 4 has no drqv2 run to pair with, so it is left out.
    for seed, reference, b2pd in ((1, 10.0, 15.0), (2, 20.0, 22.0), (3, 30.0, 41.0)):
        make_run(tmp_path, "toy", "drqv2", seed, [0.0, reference], suite="toy")
        make_run(tmp_path, "toy", "b2pd_drqv2", seed, [0.0, b2pd], suite="toy")
    make_run(tmp_path, "toy", "rad", 1, [0.0, 4.0], suite="toy")
    make_run(tmp_path, "toy", "rad", 4, [0.0, 900.0], suite="toy")
    differences = table.paired_differences(find_runs([tmp_path]), "drqv2", last=1)
    estimate, above = differences["toy", "b2pd_drqv2"]
    assert (estimate.mean, estimate.n, above) == (6.0, 3, 3)
    assert estimate.half_width == pytest.approx(T_975_DF2 * math.sqrt(21.0) / math.sqrt(3.0))
    assert differences["toy", "rad"][0].mean == -6.0 and differences["toy", "rad"][0].n == 1, "seed 4 is unpaired"
    assert ("toy", "drqv2") not in differences
    lines = table.paired_table(find_runs([tmp_path]), "drqv2", last=1, transpose=True).splitlines()
    assert "minus drqv2's on the same seed" in lines[0]
    assert lines[4] == f"| b2pd_drqv2 | +6.0 ± {T_975_DF2 * math.sqrt(7.0):.1f} (n=3), 3/3 above |"
    assert lines[5] == "| rad | -6.0 (n=1), 0/1 above |" and len(lines) == 6
    assert main(["table", str(tmp_path), "--last", "1", "--paired-with", "b2pd_drqv2"]) == 0
    assert "| task | drqv2 | rad |" in capsys.readouterr().out
    assert main(["table", str(tmp_path), "--paired-with", "sac"]) == 2
    assert "names no configuration of these runs; their labels are: b2pd_drqv2, drqv2, rad" in \
        capsys.readouterr().err


def test_duplicate_runs_keep_the_one_with_most_evaluations(tmp_path):
    make_run(tmp_path / "a", "toy", "sac", 1, [1.0, 2.0], suite="toy")
    make_run(tmp_path / "b", "toy", "sac", 1, [5.0], suite="toy")
    runs = find_runs([tmp_path])
    assert [r.score(10) for r in runs.runs] == [1.5]
    assert len(runs.duplicates) == 1


def test_a_row_cut_short_by_a_kill_or_a_run_still_writing_is_left_out(tmp_path):
    run_dir = make_run(tmp_path, "toy", "sac", 1, [10.0, 20.0, 30.0], suite="toy")
    with open(run_dir / "eval.csv", "a") as f:
        f.write("3000,3000,3,4")   # of 45.5
    assert find_runs([tmp_path]).runs[0].score(10) == pytest.approx(20.0)


def test_normalisation_ranges():
    assert stats.score_range("walker_walk", "dmc", np.array([3.0]), {}) == (0.0, 1000.0, "dmc range")
    assert stats.score_range("toy", "toy", np.array([3.0, 7.0, 5.0]), {}) == (3.0, 7.0, "min-max of these runs")
    assert stats.score_range("toy", "toy", np.array([3.0]), {"toy": (0.0, 10.0)})[:2] == (0.0, 10.0)
    np.testing.assert_allclose(stats.normalise(np.array([3.0, 5.0, 7.0]), 3.0, 7.0), [0.0, 0.5, 1.0])


def test_rliable_aggregates_on_synthetic_scores():
    # One task, four runs: IQM = mean of the middle two = 0.25; optimality gap = mean(1 - x) = 0.75.
    scores = {"a": np.array([[0.1], [0.2], [0.3], [0.4]]), "b": np.array([[0.9], [0.8], [0.7], [1.0]])}
    metrics = stats.aggregate_metrics(scores, reps=300, seed=1)
    iqm, low, high = metrics["a"]["IQM"]
    assert iqm == pytest.approx(0.25) and 0.1 <= low <= iqm <= high <= 0.4
    assert metrics["a"]["Optimality gap"][0] == pytest.approx(0.75)
    assert metrics["a"]["Mean"][0] == pytest.approx(0.25)
    assert metrics["b"]["IQM"][0] == pytest.approx(0.85)


def test_the_bootstrap_intervals_are_the_seeds_and_leave_numpys_global_stream_alone():
    scores = {"a": np.random.default_rng(1).random((5, 2)), "b": np.random.default_rng(2).random((5, 2))}
    np.random.seed(123)
    expected_draw = np.random.random()
    np.random.seed(123)
    first = stats.aggregate_metrics(scores, reps=200, seed=3)
    assert np.random.random() == expected_draw
    assert stats.aggregate_metrics(scores, reps=200, seed=3) == first
    assert stats.aggregate_metrics(scores, reps=200, seed=4) != first
    pairs = {("a", "b"): (scores["a"], scores["b"])}
    assert (stats.improvement_probabilities(pairs, reps=200, seed=3)
            == stats.improvement_probabilities(pairs, reps=200, seed=3))


def test_improvement_adds_the_probability_of_any_two_labels_and_refuses_an_unknown_one(tmp_path, capsys):
    # walker: x = [10, 20] vs y = [15, 0], 3 of 4 pairs favour x; cheetah: x always ahead. Mean 0.875.
    for task, x, y in (("walker_walk", (10.0, 20.0), (15.0, 0.0)), ("cheetah_run", (50.0, 60.0), (5.0, 6.0))):
        for seed, (x_score, y_score) in enumerate(zip(x, y), start=1):
            make_run(tmp_path, task, "td3_delay1", seed, [x_score])
            make_run(tmp_path, task, "td3", seed, [y_score])
    assert main(["table", str(tmp_path), "--last", "1", "--reps", "200", "--improvement", "td3_delay1", "td3"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| P(")]
    assert len(rows) == 1 and rows[0].startswith("| P(td3_delay1 > td3) | 0.88 [")
    assert main(["table", str(tmp_path), "--last", "1", "--improvement", "td3_delay1", "td4"]) == 2
    assert "'td4' names no configuration" in capsys.readouterr().err


def test_aggregates_of_agents_that_share_no_task_say_so(tmp_path):
    make_run(tmp_path, "walker_walk", "drqv2", 1, [10.0])
    make_run(tmp_path, "cheetah_run", "b2pd_drqv2", 1, [20.0])
    text = table.aggregates_section(find_runs([tmp_path]), last=1, reps=50, improvements=[("b2pd_drqv2", "drqv2")])
    assert text.startswith("Aggregates: no task has runs of every agent.")
    assert "P(" not in text


def test_the_probability_of_improvement_and_the_iqm_are_rliables_to_the_last_bit():
    from rliable import metrics

    rng = np.random.default_rng(0)
    for _ in range(300):
        runs_x, runs_y, tasks = rng.integers(1, 6, size=3)
        x = rng.integers(0, 4, size=(runs_x, tasks)) / 3   # few values: many ties
        y = x.copy() if rng.random() < 0.1 else rng.integers(0, 4, size=(runs_y, tasks)) / 3
        assert stats.probability_of_improvement(x, y) == metrics.probability_of_improvement(x, y)
        assert stats.interquartile_mean(x) == metrics.aggregate_iqm(x)


def test_probability_of_improvement_on_synthetic_scores():
    # Task 1: x = [1, 2] vs y = [1.5, 0] -> 3 of 4 pairs favour x; task 2: x always better -> 1. Mean 0.875.
    x = np.array([[1.0, 5.0], [2.0, 6.0]])
    y = np.array([[1.5, 0.0], [0.0, 1.0]])
    result = stats.improvement_probabilities({("x", "y"): (x, y)}, reps=300, seed=0)
    point, low, high = result["x", "y"]
    assert point == pytest.approx(0.875) and 0.5 <= low <= point <= high <= 1.0


def test_an_interval_depends_on_its_own_scores_not_on_what_else_the_table_holds():
    rng = np.random.default_rng(5)
    a, b, c = (rng.random((5, 2)) for _ in range(3))
    alone = stats.aggregate_metrics({"a": a}, reps=200, seed=0)["a"]
    assert stats.aggregate_metrics({"b": b, "c": c, "a": a}, reps=200, seed=0)["a"] == alone
    pair = stats.improvement_probabilities({("a", "b"): (a, b)}, reps=200, seed=0)["a", "b"]
    more = stats.improvement_probabilities({("c", "b"): (c, b), ("a", "c"): (a, c), ("a", "b"): (a, b)},
                                           reps=200, seed=0)
    assert more["a", "b"] == pair
