"""Transitions between body states: sit down, stand up, kneel, crouch, lie down, get up.

Each transition is a short list of keyframes (pelvis position, angle channels, toe targets
and heel pitch) between the resting stances of its two states, eased with splines. Every
transition is keyed once in the "down" direction, from standing; the way back up plays the
same keys in reverse, re-anchored at the other end. Planted feet are keyed with identical
toe positions, so they do not move; a foot that has to move steps with a lifted mid key.
After the transition the body rests in the new stance for the remaining frames.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from seqmotion.data.labels import BodyState
from seqmotion.skeleton import FPS
from seqmotion.synth.animation import easing, poses, rig
from seqmotion.synth.animation.poses import LEFT, RIGHT, Stance, arm, side_pose, spine_bend
from seqmotion.synth.animation.track import Cue, SegmentTrack

_ARMS = ((rig.L_COLLAR, rig.L_SHOULDER, rig.L_ELBOW), (rig.R_COLLAR, rig.R_SHOULDER, rig.R_ELBOW))


@dataclasses.dataclass(frozen=True)
class Keys:
    """Keyframes of a transition in the frame of its standing end (pelvis over the origin)."""

    times: np.ndarray  # (K,) 0..1
    root: np.ndarray  # (K, 3)
    angles: np.ndarray  # (K, 22, 3)
    toes: np.ndarray  # (K, 2, 3)
    foot_yaw: np.ndarray  # (K, 2)
    foot_pitch: np.ndarray  # (K, 2)
    seconds: float  # duration at normal tempo

    def reversed(self) -> Keys:
        return Keys(1.0 - self.times[::-1], self.root[::-1], self.angles[::-1], self.toes[::-1],
                    self.foot_yaw[::-1], self.foot_pitch[::-1], self.seconds)


def _with_arms(angles: np.ndarray, pose: np.ndarray) -> np.ndarray:
    out = np.array(angles, copy=True)
    for side in (LEFT, RIGHT):
        out[list(_ARMS[side])] = side_pose(pose, side)
    return out


def _bent(stance: Stance, pelvis_deg: float, trunk_deg: float, neck_deg: float = 0.0,
          arms: np.ndarray | None = None) -> np.ndarray:
    angles = np.array(stance.angles, copy=True)
    angles[rig.PELVIS, 0] += np.radians(pelvis_deg)
    angles[list(rig.SPINE)] += spine_bend(trunk_deg)
    angles[rig.NECK, 0] += np.radians(neck_deg)
    return angles if arms is None else _with_arms(angles, arms)


def _stack(*arrays: np.ndarray) -> np.ndarray:
    return np.stack([np.asarray(a, dtype=np.float64) for a in arrays])


KeyValues = Sequence[np.ndarray | tuple[float, ...]]


def _keys(times: tuple[float, ...], roots: KeyValues, angles: KeyValues, toes: KeyValues, foot_yaw: KeyValues,
          foot_pitch: KeyValues, seconds: float) -> Keys:
    return Keys(np.asarray(times, dtype=np.float64), _stack(*roots), _stack(*angles), _stack(*toes),
                _stack(*foot_yaw), _stack(*foot_pitch), seconds)


def _anchor(stand: Stance, other: Stance, planted: tuple[int, ...]) -> np.ndarray:
    """Pelvis floor point of ``other`` that leaves the ``planted`` feet of ``stand`` where they are."""
    shift = np.mean([stand.toes[f] - other.toes[f] for f in planted], axis=0)
    return np.array([shift[0], 0.0, shift[2]])


def _raised(floor_point: np.ndarray, height: float) -> np.ndarray:
    return floor_point + np.array([0.0, height, 0.0])


def _sit_keys(stand: Stance, seat: Stance) -> Keys:
    end = _anchor(stand, seat, (LEFT, RIGHT))
    forward = arm(30.0, 80.0, 0.0, 25.0)
    roots = ((0.0, stand.height, 0.0), (0.0, stand.height - 0.07, -0.05), (0.0, 0.68, 0.6 * end[2]),
             (0.0, seat.height + 0.03, end[2]), _raised(end, seat.height))
    angles = (stand.angles, _bent(stand, 14.0, 8.0), _bent(stand, 34.0, 12.0, -10.0, forward),
              _bent(seat, 14.0, 6.0), seat.angles)
    toes = [stand.toes] * 5
    return _keys((0.0, 0.22, 0.55, 0.82, 1.0), roots, angles, toes, [stand.foot_yaw] * 5,
                 [stand.foot_pitch] * 5, 2.2)


def _crouch_keys(stand: Stance, crouch: Stance) -> Keys:
    end = _anchor(stand, crouch, (LEFT, RIGHT))
    middle = 0.5 * (stand.height + crouch.height)
    roots = ((0.0, stand.height, 0.0), (0.0, middle, 0.5 * end[2]), _raised(end, crouch.height))
    angles = (stand.angles, _bent(stand, 22.0, 12.0, -10.0, arm(25.0, 70.0, 0.0, 35.0)), crouch.angles)
    return _keys((0.0, 0.5, 1.0), roots, angles, [stand.toes, stand.toes, crouch.toes + end],
                 [stand.foot_yaw, stand.foot_yaw, crouch.foot_yaw], [stand.foot_pitch] * 3, 1.4)


def _kneel_keys(stand: Stance, kneel: Stance) -> Keys:
    """Step the front foot forward, the other foot back, then lower that knee to the floor."""
    down = kneel.kneel_side
    front = 1 - down
    step = 0.3
    toes_front = np.array(stand.toes, copy=True)
    toes_front[front, 2] += step
    end = _anchor(stand, kneel, (front,)) + np.array([0.0, 0.0, step])
    final = kneel.toes + end
    toes_back = np.array(toes_front, copy=True)
    toes_back[down] = final[down] * np.array([1.0, 0.0, 1.0]) + np.array([0.0, rig.TOE_CLEARANCE, 0.0])
    lifted = 0.5 * (toes_front + toes_back)
    lifted[down, 1] += 0.08
    lifted_front = 0.5 * (stand.toes + toes_front)
    lifted_front[front, 1] += 0.07
    yaw_end = kneel.foot_yaw
    pitch_back = np.array(stand.foot_pitch, copy=True)
    pitch_back[down] = 0.5 * kneel.foot_pitch[down]
    lunge_height = 0.5 * (stand.height + kneel.height) + 0.05
    roots = ((0.0, stand.height, 0.0), (0.0, stand.height - 0.02, 0.45 * step), (0.0, stand.height - 0.04, step),
             (0.0, stand.height - 0.12, 0.5 * (step + end[2])), (0.0, lunge_height, end[2]),
             _raised(end, kneel.height))
    angles = (stand.angles, _bent(stand, 4.0, 2.0), _bent(stand, 6.0, 3.0), _bent(stand, 10.0, 6.0),
              _bent(kneel, 12.0, 6.0), kneel.angles)
    toes = (stand.toes, lifted_front, toes_front, lifted, toes_back, final)
    foot_yaw = (stand.foot_yaw, stand.foot_yaw, stand.foot_yaw, 0.5 * (stand.foot_yaw + yaw_end), yaw_end, yaw_end)
    foot_pitch = (stand.foot_pitch, stand.foot_pitch, stand.foot_pitch, stand.foot_pitch, pitch_back,
                  kneel.foot_pitch)
    return _keys((0.0, 0.14, 0.28, 0.45, 0.65, 1.0), roots, angles, toes, foot_yaw, foot_pitch, 2.6)


def _lie_keys(stand: Stance, lying: Stance) -> Keys:
    """Crouch, sit down on the floor behind the feet, then lie back while the legs slide out."""
    seat_back = 0.50  # pelvis behind the feet when sitting on the floor
    floor_seat = np.array([0.0, 0.13, -seat_back])
    end = floor_seat * np.array([1.0, 0.0, 1.0])
    reach_down = arm(35.0, 60.0, 0.0, 20.0)
    prop_back = arm(30.0, -60.0, 0.0, 10.0)
    crouched = (0.0, 0.55, -0.18)
    roots = ((0.0, stand.height, 0.0), crouched, (0.0, 0.30, -0.38), tuple(floor_seat),
             (0.0, 0.5 * (0.13 + lying.height), -seat_back), _raised(end, lying.height))
    sitting_up = _bent(stand, -20.0, 25.0, 0.0, prop_back)
    reclining = 0.5 * (sitting_up + lying.angles)
    reclining[rig.PELVIS, 0] = np.radians(-62.0)
    angles = (stand.angles, _bent(stand, 35.0, 15.0, -15.0, reach_down), _bent(stand, 10.0, 25.0, -5.0, prop_back),
              sitting_up, reclining, lying.angles)
    slid = lying.toes + end
    half = 0.5 * (stand.toes + slid)
    half[:, 1] = stand.toes[:, 1]
    toes = (stand.toes, stand.toes, stand.toes, stand.toes, half, slid)
    pitch = (stand.foot_pitch,) * 4 + (0.5 * lying.foot_pitch, lying.foot_pitch)
    foot_yaw = (stand.foot_yaw,) * 4 + (0.5 * (stand.foot_yaw + lying.foot_yaw), lying.foot_yaw)
    return _keys((0.0, 0.22, 0.4, 0.55, 0.78, 1.0), roots, angles, toes, foot_yaw, pitch, 3.4)


def _realize(cue: Cue, keys: Keys, origin: np.ndarray, end_state: BodyState, kneel_side: int) -> SegmentTrack:
    """Sample ``keys`` (shifted so that ``origin`` becomes the segment origin) into a track."""
    n = cue.frames
    start = float(min(cue.style.reaction_frames, 0.08 * n))
    duration = min(keys.seconds * FPS / cue.tempo, n - start - 2.0)
    times = start + duration * keys.times
    shift = np.asarray(origin) * np.array([1.0, 0.0, 1.0])
    root = easing.interpolate_keys(times, keys.root - shift, n, tension=0.2)
    angles = easing.interpolate_keys(times, keys.angles, n, tension=0.2)
    # Tension 1 stops at every key, so a foot keyed at the same spot twice stays planted.
    toes = easing.interpolate_keys(times, keys.toes - shift, n, tension=1.0)
    foot_yaw = easing.interpolate_keys(times, keys.foot_yaw, n, tension=1.0)
    foot_pitch = easing.interpolate_keys(times, keys.foot_pitch, n, tension=1.0)
    return SegmentTrack(angles, root, np.zeros(n), toes, foot_yaw, foot_pitch, end_state, kneel_side)


def _down(cue: Cue, keys: Keys, end_state: BodyState, kneel_side: int = LEFT) -> SegmentTrack:
    return _realize(cue, keys, np.zeros(3), end_state, kneel_side)


def _up(cue: Cue, keys: Keys) -> SegmentTrack:
    back = keys.reversed()
    return _realize(cue, back, back.root[0], BodyState.STANDING, LEFT)


def _standing(cue: Cue) -> Stance:
    return poses.stance(BodyState.STANDING, cue.style)


def perform_sit_down(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    return _down(cue, _sit_keys(cue.start, poses.stance(BodyState.SITTING, cue.style)), BodyState.SITTING)


def perform_crouch_down(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    return _down(cue, _crouch_keys(cue.start, poses.stance(BodyState.CROUCHING, cue.style)), BodyState.CROUCHING)


def perform_kneel_down(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    side = cue.side(int(rng.integers(0, 2)))
    kneel = poses.stance(BodyState.KNEELING, cue.style, side)
    return _down(cue, _kneel_keys(cue.start, kneel), BodyState.KNEELING, side)


def perform_lie_down(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    return _down(cue, _lie_keys(cue.start, poses.stance(BodyState.LYING, cue.style)), BodyState.LYING)


def perform_stand_up(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    stand = _standing(cue)
    state = cue.start.state
    if state is BodyState.SITTING:
        return _up(cue, _sit_keys(stand, cue.start))
    if state is BodyState.CROUCHING:
        return _up(cue, _crouch_keys(stand, cue.start))
    return _up(cue, _kneel_keys(stand, cue.start))


def perform_get_up_from_floor(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    return _up(cue, _lie_keys(_standing(cue), cue.start))


PERFORMERS = {
    "sit_down": perform_sit_down,
    "stand_up": perform_stand_up,
    "kneel_down": perform_kneel_down,
    "crouch_down": perform_crouch_down,
    "lie_down": perform_lie_down,
    "get_up_from_floor": perform_get_up_from_floor,
}

# Seconds a transition takes at normal tempo when it is performed as a prelude.
PRELUDE_SECONDS = {"sit_down": 2.3, "stand_up": 2.2, "kneel_down": 2.8, "crouch_down": 1.6, "lie_down": 3.4,
                   "get_up_from_floor": 3.0}
# The same before an action that travels ("stands up and walks forward"): someone about to set
# off rises quicker than someone who stays, leaning into the first step (corpus version 4 rose
# in 2.2 s there too, and left a 4 s "stands up and walks forward" 1.8 s to walk).
PRELUDE_BEFORE_TRAVEL_SECONDS = {"stand_up": 1.5}
