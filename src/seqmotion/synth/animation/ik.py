"""Analytic two-bone inverse kinematics for legs (per frame) and arms (per keyframe).

Legs: every frame, each ankle is placed exactly where the foot target puts it, with the
knee bending towards the toes (and upwards when the leg is lifted forward). The result is a
set of local rotations that plug straight into :func:`rig.forward_kinematics`, with the knee
a pure hinge about the thigh's x-axis.

Arms: a wrist target in the chest (spine3) frame becomes the shoulder and elbow angle
channels of :mod:`rig`, so arm poses can be keyed by where the hand should be.
"""

from __future__ import annotations

import numpy as np

from seqmotion.synth.animation import rig

_UP = np.array([0.0, 1.0, 0.0])
_MIN_FLEX_COS = np.cos(rig.MAX_HINGE_FLEX)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross has a large fixed overhead on small batches; this is the same product.
    return np.stack(
        (a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
         a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
         a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]),
        axis=-1,
    )


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(-1)


def _reach(distance: np.ndarray, upper: np.ndarray, lower: np.ndarray) -> np.ndarray:
    # Keep the chain between nearly straight and the 150-degree hinge limit.
    shortest = np.sqrt(upper**2 + lower**2 + 2.0 * upper * lower * _MIN_FLEX_COS)
    return np.clip(distance, shortest * 1.001, (upper + lower) * 0.9995)


def _hinge_angle(distance: np.ndarray, upper: np.ndarray, lower: np.ndarray) -> np.ndarray:
    cos_inner = (upper**2 + lower**2 - distance**2) / (2.0 * upper * lower)
    return np.pi - np.arccos(np.clip(cos_inner, -1.0, 1.0))


def foot_rotations(foot_yaw: np.ndarray, foot_pitch: np.ndarray) -> np.ndarray:
    """Global foot rotations: heading ``foot_yaw`` then ``foot_pitch`` (> 0 lifts the heel)."""
    return rig.yaw_matrices(foot_yaw) @ rig.pitch_matrices(foot_pitch)


def ankle_rise(pitch: np.ndarray) -> np.ndarray:
    """How much higher the ankle is when the heel is lifted by ``pitch`` about a planted toe."""
    length = rig.BONE_LENGTHS_FOOT[0]
    flat = np.arcsin((rig.ANKLE_CLEARANCE - rig.TOE_CLEARANCE) / length)
    return length * (np.sin(flat + np.asarray(pitch)) - np.sin(flat))


def ankles_from_toes(toes: np.ndarray, foot_rotation: np.ndarray) -> np.ndarray:
    """Ankle positions ``(..., 2, 3)`` for toe positions and global foot rotations (left, right)."""
    return toes - (foot_rotation @ rig.FOOT_OFFSETS[:, :, None])[..., 0]


def solve_legs(pelvis_rotation: np.ndarray, pelvis_position: np.ndarray, toes: np.ndarray,
               foot_yaw: np.ndarray, foot_pitch: np.ndarray) -> dict[int, np.ndarray]:
    """Local rotations of hips, knees and ankles that put the toes on ``toes``.

    Shapes: pelvis ``(n, 3, 3)`` and ``(n, 3)``; toes ``(n, 2, 3)``; foot yaw and pitch
    ``(n, 2)`` (index 0 left, 1 right). Returns ``{joint: (n, 3, 3)}`` for the six leg joints.
    Out-of-reach targets are approached as closely as the straight leg allows.
    """
    feet = foot_rotations(foot_yaw, foot_pitch)
    ankles = ankles_from_toes(toes, feet)
    hips = pelvis_position[:, None, :] + (pelvis_rotation[:, None] @ rig.HIP_OFFSETS[None, :, :, None])[..., 0]
    reach = ankles - hips
    distance = np.linalg.norm(reach, axis=-1)
    along = reach / np.maximum(distance, 1e-9)[..., None]
    distance = _reach(distance, rig.THIGH, rig.SHIN)
    forward = np.stack((np.sin(foot_yaw), np.zeros_like(foot_yaw), np.cos(foot_yaw)), axis=-1)
    # A leg lifted forward bends its knee upwards; a hanging leg bends it towards the toes.
    lift = np.maximum(_dot(along, forward), 0.0)[..., None]
    pole = forward + 2.0 * lift * _UP
    hinge_axis = _unit(_cross(pole, along))
    bend = _cross(along, hinge_axis)
    cos_hip = (rig.THIGH**2 + distance**2 - rig.SHIN**2) / (2.0 * rig.THIGH * distance)
    cos_hip = np.clip(cos_hip, -1.0, 1.0)
    thigh = cos_hip[..., None] * along + np.sqrt(1.0 - cos_hip**2)[..., None] * bend
    up_axis = -thigh
    hip_global = np.stack((hinge_axis, up_axis, _cross(hinge_axis, up_axis)), axis=-1)
    hip_local = np.swapaxes(pelvis_rotation, -1, -2)[:, None] @ hip_global
    knee_local = rig.pitch_matrices(_hinge_angle(distance, rig.THIGH, rig.SHIN))
    shin_global = hip_global @ knee_local
    ankle_local = np.swapaxes(shin_global, -1, -2) @ feet
    return {
        rig.L_HIP: hip_local[:, 0], rig.R_HIP: hip_local[:, 1],
        rig.L_KNEE: knee_local[:, 0], rig.R_KNEE: knee_local[:, 1],
        rig.L_ANKLE: ankle_local[:, 0], rig.R_ANKLE: ankle_local[:, 1],
    }


def shoulder_in_chest(side: int, collar_angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Collar rotation and shoulder-joint position in the chest frame for arm ``side`` (0 left)."""
    collar = rig.COLLARS[side]
    rotation = rig.angles_to_matrices(collar_angles)
    position = rig.BIND_OFFSETS[collar] + (rotation @ rig.BIND_OFFSETS[rig.SHOULDERS[side]][:, None])[..., 0]
    return rotation, position


def solve_arm(side: int, target: np.ndarray, elbow_hint: np.ndarray, collar_angles: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """Shoulder channels ``(..., 3)`` and elbow channels ``(..., 3)`` that put the wrist on ``target``.

    ``target`` and ``elbow_hint`` (the direction the elbow should point to) are in the chest
    frame; ``collar_angles`` are that arm's collar channels. Unreachable targets are met by
    the straight arm pointing at them.
    """
    collar_rotation, shoulder = shoulder_in_chest(side, collar_angles)
    upper, lower = rig.UPPER_ARM[side], rig.FOREARM[side]
    reach = np.asarray(target, dtype=np.float64) - shoulder
    distance = np.linalg.norm(reach, axis=-1)
    along = reach / np.maximum(distance, 1e-9)[..., None]
    distance = _reach(distance, upper, lower)
    hint = np.asarray(elbow_hint, dtype=np.float64)
    bend = _unit(hint - _dot(hint, along)[..., None] * along)
    cos_a = np.clip((upper**2 + distance**2 - lower**2) / (2.0 * upper * distance), -1.0, 1.0)
    upper_dir = cos_a[..., None] * along + np.sqrt(1.0 - cos_a**2)[..., None] * bend
    fore_dir = _unit(shoulder + distance[..., None] * along - (shoulder + upper * upper_dir))
    collar_t = np.swapaxes(collar_rotation, -1, -2)
    a = (collar_t @ upper_dir[..., None])[..., 0]
    f = (collar_t @ fore_dir[..., None])[..., 0]
    # Swing that takes the hanging bone (0, -1, 0) onto a: axis (-a_z, 0, a_x), angle acos(-a_y).
    swing_angle = np.arccos(np.clip(-a[..., 1], -1.0, 1.0))
    axis = np.stack((-a[..., 2], a[..., 0]), axis=-1)
    axis = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
    swing = np.stack((axis[..., 0] * swing_angle, np.zeros_like(swing_angle), axis[..., 1] * swing_angle), -1)
    local_f = (np.swapaxes(rig.angles_to_matrices(swing), -1, -2) @ f[..., None])[..., 0]
    flex = np.arccos(np.clip(_dot(a, f), -1.0, 1.0))
    twist = np.where(flex > 1e-4, np.arctan2(local_f[..., 0], local_f[..., 2]), 0.0)
    shoulder_angles = swing.copy()
    shoulder_angles[..., 1] = twist
    elbow_angles = np.zeros_like(shoulder_angles)
    elbow_angles[..., 0] = -flex
    return shoulder_angles, elbow_angles
