"""The figures' common helpers: file names, and saving that is reproducible byte for byte."""

import matplotlib.pyplot as plt

from pixel_b2pd.analysis.plotting import file_stem, save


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
