"""The repo's own checks: the linter and the type checker report nothing (their settings are pyproject.toml's
[tool.ruff] and [tool.mypy]), and CI runs the README's test command."""

import importlib.util
import subprocess
import sys

import pytest

from conftest import REPO


def run_tool(module: str, *args: str) -> None:
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not installed (pip install -e '.[dev]')")
    result = subprocess.run([sys.executable, "-m", module, *args], cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, f"{module} {' '.join(args)} failed:\n{result.stdout}{result.stderr}"


@pytest.mark.slow
def test_ruff_reports_nothing():
    run_tool("ruff", "check", "pixel_b2pd", "train.py", "tests")


@pytest.mark.slow
def test_mypy_reports_nothing():
    run_tool("mypy", "pixel_b2pd", "train.py")


def test_ci_installs_and_runs_exactly_what_the_readme_says():
    readme = (REPO / "README.md").read_text().splitlines()
    command = next(line for line in readme if line.startswith("pip install") and "pytest" in line)
    installs, test_command = command.rsplit(" && ", 1)
    ci = [line for line in (REPO / ".ci" / "run").read_text().splitlines() if line and not line.startswith("#")]
    assert ci[-1] == test_command
    for install in installs.split(" && "):
        assert f"python -m {install}" in ci
    dev = next(line for line in (REPO / "pyproject.toml").read_text().splitlines() if line.startswith("dev = ["))
    if " -n " in test_command:
        assert '"pytest-xdist' in dev, "-n needs pytest-xdist in the dev extra"
