"""The paper's sequential layout (ST2M), generalised from pairs to N segments per sample.

::

    root/
      joint_vecs/<name>_C000.npy, <name>_C001.npy, ...   (T_k, 263) features of segment k
      texts/<name>.txt          line k = 'caption#tokens' of segment k
      labels/<name>.json        optional: a JSON list with one dict (or null) per segment
      train.txt, val.txt, test.txt   (or ST2M's train_4231.txt, ...)

The paper's datasets name the folders ``BABEL_TEACH_joint_vecs_2``/``BABEL_TEACH_texts`` and
``STDM_joint_vecs_2``/``STDM_texts_5289``; :func:`detect_layout` finds such a single
``*joint_vecs*`` and ``*texts*`` folder when the default names are absent.

Completeness contract: :func:`write_sequential_sample` removes the text file first, then writes
the segment files and labels, and writes the text file LAST (every file atomically). The loader
requires the text file and exactly as many consecutive segment files as it has lines, so a
sample whose writer was interrupted (segments but no text) is never taken for a finished one.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
from pathlib import Path
from typing import Any

from seqmotion.data.captions import format_caption_line, read_caption_file
from seqmotion.data.humanml3d import read_feature_file
from seqmotion.data.splits import find_split_file, read_split
from seqmotion.data.types import Segment, SequentialSample, check_name
from seqmotion.errors import DataFormatError, InputError
from seqmotion.fileio import atomic_write, read_json, save_npy

logger = logging.getLogger(__name__)

DEFAULT_MOTION_DIR = "joint_vecs"
DEFAULT_TEXT_DIR = "texts"
DEFAULT_LABEL_DIR = "labels"
# The built-in corpus's per-sequence list of the grammar template that worded each segment.
TEMPLATE_DIR = "templates"
# The built-in corpus's manifest (written by seqmotion.synth.corpus); other datasets have none.
MANIFEST_FILE = "manifest.json"
# Present while `seqmotion data synth` writes a corpus, removed when it has finished.
IN_PROGRESS_FILE = ".synth_in_progress.json"
CORPUS_IDENTITY_KEYS = ("generator_version", "preset", "seed")


def corpus_identity(root: str | os.PathLike[str]) -> dict[str, Any] | None:
    """Which built-in corpus ``root`` is ({generator_version, preset, seed}), None for other data.

    Recorded beside models and evaluators so a later run can tell whether it measures them on the
    corpus they were trained on.
    """
    path = Path(root) / MANIFEST_FILE
    if not path.is_file():
        return None
    manifest = read_json(path, what="corpus manifest")
    if not isinstance(manifest, dict) or not all(key in manifest for key in CORPUS_IDENTITY_KEYS):
        raise DataFormatError(f"{path} is not a corpus manifest (it needs {', '.join(CORPUS_IDENTITY_KEYS)})")
    return {key: manifest[key] for key in CORPUS_IDENTITY_KEYS}


def segment_file_name(name: str, index: int) -> str:
    """``<name>_C000.npy`` for segment 0, as ST2M names them (``'_C%03d'``)."""
    if index < 0:
        raise InputError(f"segment index must be >= 0, got {index}")
    return f"{name}_C{index:03d}.npy"


@dataclasses.dataclass(frozen=True)
class SequentialLayout:
    """The folders of one sequential dataset."""

    motion_dir: Path
    text_dir: Path
    label_dir: Path

    def segment_path(self, name: str, index: int) -> Path:
        """Feature file of segment ``index`` of sample ``name``."""
        return self.motion_dir / segment_file_name(name, index)

    def text_path(self, name: str) -> Path:
        """Caption file of sample ``name`` (line k = segment k)."""
        return self.text_dir / f"{name}.txt"

    def label_path(self, name: str) -> Path:
        """Optional per-segment label file of sample ``name``."""
        return self.label_dir / f"{name}.json"

    def segment_count(self, name: str) -> int:
        """Number of consecutive segment files C000, C001, ... (stops at the first missing index)."""
        count = 0
        while self.segment_path(name, count).is_file():
            count += 1
        return count


def _find_dir(base: Path, explicit: str | os.PathLike[str] | None, default: str, marker: str, what: str) -> Path:
    if explicit is not None:
        path = base / explicit
        if not path.is_dir():
            raise DataFormatError(f"{what} folder not found: {path}")
        return path
    if (base / default).is_dir():
        return base / default
    candidates = sorted(child for child in base.iterdir() if child.is_dir() and marker in child.name)
    if len(candidates) == 1:
        return candidates[0]
    if not candidates:
        raise DataFormatError(f"no {what} folder in {base}: expected '{default}' or one folder named '*{marker}*'")
    names = ", ".join(child.name for child in candidates)
    raise DataFormatError(f"several {what} folders in {base} ({names}); choose one explicitly")


def detect_layout(
    root: str | os.PathLike[str],
    motion_dir: str | os.PathLike[str] | None = None,
    text_dir: str | os.PathLike[str] | None = None,
    label_dir: str | os.PathLike[str] = DEFAULT_LABEL_DIR,
) -> SequentialLayout:
    """Resolve the folders of the dataset at ``root`` (names relative to ``root``, or absolute).

    A folder left as None is ``joint_vecs``/``texts`` if present, else the single folder whose
    name contains ``joint_vecs``/``texts`` (the paper's datasets). The label folder is optional.
    """
    base = Path(root)
    if not base.is_dir():
        raise DataFormatError(f"dataset root not found: {base}")
    return SequentialLayout(
        motion_dir=_find_dir(base, motion_dir, DEFAULT_MOTION_DIR, "joint_vecs", "motion"),
        text_dir=_find_dir(base, text_dir, DEFAULT_TEXT_DIR, "texts", "text"),
        label_dir=base / label_dir,
    )


def is_sample_complete(layout: SequentialLayout, name: str) -> bool:
    """True when ``name`` has its text file and at least segment C000 (what a finished write leaves)."""
    return layout.text_path(name).is_file() and layout.segment_path(name, 0).is_file()


def _read_labels(path: Path, num_segments: int) -> list[dict[str, Any] | None]:
    if not path.is_file():
        return [None] * num_segments
    try:
        labels = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataFormatError(f"cannot read label file {path}: {exc}") from exc
    if not isinstance(labels, list) or len(labels) != num_segments:
        found = f"a list of {len(labels)}" if isinstance(labels, list) else type(labels).__name__
        raise DataFormatError(f"{path}: expected a JSON list of {num_segments} labels (one per segment), got {found}")
    for index, label in enumerate(labels):
        if label is not None and not isinstance(label, dict):
            kind = type(label).__name__
            raise DataFormatError(f"{path}: label {index} must be an object or null, got {kind}")
    return labels


def load_sequential_sample(layout: SequentialLayout, name: str) -> SequentialSample:
    """Load one sample; DataFormatError (naming the file) if it is incomplete or inconsistent."""
    check_name(name)
    text_path = layout.text_path(name)
    if not text_path.is_file():
        raise DataFormatError(
            f"text file {text_path} not found: sample {name!r} is missing or was not completely written"
        )
    captions = read_caption_file(text_path, with_times=False)
    num_segments = layout.segment_count(name)
    if num_segments != len(captions):
        raise DataFormatError(
            f"{text_path} has {len(captions)} caption lines but {layout.motion_dir} has {num_segments} "
            f"consecutive segment files {segment_file_name(name, 0)}, ... (they must match)"
        )
    labels = _read_labels(layout.label_path(name), num_segments)
    segments = tuple(
        Segment(features=read_feature_file(layout.segment_path(name, index)), caption=caption, label=label)
        for index, (caption, label) in enumerate(zip(captions, labels, strict=True))
    )
    return SequentialSample(name=name, segments=segments)


def load_sequential(
    root: str | os.PathLike[str],
    split: str = "test",
    *,
    min_len: int = 1,
    max_len: int | None = None,
    split_file: str | os.PathLike[str] | None = None,
    motion_dir: str | os.PathLike[str] | None = None,
    text_dir: str | os.PathLike[str] | None = None,
    label_dir: str | os.PathLike[str] = DEFAULT_LABEL_DIR,
    skip_incomplete: bool = False,
) -> list[SequentialSample]:
    """Load the samples of a split, in split-file order.

    A sample is dropped unless every segment has ``min_len <= T < max_len`` frames (``max_len=None``:
    no upper bound; ST2M itself filters nothing and crops lengths at use). A sample without its
    text file (never written, or a write that was interrupted) raises, or is skipped with a
    warning when ``skip_incomplete``; any other inconsistency always raises.
    """
    if min_len < 1:
        raise InputError(f"min_len must be >= 1, got {min_len}")
    if max_len is not None and max_len <= min_len:
        raise InputError(f"max_len ({max_len}) must be greater than min_len ({min_len})")
    base = Path(root)
    if (base / IN_PROGRESS_FILE).is_file():
        raise DataFormatError(f"{base} is a corpus whose generation was interrupted: rerun `seqmotion data synth "
                              f"--out {base}` with the same preset and seed to finish it")
    layout = detect_layout(base, motion_dir, text_dir, label_dir)
    names = read_split(find_split_file(base, split, split_file))

    samples: list[SequentialSample] = []
    dropped = 0
    for name in names:
        if skip_incomplete and not layout.text_path(name).is_file():
            logger.warning("skipping incomplete sample %r: %s not found", name, layout.text_path(name))
            continue
        sample = load_sequential_sample(layout, name)
        if all(min_len <= n and (max_len is None or n < max_len) for n in sample.segment_lengths):
            samples.append(sample)
        else:
            dropped += 1
    logger.info(
        "loaded %d sequential samples of split %r from %s (%d outside the length window)",
        len(samples),
        split,
        base,
        dropped,
    )
    return samples


def write_sequential_sample(
    root: str | os.PathLike[str],
    sample: SequentialSample,
    *,
    motion_dir: str | os.PathLike[str] = DEFAULT_MOTION_DIR,
    text_dir: str | os.PathLike[str] = DEFAULT_TEXT_DIR,
    label_dir: str | os.PathLike[str] = DEFAULT_LABEL_DIR,
) -> None:
    """Write (or overwrite) one sample so that a reader sees the old one, nothing, or the new one.

    Order: remove the old text file, write segments C000..C(N-1), delete stale higher-numbered
    segment files, write or remove the label file, then write the text file last. Every file
    is written atomically. Labels are written only if some segment has one.
    """
    if not isinstance(sample, SequentialSample):
        raise InputError(f"expected a SequentialSample, got {type(sample).__name__}")
    base = Path(root)
    layout = SequentialLayout(motion_dir=base / motion_dir, text_dir=base / text_dir, label_dir=base / label_dir)
    # Everything that can fail on bad content is done before the first file is touched.
    text = "".join(format_caption_line(caption, with_times=False) + "\n" for caption in sample.captions)
    labels = [segment.label for segment in sample.segments]
    label_json: str | None = None
    if any(label is not None for label in labels):
        try:
            label_json = json.dumps(labels, indent=1) + "\n"
        except (TypeError, ValueError) as exc:
            raise InputError(f"labels of sample {sample.name!r} are not JSON-serialisable: {exc}") from exc

    layout.text_path(sample.name).unlink(missing_ok=True)
    for index, segment in enumerate(sample.segments):
        save_npy(layout.segment_path(sample.name, index), segment.features)
    stale = sample.num_segments
    while layout.segment_path(sample.name, stale).is_file():
        layout.segment_path(sample.name, stale).unlink()
        stale += 1
    if label_json is None:
        layout.label_path(sample.name).unlink(missing_ok=True)
    else:
        with atomic_write(layout.label_path(sample.name)) as handle:
            handle.write(label_json)
    with atomic_write(layout.text_path(sample.name)) as handle:
        handle.write(text)
