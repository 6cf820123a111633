"""The HumanML3D dataset layout: loading clips the way T2M does, and writing clips in that layout.

::

    root/
      new_joint_vecs/<id>.npy   (T, 263) features, 20 fps
      texts/<id>.txt            caption#tokens#start#end lines
      train.txt, val.txt, test.txt, ...   one id per line
      Mean.npy, Std.npy         (263,)

Unlike T2M, which wraps loading in a bare ``try/except: pass``, a missing or malformed file is a
:class:`DataFormatError` naming the file, and nothing is sorted or drawn at random.
"""

from __future__ import annotations

import dataclasses
import logging
import os
from pathlib import Path

import numpy as np

from seqmotion.data.captions import read_caption_file, write_caption_file
from seqmotion.data.splits import find_split_file, read_split
from seqmotion.data.types import FEATURE_DIM, MotionClip
from seqmotion.errors import DataFormatError, InputError
from seqmotion.fileio import load_npy, save_npy

logger = logging.getLogger(__name__)

FEATURE_DIR = "new_joint_vecs"
TEXT_DIR = "texts"
MEAN_FILE = "Mean.npy"
STD_FILE = "Std.npy"

# The two HumanML3D feature files that contain NaN (a clip and its mirror); use skip_nan=True.
KNOWN_NAN_CLIPS = ("007975", "M007975")


def read_feature_file(path: str | os.PathLike[str], *, require_finite: bool = True) -> np.ndarray:
    """Load a (T, 263) feature file as a read-only float32 array; DataFormatError names the file."""
    p = Path(path)
    raw = load_npy(p)
    if raw.ndim != 2 or raw.shape[1] != FEATURE_DIM:
        raise DataFormatError(f"{p}: expected features of shape (T, {FEATURE_DIM}), got {tuple(raw.shape)}")
    if raw.shape[0] < 1:
        raise DataFormatError(f"{p}: feature file has no frames")
    if not (np.issubdtype(raw.dtype, np.floating) or np.issubdtype(raw.dtype, np.integer)):
        raise DataFormatError(f"{p}: features must be numeric, got dtype {raw.dtype}")
    if require_finite and not np.all(np.isfinite(raw)):
        raise DataFormatError(f"{p}: features contain NaN or infinite values")
    features = raw.astype(np.float32, copy=True)
    features.setflags(write=False)
    return features


def subclip_name(clip_id: str, line_index: int) -> str:
    """Deterministic name of the item cut out by line ``line_index`` (0-based) of ``<clip_id>.txt``.

    T2M names such items ``<random letter A-W>_<id>``, so names (and any result keyed by them)
    change between runs; ``<id>#<line_index>`` is stable and cannot collide with a HumanML3D id.
    """
    return f"{clip_id}#{line_index}"


def _require_dir(path: Path) -> Path:
    if not path.is_dir():
        raise DataFormatError(f"HumanML3D folder not found: {path}")
    return path


def _check_length_window(min_len: int, max_len: int | None) -> None:
    if min_len < 1:
        raise InputError(f"min_len must be >= 1, got {min_len}")
    if max_len is not None and max_len <= min_len:
        raise InputError(f"max_len ({max_len}) must be greater than min_len ({min_len})")


def _length_ok(length: int, min_len: int, max_len: int | None) -> bool:
    # T2M's window is min <= length < max (a 200-frame clip is rejected).
    return length >= min_len and (max_len is None or length < max_len)


def load_humanml3d(
    root: str | os.PathLike[str],
    split: str = "test",
    *,
    min_len: int = 40,
    max_len: int | None = 200,
    fps: int = 20,
    split_file: str | os.PathLike[str] | None = None,
    skip_nan: bool = False,
) -> list[MotionClip]:
    """Load a HumanML3D split as T2M's ``Text2MotionDatasetV2`` does, but deterministically.

    For each id, in split-file order:

    * the clip is dropped (with all its sub-clips, as in T2M) unless ``min_len <= T < max_len``
      (``max_len=None``: no upper bound);
    * captions with start = end = 0 (NaN counts as 0) are grouped into one item named ``<id>``,
      emitted only if there is at least one such caption;
    * every other caption k becomes its own item :func:`subclip_name` (``<id>#<k>``) on frames
      ``[int(start*fps), int(end*fps))``, kept only if its length passes the same window. Its
      caption's times are reset to 0/0 because it now describes the whole item.

    The whole-clip item comes first, then sub-clip items in line order. Nothing is sorted; see
    :func:`seqmotion.data.sorted_by_length`. With ``skip_nan`` a feature file containing NaN
    (HumanML3D has two, :data:`KNOWN_NAN_CLIPS`) is skipped with a warning instead of raising.
    """
    _check_length_window(min_len, max_len)
    if fps <= 0:
        raise InputError(f"fps must be positive, got {fps}")
    base = Path(root)
    if not base.is_dir():
        raise DataFormatError(f"HumanML3D root not found: {base}")
    feature_dir = _require_dir(base / FEATURE_DIR)
    text_dir = _require_dir(base / TEXT_DIR)
    names = read_split(find_split_file(base, split, split_file))

    clips: list[MotionClip] = []
    dropped = 0
    for clip_id in names:
        feature_path = feature_dir / f"{clip_id}.npy"
        features = read_feature_file(feature_path, require_finite=False)
        if not np.all(np.isfinite(features)):
            if not skip_nan:
                raise DataFormatError(f"{feature_path}: features contain NaN or infinite values")
            logger.warning("skipping %s: features contain NaN or infinite values", feature_path)
            continue
        if not _length_ok(features.shape[0], min_len, max_len):
            dropped += 1
            continue
        captions = read_caption_file(text_dir / f"{clip_id}.txt", with_times=True)
        whole = tuple(caption for caption in captions if caption.is_whole_clip)
        if whole:
            clips.append(MotionClip(name=clip_id, features=features, captions=whole))
        for index, caption in enumerate(captions):
            if caption.is_whole_clip:
                continue
            # int() truncation of seconds * fps, as T2M computes the frame range.
            part = features[int(caption.start_s * fps) : int(caption.end_s * fps)]
            if not _length_ok(part.shape[0], min_len, max_len):
                continue
            whole_caption = dataclasses.replace(caption, start_s=0.0, end_s=0.0)
            name = subclip_name(clip_id, index)
            clips.append(MotionClip(name=name, features=part, captions=(whole_caption,)))
    logger.info(
        "loaded %d HumanML3D items from %d ids of split %r in %s (%d clips outside the length window)",
        len(clips),
        len(names),
        split,
        base,
        dropped,
    )
    return clips


def write_humanml3d_clip(root: str | os.PathLike[str], clip: MotionClip) -> None:
    """Write ``clip`` as ``new_joint_vecs/<name>.npy`` and ``texts/<name>.txt`` under ``root``.

    Each file is written atomically, the text file last, so a reader never finds a text without
    its features. Captions keep their start/end times.
    """
    if not isinstance(clip, MotionClip):
        raise InputError(f"expected a MotionClip, got {type(clip).__name__}")
    base = Path(root)
    save_npy(base / FEATURE_DIR / f"{clip.name}.npy", clip.features)
    write_caption_file(base / TEXT_DIR / f"{clip.name}.txt", clip.captions, with_times=True)


def _check_statistic(array: np.ndarray, what: str) -> np.ndarray:
    if array.shape != (FEATURE_DIM,):
        raise DataFormatError(f"{what}: expected shape ({FEATURE_DIM},), got {tuple(array.shape)}")
    if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise DataFormatError(f"{what}: expected numbers, got dtype {array.dtype}")
    if not np.all(np.isfinite(array)):
        raise DataFormatError(f"{what}: contains NaN or infinite values")
    frozen = array.astype(np.float32, copy=True)
    frozen.setflags(write=False)
    return frozen


def load_mean_std(
    root: str | os.PathLike[str], mean_file: str = MEAN_FILE, std_file: str = STD_FILE
) -> tuple[np.ndarray, np.ndarray]:
    """Load and validate the (263,) normalisation statistics under ``root`` (read-only float32)."""
    base = Path(root)
    mean = _check_statistic(load_npy(base / mean_file), str(base / mean_file))
    std_path = base / std_file
    std = _check_statistic(load_npy(std_path), str(std_path))
    if np.any(std <= 0):
        bad = np.flatnonzero(std <= 0)
        raise DataFormatError(f"{std_path}: std must be > 0, but {bad.size} dims are not (first: {bad[0]})")
    return mean, std


def write_mean_std(
    root: str | os.PathLike[str],
    mean: np.ndarray,
    std: np.ndarray,
    mean_file: str = MEAN_FILE,
    std_file: str = STD_FILE,
) -> None:
    """Write ``Mean.npy``/``Std.npy`` atomically after the same checks :func:`load_mean_std` makes."""
    mean_arr = np.asarray(mean)
    std_arr = np.asarray(std)
    for array, what in ((mean_arr, "mean"), (std_arr, "std")):
        if array.shape != (FEATURE_DIM,) or not np.all(np.isfinite(array)):
            raise InputError(f"{what} must be finite with shape ({FEATURE_DIM},), got {tuple(array.shape)}")
    if np.any(std_arr <= 0):
        raise InputError("std must be > 0 in every dimension")
    base = Path(root)
    save_npy(base / mean_file, mean_arr.astype(np.float32))
    save_npy(base / std_file, std_arr.astype(np.float32))
