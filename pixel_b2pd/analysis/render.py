"""Markdown and LaTeX (booktabs) tables, and the ``mean ± CI (n)`` cell format."""

from __future__ import annotations

import math
from collections.abc import Set

from pixel_b2pd.analysis.stats import Estimate

MISSING = "missing"

_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                  "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "±": r"$\pm$"}


def latex_escape(text: str) -> str:
    return "".join(_LATEX_SPECIAL.get(char, char) for char in text)


def format_estimate(estimate: Estimate | None, decimals: int, latex: bool, unit: str = "",
                    signed: bool = False) -> str:
    """``812.3 ± 45.1 (n=10)``; one value: ``812.3 (n=1)``; no value: ``missing`` (LaTeX: ``--``).

    ``signed`` writes the mean's sign, + included (a difference).
    """
    if estimate is None or estimate.n == 0 or math.isnan(estimate.mean):
        return "--" if latex else MISSING
    text = f"{estimate.mean:{'+' if signed else ''}.{decimals}f}{unit}"
    if estimate.half_width is not None:
        text += (r"$\pm$" if latex else " ± ") + f"{estimate.half_width:.{decimals}f}{unit}"
    return text + (rf" {{\scriptsize ({estimate.n})}}" if latex else f" (n={estimate.n})")


def note(text: str, latex: bool) -> str:
    """Prose around a table; a LaTeX comment in LaTeX output, so that the output pastes as it is."""
    return "\n".join(f"% {line}" for line in text.splitlines()) if latex else text


def format_interval(point: float, low: float, high: float, decimals: int = 2) -> str:
    return f"{point:.{decimals}f} [{low:.{decimals}f}, {high:.{decimals}f}]"


def render(header: list[str], body: list[list[str]], latex: bool, bold: Set[tuple[int, int]] = frozenset(),
           caption: str | None = None) -> str:
    """A table; ``body`` cells are already in the target format, the header and first column are plain text.

    ``bold`` holds (row, column) indices into ``body``.
    """
    if latex:
        lines = [r"\begin{table}[ht]", r"\centering"]
        if caption:
            lines.append(rf"\caption{{{latex_escape(caption)}}}")
        lines += [rf"\begin{{tabular}}{{l{'c' * (len(header) - 1)}}}", r"\toprule",
                  " & ".join(latex_escape(h) for h in header) + r" \\", r"\midrule"]
        for i, row in enumerate(body):
            cells = [latex_escape(row[0])] + [rf"\textbf{{{c}}}" if (i, j) in bold else c
                                              for j, c in enumerate(row[1:], start=1)]
            lines.append(" & ".join(cells) + r" \\")
        lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
        return "\n".join(lines)
    lines = [f"**{caption}**", ""] if caption else []
    lines += ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] + [":---:"] * (len(header) - 1)) + "|"]
    for i, row in enumerate(body):
        cells = [f"**{c}**" if (i, j) in bold else c for j, c in enumerate(row)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
