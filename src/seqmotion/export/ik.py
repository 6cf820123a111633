"""Full joint orientations of the BVH rest skeleton, recovered from joint positions.

Joint positions fix every bone's direction but not its twist about itself, so each joint's
global rotation is built from two directions: the bone to its child (the swing, exact) and a
second direction that pins the twist:

- pelvis and spine3 have several children; their frame is the left-right line of the hips
  (collars) plus the spine (neck) direction;
- hips and knees use the normal of the leg's hinge plane hip-knee-ankle, ankles the plane
  knee-ankle-toe; shoulders and elbows the arm's hinge plane shoulder-elbow-wrist;
- spine1 / spine2 blend the lateral axes of the pelvis and spine3, so a torso twist is spread
  over the spine instead of happening at one joint;
- collars keep their up axis on the chest's up axis;
- the neck has no second direction (the head is a single point) and takes the smallest
  rotation from spine3; leaf joints (head, toes, wrists) keep their parent's orientation.

A hinge plane is undefined when the limb is straight. A straight leg then takes its twist from
the foot (plane knee-ankle-toe); a straight arm, which has no hand to look at, keeps the twist
it had in the previous frame relative to its parent (the swing-only "no twist" frame). How far
a hinge is trusted grows smoothly with the bend, and a hinge that would turn the limb half
round must be bent much further (jitter on a straight limb looks like slight hyperextension),
so a limb passing through straight never flips. Everything before the first trusted frame
starts from the no-twist frame, which is exact for the rest pose.

Rest skeleton (the BVH T-pose): legs down, spine and head up, arms horizontal out to the
sides, feet forward, with the target bone lengths of :mod:`seqmotion.skeleton`. The children
of the pelvis and of spine3 cannot all sit on coordinate axes: real (SMPL) skeletons, and so
HumanML3D joints, have hips below the pelvis and a neck in front of the collar line, rigidly.
:func:`fit_rest_offsets` therefore takes the directions of those five bones (hips, spine1,
neck, collars) from the motion itself, averaged in the pelvis / chest frame, which makes the
rigid skeleton reproduce rigid input exactly.

Input whose bone lengths differ from the target (network output) is handled by
:func:`project_to_skeleton`: every bone keeps its direction and gets its target length, except
the five branch bones above, which keep the fitted geometry, oriented by their joint's frame.
Forward kinematics of :func:`inverse_kinematics` reproduces exactly that projection.
"""

from __future__ import annotations

import numpy as np

from seqmotion import skeleton
from seqmotion.errors import InputError
from seqmotion.fileio import check_joints
from seqmotion.rotations import qbetween, qfrom_axis_angle, quat_to_matrix

NUM_JOINTS = skeleton.NUM_JOINTS
PARENTS = skeleton.PARENTS

_X = (1.0, 0.0, 0.0)
_Y = (0.0, 1.0, 0.0)
_Z = (0.0, 0.0, 1.0)
_NEG_X = (-1.0, 0.0, 0.0)
_NEG_Y = (0.0, -1.0, 0.0)

# Rest direction of the bone parent(k) -> k in the T-pose (+X is the character's left).
TPOSE_DIRECTIONS = np.array(
    [
        (0.0, 0.0, 0.0),  # pelvis (root, no bone)
        _X,  # left_hip
        _NEG_X,  # right_hip
        _Y,  # spine1
        _NEG_Y,  # left_knee
        _NEG_Y,  # right_knee
        _Y,  # spine2
        _NEG_Y,  # left_ankle
        _NEG_Y,  # right_ankle
        _Y,  # spine3
        _Z,  # left_foot
        _Z,  # right_foot
        _Y,  # neck
        _X,  # left_collar
        _NEG_X,  # right_collar
        _Y,  # head
        _X,  # left_shoulder
        _NEG_X,  # right_shoulder
        _X,  # left_elbow
        _NEG_X,  # right_elbow
        _X,  # left_wrist
        _NEG_X,  # right_wrist
    ]
)
TPOSE_DIRECTIONS.setflags(write=False)

# Joints with several children: joint -> (left child, right child, upward child). Their
# frame is x = left - right, y = upward child orthogonalised against x.
BRANCHES: dict[int, tuple[int, int, int]] = {0: (1, 2, 3), 9: (13, 14, 12)}

LEAVES = tuple(j for j in range(NUM_JOINTS) if not skeleton.children(j))
_CHILD = {j: skeleton.children(j)[0] for j in range(NUM_JOINTS) if len(skeleton.children(j)) == 1}

# Twist from a hinge plane: joint -> ((a, b, c), rest axis). The target axis is the plane's
# normal (b - a) x (c - b); the rest axis is that normal for a bent limb in the rest pose
# (knee flexed with the shin backwards, elbow flexed with the forearm forwards, foot forwards).
_HINGES: dict[int, tuple[tuple[int, int, int], tuple[float, float, float]]] = {
    1: ((1, 4, 7), _X),
    4: ((1, 4, 7), _X),
    2: ((2, 5, 8), _X),
    5: ((2, 5, 8), _X),
    7: ((4, 7, 10), _NEG_X),
    8: ((5, 8, 11), _NEG_X),
    16: ((16, 18, 20), _NEG_Y),
    18: ((16, 18, 20), _NEG_Y),
    17: ((17, 19, 21), _Y),
    19: ((17, 19, 21), _Y),
}
# A straight leg has no knee plane; the foot still shows which way the leg faces, so hips and
# knees fall back on the plane knee-ankle-toe (normal -X at rest) before holding their twist.
_STRAIGHT_LEG_HINGES: dict[int, tuple[tuple[int, int, int], tuple[float, float, float]]] = {
    1: ((4, 7, 10), _NEG_X),
    4: ((4, 7, 10), _NEG_X),
    2: ((5, 8, 11), _NEG_X),
    5: ((5, 8, 11), _NEG_X),
}
# Spine joints: share of spine3's lateral axis (the rest is the pelvis's) in the twist target.
_SPINE_BLEND: dict[int, float] = {3: 1.0 / 3.0, 6: 2.0 / 3.0}
# Collars keep their +Y on the chest's up axis.
_COLLARS = (13, 14)

# How far a twist direction is trusted, from the size of its component across the bone (the
# sine of the bend angle for hinges): not at all below the first value, fully above the second,
# smoothstep between. A target that agrees with the current twist uses the "agree" pair; one
# that would turn the limb half round (a straight knee or elbow that looks slightly
# hyperextended, which is what jitter on a straight limb produces) must be bent much further
# before it is followed. In between, the thresholds move with the cosine of the turn.
_TRUST_AGREE = (float(np.sin(np.radians(3.0))), float(np.sin(np.radians(20.0))))
_TRUST_OPPOSE = (float(np.sin(np.radians(20.0))), float(np.sin(np.radians(45.0))))
_MIN_BONE = 1e-6  # metres; shorter bones have no usable direction


def tpose_offsets() -> np.ndarray:
    """Rest offsets (22, 3) in metres of the axis-aligned T-pose with the target bone lengths."""
    return TPOSE_DIRECTIONS * skeleton.BONE_LENGTHS[:, None]


def _normalize(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _bone_directions(joints: np.ndarray) -> np.ndarray:
    """Unit vectors parent(k) -> k, (T, 22, 3), row 0 zero; rejects zero-length bones."""
    bones = joints[:, 1:] - joints[:, list(PARENTS[1:])]
    lengths = np.linalg.norm(bones, axis=-1, keepdims=True)
    if np.any(lengths < _MIN_BONE):
        frame, bone = np.argwhere(lengths[..., 0] < _MIN_BONE)[0]
        child = skeleton.JOINT_NAMES[bone + 1]
        parent = skeleton.JOINT_NAMES[PARENTS[bone + 1]]
        raise InputError(f"bone {parent}->{child} has zero length at frame {frame}; its direction is undefined")
    directions = np.zeros_like(joints)
    directions[:, 1:] = bones / lengths
    return directions


def _frame_from_axes(x_vec: np.ndarray, y_vec: np.ndarray, what: str) -> np.ndarray:
    """Rotation matrices (..., 3, 3) with columns x, y (orthogonalised), x cross y.

    ``x_vec`` is a difference of unit vectors and ``y_vec`` a unit vector, so the thresholds
    below are angles, not lengths.
    """
    x_norm = np.linalg.norm(x_vec, axis=-1, keepdims=True)
    if np.any(x_norm < 1e-6):
        raise InputError(f"{what}: the left and right bones point the same way, so the frame is undefined")
    x = x_vec / x_norm
    y = y_vec - (y_vec * x).sum(-1, keepdims=True) * x
    y_norm = np.linalg.norm(y, axis=-1, keepdims=True)
    if np.any(y_norm < 1e-6):
        raise InputError(f"{what}: the left-right line is parallel to the upward bone, so the frame is undefined")
    y = y / y_norm
    return np.stack((x, y, np.cross(x, y)), axis=-1)


def _branch_frames(directions: np.ndarray, joint: int, what: str) -> np.ndarray:
    """Frame of a branch joint from the unit bone directions (..., 22, 3) of its children.

    Unit directions rather than bone vectors, so that the frame does not depend on bone
    lengths: input and rest skeleton may differ in length but must agree on the frame.
    """
    left, right, up = BRANCHES[joint]
    return _frame_from_axes(directions[..., left, :] - directions[..., right, :], directions[..., up, :], what)


def _check_offsets(offsets: np.ndarray) -> np.ndarray:
    arr = np.asarray(offsets, dtype=np.float64)
    if arr.shape != (NUM_JOINTS, 3) or not np.all(np.isfinite(arr)):
        raise InputError(f"rest offsets must be a finite (22, 3) array, got shape {arr.shape}")
    if np.any(np.linalg.norm(arr[1:], axis=-1) < _MIN_BONE):
        raise InputError("rest offsets contain a zero-length bone")
    return arr


def fit_rest_offsets(joints: np.ndarray) -> np.ndarray:
    """Rest offsets (22, 3) in metres: the T-pose with branch-bone directions taken from ``joints``.

    The hips and spine1 (children of the pelvis) and the neck and collars (children of spine3)
    get their mean direction in their parent's frame over all frames; every bone has its target
    length from :data:`seqmotion.skeleton.BONE_LENGTHS`. For a rigid motion this geometry is
    the motion's own, so the skeleton reproduces it exactly.
    """
    joints = check_joints(joints)
    directions = _bone_directions(joints)
    offsets = tpose_offsets()
    for joint, children in BRANCHES.items():
        frames = _branch_frames(directions, joint, f"joint {skeleton.JOINT_NAMES[joint]}")
        for child in children:
            local = np.einsum("tji,tj->ti", frames, directions[:, child])
            offsets[child] = _normalize(local.mean(axis=0)) * skeleton.BONE_LENGTHS[child]
    return offsets


def _rest_branch_frames(offsets: np.ndarray) -> dict[int, np.ndarray]:
    """Frames of the branch joints in the rest pose, built exactly as for the motion."""
    rest_directions = np.zeros_like(offsets)
    rest_directions[1:] = _normalize(offsets[1:])
    return {joint: _branch_frames(rest_directions, joint, "rest offsets") for joint in BRANCHES}


def project_to_skeleton(joints: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """Joints (T, 22, 3) moved onto the rigid rest skeleton ``offsets`` (default: fitted).

    The pelvis stays where it is; every other bone keeps its direction and takes its rest
    length, walking down the tree. The children of the pelvis and spine3 are placed by the
    frame of their parent (hip line + spine, collar line + neck) so the branch stays rigid.
    Joints already on the skeleton are returned unchanged (up to rounding). This is what
    forward kinematics of :func:`inverse_kinematics` gives back.
    """
    joints = check_joints(joints)
    offsets = fit_rest_offsets(joints) if offsets is None else _check_offsets(offsets)
    directions = _bone_directions(joints)
    rest_frames = _rest_branch_frames(offsets)
    branch_rotations = {
        joint: _branch_frames(directions, joint, f"joint {skeleton.JOINT_NAMES[joint]}") @ rest_frames[joint].T
        for joint in BRANCHES
    }
    lengths = np.linalg.norm(offsets, axis=-1)
    projected = np.empty_like(joints)
    projected[:, 0] = joints[:, 0]
    for k in range(1, NUM_JOINTS):
        parent = PARENTS[k]
        # Branch bones follow their joint's frame; the others keep their own direction.
        step = branch_rotations[parent] @ offsets[k] if parent in BRANCHES else directions[:, k] * lengths[k]
        projected[:, k] = projected[:, parent] + step
    return projected


def _trust(step: float, strength: float) -> float:
    """How far to follow a twist target ``step`` radians away, given its ``strength``."""
    agree = 0.5 * (1.0 + np.cos(step))
    low = _TRUST_OPPOSE[0] + agree * (_TRUST_AGREE[0] - _TRUST_OPPOSE[0])
    high = _TRUST_OPPOSE[1] + agree * (_TRUST_AGREE[1] - _TRUST_OPPOSE[1])
    x = min(max((strength - low) / (high - low), 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def _track_twist(target_angles: list[np.ndarray], strengths: list[np.ndarray]) -> np.ndarray:
    """Twist angle per frame: follow the targets as far as they are trusted, else hold.

    Each frame starts from the previous twist and moves towards each target in turn (the last
    one has the final word) by the shortest way round, by a trust in [0, 1] that grows with the
    target's strength (see ``_TRUST_AGREE``). A bent limb's hinge is therefore followed
    exactly, while a straight limb keeps its twist relative to the parent instead of flipping.
    The recursion is sequential in time but runs over scalars only, so a plain loop is cheap.
    """
    twist = np.empty_like(target_angles[0])
    previous = 0.0
    for t in range(len(twist)):
        for target_angle, strength in zip(target_angles, strengths, strict=True):
            step = (target_angle[t] - previous + np.pi) % (2.0 * np.pi) - np.pi
            previous = previous + _trust(step, strength[t]) * step
        twist[t] = previous
    return twist


def _hinge_normal(directions: np.ndarray, hinge: tuple[int, int, int]) -> np.ndarray:
    # a -> b -> c is a chain, so the bones a->b and b->c are the directions of b and c.
    _, b, c = hinge
    return np.cross(directions[:, b], directions[:, c])


def _twist_targets(
    joint: int, directions: np.ndarray, global_rotations: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(target axis per frame (T, 3), its rest direction (3,)) pairs, weakest first."""
    targets = []
    if joint in _STRAIGHT_LEG_HINGES:
        hinge, rest_axis = _STRAIGHT_LEG_HINGES[joint]
        targets.append((_hinge_normal(directions, hinge), np.asarray(rest_axis)))
    if joint in _HINGES:
        hinge, rest_axis = _HINGES[joint]
        targets.append((_hinge_normal(directions, hinge), np.asarray(rest_axis)))
    if joint in _SPINE_BLEND:
        share = _SPINE_BLEND[joint]
        lateral = (1.0 - share) * global_rotations[:, 0, :, 0] + share * global_rotations[:, 9, :, 0]
        targets.append((lateral, np.asarray(_X)))
    if joint in _COLLARS:
        targets.append((global_rotations[:, 9, :, 1], np.asarray(_Y)))
    return targets


def _bone_rotation(joint: int, directions: np.ndarray, offsets: np.ndarray, global_rotations: np.ndarray) -> np.ndarray:
    """Global rotation (T, 3, 3) of a single-child joint: exact swing onto its bone plus twist."""
    bone = directions[:, _CHILD[joint]]
    rest_bone = offsets[_CHILD[joint]] / np.linalg.norm(offsets[_CHILD[joint]])
    parent_rotation = global_rotations[:, PARENTS[joint]]
    # Smallest rotation from the parent's frame that puts the bone where it is: "no twist".
    bone_in_parent = np.einsum("tji,tj->ti", parent_rotation, bone)
    no_twist = parent_rotation @ quat_to_matrix(qbetween(rest_bone, bone_in_parent))
    targets = _twist_targets(joint, directions, global_rotations)
    if not targets:
        return no_twist
    target_angles, strengths = [], []
    for target_axis, rest_axis in targets:
        rest_across = rest_axis - (rest_axis @ rest_bone) * rest_bone
        if np.linalg.norm(rest_across) < 0.1:
            raise InputError(f"rest offset of {skeleton.JOINT_NAMES[_CHILD[joint]]} is too far from the T-pose")
        reference = no_twist @ _normalize(rest_across)
        across = target_axis - (target_axis * bone).sum(-1, keepdims=True) * bone
        target_angles.append(np.arctan2((np.cross(reference, across) * bone).sum(-1), (reference * across).sum(-1)))
        strengths.append(np.linalg.norm(across, axis=-1))
    twist = quat_to_matrix(qfrom_axis_angle(bone, _track_twist(target_angles, strengths)))
    return twist @ no_twist


def global_rotations(joints: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """World orientation (T, 22, 3, 3) of every joint's frame relative to the rest skeleton.

    ``offsets`` is the rest skeleton (default :func:`fit_rest_offsets` of ``joints``); with
    it, ``R[t, parent(k)] @ offsets[k]`` is the bone parent(k) -> k at frame t, with the
    bone's direction from ``joints`` (see the module docstring for the twist rules).
    """
    joints = check_joints(joints)
    offsets = fit_rest_offsets(joints) if offsets is None else _check_offsets(offsets)
    directions = _bone_directions(joints)
    rest_frames = _rest_branch_frames(offsets)
    rotations = np.empty((len(joints), NUM_JOINTS, 3, 3))
    # The branch frames first: spine1 / spine2 / collars read spine3's frame for their twist.
    for joint in BRANCHES:
        frames = _branch_frames(directions, joint, f"joint {skeleton.JOINT_NAMES[joint]}")
        rotations[:, joint] = frames @ rest_frames[joint].T
    # Parents precede children in SMPL order, so one pass fills the tree.
    for joint in range(NUM_JOINTS):
        if joint in BRANCHES:
            continue
        if joint in LEAVES:
            rotations[:, joint] = rotations[:, PARENTS[joint]]
        else:
            rotations[:, joint] = _bone_rotation(joint, directions, offsets, rotations)
    return rotations


def inverse_kinematics(joints: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """Local joint rotations (T, 22, 3, 3), parent frame to joint frame; the root's is global.

    Forward kinematics with ``offsets`` (default :func:`fit_rest_offsets` of ``joints``) and
    the pelvis trajectory ``joints[:, 0]`` gives :func:`project_to_skeleton` of ``joints``.
    """
    world = global_rotations(joints, offsets)
    local = world.copy()
    parents = list(PARENTS[1:])
    local[:, 1:] = np.swapaxes(world[:, parents], -1, -2) @ world[:, 1:]
    return local


def forward_kinematics(root_positions: np.ndarray, local_rotations: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Joint positions (T, 22, 3) from the root trajectory, local rotations and rest offsets."""
    root_positions = np.asarray(root_positions, dtype=np.float64)
    local_rotations = np.asarray(local_rotations, dtype=np.float64)
    offsets = np.asarray(offsets, dtype=np.float64)
    num_frames = len(root_positions)
    if root_positions.shape != (num_frames, 3) or local_rotations.shape != (num_frames, NUM_JOINTS, 3, 3):
        raise InputError(
            f"expected root positions (T, 3) and local rotations (T, 22, 3, 3), got "
            f"{root_positions.shape} and {local_rotations.shape}"
        )
    if offsets.shape != (NUM_JOINTS, 3):
        raise InputError(f"rest offsets must have shape (22, 3), got {offsets.shape}")
    world = np.empty_like(local_rotations)
    positions = np.empty((num_frames, NUM_JOINTS, 3))
    world[:, 0] = local_rotations[:, 0]
    positions[:, 0] = root_positions
    for k in range(1, NUM_JOINTS):
        parent = PARENTS[k]
        world[:, k] = world[:, parent] @ local_rotations[:, k]
        positions[:, k] = positions[:, parent] + world[:, parent] @ offsets[k]
    return positions
