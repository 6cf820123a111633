"""Joining segment tracks into one motion: chaining, cross-fades, IK, FK and the floor.

Each segment is moved so that it starts where the previous one ended (floor point and
heading), so the root trajectory is continuous by construction. At every boundary whatever
jump remains between the previous segment's last frame and the new segment's first is faded
out over a short window: for local joint rotations by slerping the rotation jump to
identity, for everything else (pelvis height, foot targets) by an offset that decays to
zero. The new segment therefore starts from the pose the previous one ended in and keeps its
own motion. Only then are the legs solved (IK, once for the whole sequence), the skeleton built
(FK, once) and the body lifted wherever a joint would go below the floor.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from seqmotion import rotations
from seqmotion.skeleton import FPS
from seqmotion.synth.animation import easing, ik, rig
from seqmotion.synth.animation.style import Style, smooth_noise, weight_shift
from seqmotion.synth.animation.track import SegmentTrack, place

BLEND_FRAMES = 8  # 0.4 s cross-fade into every segment
_KEYED = [rig.PELVIS, *rig.SPINE, rig.NECK, *rig.COLLARS, *rig.SHOULDERS, *rig.ELBOWS]


@dataclasses.dataclass(frozen=True)
class SequenceMotion:
    """One continuous performance of a label sequence.

    ``joints (T, 22, 3)``: metres, Y up, 20 fps, feet on the floor. ``boundaries``: first
    frame of each segment (segment k spans ``[b_k, b_{k+1})``). ``root_yaw (T,)``: facing
    angle in radians; the body faces ``(sin yaw, 0, cos yaw)``, so positive yaw is a turn to
    the left.
    """

    joints: np.ndarray
    boundaries: tuple[int, ...]
    root_yaw: np.ndarray


def chain(tracks: Sequence[SegmentTrack]) -> list[SegmentTrack]:
    """Tracks moved into world coordinates, each starting where the previous one ends."""
    placed = []
    origin, heading = np.zeros(3), 0.0
    for track in tracks:
        moved = place(track, origin, heading)
        placed.append(moved)
        origin = moved.root[-1] * np.array([1.0, 0.0, 1.0])
        heading = float(moved.yaw[-1])
    return placed


def _fade_weights(count: int) -> np.ndarray:
    # Weight of the new segment over the window; never exactly 0, so no frame is a duplicate.
    return easing.smootherstep(np.arange(1, count + 1) / (count + 1.0))


def _fade_offsets(values: np.ndarray, boundaries: Sequence[int], window: int) -> np.ndarray:
    """Remove jumps at ``boundaries`` by adding a decaying offset after each one."""
    out = np.array(values, copy=True)
    for b in boundaries:
        count = min(window, len(out) - b)
        jump = out[b - 1] - out[b]
        weights = 1.0 - _fade_weights(count)
        out[b:b + count] += weights.reshape((-1,) + (1,) * (out.ndim - 1)) * jump
    return out


def _slerp_in(local: np.ndarray, boundaries: Sequence[int], window: int) -> np.ndarray:
    """Fade away the rotation jump at every boundary of local rotations ``(T, 22, 3, 3)``.

    The jump C = q[b-1] q[b]^-1 is applied to the incoming frames and slerped from (almost)
    all of it to none over the window, so a segment starts from the pose the previous one
    ended in while keeping its own motion.
    """
    out = np.array(local, copy=True)
    for b in boundaries:
        count = min(window, len(out) - b)
        ended = rotations.matrix_to_quat(out[b - 1])
        incoming = rotations.matrix_to_quat(out[b:b + count])
        jump = rotations.qmul(ended, rotations.qinv(incoming[0]))
        weights = np.broadcast_to(1.0 - _fade_weights(count)[:, None], (count, rig.NUM_JOINTS))
        identity = rotations.qidentity((1, rig.NUM_JOINTS))
        correction = rotations.qslerp(identity, jump[None], weights)
        out[b:b + count] = rotations.quat_to_matrix(rotations.qmul(correction, incoming))
    return out


def assemble(tracks: Sequence[SegmentTrack], boundaries: Sequence[int], style: Style,
             window: int = BLEND_FRAMES) -> SequenceMotion:
    """Build the joint motion of ``tracks`` played back to back.

    ``boundaries`` are the start frames of the label segments (a prelude and its action are
    two tracks but one segment; they are still faded at their seam). A track marked
    ``continues`` carries on the previous one exactly and is not faded in.
    """
    placed = chain(tracks)
    starts = np.cumsum([t.frames for t in placed])[:-1].tolist()
    seams = [start for start, track in zip(starts, placed[1:], strict=True) if not track.continues]
    angles = np.concatenate([t.angles for t in placed])
    root = _fade_offsets(np.concatenate([t.root for t in placed]), seams, window)
    yaw = np.concatenate([t.yaw for t in placed])
    toes = _fade_offsets(np.concatenate([t.toes for t in placed]), seams, window)
    foot_yaw = _fade_offsets(np.concatenate([t.foot_yaw for t in placed]), seams, window)
    foot_pitch = _fade_offsets(np.concatenate([t.foot_pitch for t in placed]), seams, window)
    angles = angles + smooth_noise(style, len(yaw))
    # Weight shifts move the pelvis over planted feet (the legs follow by IK below), so only an
    # upright body drifts: a seated or lying one would slide on its support.
    # Nor does a body that is getting up or down: there the pelvis has its own path to follow.
    settled = 1.0 - np.clip(np.abs(np.gradient(easing.smooth(root[:, 1], 2.0))) * FPS / 0.08, 0.0, 1.0)
    upright = easing.smooth(np.clip((root[:, 1] - 0.72) / 0.12, 0.0, 1.0) * settled, 3.0)
    root = root + np.insert(weight_shift(style, len(yaw)) * upright[:, None], 1, 0.0, axis=1)
    local = np.broadcast_to(np.eye(3), (len(yaw), rig.NUM_JOINTS, 3, 3)).copy()
    # Legs come from IK below and leaves carry no bone: only the keyed joints need converting.
    local[:, _KEYED] = rig.angles_to_matrices(rig.clamp_hinges(angles)[:, _KEYED])
    local = _slerp_in(local, seams, window)
    root_rotation = rig.yaw_matrices(yaw) @ local[:, rig.PELVIS]
    legs = ik.solve_legs(root_rotation, root, toes, foot_yaw, foot_pitch)
    for joint, rotation in legs.items():
        local[:, joint] = rotation
    positions, _ = rig.forward_kinematics(local, root_rotation, root)
    # Nothing may sink into the floor: lift the whole body where a joint would.
    lift = np.maximum(rig.floor_height(positions) - root[:, 1], 0.0)
    positions[..., 1] += lift[:, None]
    return SequenceMotion(positions, tuple(int(b) for b in boundaries), yaw)
