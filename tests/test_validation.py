"""Bad configurations are refused before anything is built, each with a message that says what to change."""

import sys

import pytest
import torch
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf, open_dict

from conftest import REPO, compose_config, run_train
from pixel_b2pd import build, trainer, validation
from pixel_b2pd.errors import ConfigError
from pixel_b2pd.options import declared
from pixel_b2pd.validation import override_message, validate

STATE = ("task=cartpole_swingup", "obs=state")
AGENTS = sorted(p.stem for p in (REPO / "cfgs" / "agent").glob("*.yaml"))


def problems(*overrides: str, base=STATE) -> str:
    """The message for ``overrides``: :func:`override_message` where Hydra refuses them, else :func:`validate`'s."""
    overrides = (*base, *overrides)
    try:
        cfg = compose_config(*overrides)
    except ConfigCompositionException:
        message = override_message(list(overrides))
        assert message is not None, "Hydra refused the overrides, and no message names the option"
        return message
    with pytest.raises(ConfigError) as error:
        validate(cfg, overrides=list(overrides))
    return str(error.value)


@pytest.mark.parametrize("overrides, expected", [
    (["batch_size=0"], ["batch_size=0 is not valid", "an integer >= 1"]),
    (["frame_stack=0"], ["frame_stack=0", "an integer >= 1"]),
    (["action_repeat=-1"], ["action_repeat=-1", "an integer >= 1"]),
    (["nstep=abc"], ["nstep='abc'", "an integer >= 1"]),
    (["nstep=2.5"], ["nstep=2.5", "an integer"]),
    (["discount=1.5"], ["discount=1.5", "> 0 and <= 1"]),
    (["discount=0"], ["discount=0", "> 0"]),
    (["seed=-1"], ["seed=-1", "an integer from 0 to"]),
    (["num_train_frames=-5"], ["num_train_frames=-5", ">= 0"]),
    (["eval_every_frames=0"], ["eval_every_frames=0", ">= 1"]),
    (["snapshot_every_frames=0"], ["snapshot_every_frames=0", ">= 1"]),
    (["save_video=maybe"], ["save_video='maybe'", "true or false"]),
    (["on_nonfinite=ignore"], ["on_nonfinite='ignore'", "one of stop, skip"]),
    (["agent.lr=0"], ["agent.lr=0.0 is not valid", "a number > 0"]),
    (["agent.critic_target_tau=1.5"], ["agent.critic_target_tau=1.5", "<= 1"]),
    (["agent.update_every_steps=0"], ["agent.update_every_steps=0", ">= 1"]),
    (["agent.stddev_schedule='linear(1.0,0.1)'"], ["agent.stddev_schedule='linear(1.0,0.1)'",
                                                   "'linear(init,final,duration)'"]),
    (["replay_capacity=4", "batch_size=8"],
     ["replay_capacity=4 is smaller than batch_size=8", "Raise replay_capacity"]),
    (["num_seed_frames=0"], ["num_seed_frames=0 is less than one agent step", "num_seed_frames >= 1"]),
    (["max_episode_frames=1", "action_repeat=2"], ["max_episode_frames=1 is shorter than one agent step"]),
    (["+batchsize=8"], ["Unknown option +batchsize=8", "Did you mean batch_size?", "batch_size=8"]),
    (["+agent.lrr=0.001"], ["Unknown option +agent.lrr=0.001: agent 'b2pd_drqv2' (DrQV2Options", "agent.lr=0.001"]),
    (["+task.nmae=x"], ["Unknown option +task.nmae=x", "Did you mean task.name?"]),
    (["device=tpu"], ["device='tpu' is not a PyTorch device", "device=cpu"]),
    (["device=cuda:7"] if torch.cuda.is_available() else ["device=cuda"],
     ["cuda:7 does not exist"] if torch.cuda.is_available() else ["sees no CUDA GPU", "device=cpu"]),
    (["task.suite=bullet"], ["simulator suite 'bullet'", "known: dmc, mujoco, pybullet, toy"]),
    (["seed=4294967296"], ["seed=4294967296", "an integer from 0 to 4294967295"]),
    (["agent=sac", "agent.log_std_bounds=[2,-5]"], ["agent.log_std_bounds=[2.0, -5.0]", "low < high"]),
    (["trajectory_checkpoints=5"], ["trajectory_checkpoints=5", "a list of frames"]),
    (["trajectory_checkpoints=[soon]"], ["trajectory_checkpoints=['soon']", "a list of frames"]),
    (["agent=icm", "obs=state", "nstep=3"], ["nstep=3", "predicts one step", "nstep=1"]),
    (["agent=nnac", "obs=state", "nstep=3"], ["nstep=3", "chain one-step transitions", "nstep=1"]),
    (["agent=nnac", "obs=pixels"], ["NNAC searches the stored states", "obs=state"]),
    (["agent=b2pd_sac", "agent.b2pd.prior=false"], ["agent.b2pd.prior=false trains no prior",
                                                      "agent.b2pd.eta=1.0", "add agent.b2pd.eta=0"]),
    (["agent=alh", "obs=pixels"], ["ALH's hypotheses embed", "agent.alh with obs=state"]),
    (["save_video=true", "video_size=33"], ["video_size=33 cannot be encoded", "video_size=34"]),
    (["save_video=true", "video_size=1"], ["video_size=1 cannot be encoded", "video_size=16"]),
    (["agent.augmentation=shiftt"], ["agent.augmentation='shiftt'", "Unknown augmentation 'shiftt'"]),
    (["obs=pixels", "agent=rad", "agent.augmentation=flip"], ["renders 100x100 frames", "no 'crop'"]),
])
def test_bad_option_is_refused_with_what_to_do(overrides, expected):
    message = problems(*overrides)
    for text in expected:
        assert text in message
    assert "nothing was started" in message.lower()


def test_pixel_images_must_fit_the_encoder_and_the_render():
    pixels = ("task=cartpole_swingup", "obs=pixels")
    assert "image_size=10 is too small for the pixel encoder" in problems("image_size=10", base=pixels)
    assert "image_size >= 15" in problems("image_size=10", base=pixels)
    assert "render_size=64 is smaller than image_size=84" in problems("render_size=64", base=pixels)


def test_every_problem_is_reported_at_once():
    message = problems("batch_size=0", "discount=2")
    assert "2 problems" in message and "batch_size=0" in message and "discount=2" in message


def test_b2pd_options_are_checked():
    message = problems("agent=b2pd_drqv2", "agent.b2pd.num_candidates=0", "agent.b2pd.xi=-0.1", "agent.b2pd.eta=-1",
                       "+agent.b2pd.etaa=3")
    for text in ("agent.b2pd.num_candidates=0", "H, the behaviour-prior candidates", "an integer >= 1",
                 "agent.b2pd.xi=-0.1", "agent.b2pd.eta=-1", "a number >= 0",
                 "Unknown option +agent.b2pd.etaa=3", "Did you mean agent.b2pd.eta?"):
        assert text in message


def test_the_readings_of_b2pd_and_the_temperature_are_checked_before_anything_is_built():
    message = problems("agent=b2pd_sac", "agent.b2pd.distill=l2", "agent.b2pd.target_noise=sdaa",
                       "agent.b2pd.zeta_norm=all", "agent.b2pd.policy_action=mode", "agent.b2pd.kl_reduction=max",
                       "agent.b2pd.anchor_eps=0", "agent.b2pd.anchor_std=-1", "agent.b2pd.latent_clip=0")
    for text in ("agent.b2pd.distill='l2'", "one of nll, kl_sg, rkl, mse, mse_sample",
                 "agent.b2pd.target_noise='sdaa'", "one of sda, gaussian, linear_decay, none",
                 "agent.b2pd.zeta_norm='all'", "agent.b2pd.policy_action='mode'", "agent.b2pd.kl_reduction='max'",
                 "agent.b2pd.anchor_eps=0", "agent.b2pd.anchor_std=-1", "agent.b2pd.latent_clip=0",
                 "null or a number > 0"):
        assert text in message, text
    assert "agent.learn_temperature='maybe' is not valid" in problems("agent=b2pd_sac", "agent.learn_temperature=maybe")
    validate(compose_config(*STATE, "agent=b2pd_sac", "agent.b2pd.latent_clip=null", "agent.b2pd.distill=rkl"))
    validate(compose_config(*STATE, "agent=b2pd_sac", "agent.b2pd.prior=false", "agent.b2pd.eta=0"))


def test_an_option_that_no_declaration_has_is_refused_wherever_it_was_added():
    cfg = compose_config(*STATE)
    with open_dict(cfg.agent), open_dict(cfg.agent.b2pd):   # as code or a yaml file might add them
        cfg.agent.policy_every, cfg.agent.b2pd.etaa = 0, 1.0
    with pytest.raises(ConfigError) as error:
        validate(cfg, overrides=[])
    for text in ("Unknown option agent.policy_every=0: agent 'b2pd_drqv2' (DrQV2Options in pixel_b2pd/options.py)",
                 "Unknown option agent.b2pd.etaa=1.0: B2PDOptions", "Did you mean agent.b2pd.eta?"):
        assert text in str(error.value)


@pytest.mark.parametrize("agent", AGENTS)
def test_every_option_of_every_agent_is_declared_with_its_meaning_and_its_value_inside_its_range(agent):
    for obs in ("pixels", "state"):
        cfg = compose_config(f"agent={agent}", f"obs={obs}", "task=cartpole_swingup")
        values = OmegaConf.to_container(cfg, resolve=True)
        nodes = list(validation._declared_nodes(cfg, values))
        assert {prefix for prefix, *_ in nodes} >= {"", "task.", "obs.", "agent."}
        for prefix, schema, node_values in nodes:
            docs = {name: (doc, rule) for name, _, doc, rule in declared(schema)}
            assert set(node_values) == set(docs), (prefix, set(node_values) ^ set(docs))
            for name, (doc, rule) in docs.items():
                assert doc, f"{schema.__name__}.{name} has no meaning"
                assert rule is None or rule.accepts(node_values[name]), (prefix + name, node_values[name])


@pytest.mark.parametrize("task, module, package", [("cartpole_swingup", "dm_control", "dm-control"),
                                                  ("ant_bullet", "pybullet", "pybullet-envs-gymnasium")])
def test_a_missing_simulator_package_names_what_to_install(monkeypatch, task, module, package):
    monkeypatch.setitem(sys.modules, module, None)   # as if it were not installed
    message = problems(base=(f"task={task}", "obs=state"))
    assert f"needs the Python package {package}" in message and f'pip install "{package}"' in message


def test_a_valid_configuration_passes():
    validate(compose_config(*STATE), overrides=list(STATE))
    validate(compose_config("task=walker_walk", "obs=pixels", "agent.actor_lr=3e-4"),
             overrides=["agent.actor_lr=3e-4"])


def test_validation_comes_before_any_environment_or_agent(monkeypatch, tmp_path):
    def unexpected(*args, **kwargs):
        raise AssertionError("an environment was built for an invalid configuration")

    monkeypatch.setattr(build, "make_env", unexpected)
    with pytest.raises(ConfigError, match="batch_size=0"):
        trainer.Workspace(compose_config(*STATE, "batch_size=0"), tmp_path)
    assert not any(tmp_path.iterdir()), "nothing was written"


@pytest.mark.slow
def test_train_py_prints_the_message_without_a_traceback(tmp_path):
    result = run_train(tmp_path, *STATE, "batch_size=0", "+agent.lrr=1", check=False)
    assert result.returncode == 64
    assert "batch_size=0 is not valid" in result.stderr and "Did you mean agent.lr?" in result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    assert not (tmp_path / "train.csv").exists()


@pytest.mark.parametrize("overrides, suggestion", [
    (["stddev_schedule=x"], "Did you mean task.stddev_schedule=x or agent.stddev_schedule=x?"),
    (["agent=sac,td3", "agent.hiden_dim=8"], "Did you mean agent.hidden_dim=8"),
    (["hydra/launcher=joblib", "task=toy", "batchsize=8"], "Did you mean batch_size=8?"),
])
def test_an_override_of_a_missing_key_names_the_closest_keys(overrides, suggestion):
    message = override_message(overrides)
    assert message.startswith(f"Unknown option {overrides[-1]}: the configuration has no key")
    assert suggestion in message


@pytest.mark.parametrize("overrides", [["task=toy", "batch_size=8", "agent.b2pd.eta=0"], ["+batchsize=8"],
                                       ["agent=drqv2,sac", "seed=1,2"], ["nstep=("]])
def test_overrides_of_existing_keys_or_that_hydra_reports_itself_give_no_message(overrides):
    assert override_message(overrides) is None


@pytest.mark.slow
@pytest.mark.parametrize("override, expected", [
    ("stddev_schedule=x", "Did you mean task.stddev_schedule=x or agent.stddev_schedule=x?"),
    ("nstep=abc", "nstep='abc' is not valid: nstep (steps of the n-step return) must be an integer >= 1."),
])
def test_train_py_names_the_key_meant_or_the_range_of_an_override_hydra_refuses(tmp_path, override, expected):
    result = run_train(tmp_path, *STATE, override, check=False)
    assert result.returncode == 64
    assert expected in result.stderr
    assert "Traceback" not in result.stderr + result.stdout
