"""Evaluation videos: the first episode of each evaluation, as ``<video dir>/<frame>.mp4``.

Encoding runs on a background thread so that training does not wait for
ffmpeg; :meth:`VideoRecorder.close` waits for the last file. The thread's
time spent encoding is summed in ``encode_seconds`` (the benchmark reports it).
"""

from __future__ import annotations

import contextlib
import os
import queue
import threading
import time
import warnings
from pathlib import Path

import numpy as np


class VideoRecorder:
    def __init__(self, directory: Path | None, size: int, fps: int = 20):
        self.directory = directory
        self.size = size
        self.fps = fps
        self.frames: list[np.ndarray] = []
        self.enabled = False
        self._queue: queue.Queue = queue.Queue(maxsize=2)
        self.encode_seconds = 0.0
        self._worker: threading.Thread | None = None

    def init(self, env, enabled: bool = True) -> None:
        self.frames = []
        self.enabled = self.directory is not None and enabled
        self.record(env)

    def record(self, env) -> None:
        if self.enabled:
            self.frames.append(env.render(self.size))

    def save(self, name: str) -> None:
        if not self.enabled or not self.frames or self.directory is None:   # enabled only with a directory
            return
        if self._worker is None:
            self._worker = threading.Thread(target=self._encode_forever, daemon=True, name="video-encoder")
            self._worker.start()
        self._queue.put((self.directory / name, self.frames))
        self.frames, self.enabled = [], False

    def _encode_forever(self) -> None:
        import imageio

        while True:
            item = self._queue.get()
            if item is None:
                return
            path, frames = item
            start = time.perf_counter()
            # Encoded beside its name and renamed once complete, so that a failed encoding leaves no empty file.
            partial = path.with_name(f"{path.stem}.partial{path.suffix}")
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                imageio.mimsave(partial, frames, fps=self.fps, macro_block_size=1)
                if partial.stat().st_size == 0:
                    raise OSError("the encoder wrote an empty file")
                os.replace(partial, path)
            except Exception as error:  # a video is not worth losing the run over
                with contextlib.suppress(OSError):
                    partial.unlink(missing_ok=True)
                warnings.warn(f"Could not write evaluation video {path}: {error}. Training goes on.", stacklevel=1)
            self.encode_seconds += time.perf_counter() - start

    def close(self) -> None:
        if self._worker is not None:
            self._queue.put(None)
            self._worker.join()
            self._worker = None
