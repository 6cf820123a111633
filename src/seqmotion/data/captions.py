"""The '#'-separated caption line formats.

* HumanML3D: ``caption#tokens#start#end`` where tokens are space-separated ``word/POS`` pairs and
  start/end are seconds (``0.0#0.0`` = the whole clip; NaN counts as 0, as in HumanML3D).
* The paper's sequential layout (ST2M): ``caption#tokens``, one line per segment.

Parsing errors are :class:`DataFormatError` naming the file and the 1-based line number.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path

from seqmotion.data.types import Caption
from seqmotion.errors import DataFormatError, InputError
from seqmotion.fileio import atomic_write


def _field_count(with_times: bool) -> int:
    return 4 if with_times else 2


def _layout_hint(with_times: bool) -> str:
    return "caption#tokens#start#end" if with_times else "caption#tokens"


def _parse_seconds(field: str, what: str, where: str) -> float:
    try:
        value = float(field)
    except ValueError:
        raise DataFormatError(f"{where}: {what} time {field!r} is not a number") from None
    # HumanML3D writes 'nan' for unknown times and T2M reads them as 0 (= the whole clip).
    if math.isnan(value):
        return 0.0
    if math.isinf(value) or value < 0:
        raise DataFormatError(f"{where}: {what} time {field!r} must be finite and >= 0")
    return value


def parse_caption_line(
    line: str, *, with_times: bool = True, source: str = "<caption>", line_number: int | None = None
) -> Caption:
    """Parse one caption line (``caption#tokens#start#end``, or ``caption#tokens`` if not ``with_times``).

    ``source`` and ``line_number`` only make the error message point at the offending place.
    """
    where = source if line_number is None else f"{source}, line {line_number}"
    fields = line.strip().split("#")
    expected = _field_count(with_times)
    if len(fields) != expected:
        raise DataFormatError(
            f"{where}: expected {expected} '#'-separated fields ({_layout_hint(with_times)}), got {len(fields)}"
        )
    text, token_field = fields[0], fields[1]
    if not text.strip():
        raise DataFormatError(f"{where}: empty caption")
    for token in token_field.split():
        if "/" not in token:
            raise DataFormatError(f"{where}: token {token!r} has no '/' (expected 'word/POS')")
    start_s = _parse_seconds(fields[2], "start", where) if with_times else 0.0
    end_s = _parse_seconds(fields[3], "end", where) if with_times else 0.0
    try:
        return Caption(text=text, tokens=tuple(token_field.split()), start_s=start_s, end_s=end_s)
    except InputError as exc:
        raise DataFormatError(f"{where}: {exc}") from None


def format_caption_line(caption: Caption, *, with_times: bool = True) -> str:
    """The caption as one line (no trailing newline) that :func:`parse_caption_line` reads back exactly."""
    if not isinstance(caption, Caption):
        raise InputError(f"expected a Caption, got {type(caption).__name__}")
    fields = [caption.text, " ".join(caption.tokens)]
    if with_times:
        # repr() of a float is the shortest string that parses back to the same value.
        fields += [repr(caption.start_s), repr(caption.end_s)]
    elif not caption.is_whole_clip:
        raise InputError(
            f"caption {caption.text!r} has a time range [{caption.start_s}, {caption.end_s}) "
            "that the caption#tokens format cannot store"
        )
    return "#".join(fields)


def read_caption_file(path: str | os.PathLike[str], *, with_times: bool = True) -> list[Caption]:
    """All captions of a text file, in line order; entry k is line k+1 of the file.

    Trailing blank lines are ignored; a blank line before a caption line is an error, because
    the sequential layout matches line k to segment k and a silent shift would mislabel data.
    """
    p = Path(path)
    if not p.is_file():
        raise DataFormatError(f"caption file not found: {p}")
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"cannot read caption file {p}: {exc}") from exc
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise DataFormatError(f"caption file {p} has no caption lines")
    captions = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            raise DataFormatError(f"{p}, line {number}: blank line between captions")
        captions.append(parse_caption_line(line, with_times=with_times, source=str(p), line_number=number))
    return captions


def write_caption_file(path: str | os.PathLike[str], captions: Iterable[Caption], *, with_times: bool = True) -> None:
    """Write one caption per line, atomically (the file is complete or absent)."""
    lines = [format_caption_line(caption, with_times=with_times) for caption in captions]
    if not lines:
        raise InputError(f"no captions to write to {path}")
    with atomic_write(path) as handle:
        handle.write("\n".join(lines) + "\n")
