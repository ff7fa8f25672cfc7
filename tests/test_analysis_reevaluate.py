"""``python -m pixel_b2pd.analysis reevaluate``: a run's snapshot played again on episodes of fresh seeds."""

import csv

import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest
import torch

from conftest import state_workspace
from pixel_b2pd.analysis.__main__ import main
from pixel_b2pd.analysis.reevaluate import Reevaluation, environment_seed, format_report, reevaluate
from pixel_b2pd.analysis.runs import find_runs
from pixel_b2pd.build import EVAL_SEED_OFFSET, restore_agent
from pixel_b2pd.evaluation import run_episodes

pytestmark = pytest.mark.slow   # trains a run in-process first

TOY = ("task=toy", "agent=sac", "precision=fp32", "agent.num_expl_steps=10", "max_episode_frames=50",
       "num_seed_frames=50", "num_train_frames=150", "eval_every_frames=50", "snapshot_every_frames=50",
       "num_eval_episodes=2")


@pytest.fixture(scope="module")
def toy_runs(tmp_path_factory):
    """Two seeds of a finished toy run, and the trained agents' actions on fixed observations."""
    root = tmp_path_factory.mktemp("reevaluate")
    observations = np.random.default_rng(0).uniform(-1, 1, (16, 2)).astype(np.float32)
    actions = {}
    for seed in (1, 2):
        workspace = state_workspace(root / f"s{seed}", *TOY, f"seed={seed}")
        workspace.train()
        actions[seed] = np.stack([workspace.agent.act(o, workspace.counters.global_step, eval_mode=True)
                                  for o in observations])
    return root, observations, actions


def test_the_restored_agent_acts_as_the_trained_one(toy_runs):
    root, observations, actions = toy_runs
    restored = restore_agent(root / "s1")
    restored.env.close()
    assert restored.frame == 150
    again = np.stack([restored.agent.act(o, restored.step, eval_mode=True) for o in observations])
    np.testing.assert_array_equal(again, actions[1])
    assert not np.allclose(actions[1], actions[2]), "two seeds' agents differ, so the check above can fail"


def test_the_episodes_are_the_snapshots_policy_on_an_environment_of_its_own(toy_runs):
    root = toy_runs[0]
    run = find_runs([root / "s1"]).runs[0]
    result = reevaluate(run, episodes=3, seed=7)
    assert result.frame == 150 and len(result.returns) == 3 and len(set(result.returns)) == 3
    logged = pd.read_csv(root / "s1" / "eval.csv")
    assert result.logged == pytest.approx(logged["episode_reward"].iloc[-1])
    # The same episodes by hand: the restored agent on an environment seeded as the re-evaluation seeds it.
    restored = restore_agent(root / "s1", env_seed=environment_seed(1, 7))
    by_hand = [run_episodes(restored.agent, restored.env, 1, restored.step)[0] for _ in range(3)]
    restored.env.close()
    assert result.returns == pytest.approx(by_hand)
    assert reevaluate(run, episodes=3, seed=7).returns == result.returns, "a seed gives the same episodes"
    assert reevaluate(run, episodes=3, seed=8).returns != result.returns, "another seed gives others"
    # Apart from the run's evaluation environment (seed + EVAL_SEED_OFFSET), whose episodes eval.csv logged.
    assert environment_seed(1, 0) != 1 + EVAL_SEED_OFFSET
    assert len({environment_seed(s, k) for s in (1, 2) for k in (0, 1)}) == 4


def test_cli_prints_each_run_and_each_configuration_and_writes_every_episode(toy_runs, tmp_path, capsys):
    root = toy_runs[0]
    assert main(["reevaluate", str(root), "--episodes", "2", "--csv", str(tmp_path / "episodes.csv"),
                 "--video", str(tmp_path / "video")]) == 0
    out = capsys.readouterr().out
    rows = [line.split(" | ") for line in out.splitlines() if line.startswith("| toy | sac | ")]
    assert [row[2] for row in rows[:2]] == ["1", "2"], "a row per run, by seed"
    assert all(row[3] == "150" and row[4].endswith("(n=1)") and row[5].endswith("(n=2) |") for row in rows[:2]), \
        "its frame, the logged return and the mean over the two episodes"
    assert len(rows) == 3 and rows[2][2].endswith("(n=2)") and rows[2][3].endswith("(n=2)"), \
        "then the configuration's, over its two seeds"
    assert rows[2][4] in ("0/2 |", "1/2 |", "2/2 |")
    with open(tmp_path / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["seed"], r["episode"]) for r in rows] == [("1", "0"), ("1", "1"), ("2", "0"), ("2", "1")]
    assert {r["frame"] for r in rows} == {"150"}
    videos = sorted(p.name for p in (tmp_path / "video").glob("*.mp4"))
    assert videos == ["toy_sac_s1_150.mp4", "toy_sac_s2_150.mp4"]
    assert iio.imread(tmp_path / "video" / videos[0]).shape[0] == 51, "the first episode: a reset and 50 steps"


def test_report_tables_in_markdown_and_latex_and_a_run_that_logged_nothing_at_its_frame(toy_runs):
    runset = find_runs([toy_runs[0]])
    first, second = sorted(runset.runs, key=lambda r: r.seed)
    results = [Reevaluation(first, 150, (10.0, 20.0, 30.0), 12.0), Reevaluation(second, 140, (40.0,), None)]
    text = format_report(results, runset)
    assert "| toy | sac | 1 | 150 | 12.0 (n=1) | 20.0 ± 24.8 (n=3) |" in text
    assert "| toy | sac | 2 | 140 | missing | 40.0 (n=1) |" in text
    assert "| toy | sac | 12.0 (n=1) | 30.0 ± 127.1 (n=2) | 1/1 |" in text, "a run logging none is unpaired"
    assert "1 run(s) logged no evaluation at their snapshot's frame" in text
    latex = format_report(results, runset, latex=True)
    assert latex.count(r"\begin{tabular}") == 2 and r"20.0$\pm$24.8" in latex and "| toy |" not in latex
    assert "% 1 run(s) logged no evaluation" in latex, "prose as LaTeX comments, so that the output pastes as it is"


def test_a_run_without_a_snapshot_or_with_a_corrupt_one_is_a_clear_error(toy_runs, tmp_path, capsys):
    root = toy_runs[0]
    copy = tmp_path / "run"
    copy.mkdir()
    for name in ("config.yaml", "eval.csv", "meta.json"):
        (copy / name).write_bytes((root / "s1" / name).read_bytes())
    assert main(["reevaluate", str(copy)]) == 2
    assert "has no snapshot.pt" in capsys.readouterr().err
    (copy / "snapshot.pt").write_bytes(b"not a snapshot")
    assert main(["reevaluate", str(copy)]) == 2
    assert "cannot be read" in capsys.readouterr().err
    assert (copy / "snapshot.pt").read_bytes() == b"not a snapshot", "left as it is"
    payload = torch.load(root / "s1" / "snapshot.pt", weights_only=True)
    payload["identity"]["seed"] = 9
    torch.save(payload, copy / "snapshot.pt")
    assert main(["reevaluate", str(copy)]) == 2
    assert "belongs to another configuration" in capsys.readouterr().err
    payload["identity"]["seed"] = 1
    del payload["counters"]["global_step"]
    torch.save(payload, copy / "snapshot.pt")
    assert main(["reevaluate", str(copy)]) == 2
    assert "is malformed" in capsys.readouterr().err


def test_episodes_must_be_a_positive_count(toy_runs, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["reevaluate", str(toy_runs[0]), "--episodes", "0"])
    assert exit_info.value.code == 2 and "1 or more" in capsys.readouterr().err
