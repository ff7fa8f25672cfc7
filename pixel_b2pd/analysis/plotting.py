"""What the figures share: mean-and-band curves across seeds, colours per agent, saving PNG + PDF."""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")   # figures are files; no display is needed or wanted

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.collections import FillBetweenPolyCollection  # noqa: E402

from pixel_b2pd.analysis.stats import mean_ci  # noqa: E402

DPI = 150
#: Dash length (points) of curves that coincide and so take turns on one line (:func:`plot_bands`).
DASH = 4.0
#: Curves closer than this fraction of the runs' y range coincide on the figure: a 1.5-point line is about
#: 1% of a panel's height, so within half of it one line hides the other.
OVERLAP = 0.005
#: A matplotlib line style: a name ("-", "--") or (offset, (on, off, ...)), in points.
LineStyle = str | tuple[float, tuple[float, ...]]


def smooth(values: pd.Series, window: int) -> pd.Series:
    """Uniform smoothing: the mean of the last ``window`` points (fewer at the start), no look-ahead."""
    return values.rolling(window, min_periods=1).mean() if window > 1 else values


def mean_band(curves: list[pd.Series], window: int = 1) -> pd.DataFrame:
    """Per x: the mean across ``curves`` (each indexed by x) and its 95% Student-t band, where 2+ have a value.

    Each curve is smoothed first (``window``), then the curves are averaged at
    every x any of them has; ``n`` says how many contribute, ``lowest`` and
    ``highest`` are the extreme curves' values there.
    """
    table = pd.concat([smooth(curve.sort_index(), window) for curve in curves], axis=1)
    estimates = [mean_ci(values) for values in table.to_numpy()]
    return pd.DataFrame({"mean": [e.mean for e in estimates], "low": [e.low for e in estimates],
                         "high": [e.high for e in estimates], "n": [e.n for e in estimates],
                         "lowest": table.min(axis=1), "highest": table.max(axis=1)},
                        index=table.index, dtype=float)


def plot_band(ax, band: pd.DataFrame, label: str, color, linestyle: LineStyle = "-") -> None:
    """The mean of ``band`` (from :func:`mean_band`) and its confidence band; the y axis follows the runs."""
    ax.plot(band.index.to_numpy(float), band["mean"], label=label, color=color, linestyle=linestyle, linewidth=1.5)
    fill_band(ax, band, color)


def fill_band(ax, band: pd.DataFrame, color) -> None:
    """The confidence band of ``band`` without its mean line; the y axis follows the runs.

    Two seeds' 95% Student-t band is 12.7 standard errors each side: left to
    autoscale, it sets the axis and flattens every curve to a line. So the band
    is drawn outside the data limits, which take the runs' own lowest and highest
    values instead; a band wider than the runs runs off the axes, which still
    shows that it is wider.
    """
    x = band.index.to_numpy(float)
    ax.add_collection(FillBetweenPolyCollection("x", x, band["low"].to_numpy(float), band["high"].to_numpy(float),
                                                color=color, alpha=0.2, linewidth=0), autolim=False)
    for column in ("lowest", "highest"):
        runs = np.column_stack([x, band[column].to_numpy(float)])
        ax.update_datalim(runs[np.isfinite(runs).all(axis=1)])


def plot_bands(ax, bands: Sequence[tuple[pd.DataFrame, tuple]]) -> None:
    """Several (band, colour) pairs on one axis; where mean curves coincide, they take turns on one line.

    A quantity fixed by configuration (the exploration std of every deterministic actor) or one
    that saturates (zeta at 1 once every anchor wins) gives several agents the same curve over all
    or part of the run, and drawn solid the last hides the others there. So each segment between
    two consecutive x is drawn solid where its curve is alone, and where k curves share it (their
    means within :data:`OVERLAP` of the runs' y range at both ends) as dashes one k-th of the period
    long, offset by the curve's turn, so each colour shows.
    """
    curves = [(band.index.to_numpy(float), band["mean"].to_numpy(float)) for band, _ in bands]
    values = np.concatenate([band[column].to_numpy(float) for band, _ in bands for column in ("lowest", "highest")]
                            or [np.zeros(0)])
    values = values[np.isfinite(values)]
    tolerance = OVERLAP * float(np.ptp(values)) if len(values) else 0.0
    segments = [{(x[j], x[j + 1]): y[j:j + 2] for j in range(len(x) - 1)} for x, y in curves]
    share: dict[tuple[int, tuple], tuple[int, int]] = {}   # (curve, segment) -> (curves sharing it, turn)
    for segment in set().union(*segments):
        groups: list[list[int]] = []
        for index, ends in enumerate(segments):
            if segment not in ends:
                continue
            group = next((g for g in groups if np.allclose(segments[g[0]][segment], ends[segment], rtol=1e-6,
                                                           atol=tolerance, equal_nan=True)), None)
            if group is None:
                groups.append([index])
            else:
                group.append(index)
        for group in groups:
            for turn, index in enumerate(group):
                share[index, segment] = (len(group), turn)
    for index, (band, colour) in enumerate(bands):
        fill_band(ax, band, colour)
        x, y = curves[index]
        start = 0
        for (count, turn), run in itertools.groupby(share[index, (x[j], x[j + 1])] for j in range(len(x) - 1)):
            stop = start + len(list(run))   # one line per run of segments shared alike
            style = "-" if count == 1 else (turn * DASH, (DASH, DASH * (count - 1)))
            ax.plot(x[start:stop + 1], y[start:stop + 1], label="_", color=colour, linestyle=style, linewidth=1.5)
            start = stop
        if len(x) == 1:
            ax.plot(x, y, label="_", color=colour, linewidth=1.5)


def legend_below(fig, handles=None) -> None:
    """One legend under the panels, with as many entries a line (up to 3) as fit the figure's width."""
    if handles is None:
        handles = [h for ax in fig.axes for h in ax.get_legend_handles_labels()[0]]
    if not handles:
        return
    renderer = fig.canvas.get_renderer()
    for ncols in range(min(len(handles), 3), 0, -1):
        legend = fig.legend(handles=handles, loc="outside lower center", ncols=ncols, fontsize="small")
        if ncols == 1 or legend.get_window_extent(renderer).width <= fig.bbox.width:
            return
        legend.remove()


def colours(labels: list[str]) -> dict[str, tuple]:
    """One colour per label, the same in every figure of a set."""
    cmap = plt.get_cmap("tab10")
    return {label: cmap(i % 10) for i, label in enumerate(sorted(labels))}


def file_stem(text: str) -> str:
    """``walker_walk (pixels)`` -> ``walker_walk_pixels``: a name safe for any file system."""
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", text).strip("_")


def save(fig, out_dir: Path, stem: str) -> list[Path]:
    """``<stem>.png`` and ``<stem>.pdf`` in ``out_dir``, at the figure's own size.

    The PDF carries no creation date, so a figure regenerated from the same logs is the same file and a
    commit shows only the figures whose data changed.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{stem}.png", out_dir / f"{stem}.pdf"]
    for path in paths:
        fig.savefig(path, dpi=DPI, metadata={"CreationDate": None} if path.suffix == ".pdf" else None)
    plt.close(fig)
    return paths


def frames_formatter(ax) -> None:
    """x ticks in frames as 0, 250k, 1M, ..."""
    def label(x, _):
        if abs(x) >= 1e6:
            return f"{x / 1e6:g}M"
        return f"{x / 1e3:g}k" if abs(x) >= 1e3 else f"{x:g}"
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(label))
    ax.set_xlabel("frames")
