"""The built-in sequential text-motion corpus: presets, generation, workers, files, manifest.

:func:`synthesize` writes, under ``out_dir``::

    joint_vecs/<name>_C000.npy ...   (T_k, 263) float32 features of segment k (ST2M layout)
    texts/<name>.txt                 one 'caption#tokens' line per segment
    labels/<name>.json               the structured SegmentLabel of every segment
    templates/<name>.json            the grammar template id that worded each segment ("wave.7")
    train.txt val.txt test.txt       sequence names, 0.8 / 0.05 / 0.15 by sequence
    Mean.npy Std.npy                 train-split statistics (group-averaged std)
    humanml3d/                       every segment as a HumanML3D clip, for single-text baselines:
        new_joint_vecs/<name>_C00k.npy, new_joints/<name>_C00k.npy, texts/<name>_C00k.txt
        ('caption#tokens#0.0#0.0'), train/val/test.txt, Mean.npy, Std.npy
    manifest.json                    what was generated and how plausible it is (written last)
    generation.json                  workers and wall time of the run that wrote it

Reproducibility: sequence ``i`` draws from its own ``SeedSequence`` (child ``i`` of the
seed's sequence stream) and its script, motion and text each from a sub-stream of it, so the
output is byte-identical for a seed whatever the number of workers, and changing the
animation never changes the script or the texts, manifest included. Only ``generation.json``
(wall time, workers) differs between runs.

Features are computed ONCE over each whole continuous sequence and then sliced at the segment
boundaries. Per-segment extraction would restart HumanML3D's canonicalisation at every
segment (floor, XZ origin, facing, the identity heading of frame 0 with its spurious yaw
velocity, the heading smoothing window), so the segments would not join up; sliced, the
concatenated segments recover the continuous motion exactly. ``joints_to_features`` drops
the last frame (its velocities need a next frame), so one extrapolated frame (constant
velocity, not below the lowest real joint so the floor does not move) is appended first:
every segment then has exactly ``label.duration`` feature rows, frame for frame.

Interrupted runs: every file is written atomically and each sample's text file last, split
files, Mean/Std and the manifest only after all samples, so a loader never accepts a
half-written sample or dataset. While running, ``.synth_in_progress.json`` records the
preset and seed; a rerun with the same preset and seed restarts in place (the output is
deterministic, so files already written are rewritten with the same bytes); a folder holding
anything else is refused, and a finished corpus with the same preset and seed is left as is.
"""

from __future__ import annotations

import collections
import concurrent.futures
import dataclasses
import json
import logging
import multiprocessing
import os
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from seqmotion import __version__
from seqmotion.data import (
    Caption,
    MotionClip,
    Segment,
    SequentialSample,
    read_feature_file,
    write_humanml3d_clip,
    write_mean_std,
    write_sequential_sample,
    write_split,
)
from seqmotion.data.labels import FAMILIES, BodyState, Category, Reference, SegmentLabel
from seqmotion.data.sequential import (
    DEFAULT_MOTION_DIR,
    IN_PROGRESS_FILE,
    MANIFEST_FILE,
    TEMPLATE_DIR,
    segment_file_name,
)
from seqmotion.errors import DataFormatError, InputError
from seqmotion.fileio import (
    LOCK_FILE,
    atomic_write,
    check_output_location,
    read_json,
    remove_stale_temporaries,
    save_npy,
    write_text,
)
from seqmotion.representation import compute_mean_std, features_to_joints, joints_to_features
from seqmotion.representation.normalization import MIN_STD
from seqmotion.skeleton import FPS
from seqmotion.synth.animation import animate_sequence, sample_style
from seqmotion.synth.grammar import Description, describe, test_only_template_ids, vocabulary_size
from seqmotion.synth.plausibility import PlausibilityTotals, SequencePlausibility, measure_sequence
from seqmotion.synth.script import DEFAULT_SCRIPT, ScriptConfig, sample_num_segments, sample_sequence

log = logging.getLogger(__name__)

# Bump whenever the same seed and preset would give different files.
GENERATOR_VERSION = "6"
GENERATION_LOG_FILE = "generation.json"

SPLITS = ("train", "val", "test")
SPLIT_FRACTIONS = {"train": 0.8, "val": 0.05, "test": 0.15}
HUMANML3D_DIR = "humanml3d"
NEW_JOINTS_DIR = "new_joints"
# Sequences per worker task: small enough to balance two workers, large enough that task
# overhead does not matter.
CHUNK_SIZE = 16


@dataclasses.dataclass(frozen=True)
class CorpusPreset:
    """How much to generate."""

    name: str
    num_sequences: int
    script: ScriptConfig = DEFAULT_SCRIPT


PRESETS: dict[str, CorpusPreset] = {
    # The scale of the paper's STDM (5,289 sequences, 20.02 h).
    "default": CorpusPreset("default", 5400),
    # A few seconds, for tests.
    "tiny": CorpusPreset("tiny", 40),
}


@dataclasses.dataclass(frozen=True)
class GeneratedSequence:
    """One sequence before it is written: labels, continuous joints, texts and features."""

    name: str
    split: str
    labels: tuple[SegmentLabel, ...]
    joints: np.ndarray  # (T, 22, 3), the animation's world frame, floor at y = 0
    boundaries: tuple[int, ...]
    descriptions: tuple[Description, ...]
    segment_features: tuple[np.ndarray, ...]  # float32 (duration_k, 263) each


@dataclasses.dataclass(frozen=True)
class SequenceRecord:
    """What the manifest needs of a written sequence (sent back from the workers)."""

    name: str
    split: str
    labels: tuple[SegmentLabel, ...]
    descriptions: tuple[Description, ...]
    plausibility: SequencePlausibility

    @property
    def frames(self) -> int:
        return sum(label.duration for label in self.labels)


def sequence_name(index: int) -> str:
    """File stem of sequence ``index`` (HumanML3D-like zero-padded ids)."""
    return f"{index:06d}"


def segment_clip_name(name: str, segment: int) -> str:
    """Name of segment ``segment`` of sequence ``name`` in the HumanML3D copy."""
    return f"{name}_C{segment:03d}"


def sequence_seeds(seed: int, count: int) -> tuple[list[np.random.SeedSequence], np.random.SeedSequence]:
    """Independent seeds of sequences 0..count-1, and the seed of the split assignment.

    Child ``i`` of a stream does not depend on ``count``, so a bigger preset with the same
    seed starts with the same sequences.
    """
    split_stream, sequence_stream = np.random.SeedSequence(seed).spawn(2)
    return sequence_stream.spawn(count), split_stream


def assign_splits(count: int, split_seed: np.random.SeedSequence) -> tuple[str, ...]:
    """Split of each sequence: a random permutation cut at 0.8 / 0.05 / 0.15."""
    n_train = round(SPLIT_FRACTIONS["train"] * count)
    n_val = round(SPLIT_FRACTIONS["val"] * count)
    order = np.random.default_rng(split_seed).permutation(count)
    splits = np.empty(count, dtype=object)
    splits[order[:n_train]] = "train"
    splits[order[n_train : n_train + n_val]] = "val"
    splits[order[n_train + n_val :]] = "test"
    return tuple(str(s) for s in splits)


def segment_features(joints: np.ndarray, boundaries: Sequence[int]) -> tuple[np.ndarray, ...]:
    """Features of the whole sequence, sliced at ``boundaries``: segment k gets its frames' rows.

    See the module docstring for why features are extracted over the whole sequence and why
    one extrapolated frame is appended.
    """
    extra = 2.0 * joints[-1] - joints[-2]
    extra[:, 1] = np.maximum(extra[:, 1], joints[..., 1].min())
    features = joints_to_features(np.concatenate((joints, extra[None]), axis=0)).astype(np.float32)
    ends = (*boundaries[1:], len(joints))
    return tuple(features[start:end] for start, end in zip(boundaries, ends, strict=True))


def generate_sequence(
    index: int, seed: np.random.SeedSequence, split: str, script: ScriptConfig = DEFAULT_SCRIPT
) -> GeneratedSequence:
    """Generate sequence ``index`` from its own seed (nothing is written)."""
    script_seed, motion_seed, text_seed = seed.spawn(3)
    script_rng = np.random.default_rng(script_seed)
    labels = tuple(sample_sequence(script_rng, sample_num_segments(script_rng, script), script))

    motion_rng = np.random.default_rng(motion_seed)
    motion = animate_sequence(labels, motion_rng, sample_style(motion_rng))
    boundaries = tuple(int(b) for b in motion.boundaries)
    expected = tuple(int(b) for b in np.cumsum([0, *(label.duration for label in labels[:-1])]))
    if boundaries != expected or len(motion.joints) != sum(label.duration for label in labels):
        raise RuntimeError(f"animation of sequence {index} does not match its label durations")

    text_rng = np.random.default_rng(text_seed)
    descriptions = tuple(
        describe(label, labels[k - 1] if k else None, text_rng, split) for k, label in enumerate(labels)
    )
    joints = np.asarray(motion.joints, dtype=np.float64)
    return GeneratedSequence(
        name=sequence_name(index),
        split=split,
        labels=labels,
        joints=joints,
        boundaries=boundaries,
        descriptions=descriptions,
        segment_features=segment_features(joints, boundaries),
    )


def write_sequence(out_dir: Path, sequence: GeneratedSequence) -> None:
    """Write one sequence: its HumanML3D clips first, then the sequential sample (text last)."""
    humanml3d = out_dir / HUMANML3D_DIR
    captions = tuple(Caption(text=d.text, tokens=tuple(d.tokens)) for d in sequence.descriptions)
    for k, (features, caption) in enumerate(zip(sequence.segment_features, captions, strict=True)):
        clip = segment_clip_name(sequence.name, k)
        # HumanML3D's new_joints are the ric recovery of the clip's own features.
        joints = features_to_joints(features.astype(np.float64), method="ric").astype(np.float32)
        save_npy(humanml3d / NEW_JOINTS_DIR / f"{clip}.npy", joints)
        write_humanml3d_clip(humanml3d, MotionClip(name=clip, features=features, captions=(caption,)))
    segments = tuple(
        Segment(features=features, caption=caption, label=label.to_json())
        for features, caption, label in zip(sequence.segment_features, captions, sequence.labels, strict=True)
    )
    # Which paraphrase template worded each segment, so evaluation can report the captions
    # worded by test-only templates apart. Written before the sample's text file, which is last.
    template_ids = [d.template_id for d in sequence.descriptions]
    write_text(out_dir / TEMPLATE_DIR / f"{sequence.name}.json", json.dumps(template_ids) + "\n")
    write_sequential_sample(out_dir, SequentialSample(name=sequence.name, segments=segments))


@dataclasses.dataclass(frozen=True)
class _Chunk:
    out_dir: Path
    items: tuple[tuple[int, np.random.SeedSequence, str], ...]
    script: ScriptConfig


def _run_chunk(chunk: _Chunk) -> list[SequenceRecord]:
    records = []
    for index, seed, split in chunk.items:
        sequence = generate_sequence(index, seed, split, chunk.script)
        write_sequence(chunk.out_dir, sequence)
        plausibility = measure_sequence(sequence.joints, sequence.labels, sequence.boundaries)
        records.append(SequenceRecord(sequence.name, split, sequence.labels, sequence.descriptions, plausibility))
    return records


def _run_chunks(chunks: list[_Chunk], workers: int) -> Iterator[list[SequenceRecord]]:
    if workers == 1:
        yield from map(_run_chunk, chunks)
        return
    # spawn, not fork: the parent has imported torch, whose thread pools do not survive fork.
    # An executor rather than multiprocessing.Pool: a worker that dies raises BrokenProcessPool
    # here instead of being replaced silently while its task waits forever.
    executor = concurrent.futures.ProcessPoolExecutor(max_workers=workers,
                                                      mp_context=multiprocessing.get_context("spawn"))
    try:
        yield from executor.map(_run_chunk, chunks)
    finally:
        # On an error or Ctrl-C, drop the chunks not started yet instead of waiting for them.
        executor.shutdown(wait=True, cancel_futures=True)


# ---------------------------------------------------------------------------------------------
# Output folder state


def _run_config(preset: CorpusPreset, seed: int) -> dict[str, Any]:
    return {"generator_version": GENERATOR_VERSION, "preset": preset.name, "seed": seed}


def _read_json(path: Path) -> dict[str, Any]:
    data = read_json(path)
    if not isinstance(data, dict):
        raise DataFormatError(f"{path} does not hold a JSON object")
    return data


def _describe_config(config: dict[str, Any]) -> str:
    return (f"preset {config.get('preset')!r}, seed {config.get('seed')}, "
            f"generator version {config.get('generator_version')}")


def _existing_manifest(out_dir: Path, config: dict[str, Any]) -> dict[str, Any] | None:
    """The finished corpus' manifest if ``out_dir`` already holds this one; raise if it holds another."""
    manifest_path = out_dir / MANIFEST_FILE
    marker = out_dir / IN_PROGRESS_FILE
    if manifest_path.is_file() and not marker.exists():
        manifest = _read_json(manifest_path)
        found = {key: manifest.get(key) for key in config}
        if found == config:
            return manifest
        raise InputError(f"{out_dir} already holds a corpus ({_describe_config(found)}); "
                         "choose another --out or delete it")
    if marker.is_file():
        found = _read_json(marker)
        if {key: found.get(key) for key in config} != config:
            raise InputError(f"{out_dir} holds an interrupted run ({_describe_config(found)}); "
                             "rerun with that preset and seed to finish it, or delete the folder")
        log.info("%s holds an interrupted run with the same preset and seed: regenerating it in place", out_dir)
        # A killed run may have left atomic writes' temporary files; nothing else writes here now.
        remove_stale_temporaries(out_dir)
        return None
    if out_dir.exists() and (not out_dir.is_dir() or any(p.name != LOCK_FILE for p in out_dir.iterdir())):
        raise InputError(f"{out_dir} exists and is not an empty folder or a corpus; choose a new --out")
    return None


# ---------------------------------------------------------------------------------------------
# Synthesis


def synthesize(
    out_dir: str | os.PathLike[str], preset: str = "default", seed: int = 0, workers: int = 1,
    progress: bool = True,
) -> dict[str, Any]:
    """Generate the corpus ``preset`` with ``seed`` into ``out_dir``; returns the manifest.

    ``workers`` processes generate chunks of sequences in parallel; the output does not depend
    on it. They are spawned, so a script that calls this with ``workers > 1`` must do so under
    ``if __name__ == "__main__":``. ``progress`` shows a progress bar on stderr. See the module docstring for the files
    and for what happens when ``out_dir`` is not empty.
    """
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    spec = PRESETS[preset]
    out = check_output_location(out_dir, "folder")
    config = _run_config(spec, seed)
    existing = _existing_manifest(out, config)
    if existing is not None:
        log.info("%s already holds this corpus (%s); nothing to do", out, _describe_config(config))
        return existing

    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(out / IN_PROGRESS_FILE) as handle:
        json.dump(config, handle)

    seeds, split_seed = sequence_seeds(seed, spec.num_sequences)
    splits = assign_splits(spec.num_sequences, split_seed)
    items = [(i, seeds[i], splits[i]) for i in range(spec.num_sequences)]
    chunks = [_Chunk(out, tuple(items[i : i + CHUNK_SIZE]), spec.script) for i in range(0, len(items), CHUNK_SIZE)]

    records: list[SequenceRecord] = []
    with tqdm(total=spec.num_sequences, desc=f"synth {preset}", unit="seq", file=sys.stderr,
              disable=not progress) as bar:
        for chunk_records in _run_chunks(chunks, min(workers, len(chunks))):
            records.extend(chunk_records)
            bar.update(len(chunk_records))

    _write_splits(out, records)
    mean, std = _train_statistics(out, records)
    for root in (out, out / HUMANML3D_DIR):
        write_mean_std(root, mean, std)
    manifest = build_manifest(records, spec, seed)
    # How this run went (workers, wall time) differs between runs of one corpus: it goes to its
    # own file, so that the manifest, like every other file, is the same bytes for the same seed.
    generation = {"workers": workers, "wall_time_s": round(time.perf_counter() - started, 2)}
    with atomic_write(out / GENERATION_LOG_FILE) as handle:
        handle.write(json.dumps(generation, indent=2) + "\n")
    with atomic_write(out / MANIFEST_FILE) as handle:
        handle.write(json.dumps(manifest, indent=2) + "\n")
    (out / IN_PROGRESS_FILE).unlink()
    log.info("wrote %d sequences (%.2f h) to %s in %.1f s", len(records), manifest["duration"]["hours"], out,
             generation["wall_time_s"])
    return manifest


def _write_splits(out: Path, records: Sequence[SequenceRecord]) -> None:
    for split in SPLITS:
        names = [r.name for r in records if r.split == split]
        write_split(out, split, names)
        clips = [segment_clip_name(r.name, k) for r in records if r.split == split for k in range(len(r.labels))]
        write_split(out / HUMANML3D_DIR, split, clips)


def _train_statistics(out: Path, records: Sequence[SequenceRecord]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and group-averaged std of the train segments, read back from the written files."""
    paths = (out / DEFAULT_MOTION_DIR / segment_file_name(r.name, k)
             for r in records if r.split == "train" for k in range(len(r.labels)))
    mean, std = compute_mean_std(read_feature_file(path) for path in paths)
    if np.any(std <= MIN_STD):
        # A constant feature group means the animation never moves some part of the body.
        groups = np.flatnonzero(std <= MIN_STD)
        raise RuntimeError(f"train features are constant in {groups.size} dims (first: {groups[0]})")
    return mean, std


def _is_test_only(description: Description) -> bool:
    kind = description.template_id.rsplit(".", 1)[0]
    return description.template_id in test_only_template_ids(kind)


def build_manifest(records: Sequence[SequenceRecord], preset: CorpusPreset, seed: int) -> dict[str, Any]:
    """The reproducible part of ``manifest.json`` (everything but the ``generation`` entry)."""
    labels = [label for r in records for label in r.labels]
    frames = sum(r.frames for r in records)
    durations = np.array([label.duration for label in labels])

    families = collections.Counter(label.family for label in labels)
    by_state: dict[str, collections.Counter[str]] = {f.name: collections.Counter() for f in FAMILIES}
    for label in labels:
        if label.spec.category is not Category.TRANSITION:
            by_state[label.family][label.state_after.value] += 1
    references = collections.Counter(label.reference for label in labels if label.reference is not None)
    preludes = collections.Counter(label.prelude for label in labels if label.prelude is not None)

    plausibility = PlausibilityTotals()
    for record in records:
        plausibility.add(record.plausibility)

    descriptions = [d for r in records for d in r.descriptions]
    return {
        **_run_config(preset, seed),
        "package_version": __version__,
        "fps": FPS,
        "counts": {
            "sequences": len(records),
            "segments": len(labels),
            "sequences_per_split": {s: sum(r.split == s for r in records) for s in SPLITS},
            "segments_per_split": {s: sum(len(r.labels) for r in records if r.split == s) for s in SPLITS},
            "segments_per_sequence": {
                str(n): sum(len(r.labels) == n for r in records)
                for n in sorted({len(r.labels) for r in records})
            },
            "humanml3d_clips": len(labels),
        },
        "duration": {
            "frames": frames,
            "hours": round(frames / FPS / 3600, 3),
            "mean_segment_s": round(float(durations.mean()) / FPS, 3),
            "min_segment_frames": int(durations.min()),
            "max_segment_frames": int(durations.max()),
        },
        "families": {f.name: families[f.name] for f in FAMILIES},
        # Where each non-transition family was performed: the same text, different states.
        "family_by_state": {
            name: {s.value: counts[s.value] for s in BodyState if counts[s.value]}
            for name, counts in by_state.items() if counts
        },
        "states": {
            "segments_starting_in": {s.value: sum(label.state_before is s for label in labels) for s in BodyState},
            "segments_ending_in": {s.value: sum(label.state_after is s for label in labels) for s in BodyState},
        },
        "preludes": {f.name: preludes[f.name] for f in FAMILIES if f.category is Category.TRANSITION},
        "referential": {
            "segments": sum(references.values()),
            "fraction": round(sum(references.values()) / max(len(labels), 1), 4),
            "by_kind": {ref.value: references[ref] for ref in Reference},
        },
        "text": {
            "vocabulary_size": vocabulary_size(descriptions),
            "distinct_captions": len({d.text for d in descriptions}),
            "templates_used": len({d.template_id for d in descriptions}),
            # Only test captions may use the templates reserved for the test split.
            "test_only_template_uses": {
                split: sum(_is_test_only(d) for r in records if r.split == split for d in r.descriptions)
                for split in SPLITS
            },
        },
        "plausibility": plausibility.summary(),
        "features": {
            "extraction": "joints_to_features over each whole sequence, sliced at the segment boundaries",
            "rows_per_segment": "equal to the label duration (one extrapolated frame appended)",
            "mean_std": "train split, group-averaged std (HumanML3D recipe)",
        },
    }
