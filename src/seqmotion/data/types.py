"""Typed, immutable samples shared by the dataset loaders, the corpus generator and the trainer.

Feature arrays inside these objects are float32 and read-only: datasets are loaded once and then
shared by data loaders, augmentations and metrics, and an accidental in-place ``+=`` on shared
data would silently corrupt every later use. Take a copy (``np.array(x)``) to modify one.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import numbers
from collections.abc import Callable, Iterable
from typing import Any, Protocol, TypeVar

import numpy as np

from seqmotion.errors import InputError

FEATURE_DIM = 263  # HumanML3D feature vector for the 22-joint SMPL skeleton

# Characters that would break a file name, a split-file line or the '#'-separated text format.
_FORBIDDEN_NAME_CHARS = frozenset("/\\\n\r\t ")


def check_name(name: str, what: str = "sample name") -> str:
    """Return ``name`` if it can be used as a file stem and a split-file line, else raise InputError."""
    if not isinstance(name, str) or not name:
        raise InputError(f"{what} must be a non-empty string, got {name!r}")
    if name in (".", "..") or any(ch in _FORBIDDEN_NAME_CHARS for ch in name):
        raise InputError(f"{what} {name!r} must not be '.'/'..' or contain slashes or whitespace")
    return name


def freeze_features(features: np.ndarray, what: str = "features") -> np.ndarray:
    """Validate a (T, 263) feature array and return a read-only float32 array that nobody else can write.

    An array that is already float32 and read-only all the way down its ``base`` chain is returned
    as is (so slicing a loaded clip shares memory); anything else is copied.
    """
    arr = np.asarray(features)
    if arr.ndim != 2 or arr.shape[1] != FEATURE_DIM:
        raise InputError(f"{what} must have shape (T, {FEATURE_DIM}), got {tuple(arr.shape)}")
    if arr.shape[0] < 1:
        raise InputError(f"{what} must have at least one frame")
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise InputError(f"{what} must be numeric, got dtype {arr.dtype}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} contains NaN or infinite values")
    if arr.dtype == np.float32 and _is_immutable(arr):
        return arr
    frozen = arr.astype(np.float32, copy=True)
    frozen.setflags(write=False)
    return frozen


def _is_immutable(arr: np.ndarray) -> bool:
    # A read-only view of a writable array can still change under us, so check every base.
    current: Any = arr
    while isinstance(current, np.ndarray):
        if current.flags.writeable:
            return False
        current = current.base
    return True


@dataclasses.dataclass(frozen=True)
class Caption:
    """One text annotation: the caption, its ``word/POS`` tokens and an optional time range.

    ``start_s == end_s == 0`` means the caption describes the whole clip (HumanML3D's convention);
    otherwise it describes ``[start_s, end_s)`` seconds of it.
    """

    text: str
    tokens: tuple[str, ...]
    start_s: float = 0.0
    end_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.text, str) or not self.text.strip():
            raise InputError("caption text must be a non-empty string")
        if "#" in self.text or "\n" in self.text or "\r" in self.text:
            raise InputError(f"caption text must not contain '#' or line breaks: {self.text!r}")
        if isinstance(self.tokens, str):
            raise InputError("caption tokens must be a sequence of 'word/POS' strings, not one string")
        tokens = tuple(self.tokens)
        for token in tokens:
            _check_token(token)
        object.__setattr__(self, "tokens", tokens)
        for field in ("start_s", "end_s"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise InputError(f"caption {field} must be a number, got {value!r}")
            if not math.isfinite(value) or value < 0:
                raise InputError(f"caption {field} must be finite and >= 0, got {value!r}")
            object.__setattr__(self, field, float(value))

    @property
    def is_whole_clip(self) -> bool:
        """True when the caption covers the whole clip (start and end both 0)."""
        return self.start_s == 0.0 and self.end_s == 0.0

    @property
    def words(self) -> tuple[str, ...]:
        """The word part of every token."""
        return tuple(token.split("/")[0] for token in self.tokens)

    @property
    def pos_tags(self) -> tuple[str, ...]:
        """The part-of-speech part of every token."""
        return tuple(token.split("/")[1] for token in self.tokens)


def _check_token(token: object) -> None:
    if not isinstance(token, str):
        raise InputError(f"caption token must be a string, got {token!r}")
    if any(ch.isspace() for ch in token) or "#" in token:
        raise InputError(f"caption token {token!r} must not contain whitespace or '#'")
    # T2M's vectoriser unpacks ``word, pos = token.split('/')``, so exactly one '/' is required.
    parts = token.split("/")
    if len(parts) != 2 or not parts[0] or not parts[1]:
        raise InputError(f"caption token {token!r} is not of the form 'word/POS'")


@dataclasses.dataclass(frozen=True, eq=False)
class Segment:
    """One text-motion segment of a sequential sample; ``label`` is optional structured metadata."""

    features: np.ndarray = dataclasses.field(repr=False)
    caption: Caption
    label: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "features", freeze_features(self.features, "segment features"))
        if not isinstance(self.caption, Caption):
            raise InputError(f"segment caption must be a Caption, got {type(self.caption).__name__}")
        if self.label is not None:
            if not isinstance(self.label, dict):
                raise InputError(f"segment label must be a dict or None, got {type(self.label).__name__}")
            # A private copy so that later edits to the caller's dict do not leak into the dataset.
            object.__setattr__(self, "label", copy.deepcopy(self.label))

    @property
    def length(self) -> int:
        """Number of frames."""
        return int(self.features.shape[0])


@dataclasses.dataclass(frozen=True, eq=False)
class SequentialSample:
    """A named sequence of consecutive segments (the paper's data: one caption per segment)."""

    name: str
    segments: tuple[Segment, ...]

    def __post_init__(self) -> None:
        check_name(self.name)
        segments = tuple(self.segments)
        if not segments:
            raise InputError(f"sample {self.name!r} has no segments")
        for segment in segments:
            if not isinstance(segment, Segment):
                kind = type(segment).__name__
                raise InputError(f"sample {self.name!r}: segments must be Segment, got {kind}")
        object.__setattr__(self, "segments", segments)

    @property
    def num_segments(self) -> int:
        """Number of segments."""
        return len(self.segments)

    @property
    def length(self) -> int:
        """Total number of frames over all segments."""
        return sum(segment.length for segment in self.segments)

    @property
    def segment_lengths(self) -> tuple[int, ...]:
        """Frames of each segment, in order."""
        return tuple(segment.length for segment in self.segments)

    @property
    def max_segment_length(self) -> int:
        """Longest segment; ST2M orders its curriculum by this (max(len A, len B) for pairs)."""
        return max(self.segment_lengths)

    @property
    def captions(self) -> tuple[Caption, ...]:
        """Caption of each segment, in order."""
        return tuple(segment.caption for segment in self.segments)

    def concatenated_features(self) -> np.ndarray:
        """All segments one after another as a new (writable) (length, 263) array."""
        return np.concatenate([segment.features for segment in self.segments], axis=0)

    def pairs(self) -> tuple[SequentialSample, ...]:
        """Every two adjacent segments as a 2-segment sample named ``<name>_P<k>`` (k = first index).

        The paper trains and evaluates on pairs (ST2M's ``mul_data_size=2``); a sample with one
        segment has no pairs.
        """
        return tuple(
            SequentialSample(name=f"{self.name}_P{k}", segments=(self.segments[k], self.segments[k + 1]))
            for k in range(len(self.segments) - 1)
        )


@dataclasses.dataclass(frozen=True, eq=False)
class MotionClip:
    """A HumanML3D item: one motion and the captions that describe all of it."""

    name: str
    features: np.ndarray = dataclasses.field(repr=False)
    captions: tuple[Caption, ...]

    def __post_init__(self) -> None:
        check_name(self.name, "clip name")
        object.__setattr__(self, "features", freeze_features(self.features, f"clip {self.name!r} features"))
        captions = tuple(self.captions)
        if not captions:
            raise InputError(f"clip {self.name!r} has no captions")
        for caption in captions:
            if not isinstance(caption, Caption):
                kind = type(caption).__name__
                raise InputError(f"clip {self.name!r}: captions must be Caption, got {kind}")
        object.__setattr__(self, "captions", captions)

    @property
    def length(self) -> int:
        """Number of frames."""
        return int(self.features.shape[0])


class _HasLength(Protocol):
    @property
    def length(self) -> int: ...


ItemT = TypeVar("ItemT", bound=_HasLength)


def sorted_by_length(items: Iterable[ItemT], key: Callable[[ItemT], int] | None = None) -> list[ItemT]:
    """A new list ordered by ascending ``key`` (default: ``.length``); ties keep their input order.

    Loaders keep split-file order; call this where a length curriculum (T2M, ST2M) needs sorting.
    """
    return sorted(items, key=key if key is not None else (lambda item: item.length))
