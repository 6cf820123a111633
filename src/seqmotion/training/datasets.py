"""What the training stages read, as torch datasets built from a :class:`~seqmotion.data.folders.SplitData`.

* :class:`MotionWindowDataset`: every ``window``-frame window of every motion (the
  autoencoder stage, T2M's ``MotionDataset``);
* :class:`SegmentPairDataset`: adjacent segments (A, B) of the sequential layout, cropped as
  ST2M crops them, sorted by max(len A, len B) for the length curriculum;
* :class:`SingleSegmentDataset`: one segment per (clip, caption) of the HumanML3D layout, for
  the single-text ``t2m`` baseline, paired up within each batch (see :func:`collate_single_as_pairs`);
* :class:`TextLengthDataset`: (caption, snippet count) items for the length estimator.

Features are normalised once, when a dataset is built, into one contiguous float32 array
(:class:`MotionStore`), so items are cheap views and the caller's arrays are never touched.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence

import numpy as np
import torch
from torch.utils.data import Dataset, Subset

from seqmotion.data.folders import SegmentText, SplitData, crop_single
from seqmotion.data.labels import Reference
from seqmotion.errors import InputError
from seqmotion.model.generator import SegmentBatch
from seqmotion.representation import Normalizer

log = logging.getLogger(__name__)


# The built-in corpus's label of a text that names no side and means the previous one's opposite.
OTHER_SIDE_REFERENCE = Reference.OTHER_HAND.value


# Normalised motion storage -----------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class MotionStore:
    """Normalised features of many motions back to back in one read-only float32 array."""

    features: np.ndarray  # (total_frames, 263)
    starts: np.ndarray  # (N,) int64, first row of motion i
    lengths: np.ndarray  # (N,) int64

    @classmethod
    def build(cls, motions: Sequence[np.ndarray], normalizer: Normalizer) -> MotionStore:
        """Normalise ``motions`` into a new store (the inputs are only read)."""
        lengths = np.array([m.shape[0] for m in motions], dtype=np.int64)
        starts = np.zeros(len(motions), dtype=np.int64)
        if len(motions) > 1:
            starts[1:] = np.cumsum(lengths[:-1])
        features = np.empty((int(lengths.sum()), normalizer.mean.shape[0]), dtype=np.float32)
        mean = normalizer.mean.astype(np.float32)
        std = normalizer.std.astype(np.float32)
        for motion, start, length in zip(motions, starts, lengths, strict=True):
            np.divide(np.subtract(motion, mean), std, out=features[start : start + length])
        features.setflags(write=False)
        return cls(features=features, starts=starts, lengths=lengths)

    def __len__(self) -> int:
        return len(self.lengths)

    def frames(self, index: int, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Frames ``[start, stop)`` of motion ``index`` (a read-only view)."""
        length = int(self.lengths[index])
        stop = length if stop is None else stop
        if not 0 <= start <= stop <= length:
            raise InputError(f"frames [{start}, {stop}) are outside motion {index} of {length} frames")
        base = int(self.starts[index])
        return self.features[base + start : base + stop]


def _to_tensor(frames: np.ndarray) -> torch.Tensor:
    # A copy: torch must not share (and could not write) the store's read-only memory.
    return torch.from_numpy(np.array(frames, dtype=np.float32))


# Autoencoder windows -----------------------------------------------------------------------


class MotionWindowDataset(Dataset):
    """Every ``window``-frame window of every motion, each start offset once (T2M's ``MotionDataset``).

    Motions shorter than the window are left out. Items are (window, 263) float32 tensors.
    """

    def __init__(self, store: MotionStore, window: int) -> None:
        if window < 4 or window % 4:
            raise InputError(f"the training window must be a positive multiple of 4 frames, got {window}")
        self.store = store
        self.window = window
        counts = np.maximum(store.lengths - window + 1, 0)
        self.motion_index = np.repeat(np.arange(len(store), dtype=np.int64), counts)
        # Offset within its motion of each window: 0..count-1, one run per motion.
        run_starts = np.repeat(np.cumsum(counts) - counts, counts)
        self.offsets = np.arange(int(counts.sum()), dtype=np.int64) - run_starts
        self._rows = store.starts[self.motion_index] + self.offsets

    def __len__(self) -> int:
        return len(self._rows)

    def __getitem__(self, index: int) -> torch.Tensor:
        row = int(self._rows[index])
        return _to_tensor(self.store.features[row : row + self.window])


def collate_windows(items: Sequence[torch.Tensor]) -> torch.Tensor:
    """Stack equal-length windows into (B, window, 263)."""
    return torch.stack(list(items))


# Generator pairs ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SegmentItem:
    """One cropped, normalised segment with its caption: (frames, 263), frames a multiple of 4."""

    text: SegmentText
    motion: torch.Tensor


@dataclasses.dataclass(frozen=True)
class PairBatch:
    """A batch of adjacent segments as the generator's two :class:`SegmentBatch` halves."""

    first: SegmentBatch
    second: SegmentBatch

    def __len__(self) -> int:
        return len(self.first.texts)


class _LengthSorted(Dataset):
    """Base of the generator datasets: items sorted by their curriculum length in snippets."""

    unit_length: int
    snippets: np.ndarray  # (N,) ascending: the length the curriculum compares with its limit

    def count_up_to(self, max_snippets: int) -> int:
        """Number of items whose curriculum length is at most ``max_snippets``."""
        return int(np.searchsorted(self.snippets, max_snippets, side="right"))

    def subset_up_to(self, max_snippets: int) -> Subset:
        """The items whose curriculum length is at most ``max_snippets`` (ST2M's segmented training)."""
        return Subset(self, range(self.count_up_to(max_snippets)))


class SegmentPairDataset(_LengthSorted):
    """Adjacent segments (A, B) of a sequential split, cropped by :func:`crop_pair`, normalised.

    Sorted by max(len A, len B) in snippets, ascending and stable, as ST2M sorts its pairs.
    Pairs with a segment shorter than one snippet are left out. ``other_side_repeats`` > 1 lists
    each pair whose B refers to the other side of A ("now with the other hand", from the
    built-in corpus's labels) that many times, so the rare side flip is seen more often.
    """

    def __init__(self, data: SplitData, normalizer: Normalizer, unit_length: int = 4,
                 max_frames: int = 196, other_side_repeats: int = 1) -> None:
        if data.format != "sequential":
            raise InputError("adjacent pairs need a sequential dataset; a HumanML3D folder has single segments")
        if other_side_repeats < 1:
            raise InputError(f"other_side_repeats must be >= 1, got {other_side_repeats}")
        if other_side_repeats > 1 and not data.has_labels:
            raise InputError(
                f"repeating the 'other hand' pairs needs the built-in corpus's segment labels, which {data.root} "
                "lacks; train without --repeat-other-side"
            )
        self.unit_length = unit_length
        pairs = data.cropped_pairs(unit_length, max_frames)
        if other_side_repeats > 1:
            pairs = [pair for pair in pairs
                     for _ in range(other_side_repeats if data.references[pair[1]] == OTHER_SIDE_REFERENCE else 1)]
        used = sorted({i for a, b, _, _ in pairs for i in (a, b)})
        position = {segment: k for k, segment in enumerate(used)}
        self.store = MotionStore.build([data.motions[i] for i in used], normalizer)
        self.texts = tuple(data.captions[i][0] for i in used)
        crops = [(position[a], slice_a, position[b], slice_b) for a, b, slice_a, slice_b in pairs]
        frames = np.array([[sa.stop - sa.start, sb.stop - sb.start] for _, sa, _, sb in crops], dtype=np.int64)
        key = frames.max(axis=1) // unit_length if len(crops) else np.zeros(0, dtype=np.int64)
        order = np.argsort(key, kind="stable")
        self.pairs = tuple(crops[i] for i in order)
        self.snippets = key[order]

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, index: int) -> tuple[SegmentItem, SegmentItem]:
        a, slice_a, b, slice_b = self.pairs[index]
        return (SegmentItem(self.texts[a], _to_tensor(self.store.frames(a, slice_a.start, slice_a.stop))),
                SegmentItem(self.texts[b], _to_tensor(self.store.frames(b, slice_b.start, slice_b.stop))))

    def all_texts(self) -> list[tuple[SegmentText, SegmentText]]:
        """(A, B) captions of every pair, in dataset order (for precomputing text features)."""
        return [(self.texts[a], self.texts[b]) for a, _, b, _ in self.pairs]


class SingleSegmentDataset(_LengthSorted):
    """One item per (clip, caption) of a split, cropped by :func:`crop_single`, sorted by length.

    This is how HumanML3D-layout data trains the single-text ``t2m`` baseline: batches are
    split into two halves that the generator runs as independent segments.
    """

    def __init__(self, data: SplitData, normalizer: Normalizer, unit_length: int = 4,
                 max_frames: int = 196) -> None:
        self.unit_length = unit_length
        used = [i for i, m in enumerate(data.motions) if m.shape[0] >= unit_length]
        self.store = MotionStore.build([data.motions[i] for i in used], normalizer)
        items = [(k, crop_single(data.motions[i].shape[0], unit_length, max_frames), text)
                 for k, i in enumerate(used) for text in data.captions[i]]
        key = np.array([(s.stop - s.start) // unit_length for _, s, _ in items], dtype=np.int64)
        order = np.argsort(key, kind="stable")
        self.items = tuple(items[i] for i in order)
        self.snippets = key[order]

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> SegmentItem:
        motion, crop, text = self.items[index]
        return SegmentItem(text, _to_tensor(self.store.frames(motion, crop.start, crop.stop)))

    def all_texts(self) -> list[SegmentText]:
        """Every item's caption, in dataset order."""
        return [text for _, _, text in self.items]


def _segment_batch(items: Sequence[SegmentItem]) -> SegmentBatch:
    lengths = torch.tensor([item.motion.shape[0] for item in items], dtype=torch.int64)
    motion = torch.zeros(len(items), int(lengths.max()), items[0].motion.shape[1])
    for row, item in enumerate(items):
        motion[row, : item.motion.shape[0]] = item.motion
    return SegmentBatch(texts=[item.text.text for item in items], motion=motion, lengths=lengths,
                        tagged_texts=[item.text.tagged for item in items])


def collate_pairs(items: Sequence[tuple[SegmentItem, SegmentItem]]) -> PairBatch:
    """Zero-pad each half of a list of pairs to its longest segment."""
    return PairBatch(first=_segment_batch([a for a, _ in items]), second=_segment_batch([b for _, b in items]))


def collate_single_as_pairs(items: Sequence[SegmentItem]) -> PairBatch:
    """Even items as the first half, odd items as the second; an odd last item fills both.

    Only for modes whose two halves are independent (``t2m``: no previous text, start from the
    mean pose, no transition loss), where a "pair" of unrelated clips is just two T2M samples,
    so a clip in both halves is simply counted twice.
    """
    if not items:
        raise InputError("cannot collate an empty batch")
    first, second = list(items[0::2]), list(items[1::2])
    if len(items) % 2:
        second.append(items[-1])
    return PairBatch(first=_segment_batch(first), second=_segment_batch(second))


# Length estimator --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class TextLengthBatch:
    """Captions and their motions' snippet counts (B,) int64."""

    texts: tuple[SegmentText, ...]
    num_snippets: torch.Tensor

    def __len__(self) -> int:
        return len(self.texts)


class TextLengthDataset(Dataset):
    """(caption, snippet count) for every caption of every motion: T2M's ``m_len // 4`` target.

    Motions longer than ``max_frames`` count as ``max_frames`` (they are cropped to that).
    """

    def __init__(self, data: SplitData, unit_length: int = 4, max_frames: int = 196) -> None:
        items = []
        for motion, captions in zip(data.motions, data.captions, strict=True):
            count = min(motion.shape[0], max_frames) // unit_length
            if count >= 1:
                items.extend((text, count) for text in captions)
        self.items = tuple(items)

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> tuple[SegmentText, int]:
        return self.items[index]


def collate_text_lengths(items: Sequence[tuple[SegmentText, int]]) -> TextLengthBatch:
    """Batch of captions and their snippet counts."""
    return TextLengthBatch(texts=tuple(t for t, _ in items),
                           num_snippets=torch.tensor([n for _, n in items], dtype=torch.int64))
