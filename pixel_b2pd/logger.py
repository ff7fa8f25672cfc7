"""CSV logs (the source of truth), TensorBoard events of the same values, and metric averaging."""

from __future__ import annotations

import contextlib
import csv
import math
import warnings
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path

from pixel_b2pd.errors import LogWriteError
from pixel_b2pd.files import atomic_write


class MeanMetrics:
    """Averages of the update metrics since the last :meth:`pop`."""

    def __init__(self):
        self._sums: dict[str, float] = defaultdict(float)
        self._counts: dict[str, int] = defaultdict(int)

    def add(self, metrics: dict[str, float]) -> None:
        for key, value in metrics.items():
            self._sums[key] += float(value)
            self._counts[key] += 1

    def pop(self) -> dict[str, float]:
        means = {key: self._sums[key] / self._counts[key] for key in self._sums}
        self._sums.clear()
        self._counts.clear()
        return means


class CSVLog:
    """An append-only CSV with fixed columns, flushed after every row.

    Resuming from a snapshot taken at frame F drops the rows written after F
    (and a last row a kill cut short), so that the continued run neither
    duplicates nor skips any frame. A failing write raises :class:`LogWriteError`.
    """

    def __init__(self, path: Path, columns: Iterable[str]):
        self.path = path
        self.columns = list(columns)

    def truncate_after(self, frame: int) -> None:
        """Keep the complete rows with ``frame <= frame`` (none for ``frame=-1``)."""
        if not self.path.exists():
            return
        rows = []
        with open(self.path, newline="") as f:
            lines = f.read().splitlines(keepends=True)
        if lines:
            header = next(csv.reader(lines[:1]))
            for line in lines[1:]:
                fields = next(csv.reader([line]), [])
                if not line.endswith("\n") or len(fields) != len(header):
                    continue   # written partly when the run was killed or the disk filled up
                row = dict(zip(header, fields))
                with contextlib.suppress(ValueError):
                    if int(float(row["frame"])) <= frame:
                        rows.append(row)

        def write(f) -> None:
            writer = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)

        try:
            atomic_write(self.path, write, mode="w", newline="")
        except OSError as error:
            raise LogWriteError(f"Could not rewrite {self.path} ({error}).") from None

    def write(self, row: dict) -> None:
        try:
            new = not self.path.exists() or self.path.stat().st_size == 0
            with open(self.path, "a", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
                if new:
                    writer.writeheader()
                writer.writerow({key: _format(row.get(key)) for key in self.columns})
                f.flush()
        except OSError as error:
            raise LogWriteError(f"Could not write a row of {self.path} ({error}).") from None


def _format(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


class Logger:
    """``train.csv``, ``eval.csv`` and TensorBoard events under ``run_dir``."""

    BASE_COLUMNS = ("frame", "step", "episode", "episode_reward", "episode_length", "fps", "total_time")

    def __init__(self, run_dir: Path, metric_names: Iterable[str], use_tb: bool,
                 resume_frame: int | None = None, extra_train: Iterable[str] = (),
                 extra_eval: Iterable[str] = ()):
        metric_names = list(metric_names)
        self.train = CSVLog(run_dir / "train.csv", [*self.BASE_COLUMNS, *extra_train, *metric_names])
        self.eval = CSVLog(run_dir / "eval.csv", [*self.BASE_COLUMNS, *extra_eval, *metric_names])
        if resume_frame is not None:
            self.train.truncate_after(resume_frame)
            self.eval.truncate_after(resume_frame)
        self.tb = None
        if use_tb:
            try:
                from torch.utils.tensorboard import SummaryWriter

                # purge_step hides events a killed run wrote after its snapshot.
                purge = None if resume_frame is None else resume_frame + 1
                self.tb = SummaryWriter(str(run_dir / "tb"), purge_step=purge)
            except Exception as error:  # TensorBoard is a convenience; the CSVs are the record
                self._tb_failed("cannot be started", error)

    def _tb_failed(self, what: str, error: Exception) -> None:
        warnings.warn(f"TensorBoard logging {what} ({type(error).__name__}: {error}); it is turned off and the "
                      "run goes on with the CSV logs, which hold the same values.", stacklevel=3)
        self.tb = None

    def log(self, kind: str, row: dict) -> None:
        """Write ``row`` to ``train.csv`` or ``eval.csv`` and to TensorBoard under ``kind/``."""
        getattr(self, kind).write(row)
        if self.tb is not None:
            frame = int(row["frame"])
            try:
                for key, value in row.items():
                    if key != "frame" and isinstance(value, (int, float)) and value is not None:
                        self.tb.add_scalar(f"{kind}/{key}", value, frame)
            except Exception as error:  # a full disk, an unwritable directory: the writer thread's error
                self._tb_failed("failed", error)

    def close(self) -> None:
        if self.tb is not None:
            try:
                self.tb.close()
            except Exception as error:
                self._tb_failed("failed when closing", error)
