"""The figures' common helpers: file names, the legend, and saving that is reproducible byte for byte."""

import matplotlib.pyplot as plt
import pytest

from pixel_b2pd.analysis.plotting import file_stem, legend_below, save


def _figure():
    fig, ax = plt.subplots()
    ax.plot([0, 1, 2], [3.0, 1.0, 2.0])
    return fig


def test_a_figure_saved_twice_is_the_same_file_in_both_formats(tmp_path, monkeypatch):
    # Two saves a day apart (matplotlib dates its files from SOURCE_DATE_EPOCH when it is set).
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    first = save(_figure(), tmp_path / "a", "curves")
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700086400")
    second = save(_figure(), tmp_path / "b", "curves")
    assert [path.name for path in first] == ["curves.png", "curves.pdf"]
    for one, other in zip(first, second):
        assert one.read_bytes() == other.read_bytes(), f"{one.name} differs between two saves of one figure"


def test_file_stem_keeps_only_portable_characters():
    assert file_stem("walker_walk (pixels)") == "walker_walk_pixels"


@pytest.mark.parametrize("label, columns", [("sac", 3), ("b2pd_drqv2_zeta_positive (n=3)", 2),
                                            ("b2pd_rkl_prior_zeta_positive [agent.b2pd.eta=0.25] (n=3)", 1)])
def test_the_legend_puts_as_many_entries_a_line_as_fit_the_figure(label, columns):
    fig, ax = plt.subplots(layout="constrained")
    for i in range(6):
        ax.plot([0, 1], [i, i], label=f"{label}{i}")
    legend_below(fig)
    (legend,) = fig.legends
    fig.canvas.draw()   # lays the entries out
    renderer = fig.canvas.get_renderer()
    # the columns the reader sees: the distinct left edges of the entries' labels
    assert len({round(text.get_window_extent(renderer).x0) for text in legend.get_texts()}) == columns
    assert legend.get_window_extent(renderer).width <= fig.bbox.width, "cut at the edges"
    plt.close(fig)
