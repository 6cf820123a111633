"""A folder of BVH files in, a HumanML3D-layout training set out (``seqmotion data import-bvh``).

Every BVH file becomes one clip: SMPL-22 joints at 20 fps (:mod:`seqmotion.data.bvh_import`) in
``new_joints/``, their HumanML3D features in ``new_joint_vecs/``, and a caption in ``texts/``.
Captions come from the file name: a regular expression with named groups
(``--labels-from-filename``; ``bandai`` is the Bandai Namco pattern
``dataset-<n>_<content>_<style>_<take>``) and a text template over those groups (``--text``,
default "a person {action} in {a_style} way"). ``{action}`` is the content written as a verb
phrase (:data:`ACTION_PHRASES` knows the Bandai contents: "walk-back" -> "walks backward"), and
``{a_style}`` the style with its article ("an elderly"). ``index.json`` lists every clip's
labels. Clips are split into train / val / test
(0.8 / 0.05 / 0.15) by a seeded shuffle, and ``Mean.npy`` / ``Std.npy`` are computed from the
train clips, so the folder trains and evaluates like any HumanML3D folder.

A clip that fails to import stops the run with the file named and leaves nothing behind.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import shutil
import string
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from seqmotion import skeleton
from seqmotion.data.bvh_import import BANDAI_PATTERN, JointMap, labels_from_filename, load_bvh_joints
from seqmotion.data.humanml3d import FEATURE_DIR, write_humanml3d_clip, write_mean_std
from seqmotion.data.splits import write_split
from seqmotion.data.types import Caption, MotionClip
from seqmotion.errors import InputError
from seqmotion.fileio import check_output_location, save_npy, write_text
from seqmotion.representation import compute_mean_std, joints_to_features

log = logging.getLogger(__name__)

JOINTS_DIR = "new_joints"
INDEX_FILE = "index.json"
DEFAULT_TEXT = "a person {action} in {a_style} way"
PATTERNS = {"bandai": BANDAI_PATTERN}
SPLIT_FRACTIONS = (("train", 0.8), ("val", 0.05), ("test", 0.15))
# Verb phrases of the Bandai contents; any other content is written with its hyphens as spaces,
# as "<content>s" ("jump" -> "jumps").
ACTION_PHRASES = {
    "walk": "walks", "walk-back": "walks backward", "walk-left": "walks to the left",
    "walk-right": "walks to the right", "walk-turn-left": "walks and turns left",
    "walk-turn-right": "walks and turns right", "run": "runs", "dash": "dashes forward",
    "raise-up-left-hand": "raises the left hand", "raise-up-right-hand": "raises the right hand",
    "raise-up-both-hands": "raises both hands", "wave-left-hand": "waves the left hand",
    "wave-right-hand": "waves the right hand", "wave-both-hands": "waves both hands", "bow": "bows",
    "bye": "waves goodbye", "byebye": "waves goodbye with both hands", "call": "calls someone over",
    "guide": "shows the way with a hand", "kick": "kicks", "punch": "punches", "respond": "answers with a gesture",
    "slash": "slashes with a sword", "dance-long": "dances", "dance-short": "dances briefly",
}


def action_phrase(content: str) -> str:
    return ACTION_PHRASES.get(content, content.replace("-", " ") + "s")


def _with_article(word: str) -> str:
    return f"{'an' if word[:1].lower() in 'aeiou' else 'a'} {word}"


def caption_text(template: str, labels: dict[str, str]) -> str:
    """Fill ``template`` from the file-name labels (plus ``action``, ``a_style``, ``style`` phrases)."""
    values = dict(labels)
    if "content" in labels:
        values.setdefault("action", action_phrase(labels["content"]))
    if "style" in labels:
        values["style"] = labels["style"].replace("-", " ")
        values.setdefault("a_style", _with_article(values["style"]))
    fields = {name for _, name, _, _ in string.Formatter().parse(template) if name}
    missing = sorted(fields - set(values))
    if missing:
        raise InputError(f"text template {template!r} uses {', '.join(missing)}, which the file-name labels "
                         f"({', '.join(sorted(labels)) or 'none'}) do not give")
    return template.format(**values)


def find_bvh_files(inputs: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """BVH files named directly or found (recursively) in the named folders, sorted, no duplicates."""
    files: set[Path] = set()
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            files |= {p for p in path.rglob("*") if p.suffix.lower() == ".bvh" and p.is_file()}
        elif path.is_file() and path.suffix.lower() == ".bvh":
            files.add(path)
        else:
            raise InputError(f"not a .bvh file or a folder: {path}")
    if not files:
        raise InputError(f"no .bvh files in {', '.join(map(str, inputs))}")
    return sorted(files)


@dataclasses.dataclass(frozen=True)
class ImportReport:
    clips: int
    frames: int
    per_split: dict[str, int]


def import_bvh_folder(inputs: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str],
                      labels_pattern: str | None = None, text: str = DEFAULT_TEXT, joint_map: JointMap | None = None,
                      seed: int = 0) -> ImportReport:
    """Import BVH files into a HumanML3D-layout folder ``out`` (see the module docstring)."""
    files = find_bvh_files(inputs)
    root = check_output_location(out, "folder")
    if root.exists() and not root.is_dir():
        raise InputError(f"--out {root} is a file, not a folder")
    if root.is_dir() and any(root.iterdir()):
        raise InputError(f"--out {root} is not empty; import into a new folder")
    pattern = PATTERNS.get(labels_pattern, labels_pattern) if labels_pattern else None
    stems = [f.stem for f in files]
    if len(set(stems)) != len(stems):
        raise InputError("two BVH files have the same name; clip names must be unique")
    # Everything that can be refused on the names is refused before anything is written.
    captions, records = {}, []
    for stem in stems:
        labels = labels_from_filename(stem, pattern) if pattern else {}
        captions[stem] = caption_text(text, labels)
        records.append({"name": stem, **labels, "text": captions[stem]})
    order = np.random.default_rng(seed).permutation(len(files))
    splits: dict[str, list[str]] = {name: [] for name, _ in SPLIT_FRACTIONS}
    edges = np.cumsum([fraction for _, fraction in SPLIT_FRACTIONS]) * len(files)
    for rank, index in enumerate(order):
        split = next(name for (name, _), edge in zip(SPLIT_FRACTIONS, edges, strict=True) if rank < edge)
        splits[split].append(stems[index])
    # Written into a hidden staging folder renamed onto ``out`` at the end: a failed or killed
    # import leaves no half-written training set (and its staging folder is replaced next time).
    stage = root.parent / f".{root.name}.importing"
    if stage.exists():
        shutil.rmtree(stage)
    frames = 0
    try:
        for path in files:
            clip = load_bvh_joints(path, joint_map)
            if len(clip.joints) < 2:
                raise InputError(f"{path} has fewer than 2 frames at 20 fps")
            features = joints_to_features(clip.joints.astype(np.float64)).astype(np.float32)
            save_npy(stage / JOINTS_DIR / f"{path.stem}.npy", clip.joints)
            write_humanml3d_clip(stage, MotionClip(name=path.stem, features=features,
                                                   captions=(Caption(text=captions[path.stem], tokens=()),)))
            frames += len(clip.joints)
            log.info("%s -> %s (%d frames): %s", path, path.stem, len(clip.joints), captions[path.stem])
        for split, names in splits.items():
            write_split(stage, split, sorted(names))
        train = splits["train"] or stems
        mean, std = compute_mean_std(np.load(stage / FEATURE_DIR / f"{name}.npy") for name in train)
        write_mean_std(stage, mean, std)
        # The file-name labels per clip, as `seqmotion data realism --reference` reads them.
        write_text(stage / INDEX_FILE, json.dumps(records, indent=1) + "\n")
        if root.is_dir():
            root.rmdir()  # empty, checked above
        stage.rename(root)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return ImportReport(len(files), frames, {k: len(v) for k, v in splits.items()})


# Sequences of consecutive clips -------------------------------------------------------------------

SEAM_FRAMES = 10  # 0.5 s over which the pose jump between two joined clips is faded out


def _facing(joints: np.ndarray) -> float:
    """Facing angle (radians; +Z is 0, turning left increases it) of one (22, 3) pose."""
    across = joints[skeleton.JOINT_INDEX["left_hip"]] - joints[skeleton.JOINT_INDEX["right_hip"]]
    return float(np.arctan2(-across[2], across[0]))


def _rotate_y(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.array(points, dtype=np.float64, copy=True)
    out[..., 0] = c * points[..., 0] + s * points[..., 2]
    out[..., 2] = -s * points[..., 0] + c * points[..., 2]
    return out


def join_clips(clips: Sequence[np.ndarray], seam_frames: int = SEAM_FRAMES) -> tuple[np.ndarray, list[int]]:
    """One continuous motion from clips played back to back: (T, 22, 3) joints, segment starts.

    Each clip is turned and moved on the floor so that it starts facing and standing where the
    previous one ended; what still differs (the pose) is faded out over its first
    ``seam_frames`` frames, so the joined motion has no jump at the seams while each clip keeps
    its own motion.
    """
    joined = [np.asarray(clips[0], dtype=np.float64)]
    starts = [0]
    for clip in clips[1:]:
        previous = joined[-1]
        current = np.asarray(clip, dtype=np.float64)
        turned = _rotate_y(current, _facing(previous[-1]) - _facing(current[0]))
        offset = previous[-1, 0] - turned[0, 0]
        turned[..., 0] += offset[0]
        turned[..., 2] += offset[2]
        count = min(seam_frames, len(turned))
        jump = previous[-1] - turned[0]  # the pose (and any height) difference left at the seam
        weights = 1.0 - (np.arange(1, count + 1) / (count + 1.0))
        turned[:count] += weights[:, None, None] * jump[None]
        starts.append(starts[-1] + len(previous))
        joined.append(turned)
    return np.concatenate(joined), starts


def import_bvh_sequences(inputs: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str],
                         per_sequence: int, group_by: Sequence[str] = ("dataset", "style"),
                         labels_pattern: str | None = "bandai", text: str = DEFAULT_TEXT,
                         joint_map: JointMap | None = None, seed: int = 0) -> ImportReport:
    """Import BVH files as a *sequential* training set: consecutive clips of one group joined.

    Clips are grouped by the file-name labels ``group_by`` (the Bandai names carry no actor, so
    the default groups one dataset's clips of one style: the same performance manner), sorted
    by name within a group, and cut into sequences of ``per_sequence`` clips; each sequence is
    joined with :func:`join_clips` and its features computed once over the whole sequence, then
    cut at the clip boundaries (as the built-in corpus does), so the folder has adjacent text
    pairs with real motion on both sides. The layout is the corpus's (``joint_vecs/``,
    ``texts/``, split files, Mean/Std); splits are drawn per sequence.
    """
    from seqmotion.data.sequential import load_sequential, write_sequential_sample
    from seqmotion.data.types import Segment, SequentialSample

    if per_sequence < 2:
        raise InputError(f"a sequence joins at least 2 clips, got {per_sequence}")
    files = find_bvh_files(inputs)
    root = check_output_location(out, "folder")
    if root.exists() and (not root.is_dir() or any(root.iterdir())):
        raise InputError(f"--out {root} is not a new or empty folder")
    pattern = PATTERNS.get(labels_pattern, labels_pattern) if labels_pattern else None
    labels = {f: (labels_from_filename(f.stem, pattern) if pattern else {}) for f in files}
    missing = sorted({key for key in group_by for f in files if key not in labels[f]})
    if missing:
        raise InputError(f"--group-by {', '.join(missing)}: not a field of the file-name labels")
    groups: dict[tuple[str, ...], list[Path]] = {}
    for f in files:
        groups.setdefault(tuple(str(labels[f][key]) for key in group_by), []).append(f)
    sequences = [members[i:i + per_sequence] for _, members in sorted(groups.items())
                 for i in range(0, len(members) - per_sequence + 1, per_sequence)]
    if not sequences:
        raise InputError(f"no group has {per_sequence} clips to join (groups by {', '.join(group_by)})")
    order = np.random.default_rng(seed).permutation(len(sequences))
    edges = np.cumsum([fraction for _, fraction in SPLIT_FRACTIONS]) * len(sequences)
    split_of = {int(index): next(name for (name, _), edge in zip(SPLIT_FRACTIONS, edges, strict=True) if rank < edge)
                for rank, index in enumerate(order)}
    stage = root.parent / f".{root.name}.importing"
    if stage.exists():
        shutil.rmtree(stage)
    names: dict[str, list[str]] = {name: [] for name, _ in SPLIT_FRACTIONS}
    frames = 0
    try:
        for index, members in enumerate(sequences):
            clips = [load_bvh_joints(f, joint_map).joints for f in members]
            joints, starts = join_clips(clips)
            features = joints_to_features(joints).astype(np.float32)
            ends = [*starts[1:], len(joints)]
            segments = tuple(
                Segment(features=features[a:b], caption=Caption(text=caption_text(text, labels[f]), tokens=()))
                for f, a, b in zip(members, starts, ends, strict=True))
            name = f"{index:06d}"
            write_sequential_sample(stage, SequentialSample(name=name, segments=segments))
            names[split_of[index]].append(name)
            frames += len(joints)
            log.info("%s: %s", name, " + ".join(f.stem for f in members))
        for split, listed in names.items():
            write_split(stage, split, listed)
        # Statistics from the train sequences (from all of them when a tiny import has none).
        stat_splits = ["train"] if names["train"] else [split for split, listed in names.items() if listed]
        mean, std = compute_mean_std(np.concatenate([s.features for s in sample.segments])
                                     for split in stat_splits for sample in load_sequential(stage, split))
        write_mean_std(stage, mean, std)
        records = [{"name": f"{i:06d}", "clips": [f.stem for f in members]} for i, members in enumerate(sequences)]
        write_text(stage / INDEX_FILE, json.dumps(records, indent=1) + "\n")
        if root.is_dir():
            root.rmdir()
        stage.rename(root)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return ImportReport(sum(len(m) for m in sequences), frames, {k: len(v) for k, v in names.items()})
