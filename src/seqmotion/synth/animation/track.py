"""What a performer returns: target tracks for one segment, before IK and FK.

A :class:`SegmentTrack` holds, per frame, the angle channels of the trunk, head and arms,
the pelvis position and heading, and where each foot is (toe position, heading, heel
pitch). Coordinates are local to the segment: the pelvis' floor point at the first frame is
the origin and the initial heading looks along +Z. The sequence assembler (``blend``) moves
tracks into world coordinates, joins them and only then solves IK and FK once for the whole
sequence.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from seqmotion.data.labels import BodyState, SegmentLabel, Side, Speed
from seqmotion.synth.animation.poses import Stance
from seqmotion.synth.animation.style import Style


@dataclasses.dataclass
class SegmentTrack:
    """Per-frame targets of one segment (see module docstring)."""

    angles: np.ndarray  # (n, 22, 3) channels; leg joints are ignored (legs follow the feet)
    root: np.ndarray  # (n, 3) pelvis position: x, height, z
    yaw: np.ndarray  # (n,) heading; +Z at 0, positive turns left
    toes: np.ndarray  # (n, 2, 3) toe positions, left and right
    foot_yaw: np.ndarray  # (n, 2)
    foot_pitch: np.ndarray  # (n, 2) > 0 lifts the heel
    end_state: BodyState
    kneel_side: int
    continues: bool = False  # picks up exactly where the previous track left off (no fade)

    @property
    def frames(self) -> int:
        return len(self.yaw)


def rotate_xz(points: np.ndarray, yaw: np.ndarray | float) -> np.ndarray:
    """Rotate the x/z coordinates of ``points (..., 3)`` about +Y by ``yaw`` (broadcasting)."""
    yaw = np.asarray(yaw, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    x, z = points[..., 0], points[..., 2]
    new_x = c * x + s * z
    out = np.empty((*new_x.shape, 3))
    out[..., 0] = new_x
    out[..., 1] = points[..., 1]
    out[..., 2] = c * z - s * x
    return out


def feet_at(stance: Stance, root: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Toe positions ``(n, 2, 3)``, foot yaw and pitch ``(n, 2)`` of ``stance`` under a moving pelvis."""
    floor_point = root * np.array([1.0, 0.0, 1.0])
    toes = floor_point[:, None, :] + rotate_xz(stance.toes[None], yaw[:, None])
    foot_yaw = yaw[:, None] + stance.foot_yaw[None]
    foot_pitch = np.broadcast_to(stance.foot_pitch, (len(yaw), 2)).copy()
    return toes, foot_yaw, foot_pitch


def hold(stance: Stance, n: int) -> SegmentTrack:
    """``n`` frames of ``stance`` at rest at the origin."""
    root = np.zeros((n, 3))
    root[:, 1] = stance.height
    yaw = np.zeros(n)
    toes, foot_yaw, foot_pitch = feet_at(stance, root, yaw)
    side = stance.kneel_side if stance.kneel_side is not None else 0
    return SegmentTrack(np.broadcast_to(stance.angles, (n, *stance.angles.shape)).copy(), root, yaw, toes,
                        foot_yaw, foot_pitch, stance.state, side)


def concatenate(first: SegmentTrack, second: SegmentTrack) -> SegmentTrack:
    """``second`` played after ``first``, moved so that it starts where ``first`` ends."""
    origin = first.root[-1] * np.array([1.0, 0.0, 1.0])
    heading = first.yaw[-1]
    moved = place(second, origin, heading)
    return SegmentTrack(
        np.concatenate((first.angles, moved.angles)),
        np.concatenate((first.root, moved.root)),
        np.concatenate((first.yaw, moved.yaw)),
        np.concatenate((first.toes, moved.toes)),
        np.concatenate((first.foot_yaw, moved.foot_yaw)),
        np.concatenate((first.foot_pitch, moved.foot_pitch)),
        second.end_state,
        second.kneel_side,
    )


def split(track: SegmentTrack, frames: int) -> tuple[SegmentTrack, SegmentTrack]:
    """The first ``frames`` of ``track`` and the rest.

    The rest is re-anchored at the last frame of the first part (so its own first frame is
    one step on from the origin) and marked ``continues``: played after the first part it
    reproduces ``track`` exactly.
    """
    origin = track.root[frames - 1] * np.array([1.0, 0.0, 1.0])
    heading = float(track.yaw[frames - 1])

    def local(values: np.ndarray) -> np.ndarray:
        return rotate_xz(values[frames:] - origin, -heading)

    first = dataclasses.replace(
        track, angles=track.angles[:frames], root=track.root[:frames], yaw=track.yaw[:frames],
        toes=track.toes[:frames], foot_yaw=track.foot_yaw[:frames], foot_pitch=track.foot_pitch[:frames])
    second = dataclasses.replace(
        track, angles=track.angles[frames:], root=local(track.root), yaw=track.yaw[frames:] - heading,
        toes=local(track.toes), foot_yaw=track.foot_yaw[frames:] - heading, foot_pitch=track.foot_pitch[frames:],
        continues=True)
    return first, second


def place(track: SegmentTrack, origin: np.ndarray, heading: float) -> SegmentTrack:
    """``track`` moved from segment-local coordinates to start at floor point ``origin`` facing ``heading``."""
    root = rotate_xz(track.root, heading) + origin
    toes = rotate_xz(track.toes, heading) + origin
    return dataclasses.replace(track, root=root, yaw=track.yaw + heading, toes=toes,
                               foot_yaw=track.foot_yaw + heading)


@dataclasses.dataclass(frozen=True)
class Cue:
    """Everything a performer needs to animate one segment (or one segment's prelude)."""

    family: str  # the family to perform (a label's prelude is performed with its own cue)
    label: SegmentLabel
    frames: int
    start: Stance  # where the body is at the first frame
    style: Style
    goal: np.ndarray | None = None  # (x, z) to walk to, in segment-local coordinates
    # Segments the cue spans ("keep going"): the travel is spread over all their frames instead
    # of arriving early and standing through the later segments, and a circle walks one circle
    # per segment.
    segment_count: int = 1

    @property
    def spans_segments(self) -> bool:
        return self.segment_count > 1

    @property
    def tempo(self) -> float:
        """Speed multiplier of this performance: the label's speed times the performer's tempo."""
        return SPEED_FACTORS[self.label.speed] * self.style.tempo

    @property
    def amplitude(self) -> float:
        return float(np.clip(self.label.amplitude, 0.3, 2.0)) * self.style.amplitude

    def side(self, default: int = 0) -> int:
        """Index of the limb named by the label (0 left, 1 right); ``default`` for none or both."""
        if self.label.side is Side.LEFT:
            return 0
        if self.label.side is Side.RIGHT:
            return 1
        return default

    @property
    def both_sides(self) -> bool:
        return self.label.side is Side.BOTH


SPEED_FACTORS = {Speed.SLOW: 0.7, Speed.NORMAL: 1.0, Speed.FAST: 1.4}
