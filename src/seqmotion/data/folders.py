"""A training data folder of either layout, read into one split of segments and captions.

``--data`` is either a **sequential** folder (the built-in corpus root, or the paper's
``<name>_C000.npy`` layout) or a **HumanML3D** folder (``new_joint_vecs/`` + ``texts/``, e.g.
the corpus's ``humanml3d/`` copy). :func:`load_split` reads one split of either into a
:class:`SplitData` of segments, their captions and the order they follow each other in;
:func:`crop_pair` is the paper's crop of an adjacent pair, shared by training and evaluation;
:func:`training_normalizer` is the folder's Mean/Std with T2M's feature weighting.
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np

from seqmotion.data.humanml3d import FEATURE_DIR, TEXT_DIR, load_humanml3d, load_mean_std
from seqmotion.data.sequential import detect_layout, find_split_file, load_sequential
from seqmotion.data.splits import read_split
from seqmotion.data.types import Caption
from seqmotion.errors import DataFormatError, InputError
from seqmotion.representation import Normalizer, feature_weighted_std

log = logging.getLogger(__name__)


DataFormat = Literal["sequential", "humanml3d"]

# T2M's feature weighting: root and contact std divided by 5, once.
FEAT_BIAS = 5.0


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
