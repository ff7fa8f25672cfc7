import os
import subprocess
import sys

import pytest
import torch

from pixel_b2pd.utils import Schedule, frozen, huge_pages, soft_update


def test_constant_and_linear_schedules():
    assert Schedule("0.2")(10_000) == pytest.approx(0.2)
    linear = Schedule("linear(1.0,0.1,100000)")
    assert linear(0) == pytest.approx(1.0)
    assert linear(50_000) == pytest.approx(0.55)
    assert linear(100_000) == pytest.approx(0.1)
    assert linear(10**7) == pytest.approx(0.1)


def test_step_linear_schedule():
    schedule = Schedule("step_linear(1.0,0.5,100,0.1,100)")
    assert schedule(50) == pytest.approx(0.75)
    assert schedule(100) == pytest.approx(0.5)
    assert schedule(150) == pytest.approx(0.3)
    assert schedule(1000) == pytest.approx(0.1)


@pytest.mark.parametrize("spec", ["linear(1.0,0.1)", "cosine(1,0,10)", "linear(1,0,0)", ""])
def test_bad_schedules_are_rejected_with_the_accepted_forms(spec):
    with pytest.raises(ValueError, match="linear"):
        Schedule(spec)


def test_soft_update_is_an_exponential_moving_average():
    net, target = torch.nn.Linear(2, 2), torch.nn.Linear(2, 2)
    expected = 0.1 * net.weight.data + 0.9 * target.weight.data
    soft_update(net, target, 0.1)
    assert torch.allclose(target.weight, expected)


def test_frozen_blocks_parameter_gradients_but_not_input_gradients():
    net = torch.nn.Linear(2, 1)
    x = torch.ones(1, 2, requires_grad=True)
    with frozen(net):
        net(x).sum().backward()
    assert net.weight.grad is None and x.grad is not None
    assert net.weight.requires_grad


@pytest.mark.slow
@pytest.mark.parametrize("given, expected", [(None, "1"), ("0", "0"), ("1", "1")])
def test_importing_the_package_turns_huge_pages_on_unless_the_environment_says_otherwise(given, expected):
    env = {name: value for name, value in os.environ.items() if name != "THP_MEM_ALLOC_ENABLE"}
    if given is not None:
        env["THP_MEM_ALLOC_ENABLE"] = given
    code = "import os, pixel_b2pd, torch; print(os.environ['THP_MEM_ALLOC_ENABLE'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    assert out.strip() == expected


@pytest.mark.parametrize("value, expected", [("1", True), ("2", True), ("0", False), ("", False), ("yes", False)])
def test_huge_pages_reads_the_variable_as_pytorch_does(monkeypatch, value, expected):
    monkeypatch.setenv("THP_MEM_ALLOC_ENABLE", value)
    assert huge_pages() is expected
