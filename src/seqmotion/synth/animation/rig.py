"""The animation rig: bind pose, joint-angle channels, forward kinematics and floor contact.

Every joint carries three angle channels ``(swing_x, twist_y, swing_z)`` in radians, read in
the frame of its parent. The local rotation is ``Exp(swing_x, 0, swing_z) @ Ry(twist_y)``: a
swing of the bone (a rotation about a horizontal axis of the parent frame, given as a
rotation vector) applied after a twist about the vertical axis. For limbs that hang down,
that vertical axis is the bone itself, so the channels read anatomically:

* hip / shoulder: ``swing_x < 0`` flexes the limb forward, ``swing_z > 0`` abducts a *left*
  limb (moves it towards +X), ``twist_y`` rotates it about its own axis;
* knee: ``swing_x > 0`` flexes (shin goes back); elbow: ``swing_x < 0`` flexes (hand comes
  forward). Both are hinges: their other channels are ignored and the flexion is clamped to
  0..150 degrees, so they can never hyperextend or bend sideways;
* spine, neck, pelvis: ``swing_x > 0`` bends forward, ``swing_z > 0`` bends towards +X
  (the character's left), ``twist_y > 0`` turns left.

In the bind pose (all channels zero) every joint frame is aligned with the body axes: +X the
character's left, +Y up, +Z forward. Bone lengths are exactly ``skeleton.BONE_LENGTHS``. Bone
directions are ``skeleton.RAW_OFFSETS`` except where that rest pose is not anatomical, so that
zero angles mean a natural upright stance: hips sit below the pelvis, the spine curves, the
collar bones rise from the chest and the shoulders point outwards (RAW_OFFSETS hangs them
below the collar), the head sits forward of the neck and the feet point forward and down so
that a flat foot has its ankle higher than its toe. Arms and legs hang straight down.
"""

from __future__ import annotations

import numpy as np

from seqmotion import skeleton

NUM_JOINTS = skeleton.NUM_JOINTS
PARENTS = np.asarray(skeleton.PARENTS)

PELVIS, L_HIP, R_HIP, SPINE1, L_KNEE, R_KNEE, SPINE2, L_ANKLE, R_ANKLE, SPINE3 = range(10)
L_TOE, R_TOE, NECK, L_COLLAR, R_COLLAR, HEAD, L_SHOULDER, R_SHOULDER = range(10, 18)
L_ELBOW, R_ELBOW, L_WRIST, R_WRIST = range(18, 22)

HIPS = (L_HIP, R_HIP)
KNEES = (L_KNEE, R_KNEE)
ANKLES = (L_ANKLE, R_ANKLE)
TOES = (L_TOE, R_TOE)
SPINE = (SPINE1, SPINE2, SPINE3)
# Index 0 is the left limb, 1 the right one, in every per-limb array of this package.
COLLARS = (L_COLLAR, R_COLLAR)
SHOULDERS = (L_SHOULDER, R_SHOULDER)
ELBOWS = (L_ELBOW, R_ELBOW)
WRISTS = (L_WRIST, R_WRIST)
LEG_JOINTS = (L_HIP, R_HIP, L_KNEE, R_KNEE, L_ANKLE, R_ANKLE)

# Height above the floor of each joint centre when that body part rests on the floor (flesh,
# shoe sole, skull). The floor pass lifts the body until no joint is below its clearance.
CLEARANCE = np.array(
    [0.10, 0.08, 0.08, 0.10, 0.05, 0.05, 0.10, 0.06, 0.06, 0.10, 0.012, 0.012,
     0.09, 0.09, 0.09, 0.09, 0.07, 0.07, 0.04, 0.04, 0.03, 0.03]
)
CLEARANCE.setflags(write=False)
TOE_CLEARANCE = float(CLEARANCE[L_TOE])
ANKLE_CLEARANCE = float(CLEARANCE[L_ANKLE])


def _unit(v: tuple[float, float, float]) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a)


def _foot_direction(length: float) -> np.ndarray:
    # Pitch the foot so that, flat on the floor, the toe sits at toe clearance and the ankle
    # at ankle clearance.
    drop = (ANKLE_CLEARANCE - TOE_CLEARANCE) / length
    return np.array([0.0, -drop, np.sqrt(1.0 - drop * drop)])


def _bind_directions() -> np.ndarray:
    directions = np.array(skeleton.RAW_OFFSETS, dtype=np.float64)
    anatomical = {
        L_HIP: (0.8, -0.6, 0.0),
        R_HIP: (-0.8, -0.6, 0.0),
        # An upright spine and neck as in the mean standing pose of real mocap (Bandai clips:
        # the neck 0.9 cm behind the pelvis). The style's lean adds ~2 degrees; the previous,
        # forward-curved chain put the neck 12 cm in front of the pelvis. The head joint stays
        # well in front of the neck's axis so that turning the head moves it (label following
        # sees head actions by that motion).
        SPINE1: (0.0, 1.0, -0.12),
        SPINE2: (0.0, 1.0, -0.1),
        SPINE3: (0.0, 1.0, -0.08),
        NECK: (0.0, 1.0, 0.04),
        HEAD: (0.0, 0.85, 0.5),
        L_COLLAR: (0.33, 0.94, 0.05),
        R_COLLAR: (-0.33, 0.94, 0.05),
        # The shoulder joints sit back and a little below the collar bone's root, as in real
        # standing (Bandai: 3 cm further back and 2 cm lower than version 5's straight-out bone).
        L_SHOULDER: (0.96, -0.07, -0.25),
        R_SHOULDER: (-0.96, -0.07, -0.25),
    }
    for joint, direction in anatomical.items():
        directions[joint] = _unit(direction)
    directions[L_TOE] = _foot_direction(skeleton.BONE_LENGTHS[L_TOE])
    directions[R_TOE] = _foot_direction(skeleton.BONE_LENGTHS[R_TOE])
    return directions


BIND_DIRECTIONS = _bind_directions()
BIND_OFFSETS = BIND_DIRECTIONS * skeleton.BONE_LENGTHS[:, None]
BIND_DIRECTIONS.setflags(write=False)
BIND_OFFSETS.setflags(write=False)

THIGH = np.array([skeleton.BONE_LENGTHS[L_KNEE], skeleton.BONE_LENGTHS[R_KNEE]])
SHIN = np.array([skeleton.BONE_LENGTHS[L_ANKLE], skeleton.BONE_LENGTHS[R_ANKLE]])
UPPER_ARM = np.array([skeleton.BONE_LENGTHS[L_ELBOW], skeleton.BONE_LENGTHS[R_ELBOW]])
FOREARM = np.array([skeleton.BONE_LENGTHS[L_WRIST], skeleton.BONE_LENGTHS[R_WRIST]])
HIP_OFFSETS = BIND_OFFSETS[list(HIPS)]
FOOT_OFFSETS = BIND_OFFSETS[list(TOES)]  # ankle -> toe in the bind pose
BONE_LENGTHS_FOOT = np.array([skeleton.BONE_LENGTHS[L_TOE], skeleton.BONE_LENGTHS[R_TOE]])

MAX_HINGE_FLEX = np.radians(150.0)


def _depth_levels() -> tuple[tuple[slice, slice | list[int], bool], ...]:
    # Joints at the same depth are independent given their parents, so FK runs one batched
    # step per depth instead of one per joint. In SMPL order every depth is a contiguous run
    # of joints, and so are most parent sets, which lets FK work on views instead of copies.
    depth = np.zeros(NUM_JOINTS, dtype=int)
    for joint in range(1, NUM_JOINTS):
        depth[joint] = depth[PARENTS[joint]] + 1
    has_children = np.isin(np.arange(NUM_JOINTS), PARENTS[1:])
    levels = []
    for d in range(1, depth.max() + 1):
        joints = np.flatnonzero(depth == d)
        assert np.all(np.diff(joints) == 1), "joints of one depth must be contiguous"
        parents = PARENTS[joints]
        if np.all(np.diff(parents) == 1):
            parent_index: slice | list[int] = slice(int(parents[0]), int(parents[-1]) + 1)
        else:
            parent_index = parents.tolist()
        levels.append((slice(int(joints[0]), int(joints[-1]) + 1), parent_index, bool(has_children[joints].any())))
    return tuple(levels)


_LEVELS = _depth_levels()
_HINGES_POSITIVE = np.array([L_KNEE, R_KNEE])
_HINGES_NEGATIVE = np.array([L_ELBOW, R_ELBOW])
# Mirroring across the body's sagittal plane keeps a rotation vector's x and flips y and z.
_MIRROR_SIGNS = np.array([1.0, -1.0, -1.0])


def mirror_angles(angles: np.ndarray) -> np.ndarray:
    """Left/right mirror image of angle channels ``(..., 22, 3)``."""
    return angles[..., list(skeleton.MIRROR_PERMUTATION), :] * _MIRROR_SIGNS


def clamp_hinges(angles: np.ndarray) -> np.ndarray:
    """Copy of ``angles`` with knees and elbows reduced to one-way hinges within 0..150 degrees."""
    out = np.array(angles, dtype=np.float64, copy=True)
    out[..., _HINGES_POSITIVE, 1:] = 0.0
    out[..., _HINGES_NEGATIVE, 1:] = 0.0
    out[..., _HINGES_POSITIVE, 0] = np.clip(out[..., _HINGES_POSITIVE, 0], 0.0, MAX_HINGE_FLEX)
    out[..., _HINGES_NEGATIVE, 0] = np.clip(out[..., _HINGES_NEGATIVE, 0], -MAX_HINGE_FLEX, 0.0)
    return out


def angles_to_matrices(angles: np.ndarray) -> np.ndarray:
    """Angle channels ``(..., 3)`` = (swing_x, twist_y, swing_z) -> local rotations ``(..., 3, 3)``."""
    angles = np.asarray(angles, dtype=np.float64)
    sx, twist, sz = angles[..., 0], angles[..., 1], angles[..., 2]
    theta = np.sqrt(sx * sx + sz * sz)
    safe = np.where(theta < 1e-12, 1.0, theta)
    kx, kz = sx / safe, sz / safe
    c, s = np.cos(theta), np.sin(theta)
    one_c = 1.0 - c
    # Rodrigues' formula for an axis in the XZ plane (ky = 0).
    r00 = c + one_c * kx * kx
    r02 = one_c * kx * kz
    r10 = s * kz
    r12 = -s * kx
    r22 = c + one_c * kz * kz
    ct, st = np.cos(twist), np.sin(twist)
    out = np.empty((*angles.shape[:-1], 3, 3))
    # (swing) @ Ry(twist): columns 0 and 2 mix, column 1 is unchanged.
    out[..., 0, 0] = r00 * ct - r02 * st
    out[..., 1, 0] = r10 * ct - r12 * st
    out[..., 2, 0] = r02 * ct - r22 * st
    out[..., 0, 1] = -r10
    out[..., 1, 1] = c
    out[..., 2, 1] = -r12
    out[..., 0, 2] = r00 * st + r02 * ct
    out[..., 1, 2] = r10 * st + r12 * ct
    out[..., 2, 2] = r02 * st + r22 * ct
    return out


def yaw_matrices(yaw: np.ndarray) -> np.ndarray:
    """Rotations about +Y by ``yaw`` radians, ``(..., 3, 3)``. Yaw 0 faces +Z; positive turns left."""
    yaw = np.asarray(yaw, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros((*yaw.shape, 3, 3))
    out[..., 0, 0] = c
    out[..., 0, 2] = s
    out[..., 1, 1] = 1.0
    out[..., 2, 0] = -s
    out[..., 2, 2] = c
    return out


def pitch_matrices(pitch: np.ndarray) -> np.ndarray:
    """Rotations about +X by ``pitch`` radians, ``(..., 3, 3)``."""
    pitch = np.asarray(pitch, dtype=np.float64)
    c, s = np.cos(pitch), np.sin(pitch)
    out = np.zeros((*pitch.shape, 3, 3))
    out[..., 0, 0] = 1.0
    out[..., 1, 1] = c
    out[..., 1, 2] = -s
    out[..., 2, 1] = s
    out[..., 2, 2] = c
    return out


def forward_kinematics(local: np.ndarray, root_rotation: np.ndarray, root_position: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions and global rotations from local rotations.

    ``local`` is ``(T, 22, 3, 3)``; its entry 0 is ignored (the root's full rotation is
    ``root_rotation (T, 3, 3)``). The bone parent(j) -> j is ``R_global[parent(j)] @
    BIND_OFFSETS[j]``, so every bone has exactly its target length. Returns positions
    ``(T, 22, 3)`` and global rotations ``(T, 22, 3, 3)``; the leaves (toes, head, wrists)
    carry no bone, so their rotations are left at zero.
    """
    frames = local.shape[0]
    rotations = np.zeros((frames, NUM_JOINTS, 3, 3))
    positions = np.empty((frames, NUM_JOINTS, 3))
    rotations[:, 0] = root_rotation
    positions[:, 0] = root_position
    for joints, parents, needed in _LEVELS:
        parent_rot = rotations[:, parents]
        positions[:, joints] = positions[:, parents] + (parent_rot @ _BIND_COLUMNS[joints])[..., 0]
        if needed:  # leaves (toes, head, wrists) carry no bones, so their rotation is never used
            rotations[:, joints] = parent_rot @ local[:, joints]
    return positions, rotations


_BIND_COLUMNS = BIND_OFFSETS[:, :, None]


def floor_height(positions: np.ndarray) -> np.ndarray:
    """Lowest root height ``(T,)`` at which no joint of ``positions (T, 22, 3)`` is below its clearance.

    ``positions`` are taken relative to the current root height: the result is the root
    height that would put the body's lowest point exactly on the floor.
    """
    relative = positions[..., 1] - positions[:, :1, 1]
    return np.max(CLEARANCE - relative, axis=-1)
