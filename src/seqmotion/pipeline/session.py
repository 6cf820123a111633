"""Streaming generation: feed texts one at a time, get each new piece of motion as it is made.

    session = pipe.session(GenerationOptions(seed=0))
    first = session.say("a person walks forward", seconds=4)   # frames [0, 76)
    second = session.say("he sits down on a chair", seconds=3)  # frames [76, 136), continuing
    whole = session.motion                                      # all 140 frames so far

This is the paper's motivating use: an application that only learns the next text once the
previous one has played. Each :meth:`GenerationSession.say` continues from everything said
before: the model sees the previous text and the previous segment's codes, and the new joints
carry on from the previous root position and heading (they are not re-centred). The session
drives the same engine as the one-shot call with the same random streams, so saying texts one
by one gives the motion ``pipe(texts, durations, options)`` gives (features bit for bit, joints to
float rounding). The last 4 frames said are held back until the next text, because joint
decoding revises them (see :class:`GenerationSession`).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from seqmotion.errors import InputError
from seqmotion.pipeline.foot_lock import FootLockState, lock_feet
from seqmotion.pipeline.motion_sequence import MotionSequence
from seqmotion.pipeline.options import GenerationOptions
from seqmotion.pipeline.script import ScriptItem, plan_segments
from seqmotion.representation import features_to_joints
from seqmotion.rotations import qinv, qrot
from seqmotion.timeline import SegmentSpan

if TYPE_CHECKING:
    from seqmotion.pipeline.pipeline import SequentialMotionPipeline
    from seqmotion.pipeline.stream import GenerationStream


@dataclasses.dataclass(frozen=True)
class RootState:
    """The root's heading and ground position at the last frame, to place the next frames' joints.

    HumanML3D stores the root as per-frame yaw and ground velocities; a new piece is recovered on
    its own (starting at the origin, facing +Z) and then turned and moved onto this state.
    """

    last_features: np.ndarray  # (263,) the last frame, whose velocities lead into the next one
    half_yaw: float  # heading at the last frame, in the features' half-angle convention [cos a, 0, sin a, 0]
    position: np.ndarray  # (3,) root position at the last frame

    @classmethod
    def after(cls, features: np.ndarray, joints: np.ndarray) -> RootState:
        """The state at the end of a motion recovered from its own start (the first piece)."""
        return cls(features[-1].copy(), float(np.sum(features[:-1, 0], dtype=np.float64)), joints[-1, 0].copy())

    def continue_joints(self, features: np.ndarray) -> tuple[np.ndarray, RootState]:
        """Joints (T, 22, 3) of ``features`` (T, 263) that follow this state, and the state after them.

        The last known frame is recovered together with the new ones, so its velocities move the
        root into the first new frame exactly as they would in the whole motion.
        """
        window = np.concatenate([self.last_features[None].astype(np.float64), features.astype(np.float64)])
        local = features_to_joints(window, method="ric")
        heading = np.array([np.cos(self.half_yaw), 0.0, np.sin(self.half_yaw), 0.0])
        placed = qrot(np.broadcast_to(qinv(heading), (*local.shape[:-1], 4)), local)
        placed[..., 0] += self.position[0]
        placed[..., 2] += self.position[2]
        joints = placed[1:]
        state = RootState(features[-1].copy(), self.half_yaw + float(np.sum(window[:-1, 0])), joints[-1, 0].copy())
        return joints, state


class GenerationSession:
    """A streaming session over one motion (one sample); make it with ``pipe.session(options)``.

    With joint decoding (the default) the last :data:`~seqmotion.pipeline.stream.PROVISIONAL_FRAMES`
    frames (0.2 s) of what has been said are held back: they depend on the next text's first
    codes, so :meth:`say` returns them with the next text's motion (its first span then belongs
    to the previous text). :attr:`motion` and :meth:`pending` include them as they stand.

    There is no limit on how much a session says in total (each text is limited to 60 s as in
    the one-shot call); memory grows with the motion kept for :attr:`motion`.
    """

    def __init__(self, pipeline: SequentialMotionPipeline, options: GenerationOptions) -> None:
        options = GenerationOptions.of(options)
        if options.num_samples != 1:
            raise InputError(f"a session generates one motion; got num_samples={options.num_samples}")
        self.pipeline = pipeline
        # A None seed is drawn once here and kept across reset().
        self.options = options.with_seed()
        self._stream: GenerationStream = pipeline.stream(self.options)
        self._clear()

    @property
    def seed(self) -> int:
        return self.options.seed

    def _clear(self) -> None:
        self._pieces: list[MotionSequence] = []
        self._warnings: list[str] = []
        self._feet: FootLockState | None = None  # planted feet carried from piece to piece
        self._root: RootState | None = None
        self._spans: list[SegmentSpan] = []  # every text, in whole-motion frames
        self._chunks: list[SegmentSpan] = []  # every model segment, in whole-motion frames
        self._pending = np.zeros((0, 263), dtype=np.float32)  # generated, not yet returned

    @property
    def num_frames(self) -> int:
        """Frames returned by :meth:`say` so far (the held-back ones not included)."""
        return sum(piece.num_frames for piece in self._pieces)

    @property
    def texts(self) -> tuple[str, ...]:
        return tuple(span.text for span in self._spans)

    @property
    def model_texts(self) -> tuple[str, ...]:
        """What the model read for each text: the same, or a side reference resolved
        (``GenerationOptions.resolve_references``)."""
        return tuple(self._stream.model_texts)

    def say(self, text: str, seconds: float | None = None) -> MotionSequence:
        """Generate the next text's motion; returns the frames that are now final.

        The result's ``start_frame`` is where it begins in the whole motion; its joints continue
        from the previous frame's root position and heading. ``seconds`` None lets the length
        estimator choose. Bad input raises InputError and leaves the session unchanged.
        """
        item = ScriptItem(text, seconds)
        pieces = plan_segments([item], self.pipeline.config.max_snippets)[0]
        segments = self._stream.segments[0]
        first_new = len(segments)
        self._stream.add(item, pieces)
        # The held-back frames of the previous segment, as the new decode revised them.
        held = segments[first_new - 1][len(segments[first_new - 1]) - len(self._pending):] if first_new else None
        new = [*([] if held is None else [held]), *segments[first_new:]]
        features = np.concatenate(new).astype(np.float32)
        text_start = start = self.num_frames + len(self._pending)
        for segment in segments[first_new:]:
            self._chunks.append(SegmentSpan(item.text, start, start + len(segment)))
            start += len(segment)
        self._spans.append(SegmentSpan(item.text, text_start, start))
        keep = len(features) - self._stream.provisional_frames
        self._pending = features[keep:]
        piece = self._piece(features[:keep], self.num_frames, advance=True)
        warnings = self.pipeline.text_warnings([item.text], [item.seconds])
        if warnings:
            piece = dataclasses.replace(piece, warnings=warnings)
            self._warnings += warnings
        self._pieces.append(piece)
        return piece

    def pending(self) -> MotionSequence | None:
        """The held-back last frames as they stand; None without joint decoding or before the first text."""
        if len(self._pending) == 0:
            return None
        return self._piece(self._pending, self.num_frames, advance=False)

    def _piece(self, features: np.ndarray, start_frame: int, advance: bool) -> MotionSequence:
        if self._root is None:
            joints = features_to_joints(features, method="ric")
            if advance:
                self._root = RootState.after(features, joints)
        else:
            joints, root = self._root.continue_joints(features)
            if advance:
                self._root = root
        end_frame = start_frame + len(features)
        # Projected after the root bookkeeping: the projection keeps the pelvis where it is.
        joints = self.pipeline.onto_skeleton(joints)
        if self.options.foot_lock:
            joints, feet = lock_feet(joints, features, self._feet)
            joints = joints.astype(np.float32)
            if advance:
                self._feet = feet
        return MotionSequence(
            features=features, joints=joints, spans=_clip(self._spans, start_frame, end_frame),
            chunks=_clip(self._chunks, start_frame, end_frame), fps=self.pipeline.fps, seed=self.seed,
            start_frame=start_frame, temperature=self.options.temperature,
        )

    @property
    def motion(self) -> MotionSequence:
        """Everything said so far as one MotionSequence (returned pieces and held-back frames, joined)."""
        if not self._spans:
            raise InputError("the session has no motion yet: call say(text, seconds) first")
        pending = self.pending()
        pieces = [*self._pieces, *([] if pending is None else [pending])]
        return MotionSequence(
            features=np.concatenate([p.features for p in pieces]),
            joints=np.concatenate([p.joints for p in pieces]),
            spans=tuple(self._spans), chunks=tuple(self._chunks), fps=self.pipeline.fps, seed=self.seed,
            temperature=self.options.temperature, warnings=tuple(self._warnings),
        )

    def reset(self) -> None:
        """Forget everything said; the next ``say`` starts a new motion with the same seed."""
        self._stream = self.pipeline.stream(self.options)
        self._clear()

    def __repr__(self) -> str:
        return f"GenerationSession({self.options}, {len(self._spans)} text(s), {self.num_frames} frames returned)"


def _clip(spans: list[SegmentSpan], start: int, end: int) -> tuple[SegmentSpan, ...]:
    """The parts of ``spans`` inside frames [start, end), relative to ``start``."""
    return tuple(SegmentSpan(s.text, max(s.start, start) - start, min(s.end, end) - start)
                 for s in spans if s.start < end and s.end > start)
