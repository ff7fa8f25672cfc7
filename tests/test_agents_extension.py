"""The Extension interface: every hook is called once per update, in the documented order, and its results used."""

import torch

from conftest import assert_same_weights, compose_config, fixed_batch
from pixel_b2pd.agents.extension import Extension
from pixel_b2pd.config import make_agent


class Recording(Extension):
    """Records each hook's call and changes what each hook may change, by amounts the test checks."""

    metric_names = ("recorded",)
    optimizer_name = "recording"

    def __init__(self):
        super().__init__()
        self.weight = torch.nn.Parameter(torch.tensor(1.0))
        self.optimizer = torch.optim.SGD([self.weight], lr=0.1)
        self.calls: list[str] = []

    def reward(self, batch, features, next_features):
        self.calls.append("reward")
        return batch.reward + 100.0, {}

    def target_action(self, next_action, policy_std, step):
        self.calls.append("target_action")
        return next_action, {}

    def target_value(self, target_value, next_features, step):
        self.calls.append("target_value")
        return target_value * 0.0, {}

    def auxiliary_loss(self, features, next_features, batch, critic, critic_target, critic_embedding):
        self.calls.append("auxiliary_loss")
        assert critic_embedding is not None
        return (self.weight - 3.0) ** 2, {"recorded": self.weight.detach().clone()}

    def actor_loss(self, features, actor_step, critic, critic_target):
        self.calls.append("actor_loss")
        return 5.0 - actor_step.loss, {}

    def update_targets(self):
        self.calls.append("update_targets")


def test_the_skeleton_calls_each_hook_in_order_and_uses_what_it_returns():
    torch.manual_seed(0)
    cfg = compose_config("agent=sac", "obs=state", "task=toy", "agent.hidden_dim=16", "precision=fp32")
    agent = make_agent(cfg, (7,), (2,), torch.device("cpu"))
    recording = Recording()
    agent.extensions.append(recording)
    batch = fixed_batch((7,))
    metrics = agent.update(batch, step=10_000)
    assert recording.calls == ["reward", "target_action", "target_value", "auxiliary_loss", "actor_loss",
                               "update_targets"]
    # The TD target is the extension's reward (+100) and next value (0); its optimiser stepped its loss.
    assert metrics["critic_target_q"] == torch.mean(batch.reward + 100.0).item()
    assert metrics["recorded"] == 1.0 and abs(recording.weight.item() - 1.4) < 1e-6   # 1 - 0.1 * 2 * (1 - 3)
    assert agent.optimizers()["recording"] is recording.optimizer
    # The actor's loss is the backbone's plus the extension's term.
    assert abs(metrics["actor_loss"] - 5.0) < 1e-5


def test_an_extension_that_changes_nothing_leaves_the_backbones_update_as_it_is():
    batch = fixed_batch((7,))
    agents = []
    for extended in (False, True):
        torch.manual_seed(0)
        cfg = compose_config("agent=sac", "obs=state", "task=toy", "agent.hidden_dim=16", "precision=fp32")
        agent = make_agent(cfg, (7,), (2,), torch.device("cpu"))
        if extended:
            agent.extensions.append(Extension())
        torch.manual_seed(1)
        agent.update(batch, step=10_000)
        agents.append(agent)
    assert_same_weights(*agents)
