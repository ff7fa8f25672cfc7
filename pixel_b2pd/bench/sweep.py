"""``python -m pixel_b2pd.bench sweep OVERRIDES``: every configuration of a sweep, each in a fresh process.

Overrides take Hydra's sweep syntax: ``agent=drqv2,b2pd_drqv2 batch_size=64,128`` measures every
combination; ``--separately`` varies each comma list alone around the other settings (a scaling
sweep: batch sizes at the default image size, then image sizes at the default batch size, ...).
Each measurement runs ``python -m pixel_b2pd.bench`` in its own process, so that peak memory is
its own, and ``--repeats`` rounds go through the whole list in turn, so that a shared machine's
load changes affect every configuration alike. Every line is appended to ``--output``.
"""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path
from typing import cast

from hydra.core.override_parser.overrides_parser import OverridesParser


def expand(overrides: list[str], separately: bool = False) -> list[list[str]]:
    """The configurations a list of overrides with comma-separated alternatives describes, in order."""
    fixed: list[str] = []
    swept: list[list[str]] = []
    for override in OverridesParser.create().parse_overrides(overrides):
        if override.is_sweep_override():
            key = override.get_key_element()
            swept.append([f"{key}={value}" for value in override.sweep_string_iterator()])
        else:
            fixed.append(cast(str, override.input_line))   # set for every override the parser read
    if separately:
        return [[*fixed, choice] for choices in swept for choice in choices] or [fixed]
    return [[*fixed, *combination] for combination in itertools.product(*swept)]


def _quoted(text: str) -> str:
    """A Hydra override value holding ``text`` as it is."""
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"


def run(overrides: list[str], output: Path, repeats: int = 1, separately: bool = False,
        python: str = sys.executable) -> int:
    """Measure each configuration ``repeats`` times, round by round; the number of failed measurements."""
    configurations = expand(overrides, separately)
    output.parent.mkdir(parents=True, exist_ok=True)
    failures = 0
    for round_ in range(repeats):
        for number, configuration in enumerate(configurations, start=1):
            tag = " ".join(configuration)
            print(f"[round {round_ + 1}/{repeats}, {number}/{len(configurations)}] {tag}", flush=True)
            command = [python, "-m", "pixel_b2pd.bench", *configuration, f"bench.output={output}",
                       f"bench.tag={_quoted(tag)}"]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                failures += 1
                print(f"  failed ({result.returncode}):\n{result.stderr[-2000:]}", file=sys.stderr, flush=True)
    return failures
