"""Joint positions -> HumanML3D 263-d features (``joints_to_features``).

The default reproduces HumanML3D's ``process_file`` exactly, quirks included, so features
match published data and official checkpoints. Each quirk is named where it happens:

* QUIRK hip order: the heading inside IK unpacks the face joints as (l_hip, r_hip) while
  they are stored (r_hip, l_hip), so the hip term of the "across" vector points the wrong way
  and the heading is dominated by the shoulders (HumanML3D issues #55, #107, #112, #119, #131).
* QUIRK identity heading at frame 0: IK overwrites frame 0's heading with identity, while the
  motion was faced to +Z with the *correct* hip order; row 0's yaw velocity is therefore a
  spurious jump (0.106 on sample 012314 against ~0.005 on later rows).
* QUIRK half-angle yaw velocity: the stored yaw velocity is arcsin of the y component of the
  per-frame heading change, i.e. half the yaw angle in radians.
* QUIRK two heading frames: the root linear velocity is rotated by the *next* frame's heading,
  the local joint velocities by the *current* frame's.
* QUIRK arm chains: the arm chains start at spine3 but their local rotations are taken
  relative to the root heading, not to spine3's orientation (HumanML3D GitHub issue #119).

``clean=True`` fixes the first two (correct hip order; the whole motion is turned so its
smoothed heading at frame 0 is the identity, so no spurious row-0 velocity). Its features are
NOT compatible with published HumanML3D data or checkpoints trained on it; the other quirks
are part of the representation itself and are kept so ``features_to_joints`` works for both.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.ndimage import gaussian_filter1d

from seqmotion import skeleton as sk
from seqmotion.fileio import check_joints
from seqmotion.rotations import qbetween, qinv, qmul, qrot, quat_to_cont6d

# Gaussian low-pass of the per-frame forward direction (HumanML3D: sigma 20 frames, 'nearest').
HEADING_SMOOTHING_SIGMA = 20.0
_UP = np.array([0.0, 1.0, 0.0])
_FORWARD = np.array([0.0, 0.0, 1.0])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def uniform_skeleton(joints: np.ndarray) -> np.ndarray:
    """Retarget joints (T, 22, 3) to the target bone lengths, keeping every bone's direction.

    HumanML3D does this with IK followed by FK on the target offsets; since the IK only
    records each bone's direction, that equals rebuilding each chain from the root with the
    target lengths. The root trajectory (height included) is scaled by the ratio of the right
    leg's length (thigh + shin, joints 5 and 8) in frame 0.
    """
    src_len = np.linalg.norm(joints[0, list(sk.SCALE_BONES)] - joints[0, [sk.PARENTS[j] for j in sk.SCALE_BONES]],
                             axis=-1).sum()
    tgt_len = sk.BONE_LENGTHS[list(sk.SCALE_BONES)].sum()
    scale = tgt_len / max(src_len, 1e-12)
    out = np.empty_like(joints)
    out[:, 0] = joints[:, 0] * scale
    for chain in sk.KINEMATIC_CHAINS:  # spine before arms: arms start at joint 9
        for parent, child in itertools.pairwise(chain):
            direction = _unit(joints[:, child] - joints[:, parent])
            out[:, child] = out[:, parent] + sk.BONE_LENGTHS[child] * direction
    return out


def _across(joints: np.ndarray, clean: bool) -> np.ndarray:
    r_hip, l_hip, r_sh, l_sh = sk.FACE_JOINTS
    # QUIRK hip order (see module docstring): unless clean, left minus right for the hips only.
    hips = joints[..., r_hip, :] - joints[..., l_hip, :] if clean else joints[..., l_hip, :] - joints[..., r_hip, :]
    return hips + (joints[..., r_sh, :] - joints[..., l_sh, :])


def facing_directions(joints: np.ndarray, clean: bool = False, smooth: bool = True) -> np.ndarray:
    """Per-frame horizontal forward direction (T, 3) as HumanML3D's IK computes it."""
    forward = np.cross(_UP, _unit(_across(joints, clean)))
    if smooth:
        forward = gaussian_filter1d(forward, HEADING_SMOOTHING_SIGMA, axis=0, mode="nearest")
    return _unit(forward)


def foot_contacts(global_positions: np.ndarray) -> np.ndarray:
    """(T-1, 4) contacts [L ankle, L toe, R ankle, R toe]: squared displacement < 0.002.

    There is no height test (HumanML3D defines height factors but never uses them).
    """
    feet = list(sk.LEFT_FOOT_JOINTS + sk.RIGHT_FOOT_JOINTS)
    displacement = ((global_positions[1:, feet] - global_positions[:-1, feet]) ** 2).sum(-1)
    return (displacement < sk.FOOT_CONTACT_THRESHOLD).astype(np.float64)


def local_bone_rotations(joints: np.ndarray, root_heading: np.ndarray) -> np.ndarray:
    """Swing-only local quaternions (T, 22, 4) of every bone; entry 0 is the root heading.

    The global rotation of bone parent(c) -> c is the shortest arc from its rest direction
    to its current direction; the local one is relative to the previous joint of its chain,
    or to the root heading at the start of every chain (QUIRK arm chains).
    """
    T = joints.shape[0]
    local = np.zeros((T, sk.NUM_JOINTS, 4))
    local[:, 0] = root_heading
    for chain in sk.KINEMATIC_CHAINS:
        accumulated = root_heading
        for parent, child in itertools.pairwise(chain):
            bone = _unit(joints[:, child] - joints[:, parent])
            global_rot = qbetween(np.broadcast_to(sk.RAW_OFFSETS[child], bone.shape), bone)
            local[:, child] = qmul(qinv(accumulated), global_rot)
            accumulated = qmul(accumulated, local[:, child])
    return local


def joints_to_features(joints: np.ndarray, clean: bool = False) -> np.ndarray:
    """Global joint positions (T, 22, 3), Y up, metres -> features (T-1, 263), float64.

    Implements every step of HumanML3D's extraction in order: uniform skeleton, floor,
    XZ origin, face +Z, foot contacts, smoothed heading, IK, root velocities, RIC positions,
    6-D rotations, local velocities. See the module docstring for ``clean``.
    """
    positions = uniform_skeleton(check_joints(joints, min_frames=2))

    # Put on the floor, then move frame 0's root to the XZ origin.
    positions = positions - np.array([0.0, positions[..., 1].min(), 0.0])
    positions = positions - positions[0, 0] * np.array([1.0, 0.0, 1.0])

    # Face +Z at frame 0 (correct hip order here, unlike inside IK).
    forward0 = facing_directions(positions[:1], clean=True, smooth=False)[0]
    positions = qrot(qbetween(forward0, _FORWARD), positions)

    if clean:
        # Turn the whole motion so its *smoothed* heading at frame 0 is exactly +Z: then the
        # identity heading at frame 0 is true and row 0 carries no spurious yaw velocity.
        smoothed0 = facing_directions(positions, clean=True)[0]
        positions = qrot(qbetween(smoothed0, _FORWARD), positions)
    global_positions = positions

    contacts = foot_contacts(global_positions)

    heading = qbetween(facing_directions(global_positions, clean=clean), np.broadcast_to(_FORWARD, (len(positions), 3)))
    # QUIRK identity heading at frame 0 (with clean=True it is true by construction).
    heading[0] = np.array([1.0, 0.0, 0.0, 0.0])

    rot6d = quat_to_cont6d(local_bone_rotations(global_positions, heading)[:, 1:])

    root = global_positions[:, 0]
    # QUIRK two heading frames: the root velocity uses the heading of the next frame.
    root_velocity = qrot(heading[1:], root[1:] - root[:-1])[:, [0, 2]]
    # QUIRK half-angle yaw velocity: arcsin of the y component of the heading change.
    heading_change = qmul(heading[1:], qinv(heading[:-1]))
    yaw_velocity = np.arcsin(np.clip(heading_change[:, 2], -1.0, 1.0))

    relative = global_positions - root[:, None, :] * np.array([1.0, 0.0, 1.0])
    ric = qrot(heading[:, None, :], relative)[:, 1:]
    local_velocity = qrot(heading[:-1, None, :], global_positions[1:] - global_positions[:-1])

    T1 = len(positions) - 1
    return np.concatenate(
        (
            yaw_velocity[:, None],
            root_velocity,
            root[:-1, 1:2],
            ric[:-1].reshape(T1, -1),
            rot6d[:-1].reshape(T1, -1),
            local_velocity.reshape(T1, -1),
            contacts,
        ),
        axis=-1,
    )
