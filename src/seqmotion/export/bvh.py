"""BVH export of a joint-position motion on the SMPL 22-joint skeleton.

The file uses the smplx joint names and the SMPL hierarchy, a T-pose rest skeleton with the
target bone lengths (see :mod:`seqmotion.export.ik` for its exact geometry), Y up, and
``ROOT pelvis`` with ``OFFSET 0 0 0`` and six channels, so the root channels carry the pelvis's
world position including its height. Every other joint has three rotation channels in
:data:`ROTATION_ORDER`. Leaf joints (head, toes, wrists) end in an End Site.

Joint rotations come from :func:`seqmotion.export.ik.inverse_kinematics`; forward kinematics
of the file gives back :func:`seqmotion.export.ik.project_to_skeleton` of the input, which is
the input itself when its bone lengths already match the target skeleton.
"""

from __future__ import annotations

import dataclasses
import io
import math
import numbers
import os
from collections.abc import Iterator
from typing import Literal

import numpy as np

from seqmotion import skeleton
from seqmotion.errors import InputError
from seqmotion.export.ik import fit_rest_offsets, forward_kinematics, inverse_kinematics
from seqmotion.fileio import atomic_write, check_joints, check_output_location
from seqmotion.rotations import euler_to_matrix, matrix_to_euler

Units = Literal["m", "cm"]
UNIT_SCALE: dict[str, float] = {"m": 1.0, "cm": 100.0}
ROTATION_ORDER = "ZXY"  # also the CHANNELS order; R = Rz @ Rx @ Ry, intrinsic
DECIMALS = 6  # 1 micrometre / 1e-6 degree: rounding stays far below the 1 mm round-trip bound

# End Site offsets (metres, rest pose) of the leaf joints. HumanML3D has no joints past these,
# so the lengths are nominal (top of the head, toe tip, hand) and only matter for display.
END_SITES: dict[int, tuple[float, float, float]] = {
    10: (0.0, 0.0, 0.05),  # left_foot -> toe tip
    11: (0.0, 0.0, 0.05),  # right_foot -> toe tip
    15: (0.0, 0.10, 0.0),  # head -> top of the head
    20: (0.08, 0.0, 0.0),  # left_wrist -> hand
    21: (-0.08, 0.0, 0.0),  # right_wrist -> hand
}


def _depth_first(joint: int = 0) -> Iterator[int]:
    yield joint
    for child in skeleton.children(joint):
        yield from _depth_first(child)


# Joint ids in the order the hierarchy declares them, which is also the channel order.
FILE_JOINT_ORDER: tuple[int, ...] = tuple(_depth_first())


@dataclasses.dataclass(frozen=True)
class BvhMotion:
    """Everything a BVH file holds; arrays are indexed by SMPL joint id, lengths in ``units``.

    ``offsets[k]`` is the rest offset parent(k) -> k (row 0, the root's, is zero);
    ``root_positions`` the pelvis's world position per frame; ``euler_degrees[t, k]`` the local
    rotation of joint k in :data:`ROTATION_ORDER`, in degrees (the root's is its world rotation).
    """

    offsets: np.ndarray  # (22, 3)
    root_positions: np.ndarray  # (T, 3)
    euler_degrees: np.ndarray  # (T, 22, 3)
    frame_time: float
    units: Units = "m"

    def __post_init__(self) -> None:
        num_frames = len(self.root_positions)
        if self.offsets.shape != (skeleton.NUM_JOINTS, 3):
            raise InputError(f"BVH offsets must have shape (22, 3), got {self.offsets.shape}")
        if num_frames < 1 or self.root_positions.shape != (num_frames, 3):
            raise InputError(f"BVH root positions must have shape (T, 3) with T >= 1, got {self.root_positions.shape}")
        if self.euler_degrees.shape != (num_frames, skeleton.NUM_JOINTS, 3):
            raise InputError(f"BVH rotations must have shape ({num_frames}, 22, 3), got {self.euler_degrees.shape}")
        for name in ("offsets", "root_positions", "euler_degrees"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise InputError(f"BVH {name} contain NaN or infinite values")
        if not (math.isfinite(self.frame_time) and self.frame_time > 0):
            raise InputError(f"BVH frame time must be a positive number of seconds, got {self.frame_time}")
        _check_units(self.units)

    @property
    def num_frames(self) -> int:
        return len(self.root_positions)

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    def local_rotations(self) -> np.ndarray:
        """Local rotation matrices (T, 22, 3, 3) of the Euler channels."""
        return euler_to_matrix(np.radians(self.euler_degrees), ROTATION_ORDER)

    def joint_positions(self) -> np.ndarray:
        """Forward kinematics of the motion: joint positions (T, 22, 3) in ``units``."""
        return forward_kinematics(self.root_positions, self.local_rotations(), self.offsets)


def _check_units(units: str) -> None:
    if units not in UNIT_SCALE:
        raise InputError(f"unknown BVH units {units!r}; choose one of {', '.join(UNIT_SCALE)}")


def check_fps(fps: float) -> int | float:
    """``fps`` as a plain int (when whole) or float; rejects non-numbers, zero, NaN, infinity."""
    if isinstance(fps, bool) or not isinstance(fps, numbers.Real) or not math.isfinite(fps) or fps <= 0:
        raise InputError(f"fps must be a positive number, got {fps!r}")
    return int(fps) if float(fps).is_integer() else float(fps)


def continuous_euler(angles: np.ndarray) -> np.ndarray:
    """Euler angles (T, J, 3) re-expressed frame by frame as close as possible to the last frame.

    Every rotation has two Euler triples, (a, b, c) and (a + pi, pi - b, c + pi), each up to
    whole turns. :func:`~seqmotion.rotations.matrix_to_euler` always returns the one with the
    middle angle in [-90, 90] degrees, so a knee bending past 90 degrees about X (the middle
    axis of ZXY) would make all three channels jump by 180. Picking, per frame, the triple
    nearest the previous frame keeps the channels continuous (the rotations are unchanged).
    Near gimbal lock (middle angle +-90 degrees) the outer two channels can still move fast.
    """
    alternative = angles + np.array([np.pi, 0.0, np.pi])
    alternative[..., 1] = np.pi - angles[..., 1]
    candidates = np.stack((angles, alternative), axis=1)  # (T, 2, J, 3)
    joints = np.arange(angles.shape[1])
    result = np.empty_like(angles)
    # The first frame takes the smaller triple, so a knee flexed 100 degrees reads (0, 100, 0)
    # rather than (180, 80, 180) and returns to zeros when it straightens.
    first = (candidates[0] + np.pi) % (2.0 * np.pi) - np.pi
    result[0] = first[np.argmin(np.abs(first).sum(-1), axis=0), joints]
    for t in range(1, len(angles)):
        turns = np.round((result[t - 1] - candidates[t]) / (2.0 * np.pi))
        shifted = candidates[t] + 2.0 * np.pi * turns
        distance = np.abs(shifted - result[t - 1]).sum(-1)  # (2, J)
        result[t] = shifted[np.argmin(distance, axis=0), joints]
    return result


def joints_to_bvh_motion(joints: np.ndarray, fps: float = skeleton.FPS, units: Units = "m") -> BvhMotion:
    """Rotations and rest skeleton (see :mod:`seqmotion.export.ik`) for joints (T, 22, 3) in metres.

    Bone lengths of ``joints`` need not match the target skeleton: the motion written is their
    projection onto it (:func:`seqmotion.export.ik.project_to_skeleton`), each bone keeping its
    direction. Euler angles are made continuous over time (:func:`continuous_euler`).
    """
    joints = check_joints(joints, min_frames=1)
    fps = check_fps(fps)
    _check_units(units)
    offsets = fit_rest_offsets(joints)
    local = inverse_kinematics(joints, offsets)
    euler = continuous_euler(matrix_to_euler(local, ROTATION_ORDER))
    scale = UNIT_SCALE[units]
    return BvhMotion(
        offsets=offsets * scale,
        root_positions=joints[:, 0] * scale,
        euler_degrees=np.degrees(euler),
        frame_time=1.0 / fps,
        units=units,
    )


def _format_vector(values: np.ndarray) -> str:
    return " ".join(f"{v:.{DECIMALS}f}" for v in values)


def _hierarchy_lines(motion: BvhMotion, joint: int, depth: int) -> Iterator[str]:
    indent = "\t" * depth
    rotation_channels = " ".join(f"{axis}rotation" for axis in ROTATION_ORDER)
    if joint == 0:
        yield f"{indent}ROOT {skeleton.JOINT_NAMES[joint]}"
        channels = f"CHANNELS 6 Xposition Yposition Zposition {rotation_channels}"
    else:
        yield f"{indent}JOINT {skeleton.JOINT_NAMES[joint]}"
        channels = f"CHANNELS 3 {rotation_channels}"
    yield f"{indent}{{"
    yield f"{indent}\tOFFSET {_format_vector(motion.offsets[joint])}"
    yield f"{indent}\t{channels}"
    for child in skeleton.children(joint):
        yield from _hierarchy_lines(motion, child, depth + 1)
    if joint in END_SITES:
        end_offset = np.asarray(END_SITES[joint]) * UNIT_SCALE[motion.units]
        yield f"{indent}\tEnd Site"
        yield f"{indent}\t{{"
        yield f"{indent}\t\tOFFSET {_format_vector(end_offset)}"
        yield f"{indent}\t}}"
    yield f"{indent}}}"


def format_bvh(motion: BvhMotion) -> str:
    """The text of the BVH file for ``motion``."""
    text = io.StringIO()
    text.write("HIERARCHY\n")
    for line in _hierarchy_lines(motion, 0, 0):
        text.write(line + "\n")
    text.write(f"MOTION\nFrames: {motion.num_frames}\nFrame Time: {motion.frame_time!r}\n")
    order = list(FILE_JOINT_ORDER)
    channels = np.concatenate(
        (motion.root_positions, motion.euler_degrees[:, order].reshape(motion.num_frames, -1)), axis=1
    )
    # Adding 0.0 turns -0.0 into 0.0, so an idle channel does not print as "-0.000000".
    np.savetxt(text, np.round(channels, DECIMALS) + 0.0, fmt=f"%.{DECIMALS}f", delimiter=" ")
    return text.getvalue()


def write_bvh(motion: BvhMotion, path: str | os.PathLike[str]) -> None:
    """Write ``motion`` to ``path`` atomically (a failure leaves no file behind)."""
    content = format_bvh(motion)
    with atomic_write(path) as handle:
        handle.write(content)


def save_bvh(
    joints: np.ndarray, path: str | os.PathLike[str], fps: float = skeleton.FPS, units: Units = "m"
) -> BvhMotion:
    """Convert joints (T, 22, 3) in metres to a BVH file at ``path``; returns what was written.

    ``units`` is the file's length unit, ``"m"`` or ``"cm"``; ``fps`` sets the Frame Time.
    Invalid input raises :class:`~seqmotion.errors.InputError` before anything is written.
    """
    check_output_location(path, "file")
    motion = joints_to_bvh_motion(joints, fps=fps, units=units)
    write_bvh(motion, path)
    return motion
