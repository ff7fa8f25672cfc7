"""The linter and the type checker report nothing (their settings are pyproject.toml's [tool.ruff] and [tool.mypy])."""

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
