"""Frame ranges of the texts that make up one continuous motion.

Renderers, exporters and the pipeline's result all describe "which text is playing when"
with :class:`SegmentSpan`, so captions and transition marks line up everywhere.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from seqmotion.errors import InputError


@dataclasses.dataclass(frozen=True)
class SegmentSpan:
    """Text ``text`` plays over frames ``start`` (inclusive) to ``end`` (exclusive)."""

    text: str
    start: int
    end: int

    def __post_init__(self) -> None:
        if self.start < 0 or self.end <= self.start:
            raise InputError(f"segment {self.text!r} has an empty or negative frame range [{self.start}, {self.end})")

    @property
    def length(self) -> int:
        return self.end - self.start


def check_spans(spans: Sequence[SegmentSpan], num_frames: int) -> tuple[SegmentSpan, ...]:
    """Validate that spans are ordered, non-overlapping and inside ``num_frames``."""
    previous_end = 0
    for span in spans:
        if span.start < previous_end:
            raise InputError(f"segment {span.text!r} starts at frame {span.start}, before the previous one ends")
        if span.end > num_frames:
            raise InputError(f"segment {span.text!r} ends at frame {span.end}, past the motion's {num_frames} frames")
        previous_end = span.end
    return tuple(spans)


def transition_frames(spans: Sequence[SegmentSpan]) -> tuple[int, ...]:
    """First frame of every segment after the first: where one text hands over to the next."""
    return tuple(span.start for span in spans[1:])


def span_at(spans: Sequence[SegmentSpan], frame: int) -> SegmentSpan | None:
    """The span that plays at ``frame``, or None."""
    for span in spans:
        if span.start <= frame < span.end:
            return span
    return None
