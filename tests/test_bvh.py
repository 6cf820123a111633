"""BVH export, checked by reading the files back with the independent ``pybvh`` reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybvh
import pytest
from pybvh.rotations import euler_to_rotmat
from scipy.spatial.transform import Rotation

from seqmotion import skeleton
from seqmotion.errors import InputError
from seqmotion.export import (
    FILE_JOINT_ORDER,
    fit_rest_offsets,
    forward_kinematics,
    global_rotations,
    inverse_kinematics,
    joints_to_bvh_motion,
    project_to_skeleton,
    save_bvh,
    tpose_offsets,
)
from seqmotion.rotations import euler_to_matrix, matrix_to_euler

GOLDEN_JOINTS = Path("/work/shared/reference/humanml3d/012314_new_joints.npy")
TOLERANCE_M = 1e-3  # the export's guarantee


def read_bvh(path: Path) -> pybvh.Bvh:
    return pybvh.read_bvh_file(path, world_up="+y")


def pybvh_joints(bvh: pybvh.Bvh) -> np.ndarray:
    """Forward kinematics by pybvh, as (T, 22, 3) in SMPL joint order."""
    positions = bvh.joint_positions()
    return positions[:, [bvh.joint_index[name] for name in skeleton.JOINT_NAMES]]


def max_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b, axis=-1).max())


def rotation_angles_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic angle between rotation matrices a and b (..., 3, 3), in degrees."""
    relative = np.swapaxes(a, -1, -2) @ b
    cos = (np.trace(relative, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def rest_pose(num_frames: int = 4) -> np.ndarray:
    """The T-pose, standing with the pelvis 0.9 m up and drifting forward."""
    offsets = tpose_offsets()
    joints = np.zeros((num_frames, skeleton.NUM_JOINTS, 3))
    for k in range(1, skeleton.NUM_JOINTS):
        joints[:, k] = joints[:, skeleton.PARENTS[k]] + offsets[k]
    return joints + np.array([0.0, 0.9, 0.0]) + np.linspace(0, 0.3, num_frames)[:, None, None] * [0, 0, 1]


# Peak angle (degrees) of the smooth random 3-DoF local rotation per joint.
AMPLITUDE_DEG = {0: 35, 1: 80, 2: 80, 3: 25, 6: 25, 9: 25, 7: 35, 8: 35, 12: 35, 13: 20, 14: 20, 16: 90, 17: 90}
KNEES, ELBOWS = (4, 5), (18, 19)
# Flexion axes in the T-pose: shin goes backwards, forearm forwards.
HINGE_AXES = {4: (1, 0, 0), 5: (1, 0, 0), 18: (0, -1, 0), 19: (0, 1, 0)}


def hinge_angles(rng: np.random.Generator, phase: np.ndarray) -> np.ndarray:
    """Flexion over time with straight stretches and slight hyperextension (-3 degrees)."""
    bend = np.clip(np.sin(2 * np.pi * rng.uniform(0.8, 1.6) * phase + rng.uniform(0, 2 * np.pi)), 0.0, None)
    return np.radians(110.0 * bend - 3.0)


def synthetic_motion(seed: int, num_frames: int = 80) -> tuple[np.ndarray, np.ndarray]:
    """Joints (T, 22, 3) and true global rotations by FK of random smooth local rotations.

    Large 3-DoF rotations at hips, shoulders, pelvis; knees and elbows are hinges that go
    straight for a while; the character turns 1.5 times around while moving.
    """
    rng = np.random.default_rng(seed)
    phase = np.linspace(0.0, 1.0, num_frames)[:, None]
    rotvecs = np.zeros((num_frames, skeleton.NUM_JOINTS, 3))
    for joint, amplitude in AMPLITUDE_DEG.items():
        frequency = rng.uniform(0.5, 1.5, size=3)
        offset = rng.uniform(0, 2 * np.pi, size=3)
        rotvecs[:, joint] = np.radians(amplitude) * np.sin(2 * np.pi * frequency * phase + offset)
    for joint in KNEES + ELBOWS:
        rotvecs[:, joint] = hinge_angles(rng, phase[:, 0])[:, None] * np.array(HINGE_AXES[joint])
    local = Rotation.from_rotvec(rotvecs.reshape(-1, 3)).as_matrix().reshape(num_frames, -1, 3, 3)
    heading = Rotation.from_euler("y", 3 * np.pi * phase).as_matrix()
    local[:, 0] = heading @ local[:, 0]
    root = np.stack((np.sin(2 * np.pi * phase[:, 0]), 0.9 + 0.1 * np.sin(6 * phase[:, 0]), 2 * phase[:, 0]), -1)
    offsets = tpose_offsets()
    joints = forward_kinematics(root, local, offsets)
    world = local.copy()
    for k in range(1, skeleton.NUM_JOINTS):
        world[:, k] = world[:, skeleton.PARENTS[k]] @ local[:, k]
    return joints, world


def bend_deg(joints: np.ndarray, a: int, b: int, c: int) -> np.ndarray:
    upper = joints[:, b] - joints[:, a]
    lower = joints[:, c] - joints[:, b]
    cos = (upper * lower).sum(-1) / np.linalg.norm(upper, axis=-1) / np.linalg.norm(lower, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


@pytest.fixture(scope="module")
def golden_joints() -> np.ndarray:
    return np.load(GOLDEN_JOINTS)


# --- rotation helpers the export relies on -------------------------------------------------


@pytest.mark.parametrize("order", ["ZXY", "XYZ", "ZYX", "YXZ"])
def test_euler_helpers_agree_with_pybvh_and_invert(order: str) -> None:
    rng = np.random.default_rng(7)
    angles = rng.uniform(-np.pi, np.pi, size=(500, 3))
    angles[:, 1] = rng.uniform(-np.pi / 2, np.pi / 2, size=500)
    angles[:20, 1] = np.pi / 2  # gimbal lock
    matrices = euler_to_matrix(angles, order)
    np.testing.assert_allclose(matrices, euler_to_rotmat(angles, order), atol=1e-12)
    np.testing.assert_allclose(euler_to_matrix(matrix_to_euler(matrices, order), order), matrices, atol=1e-9)


# --- round trips through pybvh -----------------------------------------------------------


def test_golden_sample_round_trips_through_pybvh(tmp_path: Path, golden_joints: np.ndarray) -> None:
    path = tmp_path / "golden.bvh"
    save_bvh(golden_joints, path)
    error = max_distance(pybvh_joints(read_bvh(path)), golden_joints)
    assert error < TOLERANCE_M
    assert error < 2e-5  # what the implementation achieves (float32 input, 6 decimals in the file)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_synthetic_motion_with_large_rotations_round_trips(tmp_path: Path, seed: int) -> None:
    joints, _ = synthetic_motion(seed)
    path = tmp_path / "synthetic.bvh"
    save_bvh(joints, path)
    assert max_distance(pybvh_joints(read_bvh(path)), joints) < 1e-5


def test_own_forward_kinematics_matches_pybvh(tmp_path: Path) -> None:
    joints, _ = synthetic_motion(3, num_frames=20)
    path = tmp_path / "own_fk.bvh"
    motion = save_bvh(joints, path)
    assert max_distance(motion.joint_positions(), pybvh_joints(read_bvh(path))) < 1e-5


def test_projection_of_mismatched_bone_lengths(tmp_path: Path, golden_joints: np.ndarray) -> None:
    rng = np.random.default_rng(4)
    # Rescale every bone by its own factor, as a network's output would be, then add jitter.
    bones = golden_joints[:, 1:] - golden_joints[:, list(skeleton.PARENTS[1:])]
    scaled = bones * rng.uniform(0.85, 1.15, size=(1, 21, 1)) + rng.normal(0, 0.004, size=bones.shape)
    joints = golden_joints.astype(np.float64).copy()
    for k in range(1, skeleton.NUM_JOINTS):
        joints[:, k] = joints[:, skeleton.PARENTS[k]] + scaled[:, k - 1]

    projected = project_to_skeleton(joints)
    lengths = np.linalg.norm(projected[:, 1:] - projected[:, list(skeleton.PARENTS[1:])], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(skeleton.BONE_LENGTHS[1:], lengths.shape), atol=1e-9)
    np.testing.assert_allclose(projected[:, 0], joints[:, 0])
    # Bones below the pelvis / spine3 branches keep their direction exactly.
    for k in range(1, skeleton.NUM_JOINTS):
        if skeleton.PARENTS[k] in (0, 9):
            continue
        before = scaled[:, k - 1] / np.linalg.norm(scaled[:, k - 1], axis=-1, keepdims=True)
        after = (projected[:, k] - projected[:, skeleton.PARENTS[k]]) / skeleton.BONE_LENGTHS[k]
        np.testing.assert_allclose(after, before, atol=1e-9)
    np.testing.assert_allclose(project_to_skeleton(projected), projected, atol=1e-9)

    path = tmp_path / "projected.bvh"
    save_bvh(joints, path)
    assert max_distance(pybvh_joints(read_bvh(path)), projected) < 1e-5
    assert max_distance(projected, joints) > 0.01  # the projection really moved the input


def test_projection_leaves_matching_skeletons_alone(golden_joints: np.ndarray) -> None:
    assert max_distance(project_to_skeleton(golden_joints), golden_joints) < 1e-5


# --- file layout as pybvh reads it --------------------------------------------------------


def test_hierarchy_names_frames_and_frame_time(tmp_path: Path) -> None:
    joints, _ = synthetic_motion(5, num_frames=30)
    path = tmp_path / "layout.bvh"
    save_bvh(joints, path, fps=30)
    bvh = read_bvh(path)
    assert bvh.joint_names == [skeleton.JOINT_NAMES[j] for j in FILE_JOINT_ORDER]
    assert sorted(bvh.joint_names) == sorted(skeleton.JOINT_NAMES)
    nodes = {node.name: node for node in bvh.nodes if not node.is_end_site()}
    for k, name in enumerate(skeleton.JOINT_NAMES):
        parent = nodes[name].parent
        assert (parent.name if parent is not None else None) == (
            skeleton.JOINT_NAMES[skeleton.PARENTS[k]] if k else None
        )
    assert bvh.root.name == "pelvis"
    np.testing.assert_array_equal(bvh.root.offset, [0.0, 0.0, 0.0])
    assert bvh.root.pos_channels == ["X", "Y", "Z"]
    assert set(bvh.euler_orders) == {"ZXY"}
    tips = bvh.joint_tips
    assert {name for name, tip in tips.items() if tip is not None} == {
        "head",
        "left_foot",
        "right_foot",
        "left_wrist",
        "right_wrist",
    }
    assert bvh.frame_count == 30
    assert bvh.frame_time == pytest.approx(1 / 30)
    # The root channels are the pelvis's world position, height included.
    np.testing.assert_allclose(bvh.root_pos, joints[:, 0], atol=1e-6)


def test_default_frame_time_is_twenty_fps(tmp_path: Path) -> None:
    path = tmp_path / "default.bvh"
    save_bvh(rest_pose(), path)
    assert "Frame Time: 0.05\n" in path.read_text()
    assert read_bvh(path).frame_time == pytest.approx(0.05)


def test_centimetres_scale_positions_by_100(tmp_path: Path) -> None:
    joints, _ = synthetic_motion(6, num_frames=25)
    metres, centimetres = tmp_path / "m.bvh", tmp_path / "cm.bvh"
    save_bvh(joints, metres, units="m")
    save_bvh(joints, centimetres, units="cm")
    in_m, in_cm = read_bvh(metres), read_bvh(centimetres)
    np.testing.assert_allclose(pybvh_joints(in_cm), 100.0 * pybvh_joints(in_m), atol=1e-3)
    np.testing.assert_allclose(pybvh_joints(in_cm), 100.0 * joints, atol=1e-3)
    np.testing.assert_allclose(in_cm.joint_angles, in_m.joint_angles, atol=1e-7)
    np.testing.assert_allclose(in_cm.rest_pose_positions(), 100.0 * in_m.rest_pose_positions(), atol=1e-4)


def test_rest_pose_input_gives_zero_rotations(tmp_path: Path) -> None:
    path = tmp_path / "rest.bvh"
    joints = rest_pose()
    save_bvh(joints, path)
    bvh = read_bvh(path)
    assert np.abs(bvh.joint_angles).max() < 1e-8
    np.testing.assert_allclose(bvh.root_pos, joints[:, 0], atol=1e-6)


def test_rest_skeleton_is_a_tpose_with_target_bone_lengths(tmp_path: Path, golden_joints: np.ndarray) -> None:
    for offsets in (tpose_offsets(), fit_rest_offsets(golden_joints)):
        np.testing.assert_allclose(np.linalg.norm(offsets, axis=-1), skeleton.BONE_LENGTHS, atol=1e-12)
    path = tmp_path / "tpose.bvh"
    save_bvh(golden_joints, path)
    bvh = read_bvh(path)
    rest = bvh.rest_pose_positions()
    at = {name: rest[bvh.node_index[name]] for name in skeleton.JOINT_NAMES}
    lengths = [
        np.linalg.norm(at[name] - at[skeleton.JOINT_NAMES[skeleton.PARENTS[k]]])
        for k, name in enumerate(skeleton.JOINT_NAMES)
        if k
    ]
    np.testing.assert_allclose(lengths, skeleton.BONE_LENGTHS[1:], atol=2e-6)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        # Arms horizontal and straight out to the side.
        arm = at[f"{side}_wrist"] - at[f"{side}_collar"]
        np.testing.assert_allclose(arm / np.linalg.norm(arm), [sign, 0.0, 0.0], atol=1e-6)
        # Legs straight down, feet forward.
        leg = at[f"{side}_ankle"] - at[f"{side}_hip"]
        np.testing.assert_allclose(leg / np.linalg.norm(leg), [0.0, -1.0, 0.0], atol=1e-6)
        foot = at[f"{side}_foot"] - at[f"{side}_ankle"]
        np.testing.assert_allclose(foot / np.linalg.norm(foot), [0.0, 0.0, 1.0], atol=1e-6)
        assert at[f"{side}_hip"][0] * sign > 0.05
    # Spine and head straight up (the neck's own direction is fitted, like the hips').
    for lower, upper in (("spine1", "spine3"), ("neck", "head")):
        bone = at[upper] - at[lower]
        np.testing.assert_allclose(bone / np.linalg.norm(bone), [0.0, 1.0, 0.0], atol=1e-6)


# --- orientations ------------------------------------------------------------------------


def test_orientations_match_the_truth_where_positions_determine_them() -> None:
    joints, truth = synthetic_motion(8, num_frames=120)
    recovered = global_rotations(joints)
    # Pelvis and spine3 are fixed by their children.
    # (1e-4 degrees: arccos near 1 only resolves about 1e-6 degrees.)
    assert rotation_angles_deg(recovered[:, [0, 9]], truth[:, [0, 9]]).max() < 1e-4
    # Bent hinges fix the whole limb: thigh, shin, upper arm, forearm.
    for (a, b, c), limb in (
        ((1, 4, 7), (1, 4)),
        ((2, 5, 8), (2, 5)),
        ((16, 18, 20), (16, 18)),
        ((17, 19, 21), (17, 19)),
    ):
        bent = bend_deg(joints, a, b, c) > 50.0
        assert bent.sum() > 10
        assert rotation_angles_deg(recovered[bent][:, list(limb)], truth[bent][:, list(limb)]).max() < 1e-4
    # Leaf joints keep their parent's orientation.
    for leaf in (10, 11, 15, 20, 21):
        np.testing.assert_allclose(recovered[:, leaf], recovered[:, skeleton.PARENTS[leaf]])


def test_legs_passing_through_straight_do_not_flip() -> None:
    # Knees go straight (even 3 degrees hyperextended) for half of each cycle while the hips
    # keep rotating; the foot then carries the leg's twist.
    joints, truth = synthetic_motion(9, num_frames=120)
    recovered = global_rotations(joints)
    legs = [1, 2, 4, 5]
    true_step = rotation_angles_deg(truth[:-1, legs], truth[1:, legs]).max()
    recovered_step = rotation_angles_deg(recovered[:-1, legs], recovered[1:, legs]).max()
    assert true_step < 25.0
    assert recovered_step < true_step + 20.0  # a flip would be a step of about 180 degrees


def test_straight_arm_swinging_keeps_its_twist() -> None:
    rng = np.random.default_rng(12)
    num_frames = 100
    phase = np.linspace(0.0, 1.0, num_frames)
    # Pure swings of the shoulders (axes across the arm, up to 90 degrees), elbows straight
    # but jittering 5 degrees in random directions: the elbow plane is pure noise.
    rotvecs = np.zeros((num_frames, skeleton.NUM_JOINTS, 3))
    rotvecs[:, 16] = np.radians(100.0) * np.stack((0 * phase, np.sin(4 * phase), np.sin(7 * phase + 1)), -1) / 1.5
    rotvecs[:, 17] = np.radians(100.0) * np.stack((0 * phase, np.cos(5 * phase), np.sin(3 * phase)), -1) / 1.5
    for elbow in ELBOWS:
        angle = rng.uniform(0, 2 * np.pi, num_frames)
        rotvecs[:, elbow] = np.radians(5.0) * np.stack((0 * phase, np.cos(angle), np.sin(angle)), -1)
    local = Rotation.from_rotvec(rotvecs.reshape(-1, 3)).as_matrix().reshape(num_frames, -1, 3, 3)
    joints = forward_kinematics(np.tile([0.0, 0.9, 0.0], (num_frames, 1)), local, tpose_offsets())
    recovered = global_rotations(joints)
    # With the collars and spine at rest, the shoulders' world rotation is their local one. The
    # twist may drift by a few degrees under the jitter, but never turns over.
    assert rotation_angles_deg(recovered[:, [16, 17]], local[:, [16, 17]]).max() < 8.0


def test_jitter_on_a_straight_leg_does_not_spin_the_thigh() -> None:
    rng = np.random.default_rng(10)
    num_frames = 100
    # Perfectly still T-pose except for the knees, whose shins wobble 4 degrees in random
    # directions: the hinge plane then points anywhere from frame to frame.
    joints = rest_pose(num_frames)
    for knee, ankle, foot in ((4, 7, 10), (5, 8, 11)):
        heading = rng.uniform(0, 2 * np.pi, num_frames)
        axes = np.stack((np.cos(heading), np.zeros(num_frames), np.sin(heading)), -1)
        tilt = Rotation.from_rotvec(np.radians(4.0) * axes).as_matrix()
        for joint in (ankle, foot):
            joints[:, joint] = joints[:, knee] + np.einsum("tij,tj->ti", tilt, joints[:, joint] - joints[:, knee])
    recovered = global_rotations(joints)
    thighs = recovered[:, [1, 2]]
    assert rotation_angles_deg(thighs, np.broadcast_to(np.eye(3), thighs.shape)).max() < 5.0


def test_euler_channels_are_continuous_while_turning_and_bending() -> None:
    joints, _ = synthetic_motion(11, num_frames=120)
    motion = joints_to_bvh_motion(joints)
    root_steps = np.abs(np.diff(motion.euler_degrees[:, 0], axis=0))
    assert root_steps.max() < 30.0
    # The character turns 1.5 times: the heading channel runs on past 360 degrees.
    assert np.ptp(motion.euler_degrees[:, 0]) > 360.0
    # Knees flex past 90 degrees about X, the middle ZXY axis, without the channels jumping.
    knees = motion.euler_degrees[:, list(KNEES)]
    assert 100.0 < np.abs(knees[..., 1]).max() < 120.0
    assert np.abs(np.diff(knees, axis=0)).max() < 20.0
    np.testing.assert_allclose(motion.local_rotations(), inverse_kinematics(joints), atol=1e-9)


# --- bad input ----------------------------------------------------------------------------


def nan_joints() -> np.ndarray:
    joints = rest_pose()
    joints[2, 5, 1] = np.nan
    return joints


def hips_together() -> np.ndarray:
    joints = rest_pose()
    joints[:, 2] = joints[:, 1]  # both hips in one place: no left-right line
    return joints


def collapsed_bone() -> np.ndarray:
    joints = rest_pose()
    joints[1, 18] = joints[1, 16]  # elbow on the shoulder
    return joints


@pytest.mark.parametrize(
    ("joints", "options"),
    [
        (np.zeros((10, 21, 3)), {}),
        (np.zeros((10, 22)), {}),
        (np.zeros((0, 22, 3)), {}),
        (nan_joints(), {}),
        (collapsed_bone(), {}),
        (hips_together(), {}),
        (rest_pose(), {"units": "mm"}),
        (rest_pose(), {"fps": 0}),
        (rest_pose(), {"fps": float("nan")}),
        (rest_pose(), {"fps": "20"}),
    ],
    ids=[
        "21-joints",
        "2-d",
        "no-frames",
        "nan",
        "zero-bone",
        "hips-together",
        "units",
        "fps-zero",
        "fps-nan",
        "fps-text",
    ],
)
def test_bad_input_raises_input_error_and_writes_nothing(tmp_path: Path, joints: np.ndarray, options: dict) -> None:
    path = tmp_path / "out" / "bad.bvh"
    with pytest.raises(InputError):
        save_bvh(joints, path, **options)
    assert not path.exists()
    assert not path.parent.exists() or not any(path.parent.iterdir())


def test_input_array_is_not_modified(golden_joints: np.ndarray, tmp_path: Path) -> None:
    before = golden_joints.copy()
    save_bvh(golden_joints, tmp_path / "x.bvh", units="cm")
    np.testing.assert_array_equal(golden_joints, before)
