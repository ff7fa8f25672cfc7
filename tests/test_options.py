"""The declarations: rules, defaults for direct construction, each agent's schema, and the generated docs."""

import pytest
from omegaconf import OmegaConf

from conftest import REPO, compose_config
from pixel_b2pd import options
from pixel_b2pd.options import REQUIRED, B2PDOptions, Choice, Pair, Real, SACOptions, defaults

AGENTS = sorted(p.stem for p in (REPO / "cfgs" / "agent").glob("*.yaml"))


@pytest.mark.parametrize("rule, good, bad", [
    (Real(gt=0, lt=1), [0.5, 1e-9], [0, 1, float("nan"), True, "0.5"]),
    (Pair(Real(min=0, lt=1)), [[0.9, 0.999], (0.0, 0.5)], [[0.9, 1.0], [0.9], [-0.1, 0.5], 0.9]),
    (Pair(increasing=True), [[-5, 2], [-10.0, 2.0]], [[2, -5], [1, 1], [1, "x"]]),
    (Choice(("a", "b"), nullable=True), ["a", None], ["c", ""]),
])
def test_each_rule_accepts_its_range_and_says_what_it_is(rule, good, bad):
    assert all(rule.accepts(value) for value in good)
    assert not any(rule.accepts(value) for value in bad)
    assert rule.describe()


def test_defaults_for_a_direct_construction_leave_out_what_a_run_sets():
    values = defaults(B2PDOptions, distill="rkl")
    assert values["distill"] == "rkl" and values["eta"] == 1.0 and values["latent_clip"] is None
    assert not {"hidden_dim", "lr", "seed"} & set(values)   # ${...}: the run's values
    sac = defaults(SACOptions)
    assert "lr" not in sac and "init_temperature" not in sac   # REQUIRED: each agent's yaml sets them
    assert sac["adam_betas"] == [0.9, 0.999] and sac["b2pd"] is None and "name" not in sac
    assert sac["adam_betas"] is not defaults(SACOptions)["adam_betas"]   # a fresh list each time


@pytest.mark.parametrize("agent", AGENTS)
def test_every_agent_is_built_from_its_class_declaration(agent):
    cfg = compose_config(f"agent={agent}")
    assert OmegaConf.get_type(cfg.agent) is options.AGENT_SCHEMAS[cfg.agent._target_]
    assert (OmegaConf.get_type(cfg.agent.b2pd) is B2PDOptions) == agent.startswith("b2pd_")
    missing = [key for key in cfg.agent if OmegaConf.is_missing(cfg.agent, key)]
    assert missing == [], f"cfgs/agent/{agent}.yaml leaves {missing} unset ({REQUIRED})"


def test_the_options_page_is_generated_from_the_declarations():
    page = (REPO / "docs" / "options.md").read_text()
    assert page == options.markdown(), "regenerate it: python -m pixel_b2pd.options > docs/options.md"
    assert "| `num_candidates` | `10` | an integer >= 1 | H, the behaviour-prior candidates" in page
