"""What the three training stages read: motions, text-motion pairs and text-length items.

``--data`` is either a **sequential** folder (the built-in corpus root, or the paper's
``<name>_C000.npy`` layout) or a **HumanML3D** folder (``new_joint_vecs/`` + ``texts/``, e.g.
the corpus's ``humanml3d/`` copy). :func:`load_split` reads one split of either into a
:class:`SplitData` of segments, their captions and the order they follow each other in; the
torch datasets below are built from it:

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
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch.utils.data import Dataset, Subset

from seqmotion.data import Caption, detect_layout, find_split_file, load_humanml3d, load_mean_std, load_sequential
from seqmotion.data.humanml3d import FEATURE_DIR, TEXT_DIR
from seqmotion.data.splits import read_split
from seqmotion.errors import DataFormatError, InputError
from seqmotion.model.generator import SegmentBatch
from seqmotion.representation import Normalizer, feature_weighted_std
from seqmotion.synth.labels import Reference

log = logging.getLogger(__name__)

DataFormat = Literal["sequential", "humanml3d"]

# T2M's feature weighting: root and contact std divided by 5, once.
FEAT_BIAS = 5.0
# The built-in corpus's label of a text that names no side and means the previous one's opposite.
OTHER_SIDE_REFERENCE = Reference.OTHER_HAND.value


# Reading a data folder ---------------------------------------------------------------------


def detect_data_format(root: str | os.PathLike[str]) -> DataFormat:
    """``"humanml3d"`` for a folder with ``new_joint_vecs/`` and ``texts/``, else ``"sequential"``.

    Raises DataFormatError when ``root`` is neither.
    """
    base = Path(root)
    if not base.is_dir():
        raise DataFormatError(f"data folder not found: {base}")
    if (base / FEATURE_DIR).is_dir() and (base / TEXT_DIR).is_dir():
        return "humanml3d"
    try:
        detect_layout(base)
    except DataFormatError as exc:
        raise DataFormatError(
            f"{base} is neither a sequential dataset nor a HumanML3D folder ({FEATURE_DIR}/ + {TEXT_DIR}/): {exc}"
        ) from None
    return "sequential"


def check_split(root: str | os.PathLike[str], split: str) -> None:
    """DataFormatError naming the split when ``root`` has no split file for it."""
    find_split_file(root, split)


@dataclasses.dataclass(frozen=True)
class SegmentText:
    """A caption as the text encoders read it: plain text and T2M's ``word/POS`` tokens."""

    text: str
    tagged: str

    @classmethod
    def from_caption(cls, caption: Caption) -> SegmentText:
        # Without tokens the plain words still reach the GloVe reader (as POS OTHER).
        return cls(caption.text, " ".join(caption.tokens) if caption.tokens else caption.text)


@dataclasses.dataclass(frozen=True, eq=False)
class SplitData:
    """One split of a data folder, whatever its layout.

    ``motions[i]`` is the raw (T_i, 263) features of segment / clip i, ``captions[i]`` its
    captions (one per segment in the sequential layout, one or more per HumanML3D clip), and
    ``sequences`` lists, in order, the segments that follow each other (one-element
    sequences in the HumanML3D layout). ``references[i]`` is the built-in corpus's label of
    which earlier text segment i refers to ("other_hand", "again", ...; None for none, or for
    data without labels).
    """

    root: Path
    format: DataFormat
    split: str
    motions: tuple[np.ndarray, ...]
    captions: tuple[tuple[SegmentText, ...], ...]
    sequences: tuple[tuple[int, ...], ...]
    references: tuple[str | None, ...] = ()

    @property
    def has_labels(self) -> bool:
        """True when the data carries the built-in corpus's structured segment labels."""
        return bool(self.references)

    def adjacent_pairs(self) -> list[tuple[int, int]]:
        """(segment k, segment k + 1) of every sequence, in order."""
        return [(seq[k], seq[k + 1]) for seq in self.sequences for k in range(len(seq) - 1)]

    def cropped_pairs(self, unit_length: int = 4, max_frames: int = 196) -> list[tuple[int, int, slice, slice]]:
        """(A, B, crop of A, crop of B) by :func:`crop_pair` for every adjacent pair whose segments
        both hold at least one snippet; the others are left out."""
        out = []
        for a, b in self.adjacent_pairs():
            length_a, length_b = self.motions[a].shape[0], self.motions[b].shape[0]
            if length_a >= unit_length and length_b >= unit_length:
                out.append((a, b, *crop_pair(length_a, length_b, unit_length, max_frames)))
        return out


def load_split(root: str | os.PathLike[str], split: str, data_format: DataFormat | None = None) -> SplitData:
    """Read ``split`` of the data folder ``root`` (format detected unless given)."""
    base = Path(root)
    fmt = detect_data_format(base) if data_format is None else data_format
    check_split(base, split)
    if fmt == "humanml3d":
        # T2M's length window (40 <= T < 200); longer motions are cropped to a segment later.
        clips = load_humanml3d(base, split, skip_nan=True)
        motions = tuple(clip.features for clip in clips)
        captions = tuple(tuple(SegmentText.from_caption(c) for c in clip.captions) for clip in clips)
        sequences = tuple((i,) for i in range(len(clips)))
        references: tuple[str | None, ...] = ()
    else:
        samples = load_sequential(base, split)
        motions_list: list[np.ndarray] = []
        captions_list: list[tuple[SegmentText, ...]] = []
        sequences_list: list[tuple[int, ...]] = []
        references_list: list[str | None] = []
        labelled = True
        for sample in samples:
            first = len(motions_list)
            for segment in sample.segments:
                motions_list.append(segment.features)
                captions_list.append((SegmentText.from_caption(segment.caption),))
                labelled = labelled and segment.label is not None
                references_list.append(None if segment.label is None else segment.label.get("reference"))
            sequences_list.append(tuple(range(first, len(motions_list))))
        motions, captions, sequences = tuple(motions_list), tuple(captions_list), tuple(sequences_list)
        references = tuple(references_list) if labelled else ()
    if not motions:
        raise DataFormatError(f"split {split!r} of {base} holds no usable motion")
    return SplitData(root=base, format=fmt, split=split, motions=motions, captions=captions, sequences=sequences,
                     references=references)


def merge_splits(parts: Sequence[SplitData]) -> SplitData:
    """One split made of several folders' splits, in order (the first one's root and format).

    Sequences stay within their own folder, so no pair spans two datasets. The structured labels
    survive only when every part has them.
    """
    if not parts:
        raise ValueError("merge_splits needs at least one split")
    if len(parts) == 1:
        return parts[0]
    motions: list[np.ndarray] = []
    captions: list[tuple[SegmentText, ...]] = []
    sequences: list[tuple[int, ...]] = []
    for part in parts:
        offset = len(motions)
        motions.extend(part.motions)
        captions.extend(part.captions)
        sequences.extend(tuple(offset + i for i in seq) for seq in part.sequences)
    labelled = all(part.has_labels for part in parts)
    references = tuple(r for part in parts for r in part.references) if labelled else ()
    first = parts[0]
    return SplitData(root=first.root, format=first.format, split=first.split, motions=tuple(motions),
                     captions=tuple(captions), sequences=tuple(sequences), references=references)


def check_extra_data(extra: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """The ``--extra-data`` folders, each checked to hold train and val splits (before any work)."""
    roots = [Path(p) for p in extra]
    for root in roots:
        if not root.is_dir():
            raise InputError(f"--extra-data folder not found: {root}")
        detect_data_format(root)
        for split in ("train", "val"):
            check_split(root, split)
    return roots


def load_training_split(root: str | os.PathLike[str], split: str, data_format: DataFormat | None = None,
                        extra: Sequence[str | os.PathLike[str]] = ()) -> SplitData:
    """``split`` of ``root`` followed by the same split of every ``extra`` folder (``--extra-data``:
    for example real mocap imported with ``seqmotion data import-bvh``). The normaliser stays the
    main folder's. An extra folder whose split lists nothing (a small import's val split) adds nothing."""
    parts = [load_split(root, split, data_format)]
    for folder in extra:
        if read_split(find_split_file(folder, split)):
            parts.append(load_split(folder, split))
        else:
            log.info("--extra-data %s: its %s split is empty", folder, split)
    return merge_splits(parts)


def training_normalizer(root: str | os.PathLike[str], feat_bias: float = FEAT_BIAS) -> Normalizer:
    """The data's Mean with its Std up-weighted by T2M's feature bias, divided once (not T2M's ÷25)."""
    mean, std = load_mean_std(root)
    return Normalizer(mean, feature_weighted_std(std, feat_bias))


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


def crop_pair(length_a: int, length_b: int, unit_length: int = 4, max_frames: int = 196) -> tuple[slice, slice]:
    """ST2M's crop of an adjacent pair to multiples of ``unit_length``, the boundary kept intact.

    The remainder is cut from the *start* of A and the *end* of B. A segment longer
    than ``max_frames`` keeps the ``max_frames`` next to the boundary: A its last frames, B its
    first (ST2M's data never exceeds 196 frames; this extends the same rule).
    """
    keep_a = min(length_a - length_a % unit_length, max_frames)
    keep_b = min(length_b - length_b % unit_length, max_frames)
    return slice(length_a - keep_a, length_a), slice(0, keep_b)


def crop_single(length: int, unit_length: int = 4, max_frames: int = 196) -> slice:
    """A lone segment cropped to a multiple of ``unit_length`` (at most ``max_frames``) from its start."""
    return slice(0, min(length - length % unit_length, max_frames))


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
