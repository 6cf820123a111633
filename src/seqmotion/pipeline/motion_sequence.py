"""The pipeline's result: one continuous motion with the texts that drive it.

A :class:`MotionSequence` holds the de-normalised HumanML3D features and the joint positions
recovered from them (root trajectory integrated over the whole motion, so it continues across
segments), the frame range of every text, and how it was made (seed, sample index). It writes
itself as ``.npy``, BVH, web JSON and stick-figure video through the project's exporters.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from seqmotion import skeleton
from seqmotion.errors import InputError
from seqmotion.export import save_bvh, save_web_json
from seqmotion.export.bvh import Units
from seqmotion.fileio import check_output_location, save_npy
from seqmotion.pipeline.options import GenerationOptions
from seqmotion.render import DEFAULT_SIZE, render_motion
from seqmotion.representation import layout
from seqmotion.timeline import SegmentSpan, check_spans, transition_frames

DEFAULT_NAME = "motion"
JOINTS_SUFFIX = "_joints"


def _frozen_array(array: np.ndarray, shape_tail: tuple[int, ...], name: str) -> np.ndarray:
    # A read-only float32 copy: the result is immutable and never aliases the caller's array.
    value = np.array(array, dtype=np.float32, copy=True)
    if value.ndim != 1 + len(shape_tail) or value.shape[1:] != shape_tail:
        raise InputError(f"{name} must have shape (T, {', '.join(map(str, shape_tail))}), got {value.shape}")
    if not np.all(np.isfinite(value)):
        raise InputError(f"{name} contains NaN or infinite values")
    value.setflags(write=False)
    return value


@dataclasses.dataclass(frozen=True, repr=False, eq=False)
class MotionSequence:
    """A generated motion: features (T, 263), joints (T, 22, 3) and the texts' frame ranges.

    ``spans`` has one entry per text; ``chunks`` one per model segment the motion was generated
    in (at most 196 frames each, so a text longer than 9.8 s has several), both with frames
    counted from this motion's first frame.
    ``start_frame`` is where this motion begins inside the motion it was cut from (a streaming
    session's whole output, or :meth:`segment`'s parent); it is 0 for a whole motion. ``seed``,
    ``sample`` and ``temperature`` say how it was made; the :class:`GenerationOutput` it came in
    holds the whole :class:`~seqmotion.pipeline.options.GenerationOptions`, and the same texts,
    durations and options give the same motion. Instances compare by
    identity (their arrays would make ``==`` ambiguous); compare ``features`` to compare motions.
    """

    features: np.ndarray
    joints: np.ndarray
    spans: tuple[SegmentSpan, ...]
    chunks: tuple[SegmentSpan, ...] = ()
    fps: int = skeleton.FPS
    seed: int | None = None
    sample: int = 0
    start_frame: int = 0
    temperature: float | None = None  # the sampling temperature; None: not recorded
    # What the pipeline warned about (texts unlike the training texts, durations that look like frame counts).
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        features = _frozen_array(self.features, (layout.NUM_FEATURES,), "features")
        joints = _frozen_array(self.joints, (skeleton.NUM_JOINTS, 3), "joints")
        if len(features) != len(joints) or len(features) == 0:
            raise InputError(f"features and joints must have the same, non-zero number of frames, "
                             f"got {len(features)} and {len(joints)}")
        object.__setattr__(self, "features", features)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "spans", check_spans(tuple(self.spans), len(features)))
        object.__setattr__(self, "chunks", check_spans(tuple(self.chunks), len(features)))
        if isinstance(self.warnings, str) or not all(isinstance(w, str) for w in self.warnings):
            raise InputError("warnings must be a sequence of strings")
        object.__setattr__(self, "warnings", tuple(self.warnings))
        if self.start_frame < 0:
            raise InputError(f"start_frame must be >= 0, got {self.start_frame}")

    # Views ---------------------------------------------------------------------------------

    @property
    def num_frames(self) -> int:
        return len(self.features)

    @property
    def seconds(self) -> float:
        """Duration in seconds."""
        return self.num_frames / self.fps

    @property
    def texts(self) -> tuple[str, ...]:
        return tuple(span.text for span in self.spans)

    @property
    def transitions(self) -> tuple[int, ...]:
        """First frame of every text after the first."""
        return transition_frames(self.spans)

    def __len__(self) -> int:
        return self.num_frames

    def segment(self, index: int) -> MotionSequence:
        """The frames of text ``index`` as their own MotionSequence (negative indices count from the end).

        The joints keep their place in the world (they are cut, not re-rooted), and
        ``start_frame`` tells where the piece sits in this motion.
        """
        if not -len(self.spans) <= index < len(self.spans):
            raise InputError(f"segment index {index} is out of range for {len(self.spans)} text(s)")
        span = self.spans[index]
        return self.frames(span.start, span.end)

    def frames(self, start: int, end: int) -> MotionSequence:
        """Frames ``[start, end)`` as a MotionSequence, with the spans clipped to that range."""
        if not 0 <= start < end <= self.num_frames:
            raise InputError(f"frame range [{start}, {end}) is not inside the motion's {self.num_frames} frames")

        def clip(spans: tuple[SegmentSpan, ...]) -> tuple[SegmentSpan, ...]:
            return tuple(
                SegmentSpan(s.text, max(s.start, start) - start, min(s.end, end) - start)
                for s in spans if s.start < end and s.end > start
            )

        return MotionSequence(
            features=self.features[start:end], joints=self.joints[start:end], spans=clip(self.spans),
            chunks=clip(self.chunks), fps=self.fps, seed=self.seed, sample=self.sample,
            start_frame=self.start_frame + start, temperature=self.temperature,
        )

    def __repr__(self) -> str:
        lines = [
            f"MotionSequence({self.num_frames} frames, {self.seconds:.2f} s at {self.fps} fps, "
            f"seed={self.seed}, sample={self.sample}"
            + (f", temperature={self.temperature:g}" if self.temperature is not None else "")
            + (f", start_frame={self.start_frame}" if self.start_frame else "")
            + f", {len(self.spans)} text(s), {len(self.chunks)} model segment(s))"
        ]
        lines += [f"  [{s.start:5d}, {s.end:5d})  {s.text!r}" for s in self.spans]
        return "\n".join(lines)

    # Files ---------------------------------------------------------------------------------

    def save_npy(self, path: str | os.PathLike[str]) -> tuple[Path, Path]:
        """Write the features and the joints as float32 ``.npy``; returns both paths.

        ``path`` ending in ``.npy`` names the features file and the joints go beside it as
        ``<stem>_joints.npy``; any other path is a folder that receives ``motion.npy`` and
        ``motion_joints.npy``.
        """
        target = Path(path)
        if target.suffix.lower() != ".npy":
            check_output_location(target, "folder")
            target = target / f"{DEFAULT_NAME}.npy"
        check_output_location(target, "file")
        joints_path = target.with_name(f"{target.stem}{JOINTS_SUFFIX}.npy")
        save_npy(target, self.features)
        save_npy(joints_path, self.joints)
        return target, joints_path

    def save_bvh(self, path: str | os.PathLike[str], units: Units = "m") -> Path:
        """Write a BVH animation of the joints (``units`` "m" or "cm")."""
        check_output_location(path, "file")
        save_bvh(self.joints, path, fps=self.fps, units=units)
        return Path(path)

    def save_json(self, path: str | os.PathLike[str]) -> Path:
        """Write the web-viewer JSON (joints, skeleton and the texts' frame ranges)."""
        check_output_location(path, "file")
        save_web_json(self.joints, path, fps=self.fps, spans=self.spans)
        return Path(path)

    def render(self, *paths: str | os.PathLike[str], size: Sequence[int] | None = None) -> tuple[Path, ...]:
        """Draw the stick figure to ``.mp4`` / ``.gif`` / ``.png`` (contact sheet) files.

        Every text is captioned over its frames and transitions are marked.
        """
        for target in paths:
            check_output_location(target, "file")
        return render_motion(self.joints, paths, spans=self.spans, fps=self.fps, size=size or DEFAULT_SIZE)


@dataclasses.dataclass(frozen=True)
class GenerationOutput:
    """What one call of the pipeline returns: every sample of the request, and how it was made.

    ``motions`` holds one :class:`MotionSequence` per sample, in sample order (one unless
    ``num_samples > 1``): ``pipe(texts).motions[0]``. ``options`` are the options it was made
    with, with the seed that was used (drawn when the request left it None), so calling the
    pipeline again with ``output.options`` reproduces it; ``seed`` is that seed. ``warnings`` are
    the script's warnings (unknown texts, frame-count-like durations), the same for every sample.
    """

    motions: tuple[MotionSequence, ...]
    options: GenerationOptions
    warnings: tuple[str, ...] = ()

    @property
    def seed(self) -> int:
        return self.options.seed

    def __post_init__(self) -> None:
        if not self.motions:
            raise InputError("a generation output holds at least one motion")

    def __len__(self) -> int:
        return len(self.motions)

    def __iter__(self) -> Iterator[MotionSequence]:
        return iter(self.motions)

    def __getitem__(self, index: int) -> MotionSequence:
        return self.motions[index]

    def __repr__(self) -> str:
        return (f"GenerationOutput({len(self.motions)} motion(s), {self.motions[0].num_frames} frames, "
                f"{self.options}, {len(self.warnings)} warning(s))")
