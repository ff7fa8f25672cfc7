"""Crash-safe file writes: a file is either its old version or its complete new one, never a mix."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import IO


def fsync_directory(directory: Path) -> None:
    """Make a rename in ``directory`` durable (POSIX needs the directory itself synced)."""
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write(path: Path, write: Callable[[IO], None], mode: str = "wb", **open_kwargs) -> None:
    """Write ``path`` through ``write(file)`` into a temporary file beside it, fsync, then rename over it.

    A failure or a kill at any point leaves the previous ``path`` untouched (and
    no temporary file behind, except after a kill: its name ends in ``.tmp``).
    """
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, mode, **open_kwargs) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
    fsync_directory(path.parent)
