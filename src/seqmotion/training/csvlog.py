"""Append-only CSV metrics log that survives resumes (and optional TensorBoard)."""

from __future__ import annotations

import csv
import logging
import os
from collections.abc import Mapping
from pathlib import Path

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

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
