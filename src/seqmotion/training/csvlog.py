"""Append-only CSV metrics log that survives resumes (and optional TensorBoard)."""

from __future__ import annotations

import csv
import logging
import os
from collections.abc import Mapping
from pathlib import Path

from seqmotion.fileio import atomic_write

log = logging.getLogger(__name__)


class MetricsLog:
    """Rows of ``{column: number}``; the header is the union of columns of the first row.

    On resume the file is kept and new rows are appended, so one run has one log. If the
    columns of a later row differ from the header, the missing ones are left empty and the
    extra ones dropped with a warning (the header can't change without rewriting the file).
    """

    def __init__(self, path: str | os.PathLike[str], tensorboard_dir: str | os.PathLike[str] | None = None) -> None:
        self.path = Path(path)
        self._columns: list[str] | None = None
        if self.path.exists() and self.path.stat().st_size > 0:
            with open(self.path, newline="", encoding="utf-8") as handle:
                self._columns = next(csv.reader(handle), None)
        self._writer = None
        if tensorboard_dir is not None:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:
                log.warning("TensorBoard is not installed; logging to CSV only (pip install tensorboard)")
            else:
                self._writer = SummaryWriter(str(tensorboard_dir))

    def write(self, row: Mapping[str, float | int | str], step: int | None = None) -> None:
        if self._columns is None:
            self._columns = list(row)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "w", newline="", encoding="utf-8") as handle:
                csv.writer(handle).writerow(self._columns)
        extra = set(row) - set(self._columns)
        if extra:
            log.warning("dropping columns not in the log's header: %s", sorted(extra))
        with open(self.path, "a", newline="", encoding="utf-8") as handle:
            csv.writer(handle).writerow([row.get(c, "") for c in self._columns])
        if self._writer is not None and step is not None:
            for key, value in row.items():
                if isinstance(value, int | float):
                    self._writer.add_scalar(key, value, step)

    def truncate_after(self, step: int) -> int:
        """Drop the rows logged after ``step`` (a killed run's steps that a resume redoes), so a
        resumed run's log has each step once. Returns how many rows were dropped."""
        if self._columns is None or "step" not in self._columns or not self.path.exists():
            return 0
        with open(self.path, newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))[1:]
        column = self._columns.index("step")
        kept = [row for row in rows if row and row[column].isdigit() and int(row[column]) <= step]
        if len(kept) == len(rows):
            return 0
        with atomic_write(self.path) as handle:  # csv writes its own \r\n line ends either way
            writer = csv.writer(handle)
            writer.writerow(self._columns)
            writer.writerows(kept)
        return len(rows) - len(kept)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
