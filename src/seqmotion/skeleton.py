"""The SMPL 22-joint body skeleton used by HumanML3D.

Axes: +Y up, +Z forward, +X to the character's left. Lengths in metres.
Everything here is a constant; functions that move joints live in ``representation`` and
``export``.
"""

from __future__ import annotations

import numpy as np

NUM_JOINTS = 22
FPS = 20

# smplx / SMPL-H body joint names, in SMPL order (the index is the joint id).
JOINT_NAMES: tuple[str, ...] = (
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
)
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}

# Parent of each joint (-1 for the root).
PARENTS: tuple[int, ...] = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)

# HumanML3D's t2m_kinematic_chain. Order matters: the spine chain must be built before the
# arm chains, which start at spine3 (joint 9).
KINEMATIC_CHAINS: tuple[tuple[int, ...], ...] = (
    (0, 2, 5, 8, 11),  # right leg
    (0, 1, 4, 7, 10),  # left leg
    (0, 3, 6, 9, 12, 15),  # spine and head
    (9, 14, 17, 19, 21),  # right arm
    (9, 13, 16, 18, 20),  # left arm
)

# Unit rest direction of the bone parent(k) -> k (t2m_raw_offsets). Arms hang down, feet
# point forward: this is the rest pose that the 6-D rotations in the features refer to.
RAW_OFFSETS = np.array(
    [
        [0, 0, 0],
        [1, 0, 0],
        [-1, 0, 0],
        [0, 1, 0],
        [0, -1, 0],
        [0, -1, 0],
        [0, 1, 0],
        [0, -1, 0],
        [0, -1, 0],
        [0, 1, 0],
        [0, 0, 1],
        [0, 0, 1],
        [0, 1, 0],
        [1, 0, 0],
        [-1, 0, 0],
        [0, 0, 1],
        [0, -1, 0],
        [0, -1, 0],
        [0, -1, 0],
        [0, -1, 0],
        [0, -1, 0],
        [0, -1, 0],
    ],
    dtype=np.float64,
)
RAW_OFFSETS.setflags(write=False)

# Bone length parent(k) -> k of the target skeleton (frame 0 of HumanML3D sample 000021).
BONE_LENGTHS = np.array(
    [
        0.0,
        0.103074,
        0.109883,
        0.131568,
        0.393623,
        0.390188,
        0.143190,
        0.432433,
        0.425643,
        0.057365,
        0.143382,
        0.149419,
        0.219360,
        0.137487,
        0.143383,
        0.103039,
        0.131614,
        0.122984,
        0.256840,
        0.263092,
        0.266012,
        0.269876,
    ],
    dtype=np.float64,
)
BONE_LENGTHS.setflags(write=False)

# Offsets of the target skeleton in the rest pose (raw direction times target length).
TARGET_OFFSETS = RAW_OFFSETS * BONE_LENGTHS[:, None]
TARGET_OFFSETS.setflags(write=False)

# Joints HumanML3D uses to measure and orient the body.
SCALE_BONES = (5, 8)  # right thigh and right shin ("lower legs" in the original comment)
FACE_JOINTS = (2, 1, 17, 16)  # right hip, left hip, right shoulder, left shoulder
LEFT_FOOT_JOINTS = (7, 10)  # left ankle, left toe
RIGHT_FOOT_JOINTS = (8, 11)  # right ankle, right toe
FOOT_CONTACT_THRESHOLD = 0.002  # squared metres per frame
LEFT_JOINTS = (1, 4, 7, 10, 13, 16, 18, 20)
RIGHT_JOINTS = (2, 5, 8, 11, 14, 17, 19, 21)
MIRROR_PERMUTATION: tuple[int, ...] = tuple(
    {**{i: i for i in range(NUM_JOINTS)}, **dict(zip(LEFT_JOINTS, RIGHT_JOINTS, strict=True)),
     **dict(zip(RIGHT_JOINTS, LEFT_JOINTS, strict=True))}[i]
    for i in range(NUM_JOINTS)
)


def children(joint: int) -> tuple[int, ...]:
    """Direct children of ``joint`` in the kinematic tree."""
    return tuple(k for k, p in enumerate(PARENTS) if p == joint)


def rest_pose_joints() -> np.ndarray:
    """Joint positions (22, 3) of the T-pose rest skeleton with the pelvis at the origin."""
    joints = np.zeros((NUM_JOINTS, 3))
    for k in range(1, NUM_JOINTS):
        joints[k] = joints[PARENTS[k]] + TARGET_OFFSETS[k]
    return joints


def rest_pelvis_height() -> float:
    """Height of the pelvis above the floor when the rest skeleton stands on its toes' level."""
    return float(-rest_pose_joints()[:, 1].min())
