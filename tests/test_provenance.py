"""Each option's source: the command line, the yaml file that set it, or the level ${tuned:KEY} found it at."""

from omegaconf import OmegaConf

from conftest import STATE_TINY, compose_config, state_workspace
from pixel_b2pd.provenance import COMMAND_LINE, GENERATED, annotate_yaml, explain, sources


def lines(*overrides: str) -> dict[str, str]:
    table = {}
    for line in explain(list(overrides)).splitlines():
        key = line.split(" = ", 1)[0]
        table[key] = line.split("  ")[-1].strip()
    return table


def test_each_option_names_the_file_or_level_it_comes_from():
    table = lines("task=hopper", "obs=state", "agent=b2pd_sac", "seed=3", "agent.lr=1e-3")
    assert table["seed"] == table["agent.lr"] == COMMAND_LINE
    assert table["agent.b2pd.distill"] == "cfgs/agent/b2pd_sac.yaml"        # the B2PD agent's own setting
    assert table["agent.b2pd.kl_weight"] == "pixel_b2pd/options.py (B2PDOptions)"   # the component's declaration
    assert table["agent.hidden_dim"] == "cfgs/agent/sac.yaml"              # inherited from the backbone
    assert table["batch_size"] == "tuned: agent.run_defaults.batch_size (cfgs/agent/sac.yaml)"
    assert table["num_train_frames"] == "tuned: task.num_train_frames (cfgs/task_base/mujoco.yaml)"
    assert table["action_repeat"] == "tuned: obs.run_defaults.action_repeat (cfgs/obs/state.yaml)"
    assert table["eval_every_frames"] == "pixel_b2pd/options.py (RunOptions)"
    assert table["agent.trunk_tanh"] == "pixel_b2pd/options.py (SACOptions)"    # the skeleton's default


def test_a_references_per_task_setting_and_a_generated_task_are_named():
    table = lines("task=walker_walk", "agent=drqv2")
    assert table["batch_size"] == "tuned: task.tuned.pixels.drqv2.batch_size (cfgs/task/walker_walk.yaml)"
    assert lines("task=finger_spin", "agent=drqv2")["task.name"] == GENERATED


def test_the_annotated_yaml_loads_as_the_configuration_itself():
    cfg = compose_config("task=toy", "obs=state", "agent=b2pd_td3", "seed=4")
    source = sources(cfg, ["seed=4"], {"task": "toy", "agent": "b2pd_td3", "obs": "state"})
    text = annotate_yaml(OmegaConf.to_yaml(cfg, resolve=True), source)
    assert "seed: 4  # command line" in text and "  distill: mse  # cfgs/agent/b2pd_td3.yaml" in text
    assert OmegaConf.to_container(OmegaConf.create(text)) == OmegaConf.to_container(cfg, resolve=True)


def test_a_runs_config_yaml_records_each_options_source(tmp_path):
    workspace = state_workspace(tmp_path, "seed=2", overrides=[*STATE_TINY, "seed=2"])
    text = (tmp_path / "config.yaml").read_text()
    workspace.lock.release()
    assert "seed: 2  # command line" in text and "batch_size: 8  # command line" in text
    assert "nstep: 3  # tuned: agent.run_defaults.nstep (cfgs/agent/drqv2.yaml)" in text
    assert OmegaConf.to_container(OmegaConf.load(tmp_path / "config.yaml")) == \
        OmegaConf.to_container(workspace.cfg, resolve=True)
