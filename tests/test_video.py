"""A video that cannot be written is a warning; training goes on."""

import pytest

from conftest import read_csv, state_workspace

pytestmark = pytest.mark.slow   # end-to-end: trains through train.py or the Workspace


def test_an_unwritable_video_directory_warns_and_training_goes_on(tmp_path):
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("a file where the video folder should go")
    workspace = state_workspace(tmp_path / "run", "save_video=true", "video_size=32", f"video_dir={blocker}/video")
    with pytest.warns(UserWarning, match="Could not write evaluation video .*Training goes on"):
        workspace.train()
    assert [r["frame"] for r in read_csv(tmp_path / "run" / "eval.csv")] == ["0", "60"]
    assert workspace.global_frame == 90
