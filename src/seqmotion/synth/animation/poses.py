"""The pose library: resting stances of every body state and named arm poses.

A :class:`Stance` is where a body state puts the pelvis and the feet (in the heading frame
of the pelvis' floor point: +X left, +Y up, +Z forward) plus the angle channels of the trunk,
head and arms. Legs are never keyed as angles: every performer gives toe targets and the leg
IK bends the knees, so feet stay exactly where they are planted.

Arm poses are ``(3, 3)`` arrays of channels for the collar, shoulder and elbow of the *left*
arm; :func:`put_arm` mirrors them onto the right arm when asked.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from seqmotion.data.labels import BodyState
from seqmotion.synth.animation import ik, rig
from seqmotion.synth.animation.style import Style

LEFT, RIGHT = 0, 1
_ARM_JOINTS = ((rig.L_COLLAR, rig.L_SHOULDER, rig.L_ELBOW), (rig.R_COLLAR, rig.R_SHOULDER, rig.R_ELBOW))
_MIRROR = np.array([1.0, -1.0, -1.0])  # on angle channels
_MIRROR_POINT = np.array([-1.0, 1.0, 1.0])  # on positions

SEAT_HEIGHT = 0.50  # pelvis height on the (invisible) chair
SEAT_FOOT_FORWARD = 0.40  # ankles in front of the pelvis when seated
KNEEL_FOOT_FORWARD = 0.42  # front ankle in front of the pelvis when kneeling
KNEE_ON_FLOOR = 0.055  # knee-joint height of a knee resting on the floor
CROUCH_HEIGHT = 0.47
CROUCH_FOOT_FORWARD = 0.13


def radians(*values: float) -> np.ndarray:
    return np.radians(np.asarray(values, dtype=np.float64))


def arm(elevation: float, plane: float = 0.0, twist: float = 0.0, elbow: float = 10.0,
        shrug: float = 0.0, protract: float = 0.0) -> np.ndarray:
    """Left-arm pose from anatomical angles in degrees.

    ``elevation`` 0 hangs the arm, 90 holds it horizontal, 180 straight up; ``plane`` 0 is
    out to the side, 90 in front, -90 behind, above 90 across the body. ``twist`` > 0
    rotates the upper arm outwards (a bent forearm then points up when the arm is raised
    sideways). ``shrug`` lifts the shoulder, ``protract`` brings it forward.
    """
    theta, phi = np.radians(elevation), np.radians(plane)
    pose = np.zeros((3, 3))
    pose[0] = (0.0, -np.radians(protract), np.radians(shrug))
    pose[1] = (-theta * np.sin(phi), np.radians(twist), theta * np.cos(phi))
    pose[2] = (-np.radians(elbow), 0.0, 0.0)
    return pose


def arm_to(target: tuple[float, float, float], elbow_hint: tuple[float, float, float] = (0.3, -1.0, -0.2),
           shrug: float = 0.0) -> np.ndarray:
    """Left-arm pose that puts the wrist on ``target`` (chest frame, metres)."""
    pose = np.zeros((3, 3))
    pose[0] = (0.0, 0.0, np.radians(shrug))
    shoulder, elbow = ik.solve_arm(LEFT, np.asarray(target, dtype=np.float64),
                                   np.asarray(elbow_hint, dtype=np.float64), pose[0])
    pose[1], pose[2] = shoulder, elbow
    return pose


def side_pose(pose: np.ndarray, side: int) -> np.ndarray:
    """``pose`` (..., 3, 3) of the left arm expressed for ``side``."""
    return pose if side == LEFT else pose * _MIRROR


def put_arm(angles: np.ndarray, side: int, pose: np.ndarray, weight: np.ndarray | float = 1.0) -> np.ndarray:
    """Copy of ``angles (n, 22, 3)`` with arm ``side`` moved towards ``pose`` ((n,) 3, 3) by ``weight``."""
    out = np.array(angles, copy=True)
    joints = list(_ARM_JOINTS[side])
    weight = np.asarray(weight, dtype=np.float64)
    if weight.ndim == 1:
        weight = weight[:, None, None]
    out[:, joints] = out[:, joints] + weight * (side_pose(pose, side) - out[:, joints])
    return out


def arm_of(angles: np.ndarray, side: int) -> np.ndarray:
    """The ``(n, 3, 3)`` arm channels of ``side`` in ``angles``, expressed as a left-arm pose."""
    return side_pose(angles[:, list(_ARM_JOINTS[side])], side)


def hanging_arm(style: Style, state: BodyState = BodyState.STANDING) -> np.ndarray:
    # Real arms hang a little out and forward: the elbows 6 cm outside the shoulder and the
    # hands 4 cm in front of version 5's, which hung its arms straight down at the side (6 degrees).
    return arm(13.0, 25.0, 0.0, style.elbow_rest_deg)


def spine_bend(forward_deg: float, side_deg: float = 0.0, twist_deg: float = 0.0) -> np.ndarray:
    """Channels ``(3, 3)`` of spine1..3 for a whole-trunk bend, shared out along the spine."""
    share = np.array([0.3, 0.35, 0.35])[:, None]
    return share * radians(forward_deg, twist_deg, side_deg)


@dataclasses.dataclass(frozen=True)
class Stance:
    """Resting configuration of a body state (see module docstring)."""

    state: BodyState
    angles: np.ndarray  # (22, 3) channels; leg joints unused
    height: float  # pelvis height above the floor
    toes: np.ndarray  # (2, 3) toe targets (left, right) relative to the pelvis' floor point
    foot_yaw: np.ndarray  # (2,) relative to the heading
    foot_pitch: np.ndarray  # (2,) > 0 lifts the heel
    kneel_side: int | None = None  # which knee rests on the floor when kneeling


def _toes_for_ankles(ankles: np.ndarray, foot_yaw: np.ndarray, foot_pitch: np.ndarray) -> np.ndarray:
    feet = ik.foot_rotations(foot_yaw, foot_pitch)
    return ankles + (feet @ rig.FOOT_OFFSETS[:, :, None])[..., 0]


def _upright_angles(style: Style) -> np.ndarray:
    angles = np.zeros((rig.NUM_JOINTS, 3))
    angles[list(rig.SPINE)] = spine_bend(style.lean_deg)
    angles[rig.NECK] = radians(style.head_pitch_deg - 0.5 * style.lean_deg, 0.0, 0.0)
    hang = hanging_arm(style)
    for side in (LEFT, RIGHT):
        angles[list(_ARM_JOINTS[side])] = side_pose(hang, side)
    return angles


def standing_height(style: Style) -> float:
    """Pelvis height of the upright stance: the shorter leg has ``knee_bend_deg`` of flexion."""
    bend = np.radians(style.knee_bend_deg)
    leg = np.sqrt(rig.THIGH**2 + rig.SHIN**2 + 2.0 * rig.THIGH * rig.SHIN * np.cos(bend))
    lateral = style.stance_width - np.abs(rig.HIP_OFFSETS[:, 0])
    vertical = np.sqrt(leg**2 - lateral**2 - style.feet_back_m**2)
    return float(np.min(rig.ANKLE_CLEARANCE + vertical - rig.HIP_OFFSETS[:, 1]))


def _standing(style: Style) -> Stance:
    yaw = radians(style.toe_out_deg, -style.toe_out_deg)
    pitch = np.zeros(2)
    ankles = np.array([[style.stance_width, rig.ANKLE_CLEARANCE, -style.feet_back_m],
                       [-style.stance_width, rig.ANKLE_CLEARANCE, -style.feet_back_m]])
    return Stance(BodyState.STANDING, _upright_angles(style), standing_height(style),
                  _toes_for_ankles(ankles, yaw, pitch), yaw, pitch)


def _chest_transform(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and position of the chest (spine3) in the pelvis frame for one pose."""
    rotation = rig.angles_to_matrices(angles[rig.PELVIS])
    position = np.zeros(3)
    for joint in rig.SPINE:
        position = position + rotation @ rig.BIND_OFFSETS[joint]
        rotation = rotation @ rig.angles_to_matrices(angles[joint])
    return rotation, position


def to_chest(angles: np.ndarray, point_in_pelvis_frame: np.ndarray) -> np.ndarray:
    """A point given in the pelvis' heading frame (pelvis at the origin) seen from the chest."""
    rotation, position = _chest_transform(angles)
    return rotation.T @ (np.asarray(point_in_pelvis_frame) - position)


def _sitting(style: Style) -> Stance:
    angles = _upright_angles(style)
    angles[rig.PELVIS] = radians(-8.0, 0.0, 0.0)  # sit back on the pelvis
    angles[list(rig.SPINE)] = spine_bend(8.0 + 0.5 * style.lean_deg)
    # Same feet as standing, so sitting down and standing up never slide a foot.
    width = style.stance_width
    for side, sign in ((LEFT, 1.0), (RIGHT, -1.0)):
        # Hands rest on the middle of the thighs.
        thigh_point = np.array([sign * (width + 0.02), 0.0, 0.27])
        target = to_chest(angles, thigh_point)
        angles[list(_ARM_JOINTS[side])] = side_pose(
            arm_to(tuple(target * (_MIRROR_POINT if side == RIGHT else 1.0)), (0.4, -0.6, -0.6)), side)
    yaw = radians(style.toe_out_deg, -style.toe_out_deg)
    pitch = np.zeros(2)
    ankles = np.array([[width, rig.ANKLE_CLEARANCE, SEAT_FOOT_FORWARD],
                       [-width, rig.ANKLE_CLEARANCE, SEAT_FOOT_FORWARD]])
    return Stance(BodyState.SITTING, angles, SEAT_HEIGHT, _toes_for_ankles(ankles, yaw, pitch), yaw, pitch)


def _kneeling(style: Style, kneel_side: int) -> Stance:
    angles = _upright_angles(style)
    front = 1 - kneel_side
    hip = rig.HIP_OFFSETS[kneel_side]
    height = KNEE_ON_FLOOR + rig.THIGH[kneel_side] - hip[1]
    ankles = np.zeros((2, 3))
    sign = (1.0, -1.0)
    ankles[front] = (sign[front] * style.stance_width, rig.ANKLE_CLEARANCE, KNEEL_FOOT_FORWARD)
    # Rear shin runs back from the knee, rising to the ankle; the toes are tucked under.
    rise = 0.095
    back = np.sqrt(rig.SHIN[kneel_side] ** 2 - rise**2)
    ankles[kneel_side] = (hip[0], KNEE_ON_FLOOR + rise, -back)
    drop = (ankles[kneel_side, 1] - rig.TOE_CLEARANCE) / rig.BONE_LENGTHS_FOOT[kneel_side]
    bind = np.arcsin((rig.ANKLE_CLEARANCE - rig.TOE_CLEARANCE) / rig.BONE_LENGTHS_FOOT[kneel_side])
    pitch = np.zeros(2)
    pitch[kneel_side] = np.arcsin(np.clip(drop, -1.0, 1.0)) - bind
    yaw = np.zeros(2)
    yaw[front] = np.radians(sign[front] * style.toe_out_deg)
    return Stance(BodyState.KNEELING, angles, float(height), _toes_for_ankles(ankles, yaw, pitch), yaw, pitch,
                  kneel_side)


def _crouching(style: Style) -> Stance:
    angles = _upright_angles(style)
    angles[rig.PELVIS] = radians(28.0, 0.0, 0.0)
    angles[list(rig.SPINE)] = spine_bend(18.0)
    angles[rig.NECK] = radians(-25.0, 0.0, 0.0)
    width = style.stance_width
    for side, sign in ((LEFT, 1.0), (RIGHT, -1.0)):
        # Forearms rest on the knees, hands hanging in front of them.
        target = to_chest(angles, np.array([sign * 0.16, -0.05, 0.30]))
        angles[list(_ARM_JOINTS[side])] = side_pose(
            arm_to(tuple(target * (_MIRROR_POINT if side == RIGHT else 1.0)), (0.5, -0.3, -0.8)), side)
    yaw = radians(style.toe_out_deg, -style.toe_out_deg)
    pitch = np.zeros(2)
    ankles = np.array([[width, rig.ANKLE_CLEARANCE, CROUCH_FOOT_FORWARD],
                       [-width, rig.ANKLE_CLEARANCE, CROUCH_FOOT_FORWARD]])
    return Stance(BodyState.CROUCHING, angles, CROUCH_HEIGHT, _toes_for_ankles(ankles, yaw, pitch), yaw, pitch)


LYING_FOOT_PITCH = np.radians(-70.0)  # feet relax with the toes pointing up and forward


def _flat_back() -> np.ndarray:
    """Local pitches (pelvis, spine1..3, neck) that lay every trunk bone horizontal, head towards -Z."""
    # Angle of each bone from +Y towards +Z in the bind pose; a bone lies flat towards -Z at -90.
    bone_angle = np.degrees(np.arctan2(rig.BIND_DIRECTIONS[:, 2], rig.BIND_DIRECTIONS[:, 1]))
    chain = (rig.SPINE1, rig.SPINE2, rig.SPINE3, rig.NECK, rig.HEAD)
    global_pitch = -90.0 - bone_angle[list(chain)]
    return np.diff(np.concatenate(([0.0], global_pitch)))


def lying_angles(style: Style) -> np.ndarray:
    """Channels of the lying stance: on the back, legs towards +Z, head towards -Z."""
    angles = np.zeros((rig.NUM_JOINTS, 3))
    pitches = np.radians(_flat_back())
    for joint, pitch in zip((rig.PELVIS, *rig.SPINE, rig.NECK), pitches, strict=True):
        angles[joint, 0] = pitch
    angles[rig.NECK, 0] += np.radians(0.5 * style.head_pitch_deg)
    # Arms lie along the body: from the chest frame, "towards the feet" is behind and down.
    chest_pitch = np.degrees(pitches[:4].sum())
    along = -90.0 - chest_pitch
    for side in (LEFT, RIGHT):
        angles[list(_ARM_JOINTS[side])] = side_pose(arm(along, -90.0, 0.0, style.elbow_rest_deg), side)
        angles[_ARM_JOINTS[side][1], 2] += np.radians(10.0) * (1.0 if side == LEFT else -1.0)
    return angles


def _lying(style: Style) -> Stance:
    angles = lying_angles(style)
    height = upper_body_floor_height(angles)
    width = style.stance_width + 0.02
    yaw = radians(0.5 * style.toe_out_deg, -0.5 * style.toe_out_deg)
    pitch = np.full(2, LYING_FOOT_PITCH)
    hips = rig.angles_to_matrices(angles[rig.PELVIS]) @ rig.HIP_OFFSETS.T
    reach = 0.985 * (rig.THIGH + rig.SHIN)
    ankles = np.stack([np.array([s * width, rig.ANKLE_CLEARANCE + 0.01, hips[2, i] + reach[i]])
                       for i, s in enumerate((1.0, -1.0))])
    return Stance(BodyState.LYING, angles, height, _toes_for_ankles(ankles, yaw, pitch), yaw, pitch)


_UPPER = np.array([j for j in range(rig.NUM_JOINTS) if j not in rig.LEG_JOINTS + rig.TOES])


def upper_body_floor_height(angles: np.ndarray) -> float:
    """Pelvis height that rests the trunk, head and arms of a one-frame pose on the floor."""
    local = rig.angles_to_matrices(rig.clamp_hinges(angles))[None]
    positions, _ = rig.forward_kinematics(local, local[:, rig.PELVIS], np.zeros((1, 3)))
    relative = positions[0, _UPPER, 1]
    return float(np.max(rig.CLEARANCE[_UPPER] - relative))


@functools.lru_cache(maxsize=4096)
def stance(state: BodyState, style: Style, kneel_side: int = LEFT) -> Stance:
    """The resting stance of ``state`` for ``style`` (``kneel_side``: knee on the floor).

    Stances are cached and shared, so their arrays are read-only.
    """
    builders = {
        BodyState.STANDING: lambda: _standing(style),
        BodyState.SITTING: lambda: _sitting(style),
        BodyState.KNEELING: lambda: _kneeling(style, kneel_side),
        BodyState.CROUCHING: lambda: _crouching(style),
        BodyState.LYING: lambda: _lying(style),
    }
    built = builders[state]()
    for array in (built.angles, built.toes, built.foot_yaw, built.foot_pitch):
        array.setflags(write=False)
    return built
