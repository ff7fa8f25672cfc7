"""One process per run directory: :class:`RunLock`, an OS lock on ``<run dir>/run.lock``.

The lock is ``flock`` on an open file, so the kernel releases it whenever the
holder exits, however it exits (kill -9 included): a lock file left behind by
a crashed run never blocks its resume. The file's text names the holder (PID,
host, start time) for the error a second process gets; it is informative
only, the lock itself is the ``flock``. On file systems without ``flock``
support (some NFS mounts) the run goes on unlocked with a warning.
"""

from __future__ import annotations

import datetime
import errno
import fcntl
import os
import socket
import warnings
from pathlib import Path
from typing import TextIO

from pixel_b2pd.errors import ConfigError, RunDirInUse, first_line

LOCK_NAME = "run.lock"


class RunLock:
    """Holds ``<run dir>/run.lock`` from :meth:`acquire` until :meth:`release` or the process's exit."""

    def __init__(self, run_dir: Path):
        self.path = Path(run_dir) / LOCK_NAME
        self._file: TextIO | None = None

    @property
    def held(self) -> bool:
        return self._file is not None

    def acquire(self) -> None:
        """Take the lock, or raise :class:`RunDirInUse` naming the process that holds it."""
        try:
            lock_file = open(self.path, "a+")
        except OSError as error:
            raise ConfigError(
                f"Cannot open {self.path} ({first_line(error)}): the run directory is not writable. Pick a "
                "writable run directory (hydra.run.dir=...) or fix its permissions; nothing was started."
            ) from None
        try:
            fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            if error.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                warnings.warn(f"{self.path.parent} cannot be locked ({first_line(error)}): nothing stops a "
                              "second process from using it at the same time.", stacklevel=2)
                lock_file.close()
                return
            lock_file.seek(0)
            holder = lock_file.read().strip() or "an unnamed process"
            lock_file.close()
            raise RunDirInUse(
                f"{self.path.parent} is in use by another run ({holder}), so this one did not start and "
                "changed nothing the run reads (only Hydra's notes in .hydra/ are rewritten). Wait for it to "
                "finish or stop it (a lock whose process has died is released by itself), or start this run in "
                "another directory (hydra.run.dir=...)."
            ) from None
        started = datetime.datetime.now().isoformat(timespec="seconds")
        lock_file.seek(0)
        lock_file.truncate()
        lock_file.write(f"PID {os.getpid()} on host {socket.gethostname()}, since {started}\n")
        lock_file.flush()
        self._file = lock_file

    def release(self) -> None:
        if self._file is not None:
            fcntl.flock(self._file, fcntl.LOCK_UN)
            self._file.close()
            self._file = None
