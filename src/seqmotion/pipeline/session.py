"""Streaming generation: feed texts one at a time, get each new piece of motion as it is made.

    session = pipe.session(seed=0)
    first = session.say("a person walks forward", seconds=4)   # frames [0, 80)
    second = session.say("he sits down on a chair", seconds=3)  # frames [80, 140), continuing
    whole = session.motion                                      # everything so far

This is the paper's motivating use: an application that only learns the next text once the
previous one has played. Each :meth:`GenerationSession.say` continues from everything said
before: the model sees the previous text and the previous segment's codes, and the new joints
carry on from the previous root position and heading (they are not re-centred). The session
drives the same engine as the one-shot call with the same random streams, so saying texts one
by one gives the motion ``pipe(texts, durations, seed)`` gives (features bit for bit, joints to
float rounding).
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import TYPE_CHECKING

import numpy as np

from seqmotion.errors import InputError
from seqmotion.pipeline.motion_sequence import MotionSequence
from seqmotion.pipeline.script import ScriptItem, plan_segments
from seqmotion.representation import features_to_joints
from seqmotion.rotations import qinv, qrot
from seqmotion.timeline import SegmentSpan

if TYPE_CHECKING:
    from seqmotion.pipeline.pipeline import GenerationStream, SequentialMotionPipeline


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
    """A streaming session over one motion (one sample); make it with ``pipe.session(seed)``.

    There is no limit on how much a session says in total (each text is limited to 60 s as in
    the one-shot call); memory grows with the motion kept for :attr:`motion`.
    """

    def __init__(self, pipeline: SequentialMotionPipeline, seed: int | None = 0, slerp: bool = False) -> None:
        self.pipeline = pipeline
        self._stream: GenerationStream = pipeline.stream(batch=1, seed=seed, slerp=slerp)
        self.seed = self._stream.seed  # resolved: a None seed is drawn once and kept across reset()
        self.slerp = bool(slerp)
        self._clear()

    def _clear(self) -> None:
        self._pieces: list[MotionSequence] = []
        self._root: RootState | None = None

    @property
    def num_frames(self) -> int:
        return sum(piece.num_frames for piece in self._pieces)

    @property
    def texts(self) -> tuple[str, ...]:
        return tuple(span.text for piece in self._pieces for span in piece.spans)

    def say(self, text: str, seconds: float | None = None) -> MotionSequence:
        """Generate the next text's motion; returns just the new frames.

        The result's ``start_frame`` is where it begins in the whole motion; its joints continue
        from the previous frame's root position and heading. ``seconds`` None lets the length
        estimator choose. Bad input raises InputError and leaves the session unchanged.
        """
        item = ScriptItem(text, seconds)
        pieces = plan_segments([item], self.pipeline.config.max_snippets)[0]
        segments = self._stream.add(item, pieces)[0]
        features = np.concatenate(segments).astype(np.float32)
        if self._root is None:
            joints = features_to_joints(features, method="ric")
            self._root = RootState.after(features, joints)
        else:
            joints, self._root = self._root.continue_joints(features)
        bounds = np.cumsum([0] + [len(s) for s in segments])
        piece = MotionSequence(
            features=features, joints=joints, spans=(SegmentSpan(item.text, 0, len(features)),),
            chunks=tuple(SegmentSpan(item.text, int(a), int(b)) for a, b in itertools.pairwise(bounds)),
            fps=self.pipeline.fps, seed=self.seed, start_frame=self.num_frames,
        )
        self._pieces.append(piece)
        return piece

    @property
    def motion(self) -> MotionSequence:
        """Everything said so far as one MotionSequence (the pieces :meth:`say` returned, joined)."""
        if not self._pieces:
            raise InputError("the session has no motion yet: call say(text, seconds) first")
        spans, chunks = [], []
        for piece in self._pieces:
            spans += [SegmentSpan(s.text, s.start + piece.start_frame, s.end + piece.start_frame) for s in piece.spans]
            chunks += [
                SegmentSpan(s.text, s.start + piece.start_frame, s.end + piece.start_frame) for s in piece.chunks
            ]
        return MotionSequence(
            features=np.concatenate([p.features for p in self._pieces]),
            joints=np.concatenate([p.joints for p in self._pieces]),
            spans=tuple(spans), chunks=tuple(chunks), fps=self.pipeline.fps, seed=self.seed,
        )

    def reset(self) -> None:
        """Forget everything said; the next ``say`` starts a new motion with the same seed."""
        self._stream = self.pipeline.stream(batch=1, seed=self.seed, slerp=self.slerp)
        self._clear()

    def __repr__(self) -> str:
        return f"GenerationSession(seed={self.seed}, slerp={self.slerp}, {len(self._pieces)} text(s), " \
               f"{self.num_frames} frames)"
