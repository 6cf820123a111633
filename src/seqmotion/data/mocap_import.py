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

from seqmotion.data.bvh_import import BANDAI_PATTERN, JointMap, labels_from_filename, load_bvh_joints
from seqmotion.data.humanml3d import FEATURE_DIR, write_humanml3d_clip, write_mean_std
from seqmotion.data.splits import write_split
from seqmotion.data.types import Caption, MotionClip
from seqmotion.errors import InputError
from seqmotion.fileio import save_npy, write_text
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
    root = Path(out)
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
