"""A quick look at a corpus: a few random sequences drawn as MP4 and PNG contact sheets.

Each chosen sequence is recovered from its stored features (the concatenated segments, the
way a model sees the data) and drawn with every segment's text as the caption over its frames,
so a person can check that the motions read as the texts say.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from seqmotion.data import detect_layout, find_split_file, load_sequential_sample, read_split
from seqmotion.data.types import SequentialSample
from seqmotion.errors import DataFormatError, InputError
from seqmotion.render import render_motion
from seqmotion.representation import features_to_joints
from seqmotion.skeleton import FPS
from seqmotion.timeline import SegmentSpan

log = logging.getLogger(__name__)

PREVIEW_SPLITS = ("train", "val", "test")


def corpus_names(corpus_dir: str | os.PathLike[str]) -> tuple[str, ...]:
    """Names of every sequence listed in the corpus' split files, train then val then test."""
    base = Path(corpus_dir)
    if not base.is_dir():
        raise DataFormatError(f"corpus folder not found: {base}")
    names: list[str] = []
    for split in PREVIEW_SPLITS:
        names.extend(read_split(find_split_file(base, split)))
    if not names:
        raise DataFormatError(f"the split files of {base} list no sequences")
    return tuple(names)


def sample_spans(sample: SequentialSample) -> tuple[SegmentSpan, ...]:
    """The frame range of every segment of ``sample`` with its caption text."""
    spans = []
    start = 0
    for segment in sample.segments:
        spans.append(SegmentSpan(segment.caption.text, start, start + segment.length))
        start += segment.length
    return tuple(spans)


def preview_corpus(
    corpus_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str], num: int = 3, seed: int = 0
) -> list[tuple[SequentialSample, tuple[Path, ...]]]:
    """Draw ``num`` random sequences of the corpus into ``out_dir`` as ``<name>.mp4`` and ``<name>.png``.

    Returns each chosen sample with the files written for it.
    """
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise InputError(f"num must be a positive integer, got {num!r}")
    names = corpus_names(corpus_dir)
    if num > len(names):
        log.warning("the corpus has only %d sequences; drawing all of them", len(names))
        num = len(names)
    layout = detect_layout(corpus_dir)
    chosen = np.sort(np.random.default_rng(seed).choice(len(names), size=num, replace=False))
    out = Path(out_dir)
    results = []
    for index in chosen:
        sample = load_sequential_sample(layout, names[index])
        joints = features_to_joints(sample.concatenated_features().astype(np.float64), method="ric")
        outputs = (out / f"{sample.name}.mp4", out / f"{sample.name}.png")
        written = render_motion(joints, outputs, sample_spans(sample), fps=FPS)
        results.append((sample, written))
    return results
