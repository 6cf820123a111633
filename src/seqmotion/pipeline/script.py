"""What to say and for how long: ``text#seconds`` scripts, durations and the segment plan.

A *script* is a list of texts, each with an optional duration in seconds. It is written one
``text#seconds`` per line (the official code's input format, e.g. ``sit#1``), or given as
command-line arguments in the same form:

* ``#seconds`` is optional; without it the model's length estimator picks the duration;
* the duration is the part after the *last* ``#``, so a text may itself contain ``#``;
* blank lines and lines starting with ``//`` are ignored (comments).

Durations are turned into 4-frame snippet counts (20 fps: 5 snippets per second, rounded to
the nearest snippet). A text longer than one model segment (196 frames = 9.8 s) is split into
several segments of nearly equal length that continue the same text through the transition
module. The limits below keep requests bounded; anything outside them is an
:class:`~seqmotion.errors.InputError`, raised before any work starts.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
from collections.abc import Sequence

import numpy as np

from seqmotion import skeleton
from seqmotion.errors import DataFormatError, InputError
from seqmotion.fileio import read_text_file

UNIT_LENGTH = 4  # frames per snippet code, fixed by the motion autoencoder
SNIPPETS_PER_SECOND = skeleton.FPS / UNIT_LENGTH  # 5

# The shortest text: 1 s, like the shortest durations in the official example scripts (``sit#1``).
MIN_SECONDS = 1.0
MIN_SNIPPETS = round(MIN_SECONDS * SNIPPETS_PER_SECOND)
# The longest text; longer ones are several texts (the cap keeps a typo like ``walk#6000`` from running for hours).
MAX_SECONDS_PER_TEXT = 60.0
# The most model segments one request may generate (about 30 min of motion at 9.8 s per segment).
MAX_SEGMENTS = 200
# A text without a duration, when the model has no length estimator.
DEFAULT_SECONDS = 4.0

COMMENT_PREFIX = "//"


@dataclasses.dataclass(frozen=True)
class ScriptItem:
    """One text and its duration in seconds (None: let the length estimator choose)."""

    text: str
    seconds: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "text", check_text(self.text))
        if self.seconds is not None:
            object.__setattr__(self, "seconds", check_seconds(self.seconds, self.text))


def check_text(text: object) -> str:
    """The text with surrounding whitespace removed; InputError if it is not a non-empty string."""
    if not isinstance(text, str):
        raise InputError(f"a text must be a string, got {type(text).__name__}")
    stripped = " ".join(text.split())
    if not stripped:
        raise InputError("a text is empty; every segment needs a description such as 'a person walks forward'")
    return stripped


def check_seconds(seconds: object, text: str = "") -> float:
    """A duration as a float in [MIN_SECONDS, MAX_SECONDS_PER_TEXT]; InputError otherwise."""
    label = f" for {text!r}" if text else ""
    # numbers.Real takes NumPy scalars too (np.float32(2.5) from an array of durations).
    if isinstance(seconds, bool | np.bool_) or not isinstance(seconds, numbers.Real):
        raise InputError(f"duration{label} must be a number of seconds, got {seconds!r}")
    value = float(seconds)
    if not math.isfinite(value):
        raise InputError(f"duration{label} must be a finite number of seconds, got {value}")
    if value <= 0:
        raise InputError(f"duration{label} must be positive, got {value:g} s")
    if value < MIN_SECONDS:
        raise InputError(f"duration{label} is {value:g} s; the shortest segment is {MIN_SECONDS:g} s")
    if value > MAX_SECONDS_PER_TEXT:
        raise InputError(
            f"duration{label} is {value:g} s; one text plays for at most {MAX_SECONDS_PER_TEXT:g} s "
            "(split it into several texts)"
        )
    return value


def seconds_to_snippets(seconds: float) -> int:
    """Snippet count for a checked duration: nearest multiple of 4 frames (halves round up)."""
    return max(MIN_SNIPPETS, math.floor(seconds * SNIPPETS_PER_SECOND + 0.5))


def split_snippets(num_snippets: int, max_snippets: int) -> tuple[int, ...]:
    """Split a text's snippet count into as few segments of at most ``max_snippets`` as possible.

    The pieces differ by at most one snippet, longer ones first: 50 -> (25, 25), not (49, 1),
    so no segment is a sliver the model has rarely seen in training.
    """
    if num_snippets < 1 or max_snippets < 1:
        raise InputError(f"cannot split {num_snippets} snippets into segments of at most {max_snippets}")
    count = -(-num_snippets // max_snippets)
    base, extra = divmod(num_snippets, count)
    return tuple(base + 1 if i < extra else base for i in range(count))


def plan_segments(items: Sequence[ScriptItem], max_snippets: int) -> tuple[tuple[int, ...] | None, ...]:
    """Segment snippet counts per item (None where the length estimator decides: one segment).

    Raises InputError when the script has no item or needs more than :data:`MAX_SEGMENTS` segments.
    """
    if not items:
        raise InputError("nothing to generate: give at least one text")
    plan = tuple(
        None if item.seconds is None else split_snippets(seconds_to_snippets(item.seconds), max_snippets)
        for item in items
    )
    total = sum(1 if pieces is None else len(pieces) for pieces in plan)
    if total > MAX_SEGMENTS:
        raise InputError(
            f"the script needs {total} model segments; at most {MAX_SEGMENTS} are generated per request "
            f"(about {MAX_SEGMENTS * max_snippets / SNIPPETS_PER_SECOND / 60:.0f} min of motion)"
        )
    return plan


def make_items(texts: Sequence[str], durations: Sequence[float | None] | None = None) -> tuple[ScriptItem, ...]:
    """Pair ``texts`` with ``durations`` (None: every duration estimated) and check them."""
    if isinstance(texts, str):
        raise InputError("texts must be a list of strings, not one string")
    texts = list(texts)
    if durations is None:
        durations = [None] * len(texts)
    elif isinstance(durations, str):
        raise InputError("durations must be a list of seconds (or None), not a string")
    durations = list(durations)
    if len(durations) != len(texts):
        raise InputError(f"got {len(texts)} texts but {len(durations)} durations")
    return tuple(ScriptItem(text, seconds) for text, seconds in zip(texts, durations, strict=True))


def parse_item(entry: str, where: str = "") -> ScriptItem:
    """``"walk forward#4"`` -> ScriptItem("walk forward", 4.0); ``"walk forward"`` -> no duration."""
    label = f"{where}: " if where else ""
    text, sep, duration = entry.rpartition("#")
    if not sep:
        text, duration = entry, ""
    elif not duration.strip():
        raise InputError(f"{label}{entry!r} has a '#' but no duration after it; write 'text#seconds' or just 'text'")
    seconds = None
    if sep:
        try:
            seconds = float(duration)
        except ValueError as exc:
            raise InputError(f"{label}duration {duration.strip()!r} in {entry!r} is not a number of seconds") from exc
    try:
        return ScriptItem(text, seconds)
    except InputError as exc:
        raise InputError(f"{label}{exc}") from exc


def parse_script(content: str, source: str = "script") -> tuple[ScriptItem, ...]:
    """Parse a whole script: one ``text#seconds`` per line, blank and ``//`` lines skipped."""
    items = []
    for number, line in enumerate(content.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith(COMMENT_PREFIX):
            continue
        items.append(parse_item(stripped, f"{source} line {number}"))
    if not items:
        raise InputError(f"{source} has no text lines (only blank lines or // comments)")
    return tuple(items)


def load_script(path: str | os.PathLike[str]) -> tuple[ScriptItem, ...]:
    """Read a UTF-8 script file (see :func:`parse_script`)."""
    return parse_script(read_text_file(path, DataFormatError, "script file"), source=str(path))
