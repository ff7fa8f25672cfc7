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

RESULTS = REPO / "docs" / "results"


def load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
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
