"""A video that cannot be written is a warning; training goes on."""

from pathlib import Path

import numpy as np
import pytest

from conftest import read_csv, state_workspace
from pixel_b2pd.video import VideoRecorder

pytestmark = pytest.mark.slow   # end-to-end: trains through train.py or the Workspace


def test_an_unwritable_video_directory_warns_and_training_goes_on(tmp_path):
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("a file where the video folder should go")
    workspace = state_workspace(tmp_path / "run", "save_video=true", "video_size=32", f"video_dir={blocker}/video")
    with pytest.warns(UserWarning, match="Could not write evaluation video .*Training goes on"):
        workspace.train()
    assert [r["frame"] for r in read_csv(tmp_path / "run" / "eval.csv")] == ["0", "60"]
    assert workspace.global_frame == 90


@pytest.mark.parametrize("failure", ["raises", "empty"])
def test_a_video_that_fails_to_encode_leaves_no_file_behind(tmp_path, monkeypatch, failure):
    import imageio

    def broken_encoder(path, frames, **kwargs):
        Path(path).write_bytes(b"")   # ffmpeg creates the file before it fails
        if failure == "raises":
            raise OSError("ffmpeg: width not divisible by 2")

    monkeypatch.setattr(imageio, "mimsave", broken_encoder)
    recorder = VideoRecorder(tmp_path, size=16)
    recorder.enabled, recorder.frames = True, [np.zeros((16, 16, 3), np.uint8)]
    with pytest.warns(UserWarning, match="Could not write evaluation video"):
        recorder.save("0.mp4")
        recorder.close()
    assert list(tmp_path.iterdir()) == []
