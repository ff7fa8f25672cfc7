"""``python -m pixel_b2pd.analysis precision``: a trained run's values under bf16 against fp32."""

import pytest
import torch

from conftest import state_workspace
from pixel_b2pd.analysis.__main__ import main
from pixel_b2pd.analysis.precision import MODES, load_run, measure, sample_states

pytestmark = pytest.mark.slow   # end-to-end: trains through train.py or the Workspace


@pytest.fixture(scope="module")
def b2pd_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("precision") / "run"
    workspace = state_workspace(run_dir, "task=toy", "agent=b2pd_sac", "precision=fp32", "agent.num_expl_steps=10",
                                "num_seed_frames=10", "max_episode_frames=100", "num_train_frames=200",
                                "snapshot_every_frames=100", "agent.b2pd.latent_clip=null")
    workspace.train()
    return run_dir


def test_fp32_is_the_reference_and_todays_bf16_compares_exactly(b2pd_run):
    agent, replay = load_run(b2pd_run)
    before = [p.clone() for p in agent.critic_target.parameters()]
    report = measure(agent, sample_states(replay, 256), shift=300.0)
    assert all(torch.equal(a, b) for a, b in zip(before, agent.critic_target.parameters())), "the shift is undone"
    assert report["target_mean"] > 250, "the shift moves the values to a long-horizon task's scale"
    assert report["fp32"]["target_rms_error"] == 0 and report["fp32"]["zeta_max_error"] == 0
    now, before = report["bf16 now"], report["bf16"]
    assert now["argmax_agrees_frac"] == 1 and now["zeta_max_error"] == 0
    assert now["best_tied_frac"] == report["fp32"]["best_tied_frac"], "ties only where fp32 has them (equal candidates)"
    # At 300 bf16's spacing is 2.0: rounded outputs tie candidates and scramble the argmax and zeta.
    assert before["best_tied_frac"] > 0.5 and before["argmax_agrees_frac"] < 0.5
    assert before["zeta_distinct"] < now["zeta_distinct"]
    assert now["target_rms_error"] < before["target_rms_error"], "the critic's output layer in float32"


def test_cli_prints_one_table_per_shift(b2pd_run, capsys):
    assert main(["precision", str(b2pd_run), "--states", "64", "--shift", "0", "--shift", "300"]) == 0
    out = capsys.readouterr().out
    assert out.count("| target_rms_error |") == 2 and "shifted by 300" in out
    assert all(mode in out for mode in MODES)


def test_a_backbone_without_b2pd_reports_its_td_targets_only(tmp_path):
    workspace = state_workspace(tmp_path / "sac", "agent=sac", "precision=fp32", "agent.num_expl_steps=10")
    workspace.train()
    agent, replay = load_run(tmp_path / "sac")
    report = measure(agent, sample_states(replay, 32))
    assert "best_tied_frac" not in report["fp32"] and report["fp32"]["target_rms_error"] == 0
