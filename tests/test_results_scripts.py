"""The measurement and data scripts under docs/results run against today's package: an API they read
changing under them would otherwise show only when someone reruns a figure."""

import importlib.util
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
    assert [row.split(" | ")[0] for row in rows] == ["| sac: update", "| b2pd_sac: update", "| b2pd: prior step",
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
