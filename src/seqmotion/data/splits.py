"""Split files: ``<root>/<split>.txt`` with one sample name per line, in a meaningful order.

HumanML3D names them ``train.txt``/``val.txt``/``test.txt``; the paper's datasets add the size,
e.g. ``train_4231.txt``. :func:`find_split_file` accepts both.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from pathlib import Path

from seqmotion.data.types import check_name
from seqmotion.errors import DataFormatError, InputError
from seqmotion.fileio import atomic_write


def find_split_file(root: str | os.PathLike[str], split: str, split_file: str | os.PathLike[str] | None = None) -> Path:
    """Locate a split's file under ``root``.

    ``split_file`` (relative to ``root``, or absolute) wins when given. Otherwise ``<split>.txt``,
    else the single ``<split>_<digits>.txt`` (ST2M's ``train_4231.txt``). Digits only, so that
    HumanML3D's ``train_val.txt`` is never mistaken for ``train``.
    """
    base = Path(root)
    if split_file is not None:
        path = base / split_file
        if not path.is_file():
            raise DataFormatError(f"split file not found: {path}")
        return path
    check_name(split, "split name")
    exact = base / f"{split}.txt"
    if exact.is_file():
        return exact
    pattern = re.compile(rf"{re.escape(split)}_\d+\.txt")
    numbered = sorted(p for p in base.glob(f"{split}_*.txt") if pattern.fullmatch(p.name) and p.is_file())
    if len(numbered) == 1:
        return numbered[0]
    if numbered:
        names = ", ".join(p.name for p in numbered)
        raise DataFormatError(f"several split files match {split!r} in {base} ({names}); pass split_file")
    raise DataFormatError(f"no split file for {split!r} in {base} (tried {split}.txt and {split}_<N>.txt)")


def read_split(path: str | os.PathLike[str]) -> tuple[str, ...]:
    """The names listed in a split file, in file order; blank lines are ignored."""
    p = Path(path)
    if not p.is_file():
        raise DataFormatError(f"split file not found: {p}")
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"cannot read split file {p}: {exc}") from exc
    names: list[str] = []
    first_line: dict[str, int] = {}
    for number, line in enumerate(lines, start=1):
        name = line.strip()
        if not name:
            continue
        try:
            check_name(name)
        except InputError as exc:
            raise DataFormatError(f"{p}, line {number}: {exc}") from None
        if name in first_line:
            raise DataFormatError(f"{p}, line {number}: {name!r} already listed on line {first_line[name]}")
        first_line[name] = number
        names.append(name)
    return tuple(names)


def write_split(root: str | os.PathLike[str], split: str, names: Iterable[str]) -> Path:
    """Write ``<root>/<split>.txt`` atomically with one name per line; returns its path."""
    check_name(split, "split name")
    ordered = [check_name(name) for name in names]
    seen: set[str] = set()
    for name in ordered:
        if name in seen:
            raise InputError(f"split {split!r} lists {name!r} twice")
        seen.add(name)
    path = Path(root) / f"{split}.txt"
    with atomic_write(path) as handle:
        handle.write("".join(f"{name}\n" for name in ordered))
    return path
