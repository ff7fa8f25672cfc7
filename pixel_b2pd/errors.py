"""Errors that stop a run with a message for the user, and the exit code each one leaves.

``train.py`` prints the message of a :class:`RunError` without a traceback and
exits with its ``exit_code`` (the ``sysexits.h`` values, so that job scripts can
tell a typo from a preemption):

==========================  ====  ==========================================================
error                       code  meaning
==========================  ====  ==========================================================
:class:`ConfigError`          64  the configuration is invalid; nothing was started
:class:`SnapshotError`        65  the run directory's snapshot cannot be used; it is left as it is
:class:`NonFiniteError`       70  a loss or parameter became NaN/inf; the last good snapshot is kept
:class:`RunDirInUse`          73  another process holds the run directory; nothing was touched
:class:`LogWriteError`        74  a log, or the final snapshot, could not be written; the last snapshot is kept
:class:`Preempted`            75  stopped by SIGTERM/SIGINT/SIGUSR1/SIGUSR2 after writing a snapshot: resume it
==========================  ====  ==========================================================

Ctrl-C before training starts (while the environments are built) exits 130 with nothing written.
"""

from __future__ import annotations


def first_line(error: BaseException) -> str:
    """The first line of an exception's message, or its type when the message is empty."""
    lines = str(error).strip().splitlines()
    return lines[0] if lines else type(error).__name__


INTERRUPTED_EXIT_CODE = 130   # the shell's code for SIGINT


class RunError(RuntimeError):
    """A run stopped for a reason its message explains, with what to do next."""

    exit_code = 1


class ConfigError(RunError, ValueError):
    exit_code = 64   # EX_USAGE


class SnapshotError(RunError):
    exit_code = 65   # EX_DATAERR


class NonFiniteError(RunError, FloatingPointError):
    exit_code = 70   # EX_SOFTWARE


class RunDirInUse(RunError):
    exit_code = 73   # EX_CANTCREAT: the output cannot be created (it is another process's)


class LogWriteError(RunError):
    exit_code = 74   # EX_IOERR


class SnapshotWriteError(LogWriteError):
    """The run ended with its final snapshot unwritten (its logs are complete)."""


class Preempted(RunError):
    exit_code = 75   # EX_TEMPFAIL: "temporary failure, the user is invited to retry"
