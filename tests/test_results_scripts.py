"""The measurement and data scripts under docs/results run against today's package: an API they read
changing under them would otherwise show only when someone reruns a figure."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from conftest import REPO
from pixel_b2pd.analysis.runs import find_runs
from synthetic_runs import make_run

RESULTS = REPO / "docs" / "results"


def load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module   # a dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


def test_published_reads_each_sources_seeds_up_to_the_budget_and_tables_them(tmp_path):
    published = load(RESULTS / "baselines" / "published.py")
    roots = {"td3": tmp_path / "TD3", "alh": tmp_path / "ALH"}
    for _, repo, pattern in published.SOURCES:
        for env in published.TASKS.values():
            for seed in published.SEEDS:
                path = roots[repo] / pattern.format(env=env, seed=seed)
                path.parent.mkdir(parents=True, exist_ok=True)
                np.save(path, np.arange(30, dtype=np.float64) * 10 + seed)   # 30 evaluations, 5k apart
    out = tmp_path / "curves.csv"
    subprocess.run([sys.executable, str(RESULTS / "baselines" / "published.py"), str(roots["td3"]),
                    str(roots["alh"]), "--frames", "20000", "--out", str(out)], check=True, capture_output=True)
    reference = pd.read_csv(out)
    assert set(reference["frame"]) == {0, 5000, 10000, 15000, 20000}
    assert len(reference) == len(published.SOURCES) * len(published.TASKS) * len(published.SEEDS) * 5
    at_budget = reference[(reference["frame"] == 20000) & (reference["agent"] == published.SOURCES[0][0])]
    assert sorted(at_budget["episode_reward"]) == sorted([40.0 + seed for seed in published.SEEDS] * 2)
    lines = published.table(reference, 20000).splitlines()
    assert len(lines) == 2 + len(published.SOURCES) * len(published.TASKS)
    # seeds 0-9 at 20k: 40 + seed, mean 44.5; each seed's mean over 0-20k: 20 + seed, mean 24.5
    assert "| 44.5 ± " in lines[2] and "| 24.5 ± " in lines[2]


@pytest.mark.slow   # builds two agents and times each part once
def test_update_parts_times_every_part_of_b2pds_update(monkeypatch, capsys):
    update_parts = load(RESULTS / "b2pd_study" / "update_parts.py")
    monkeypatch.setattr(update_parts, "ROUNDS", 1)
    monkeypatch.setattr(update_parts, "CALLS", 1)
    monkeypatch.chdir(REPO)
    update_parts.main("toy")
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| sac") or
            line.startswith("| b2pd")]
    assert [row.split(" | ")[0] for row in rows] == ["| sac: update", "| b2pd_sac: update",
                                                     "| b2pd_sac, SDA alone: update", "| b2pd: prior step",
                                                     "| b2pd: select anchors", "| b2pd: score 2816 rows",
                                                     "| b2pd: decode 2816 rows"]
    assert rows[1].endswith("| 1.00 |")


@pytest.mark.slow   # five seeds' steps through vmap, at a small width
def test_stacking_feasibility_measures_both_ways_to_stack(monkeypatch, capsys):
    stacking = load(RESULTS / "stacking_feasibility.py")
    monkeypatch.chdir(REPO)
    monkeypatch.setattr(sys, "argv", ["stacking_feasibility.py", "16"])
    threads = torch.get_num_threads()
    try:
        stacking.main()   # it runs on one thread, as its figures were measured
    finally:
        torch.set_num_threads(threads)
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("hidden 16: SAC update ")
    assert "vmap critic+actor steps: 1 seed" in line and "stacked MLP: 1 seed" in line


update_page = load(RESULTS / "update_page.py")

PAGE = """# Study
<!-- report.sh 2: begin -->
#### Return
| old | 1 |
<!-- report.sh 2: end -->

Prose about the tables stays.
<!-- report.sh 3: begin -->
#### Return
| stage 3 | 7 |
<!-- report.sh 3: end -->
"""


def test_update_page_replaces_only_the_stages_tables_and_names_what_changed():
    report = "### Return\n| new | 2 |\n### Diagnostics\n| alpha | 0.1 |\n\n"
    page, changed = update_page.splice(PAGE, "2", report)
    assert page == PAGE.replace("#### Return\n| old | 1 |\n",
                                "#### Return\n| new | 2 |\n#### Diagnostics\n| alpha | 0.1 |\n")
    assert changed == ["Return", "Diagnostics"]
    again, changed = update_page.splice(page, "2", report)
    assert again == page and changed == []
    _, changed = update_page.splice(page, "2", "### Diagnostics\n| alpha | 0.1 |\n")
    assert changed == ["Return"]   # a table report.sh no longer prints is named too


@pytest.mark.parametrize("page", [PAGE.replace("<!-- report.sh 2: end -->\n", ""),
                                  PAGE + "<!-- report.sh 2: begin -->\n"])
def test_update_page_refuses_a_page_without_one_region_for_the_stage(page):
    with pytest.raises(ValueError, match="not one"):
        update_page.splice(page, "2", "### Return\n")


def test_update_page_refuses_a_report_that_does_not_start_at_a_title():
    with pytest.raises(ValueError, match="before its first"):
        update_page.splice(PAGE, "2", "| stray |\n### Return\n")


def test_update_page_leaves_the_page_alone_when_the_report_fails(tmp_path, monkeypatch, capsys):
    page = tmp_path / "page.md"
    page.write_text(PAGE)
    monkeypatch.setattr(update_page, "HERE", tmp_path / "docs" / "results")
    monkeypatch.setattr(update_page, "REPORTS", {"2": (page, ["bash", "-c", "echo '### Return'; exit 3"])})
    assert update_page.main(["2"]) == 2
    assert page.read_text() == PAGE and "failed (exit 3" in capsys.readouterr().err


@pytest.mark.slow   # every report's tables from the committed runs (~5-20 s a report)
@pytest.mark.parametrize("report", update_page.REPORTS)
def test_the_pages_tables_are_the_committed_runs(report, monkeypatch, capsys):
    monkeypatch.setenv("PATH", f"{Path(sys.executable).parent}:{os.environ['PATH']}")   # report.sh's python
    figures = {path: path.stat().st_mtime_ns for path in RESULTS.rglob("*.png")}
    assert update_page.main([report, "--check"]) == 0, capsys.readouterr().err
    assert {path: path.stat().st_mtime_ns for path in figures} == figures   # TABLES_ONLY: no figure remade


RANGES = {"halfcheetah": (-280.18, 12135.0), "hopper": (-20.27, 3234.3)}
SAC_SCORES = {"halfcheetah": [5000.0, 5100.0, 5200.0, 5300.0, 5400.0], "hopper": [800.0, 900.0, 1000.0, 1100.0, 1200.0]}


def rule_runs(root: Path, offsets: dict[str, dict[str, float]], seeds: int = 5):
    """SAC, b2pd_sac at SAC's scores, and each configuration at SAC's plus its offset per task, 11 evaluations
    each (so every score the rule reads agrees), in folders named as the study's tables label them."""
    for label, offset in {"sac": {}, "b2pd_sac": {}, **offsets}.items():
        for task, scores in SAC_SCORES.items():
            for seed, score in enumerate(scores[:seeds], start=1):
                make_run(root, task, label, seed, [score + offset.get(task, 0.0)] * 11, suite="gym")
            (root / task / f"{label}_state").rename(root / task / label)
    return find_runs([root], labels="folder")


def test_choose_default_picks_the_best_qualifying_ablation_and_skips_one_below_sacs_interval(tmp_path):
    choose = load(RESULTS / "b2pd_study" / "choose_default.py")
    runset = rule_runs(tmp_path, {"b2pd_sac_eta0": {}, "b2pd_sac_xi0": {"halfcheetah": 2000.0, "hopper": 800.0},
                                  "b2pd_sac_kl_sg": {"halfcheetah": 11000.0, "hopper": -700.0}})
    reading = choose.read(runset, 1, RANGES, reps=200)
    # kl_sg's IQM is the highest, but its hopper mean lies below SAC's interval.
    assert reading.iqm["b2pd_sac_kl_sg"][0] > reading.iqm["b2pd_sac_xi0"][0] > reading.iqm["b2pd_sac"][0]
    assert not reading.qualifies["b2pd_sac_kl_sg"] and reading.qualifies["b2pd_sac_xi0"]
    assert reading.default_above["b2pd_sac_xi0"][2] < 0.5 and reading.choice == "b2pd_sac_xi0"
    text = choose.report(runset, RANGES, reps=200)
    assert "Decided: b2pd_sac_xi0 (xi = 0)." in text and "The last 3 and the last 10 evaluations agree." in text


def test_choose_default_keeps_the_default_when_the_probability_does_not_exclude_one_half(tmp_path):
    choose = load(RESULTS / "b2pd_study" / "choose_default.py")
    runset = rule_runs(tmp_path, {"b2pd_sac_eta0": {}, "b2pd_sac_kl_sg": {},
                                  "b2pd_sac_xi0": {"halfcheetah": 60.0, "hopper": 60.0}})
    reading = choose.read(runset, 1, RANGES, reps=200)
    assert reading.best == "b2pd_sac_xi0" and reading.default_above["b2pd_sac_xi0"][2] >= 0.5
    assert reading.choice == "b2pd_sac"


def test_choose_default_takes_prior_false_with_eta_0_unless_eta_0_beats_it(tmp_path):
    choose = load(RESULTS / "b2pd_study" / "choose_default.py")
    ahead = {"halfcheetah": 2000.0, "hopper": 800.0}
    runset = rule_runs(tmp_path / "level", {"b2pd_sac_eta0": ahead, "b2pd_sac_xi0": {}, "b2pd_sac_kl_sg": {},
                                            "b2pd_sac_sda": ahead})
    assert choose.read(runset, 1, RANGES, reps=200).choice == "b2pd_sac_sda"
    runset = rule_runs(tmp_path / "behind", {"b2pd_sac_eta0": ahead, "b2pd_sac_xi0": {}, "b2pd_sac_kl_sg": {},
                                             "b2pd_sac_sda": {"hopper": -500.0}})
    reading = choose.read(runset, 1, RANGES, reps=200)
    assert reading.eta_zero_above_without_prior[1] > 0.5 and reading.choice == "b2pd_sac_eta0"


def test_choose_default_waits_for_every_seed_and_names_what_is_missing(tmp_path, capsys):
    choose = load(RESULTS / "b2pd_study" / "choose_default.py")
    rule_runs(tmp_path, {"b2pd_sac_eta0": {"halfcheetah": 2000.0, "hopper": 800.0}}, seeds=4)
    ranges = [f"--score-range={task}={low},{high}" for task, (low, high) in RANGES.items()]
    assert choose.main([str(tmp_path), "--reps", "200", ranges[0]]) == 2
    assert "give --score-range for hopper" in capsys.readouterr().err
    assert choose.main([str(tmp_path), "--reps", "200", *ranges]) == 0
    out = capsys.readouterr().out
    assert out.count("| b2pd_sac_eta0 | 4, 4 |") == 3
    assert ("Not decided: the rule waits for sac on halfcheetah (4 of 5)" in out
            and "b2pd_sac_xi0 on hopper (0 of 5)" in out and "b2pd_sac_sda on hopper (0 of 5)" in out)
    assert "it would pick b2pd_sac_sda (eta = 0 and prior=false)." in out
    assert out.count("the prior's clause untested: b2pd_sac_sda has not run on both tasks") == 3
    assert choose.main([str(tmp_path / "hopper" / "sac"), "--reps", "200", *ranges]) == 2
    assert "give runs of both" in capsys.readouterr().err
