"""Animation vocabulary of the built-in corpus: labels in, plausible continuous joints out."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from seqmotion import skeleton
from seqmotion.data.labels import (
    FAMILIES,
    FAMILY_BY_NAME,
    BodyState,
    Category,
    Direction,
    Reference,
    SegmentLabel,
    Side,
    Speed,
)
from seqmotion.errors import InputError
from seqmotion.evaluation.label_following import measure_segment
from seqmotion.synth.animation import PERFORMERS, SequenceMotion, Style, animate_sequence, ik, poses, rig, sample_style
from seqmotion.synth.animation.style import smooth_noise

STYLE = Style()
FEET = [*skeleton.LEFT_FOOT_JOINTS, *skeleton.RIGHT_FOOT_JOINTS]
J = skeleton.JOINT_INDEX


def label(family: str, state: BodyState = BodyState.STANDING, duration: int = 100, **fields) -> SegmentLabel:
    spec = FAMILY_BY_NAME[family]
    if spec.has_side and "side" not in fields:
        fields["side"] = Side.RIGHT
    end = spec.end_state if spec.category is Category.TRANSITION else fields.pop("performed", state)
    return SegmentLabel(family, duration, state, end, **fields)


def animate(*labels: SegmentLabel, style: Style = STYLE, seed: int = 0) -> SequenceMotion:
    return animate_sequence(list(labels), np.random.default_rng(seed), style)


def bone_error(joints: np.ndarray) -> float:
    lengths = np.linalg.norm(joints[:, 1:] - joints[:, list(skeleton.PARENTS[1:])], axis=-1)
    return float(np.abs(lengths - skeleton.BONE_LENGTHS[1:]).max())


def planted_slide(joints: np.ndarray) -> float:
    """Mean horizontal slide per frame of foot joints below 5 cm in both frames."""
    feet = joints[:, FEET]
    low = feet[..., 1] < 0.05
    planted = low[1:] & low[:-1]
    step = np.linalg.norm(np.diff(feet, axis=0)[..., [0, 2]], axis=-1)
    return float(step[planted].mean()) if planted.any() else 0.0


def flexion(joints: np.ndarray, upper: int, hinge: int, lower: int) -> np.ndarray:
    a = joints[:, hinge] - joints[:, upper]
    b = joints[:, lower] - joints[:, hinge]
    cosine = (a * b).sum(-1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))


def knee_sign(joints: np.ndarray, hip: int, knee: int, ankle: int) -> np.ndarray:
    """> 0 when the shin bends backwards about the pelvis' left-right axis (a real knee)."""
    lateral = joints[:, J["left_hip"]] - joints[:, J["right_hip"]]
    bend = np.cross(joints[:, knee] - joints[:, hip], joints[:, ankle] - joints[:, knee])
    return (bend * lateral).sum(-1)


def path_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=-1).sum())


def allowed_cases() -> list[tuple[str, BodyState]]:
    return [(f.name, s) for f in FAMILIES for s in sorted(f.states, key=lambda s: s.value)]


# --- every family, every state -------------------------------------------------------------


@pytest.mark.parametrize(("family", "state"), allowed_cases())
def test_every_family_animates_plausibly_in_each_allowed_state(family: str, state: BodyState) -> None:
    motion = animate(label(family, state, 90))
    joints = motion.joints
    assert joints.shape == (90, 22, 3) and joints.dtype == np.float64
    assert motion.boundaries == (0,) and motion.root_yaw.shape == (90,)
    assert np.isfinite(joints).all()
    assert bone_error(joints) < 1e-6
    assert joints[:, FEET, 1].min() > -0.01
    # Knees and elbows are one-way hinges within 0..150 degrees.
    for side in ("left", "right"):
        knee = flexion(joints, J[f"{side}_hip"], J[f"{side}_knee"], J[f"{side}_ankle"])
        elbow = flexion(joints, J[f"{side}_shoulder"], J[f"{side}_elbow"], J[f"{side}_wrist"])
        assert knee.max() <= 150.5 and elbow.max() <= 150.5
        bent = knee > 5.0
        assert np.all(knee_sign(joints, J[f"{side}_hip"], J[f"{side}_knee"], J[f"{side}_ankle"])[bent] > 0)


def test_every_family_has_a_performer() -> None:
    assert {f.name for f in FAMILIES} <= set(PERFORMERS)


# --- continuity, states and sides -----------------------------------------------------------


def chained_labels() -> list[SegmentLabel]:
    return [
        label("walk", duration=80, direction=Direction.FORWARD, distance_m=2.0),
        label("wave", duration=60, side=Side.LEFT),
        label("sit_down", duration=60),
        label("clap", BodyState.SITTING, duration=50, repetitions=3),
        label("jog", BodyState.SITTING, duration=120, direction=Direction.FORWARD, prelude="stand_up",
              performed=BodyState.STANDING),
        label("turn", duration=50, angle_deg=90.0, direction=Direction.RIGHT),
        label("kneel_down", duration=70, side=Side.LEFT),
        label("punch", BodyState.KNEELING, duration=60),
        label("stand_up", BodyState.KNEELING, duration=60),
        label("lie_down", duration=90),
        label("get_up_from_floor", BodyState.LYING, duration=90),
    ]


def test_segments_join_without_jumps() -> None:
    labels = chained_labels()
    motion = animate(*labels)
    durations = [lab.duration for lab in labels]
    assert len(motion.joints) == sum(durations)
    assert motion.boundaries == tuple(np.concatenate(([0], np.cumsum(durations)[:-1])).tolist())
    steps = np.linalg.norm(np.diff(motion.joints, axis=0), axis=-1).max(axis=1)
    heading_steps = np.abs(np.diff(motion.root_yaw))
    for b in motion.boundaries[1:]:
        around = slice(b - 2, b + 2)
        assert steps[around].max() < 0.08, f"joint jump at boundary {b}"
        assert heading_steps[around].max() < 0.05, f"heading jump at boundary {b}"
    assert bone_error(motion.joints) < 1e-6
    assert motion.joints[:, FEET, 1].min() > -0.01


def test_seated_and_standing_waves_differ_in_pelvis_height() -> None:
    standing = animate(label("wave", BodyState.STANDING)).joints[:, 0, 1]
    seated = animate(label("wave", BodyState.SITTING)).joints[:, 0, 1]
    assert np.median(standing) > 0.85
    assert 0.45 <= np.median(seated) <= 0.55
    assert np.median(standing) - np.median(seated) > 0.3


def test_standing_has_the_real_posture_feet_behind_the_pelvis_and_hands_in_front() -> None:
    # Version 6, from the Bandai clips' mean standing pose: the ankles 7 cm behind the pelvis,
    # the shoulders 5 cm behind it, the wrists 5 cm in front (body frame). Version 5 stood on
    # feet under the pelvis with the hands at the shoulders' depth.
    for seed in range(6):
        style = sample_style(np.random.default_rng(seed))
        first = animate(label("idle", duration=40), style=style).joints[0]
        right = first[J["left_hip"]] - first[J["right_hip"]]
        forward = np.cross(right / np.linalg.norm(right), [0.0, 1.0, 0.0])
        forward = -forward if forward @ (first[J["left_foot"]] - first[J["left_ankle"]]) < 0 else forward
        depth = {name: float((first[J[name]] - first[0]) @ forward) for name in
                 ("left_ankle", "right_ankle", "left_shoulder", "right_shoulder", "left_wrist", "right_wrist")}
        assert -0.1 < depth["left_ankle"] < -0.02 and -0.1 < depth["right_ankle"] < -0.02, depth
        assert depth["left_shoulder"] < -0.02 and depth["right_shoulder"] < -0.02, depth
        assert depth["left_wrist"] > depth["left_shoulder"] + 0.03, depth
        assert depth["right_wrist"] > depth["right_shoulder"] + 0.03, depth


def test_feet_resting_behind_the_pelvis_do_not_flatten_the_walk() -> None:
    # Steps land under the pelvis, not at the standing rest position behind it: stepping there,
    # the pelvis never rose over the supporting foot and the bob halved (version 6's draft).
    from seqmotion.evaluation.realism import gait_statistics

    walk = label("walk", duration=100, direction=Direction.FORWARD, distance_m=4.0, speed=Speed.NORMAL)
    bob = {}
    for back in (0.0, 0.08):
        style = dataclasses.replace(STYLE, feet_back_m=back)
        bob[back] = gait_statistics(animate(walk, style=style).joints)["bob_cm"]
    assert bob[0.08] > 0.85 * bob[0.0], bob


def test_seated_thighs_are_horizontal_and_feet_on_the_floor() -> None:
    joints = animate(label("idle", BodyState.SITTING)).joints
    hips, knees = joints[:, [1, 2], 1], joints[:, [4, 5], 1]
    assert np.abs(hips - knees).max() < 0.08
    assert joints[:, FEET, 1].min() < 0.02


def test_kneeling_puts_a_knee_on_the_floor() -> None:
    joints = animate(label("kneel_down", duration=100, side=Side.LEFT)).joints
    assert joints[-1, J["left_knee"], 1] < 0.07
    assert joints[-1, J["right_knee"], 1] > 0.3


def test_named_side_moves_more() -> None:
    for side, mover, other in ((Side.RIGHT, "right_wrist", "left_wrist"), (Side.LEFT, "left_wrist", "right_wrist")):
        joints = animate(label("wave", side=side)).joints
        assert path_length(joints[:, J[mover]]) > 4.0 * path_length(joints[:, J[other]])
        assert joints[:, J[mover], 1].max() > joints[:, J["head"], 1].max()
    kick = animate(label("kick", side=Side.LEFT)).joints
    assert kick[:, J["left_ankle"], 1].max() > kick[:, J["right_ankle"], 1].max() + 0.3


# --- parameters change the motion ------------------------------------------------------------


@pytest.mark.parametrize(("direction", "degrees"), [(Direction.LEFT, 90.0), (Direction.RIGHT, 90.0),
                                                   (Direction.LEFT, 180.0)])
def test_turn_changes_heading_by_the_angle(direction: Direction, degrees: float) -> None:
    motion = animate(label("turn", duration=70, angle_deg=degrees, direction=direction))
    change = np.degrees(motion.root_yaw[-1] - motion.root_yaw[0])
    expected = degrees if direction is Direction.LEFT else -degrees
    assert abs(change - expected) < 3.0
    # The body itself turned: shoulders across the new heading.
    across = motion.joints[-1, J["left_shoulder"]] - motion.joints[-1, J["right_shoulder"]]
    facing = np.array([np.sin(motion.root_yaw[-1]), 0.0, np.cos(motion.root_yaw[-1])])
    assert abs(np.dot(across / np.linalg.norm(across), facing)) < 0.2


def displacement_along_facing(motion: SequenceMotion) -> float:
    start_facing = np.array([np.sin(motion.root_yaw[0]), 0.0, np.cos(motion.root_yaw[0])])
    return float(np.dot(motion.joints[-1, 0] - motion.joints[0, 0], start_facing))


def test_walk_direction_and_distance() -> None:
    forward = animate(label("walk", duration=120, direction=Direction.FORWARD, distance_m=3.0))
    backward = animate(label("walk", duration=120, direction=Direction.BACKWARD, distance_m=2.0))
    assert displacement_along_facing(forward) == pytest.approx(3.0, abs=0.15)
    assert displacement_along_facing(backward) == pytest.approx(-2.0, abs=0.15)
    # Backward walking keeps facing the same way.
    assert abs(backward.root_yaw[-1] - backward.root_yaw[0]) < 0.05
    sideways = animate(label("walk_sideways", duration=100, direction=Direction.RIGHT, distance_m=1.5))
    assert sideways.joints[-1, 0, 0] - sideways.joints[0, 0, 0] == pytest.approx(-1.5, abs=0.15)


def test_walk_does_not_skate_and_keeps_feet_on_the_floor() -> None:
    for family in ("walk", "jog", "run", "walk_circle", "turn"):
        joints = animate(label(family, duration=150, direction=Direction.LEFT if family != "walk"
                               else Direction.FORWARD, angle_deg=180.0 if family == "turn" else None)).joints
        assert planted_slide(joints) < 0.01, family
        assert joints[:, FEET, 1].min() > -0.01
        grounded = joints[:, FEET, 1].min(axis=1) < 0.02
        assert grounded.mean() > (0.5 if family in ("jog", "run") else 0.95), family  # runs fly


def test_faster_walk_goes_further_in_the_same_time() -> None:
    slow = animate(label("walk", duration=150, speed=Speed.SLOW, direction=Direction.FORWARD))
    fast = animate(label("walk", duration=150, speed=Speed.FAST, direction=Direction.FORWARD))
    assert displacement_along_facing(fast) > 1.5 * displacement_along_facing(slow)


def airborne_phases(joints: np.ndarray) -> int:
    air = joints[:, FEET, 1].min(axis=1) > 0.05
    return int(np.count_nonzero(np.diff(air.astype(int)) == 1))


def test_more_repetitions_give_more_cycles() -> None:
    for family in ("jump_in_place", "hop"):
        few = animate(label(family, duration=150, repetitions=2)).joints
        many = animate(label(family, duration=150, repetitions=5)).joints
        assert airborne_phases(few) == 2 and airborne_phases(many) == 5, family
    claps = []
    for count in (2, 5):
        joints = animate(label("clap", duration=120, repetitions=count)).joints
        gap = np.linalg.norm(joints[:, J["left_wrist"]] - joints[:, J["right_wrist"]], axis=-1)
        touching = gap < 0.5 * (gap.max() + gap.min())
        claps.append(int(np.count_nonzero(np.diff(touching.astype(int)) == 1)))
    assert claps[1] > claps[0] >= 2


def test_amplitude_scales_the_range_of_motion() -> None:
    low = animate(label("squat", duration=80, repetitions=1, amplitude=0.6)).joints[:, 0, 1].min()
    high = animate(label("squat", duration=80, repetitions=1, amplitude=1.4)).joints[:, 0, 1].min()
    assert high < low - 0.1
    small = animate(label("raise_arms", amplitude=0.6)).joints[:, J["right_wrist"], 1].max()
    large = animate(label("raise_arms", amplitude=1.4)).joints[:, J["right_wrist"], 1].max()
    assert large > small + 0.2


def test_both_sides_move_both_arms() -> None:
    joints = animate(label("raise_arms", side=Side.BOTH)).joints
    head = joints[:, J["head"], 1].max()
    assert joints[:, J["left_wrist"], 1].max() > head and joints[:, J["right_wrist"], 1].max() > head


# --- transitions and preludes ---------------------------------------------------------------


def test_transitions_end_in_their_state() -> None:
    assert animate(label("stand_up", BodyState.SITTING)).joints[-1, 0, 1] > 0.85
    assert animate(label("stand_up", BodyState.CROUCHING)).joints[-1, 0, 1] > 0.85
    assert 0.45 <= animate(label("sit_down")).joints[-1, 0, 1] <= 0.55
    crouched = animate(label("crouch_down")).joints[-1]
    assert crouched[0, 1] < 0.6 and crouched[FEET, 1].min() < 0.02
    lying = animate(label("lie_down", duration=120)).joints[-1]
    assert 0.08 <= lying[0, 1] <= 0.2
    # Horizontal body: head and pelvis at about the same height, far apart along the floor.
    assert abs(lying[J["head"], 1] - lying[0, 1]) < 0.1
    assert np.linalg.norm((lying[J["head"]] - lying[0])[[0, 2]]) > 0.45
    up = animate(label("get_up_from_floor", BodyState.LYING, duration=120)).joints
    assert up[0, 0, 1] < 0.2 and up[-1, 0, 1] > 0.85


def test_prelude_is_performed_at_the_start_of_the_segment() -> None:
    seated = label("sit_down", duration=60)
    walk = label("walk", BodyState.SITTING, duration=150, prelude="stand_up", performed=BodyState.STANDING,
                 direction=Direction.FORWARD)
    motion = animate(seated, walk)
    own = motion.joints[60:]
    assert own[0, 0, 1] < 0.55  # still seated when the segment starts
    assert own[-1, 0, 1] > 0.85
    assert displacement_along_facing(SequenceMotion(own, (0,), motion.root_yaw[60:])) > 1.0


def test_walk_back_returns_to_where_the_walk_started() -> None:
    there = label("walk", duration=100, direction=Direction.FORWARD, distance_m=3.0)
    back = label("walk", duration=160, direction=Direction.BACKWARD, distance_m=3.0, reference=Reference.WALK_BACK)
    motion = animate(there, back)
    assert np.linalg.norm((motion.joints[-1, 0] - motion.joints[0, 0])[[0, 2]]) < 0.2
    step_left = label("walk_sideways", duration=100, direction=Direction.LEFT, distance_m=1.5)
    step_back = label("walk_sideways", duration=100, direction=Direction.RIGHT, distance_m=1.5,
                      reference=Reference.WALK_BACK)
    motion = animate(step_left, step_back)
    assert np.linalg.norm((motion.joints[-1, 0] - motion.joints[0, 0])[[0, 2]]) < 0.2


def test_keep_going_does_not_stop_at_the_boundary() -> None:
    walk = label("walk", duration=80, direction=Direction.FORWARD, distance_m=2.5)
    more = dataclasses.replace(walk, reference=Reference.KEEP_GOING)
    motion = animate(walk, more)
    speed = np.linalg.norm(np.diff(motion.joints[:, 0, [0, 2]], axis=0), axis=-1) * skeleton.FPS
    # Still walking through frame 80 (the pelvis slows over each stance, so over a whole step).
    assert np.convolve(speed[70:90], np.ones(6) / 6, mode="valid").min() > 0.6
    assert displacement_along_facing(motion) == pytest.approx(5.0, abs=0.25)
    stopped = animate(walk, dataclasses.replace(walk, reference=None))
    stop_speed = np.linalg.norm(np.diff(stopped.joints[:, 0, [0, 2]], axis=0), axis=-1) * skeleton.FPS
    assert stop_speed[75:85].min() < 0.1


def test_the_raised_arm_stays_up_while_the_walk_keeps_going() -> None:
    # "keeps his left arm raised while walking", then "keep going": version 3 raised the arm for
    # 1.2-2 s of the joined run, so the second segment walked with it down.
    walk = label("walk_and_raise_arm", duration=90, side=Side.LEFT, speed=Speed.NORMAL)
    motion = animate(walk, dataclasses.replace(walk, reference=Reference.KEEP_GOING))
    above = motion.joints[:, J["left_wrist"], 1] - motion.joints[:, J["left_shoulder"], 1]
    assert (above[30:170] > 0.0).all()  # from the end of the raise to the fall at the very end
    other = motion.joints[:, J["right_wrist"], 1] - motion.joints[:, J["right_shoulder"], 1]
    assert (other < 0.0).all()


def test_a_circle_and_its_keep_going_segment_each_walk_a_circle() -> None:
    # Performed as one run, version 4 walked one circle over both segments: a short piece turned
    # less than the label checker's 120 degrees.
    circle = label("walk_circle", duration=60, direction=Direction.LEFT)
    motion = animate(circle, dataclasses.replace(circle, duration=180, reference=Reference.KEEP_GOING))
    for start, end in ((0, 60), (60, 240)):
        turned = measure_segment(motion.joints[start:end]).peak_turn_deg
        assert turned >= 150.0, (start, turned)


def test_rising_to_walk_off_is_quicker_than_rising_to_stay() -> None:
    # "stands up and walks forward" in the 4 s users give it: a 2.2 s rise left 1.8 s to walk.
    sit = label("sit_down", duration=60)
    stay = label("stand_up", BodyState.SITTING, duration=80)
    go = label("walk", BodyState.SITTING, duration=80, performed=BodyState.STANDING, prelude="stand_up",
               direction=Direction.FORWARD, distance_m=2.0)

    def frames_to_stand(motion: SequenceMotion) -> int:
        height = motion.joints[60:, 0, 1]
        return int(np.argmax(height >= height.max() - 0.02))
    assert frames_to_stand(animate(sit, go)) <= frames_to_stand(animate(sit, stay)) - 10
    walked = animate(sit, go).joints
    assert np.linalg.norm((walked[-1, 0] - walked[60, 0])[[0, 2]]) >= 1.8


def test_labels_that_do_not_chain_are_rejected() -> None:
    with pytest.raises(InputError, match="starts sitting"):
        animate(label("wave"), label("wave", BodyState.SITTING))
    with pytest.raises(InputError, match="cannot be performed"):
        animate(SegmentLabel("walk", 60, BodyState.SITTING, BodyState.SITTING))
    with pytest.raises(InputError, match="ends"):
        animate(SegmentLabel("sit_down", 60, BodyState.STANDING, BodyState.STANDING))
    with pytest.raises(InputError):
        animate()


# --- determinism and style ------------------------------------------------------------------


def test_same_inputs_give_identical_motion_and_styles_differ() -> None:
    labels = chained_labels()[:5]
    first = animate(*labels, style=sample_style(np.random.default_rng(7)), seed=3)
    again = animate(*labels, style=sample_style(np.random.default_rng(7)), seed=3)
    np.testing.assert_array_equal(first.joints, again.joints)
    np.testing.assert_array_equal(first.root_yaw, again.root_yaw)
    other = animate(*labels, style=sample_style(np.random.default_rng(8)), seed=3)
    assert np.abs(other.joints - first.joints).max() > 0.05


def test_style_noise_is_smooth_and_small() -> None:
    style = sample_style(np.random.default_rng(1))
    noise = smooth_noise(style, 400)
    # Knots are unit normals 1.5 s apart, scaled by noise_deg (arms weigh 1.6).
    assert np.degrees(np.abs(noise).max()) < 4.0 * style.noise_deg * 1.6
    assert np.degrees(np.abs(np.diff(noise, axis=0)).max()) < 1.0
    np.testing.assert_array_equal(noise, smooth_noise(style, 400))
    assert not np.allclose(noise, smooth_noise(dataclasses.replace(style, noise_seed=style.noise_seed + 1), 400))


# --- rig and IK -----------------------------------------------------------------------------


def test_rig_rotations_are_proper_and_fk_keeps_bone_lengths() -> None:
    angles = np.random.default_rng(0).normal(0.0, 1.0, size=(50, 22, 3))
    local = rig.angles_to_matrices(angles)
    np.testing.assert_allclose(local @ np.swapaxes(local, -1, -2), np.broadcast_to(np.eye(3), local.shape),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(local), 1.0, atol=1e-12)
    positions, _ = rig.forward_kinematics(local, local[:, 0], np.zeros((50, 3)))
    assert bone_error(positions) < 1e-12
    mirrored = rig.mirror_angles(rig.mirror_angles(angles))
    np.testing.assert_array_equal(mirrored, angles)


def test_leg_ik_reaches_reachable_toe_targets() -> None:
    n = 6
    rng = np.random.default_rng(0)
    pelvis_rot = rig.yaw_matrices(rng.uniform(-np.pi, np.pi, n))
    pelvis_pos = np.column_stack((np.zeros(n), np.full(n, 0.85), np.zeros(n)))
    stance = poses.stance(BodyState.STANDING, STYLE)
    toes = np.einsum("nij,fj->nfi", pelvis_rot, stance.toes) + (pelvis_pos * np.array([1, 0, 1]))[:, None]
    toes[:, :, 1] += rng.uniform(0.0, 0.3, (n, 2))
    yaw = np.arctan2(pelvis_rot[:, 0, 2], pelvis_rot[:, 0, 0])[:, None] + stance.foot_yaw
    pitch = rng.uniform(0.0, 0.5, (n, 2))
    legs = ik.solve_legs(pelvis_rot, pelvis_pos, toes, yaw, pitch)
    local = np.broadcast_to(np.eye(3), (n, 22, 3, 3)).copy()
    for joint, rotation in legs.items():
        local[:, joint] = rotation
    positions, rotations = rig.forward_kinematics(local, pelvis_rot, pelvis_pos)
    np.testing.assert_allclose(positions[:, list(rig.TOES)], toes, atol=1e-6)
    # The knee is a hinge about the thigh's x-axis.
    for hip, knee in zip(rig.HIPS, rig.KNEES, strict=True):
        np.testing.assert_allclose(np.abs(local[:, knee, 0, 0]), 1.0, atol=1e-9)
        assert np.all(local[:, knee, 2, 1] >= 0.0)  # flexion angle in [0, pi]
        assert np.all(np.isfinite(rotations[:, hip]))


def test_arm_ik_puts_the_wrist_on_the_target() -> None:
    target = np.array([0.15, -0.05, 0.35])
    pose = poses.arm_to(tuple(target))
    angles = np.zeros((1, 22, 3))
    angles[0, [rig.L_COLLAR, rig.L_SHOULDER, rig.L_ELBOW]] = pose
    local = rig.angles_to_matrices(angles)
    positions, _ = rig.forward_kinematics(local, np.eye(3)[None], np.zeros((1, 3)))
    np.testing.assert_allclose(positions[0, rig.L_WRIST] - positions[0, rig.SPINE3], target, atol=1e-9)


def test_features_of_a_sequence_are_finite() -> None:
    from seqmotion import representation

    motion = animate(*chained_labels()[:6])
    features = representation.joints_to_features(motion.joints)
    assert features.shape == (len(motion.joints) - 1, 263)
    assert np.isfinite(features).all()
