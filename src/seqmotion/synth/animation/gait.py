"""Locomotion: a footstep engine driven by a root path, and the locomotion performers.

The engine works in three passes, all vectorised over frames:

1. a **root path** gives the pelvis' floor point and heading per frame (a straight line, an
   arc, an S, a turn on the spot), with eased start and stop;
2. **footsteps** are scheduled evenly over the active part of the segment, feet
   alternating. A step lands where its foot's rest position (the stance's toe placement
   under the moving pelvis) will be part-way (``Gait.plant_at``) through the stance that
   follows, so the body passes over a planted foot. A planted toe never moves: the heel rises about it before
   the foot lifts (toe-off), the swing follows an eased arc, and the last two steps bring
   the feet back side by side;
3. the **pelvis height** follows the legs: it is the gait's nominal height, lowered where a
   planted foot would otherwise be out of reach, then low-passed. That gives the vertical
   bob of walking for free; runs add a lift during the flight phase.

The upper body swings its arms against the legs (driven by which foot leads), twists the
pelvis a little with each step and leans into the gait.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from scipy.ndimage import minimum_filter1d

from seqmotion.data.labels import BodyState, Direction, Reference
from seqmotion.skeleton import FPS
from seqmotion.synth.animation import easing, ik, poses, rig
from seqmotion.synth.animation.track import Cue, SegmentTrack, concatenate, feet_at, rotate_xz


@dataclasses.dataclass(frozen=True)
class Gait:
    """Parameters of one way of moving on foot (speeds at normal tempo)."""

    speed: float  # forward speed, m/s
    cadence: float  # steps per second
    swing: float  # swing time / step interval (> 1 has a flight phase)
    lift: float  # toe clearance at mid-swing, m
    knee_lift: float = 0.0  # extra ankle rise at mid-swing, m (marching, skipping)
    drop: float = 0.02  # pelvis lowered while moving, m
    heel_off_deg: float = 28.0  # heel lift at toe-off
    heel_up_deg: float = 0.0  # heel held up all along (tiptoe)
    bounce: float = 0.0  # pelvis rise during flight, m
    arm_swing_deg: float = 18.0
    elbow_deg: float = 18.0
    lean_deg: float = 2.0
    max_step: float = 0.85  # longest step, m
    plant_at: float = 0.5  # a step lands at the rest position this far into the stance it starts
    surge: float = 0.0  # pelvis speed modulation within a step (0.3: +-30% around the mean)
    sway: float = 0.0  # sideways pelvis shift towards the supporting foot, m
    # Low-pass (frames) on the foot curves; fast feet keep it short, or they slide while low.
    foot_smoothing: float = 0.8


GAITS: dict[str, Gait] = {
    "walk": Gait(speed=1.15, cadence=1.95, swing=0.8, lift=0.075, heel_off_deg=50.0, plant_at=0.4, surge=0.3,
                 sway=0.04, foot_smoothing=1.4),
    "backward": Gait(speed=0.75, cadence=1.7, swing=0.8, lift=0.05, heel_off_deg=10.0, arm_swing_deg=10.0,
                     lean_deg=-1.0, max_step=0.5, surge=0.25, sway=0.02),
    "sideways": Gait(speed=0.6, cadence=1.6, swing=0.8, lift=0.05, heel_off_deg=5.0, arm_swing_deg=3.0,
                     max_step=0.45),
    "turn": Gait(speed=0.0, cadence=1.7, swing=0.8, lift=0.04, heel_off_deg=5.0, arm_swing_deg=4.0),
    "jog": Gait(speed=2.3, cadence=2.6, swing=1.25, lift=0.1, drop=0.05, heel_off_deg=25.0, bounce=0.03,
                arm_swing_deg=30.0, elbow_deg=80.0, lean_deg=7.0, max_step=1.1, plant_at=0.4, surge=0.12, sway=0.015),
    "run": Gait(speed=3.4, cadence=2.9, swing=1.4, lift=0.16, drop=0.06, heel_off_deg=30.0, bounce=0.05,
                arm_swing_deg=42.0, elbow_deg=90.0, lean_deg=11.0, max_step=1.5, plant_at=0.4, surge=0.1, sway=0.012),
    "tiptoe": Gait(speed=0.6, cadence=2.0, swing=0.7, lift=0.04, drop=0.0, heel_off_deg=0.0, heel_up_deg=38.0,
                   arm_swing_deg=6.0, elbow_deg=45.0, lean_deg=4.0, max_step=0.4, surge=0.2, sway=0.015),
    "march": Gait(speed=0.0, cadence=1.8, swing=0.85, lift=0.06, knee_lift=0.26, drop=0.0, heel_off_deg=10.0,
                  arm_swing_deg=38.0, elbow_deg=85.0, lean_deg=-2.0, sway=0.03),
    "skip": Gait(speed=1.7, cadence=2.4, swing=1.2, lift=0.12, knee_lift=0.14, drop=0.03, bounce=0.08,
                 arm_swing_deg=45.0, elbow_deg=70.0, lean_deg=3.0, max_step=0.8, surge=0.15, sway=0.015),
}

Heading = Callable[[np.ndarray], np.ndarray]  # travel direction (rad) after s metres
_LEG_EXTENSION = 0.996  # planted legs keep ~10 degrees of knee flexion at most extension


@dataclasses.dataclass(frozen=True)
class Path:
    """Pelvis floor point ``(n, 2)`` (x, z), heading ``(n,)`` and activity ``(n,)`` (0 still .. 1 moving)."""

    xz: np.ndarray
    yaw: np.ndarray
    activity: np.ndarray


def _progress(n: int, start: float, end: float, rise: float) -> tuple[np.ndarray, np.ndarray]:
    """Distance fraction covered per frame for a trapezoid speed profile with eased corners."""
    rise = min(rise, 0.45 * max(end - start, 1.0))
    speed = easing.envelope(n, start, end, rise)
    covered = np.concatenate(([0.0], np.cumsum(speed[:-1])))
    return covered / max(covered[-1], 1e-9), speed


def path_from_heading(progress: np.ndarray, length: float, heading_of_distance: Heading, body_offset: float,
                      activity: np.ndarray) -> Path:
    """Integrate a path whose travel direction is ``heading_of_distance(s)`` at distance ``s``.

    The body faces the travel direction minus ``body_offset`` (0 forward, pi backward, +-pi/2
    sideways).
    """
    distance = progress * length
    travel = heading_of_distance(distance)
    step = np.diff(distance)
    mid = 0.5 * (travel[1:] + travel[:-1])
    delta = np.stack((np.sin(mid) * step, np.cos(mid) * step), axis=-1)
    xz = np.concatenate((np.zeros((1, 2)), np.cumsum(delta, axis=0)))
    return Path(xz, travel - body_offset, activity)


def _home_toes(stance: poses.Stance, path: Path, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rest toe positions ``(k, 2, 3)`` and foot headings ``(k, 2)`` under the pelvis at fractional ``times``."""
    grid = easing.frames(len(path.yaw))
    x = np.interp(times, grid, path.xz[:, 0])
    z = np.interp(times, grid, path.xz[:, 1])
    yaw = np.interp(times, grid, path.yaw)
    root = np.stack((x, np.zeros_like(x), z), axis=-1)
    toes, foot_yaw, _ = feet_at(stance, root, yaw)
    return toes, foot_yaw


def _schedule(start: float, end: float, steps: int, swing: float) -> tuple[np.ndarray, np.ndarray]:
    """Lift and landing frames of ``steps`` evenly spaced steps, the last landing at ``end``."""
    interval = (end - start) / (steps - 1 + swing)
    lifts = start + interval * np.arange(steps)
    return lifts, lifts + swing * interval


def _foot_track(n: int, lifts: np.ndarray, lands: np.ndarray, plants: np.ndarray, plant_yaw: np.ndarray,
                gait: Gait, heel_up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Toe position ``(n, 3)``, heading and pitch ``(n,)`` of one foot.

    ``plants (k + 1, 3)`` holds the initial placement then where each of the ``k`` steps
    (lifting at ``lifts``, landing at ``lands``) puts the toe.
    """
    t = easing.frames(n)
    step = np.searchsorted(lifts, t, side="right") - 1
    moving = step >= 0
    index = np.maximum(step, 0)
    u = np.where(moving, np.clip((t - lifts[index]) / (lands[index] - lifts[index]), 0.0, 1.0), 1.0)
    source = np.where(moving, index, 0)
    target = np.where(moving, index + 1, 0)
    # Lift first, travel, then set down: the toe hardly moves while it is near the floor. The
    # travel is part linear so the swing foot does not whip forward at mid-swing (real ankles
    # peak at about 2.8x the walking speed), and C2 so the knee's jerk stays bounded.
    travel = np.clip((u - 0.1) / 0.8, 0.0, 1.0)
    ease = (0.6 * travel + 0.4 * easing.smootherstep(travel))[:, None]
    arc = easing.smootherstep(u / 0.3) * easing.smootherstep((1.0 - u) / 0.3)
    toes = plants[source] + (plants[target] - plants[source]) * ease
    toes[:, 1] += gait.lift * arc + gait.knee_lift * np.sin(np.pi * u) ** 2
    yaw = plant_yaw[source] + (plant_yaw[target] - plant_yaw[source]) * ease[:, 0]
    # Heel-off: during the last part of a stance the heel rises about the planted toe.
    following = np.minimum(step + 1, len(lifts) - 1)
    next_lift = np.where(step + 1 < len(lifts), lifts[following], np.inf)
    stance_start = np.where(moving, lands[index], -np.inf)
    roll = 0.45 * np.minimum(next_lift - stance_start, 12.0)
    heel = np.radians(gait.heel_off_deg)
    stance_pitch = heel * easing.smoothstep((t - (next_lift - roll)) / np.maximum(roll, 1e-6))
    swing_pitch = heel * (1.0 - easing.smoothstep(u / 0.5)) - np.radians(8.0) * np.sin(np.pi * u)
    in_swing = u < 1.0
    pitch = np.where(in_swing, swing_pitch, stance_pitch) + heel_up
    return toes, yaw, pitch


def _step_count(active: float, interval: float, swing: float, length: float, max_step: float,
                minimum: int = 2) -> int:
    """Steps for ``active`` frames at the gait's step ``interval``, more if steps would be too long."""
    by_time = round(active / interval - swing + 1.0)
    by_length = int(np.ceil(length / max_step)) + 1
    most = max(minimum, int(active / 5.0))  # no faster than four steps a second
    return int(np.clip(max(by_time, by_length, minimum), minimum, most))


def _pelvis_height(toes: np.ndarray, foot_yaw: np.ndarray, foot_pitch: np.ndarray, path: Path,
                   nominal: np.ndarray) -> np.ndarray:
    """Nominal pelvis height lowered wherever a foot target would be out of reach, then smoothed."""
    ankles = ik.ankles_from_toes(toes, ik.foot_rotations(foot_yaw, foot_pitch))
    hips = rotate_xz(rig.HIP_OFFSETS[None], path.yaw[:, None])
    hips[..., 0] += path.xz[:, None, 0]
    hips[..., 2] += path.xz[:, None, 1]
    horizontal = np.hypot(ankles[..., 0] - hips[..., 0], ankles[..., 2] - hips[..., 2])
    leg = _LEG_EXTENSION * (rig.THIGH + rig.SHIN)
    vertical = np.sqrt(np.maximum(leg**2 - horizontal**2, 0.04))
    # Only planted feet hold the pelvis down; a swinging foot out of reach just swings short.
    planted = toes[..., 1] < rig.TOE_CLEARANCE + 0.005
    reach = np.where(planted, ankles[..., 1] + vertical - rig.HIP_OFFSETS[:, 1], np.inf)
    reachable = np.min(reach, axis=-1)
    height = np.minimum(nominal, reachable)
    height = minimum_filter1d(height, size=3, mode="nearest")
    return easing.smooth(height, 1.5)


def walk_on_path(cue: Cue, gait: Gait, path: Path, start: float, end: float, steps: int,
                 first_left: bool) -> SegmentTrack:
    """Footsteps, pelvis and upper body of ``gait`` along ``path`` (steps over frames ``start..end``)."""
    n = cue.frames
    stance = poses.stance(BodyState.STANDING, cue.style)
    lifts, lands = _schedule(start, end, steps, gait.swing)
    path = _surge(path, lifts, lands, gait)
    foot_of_step = (np.arange(steps) + (0 if first_left else 1)) % 2
    # Tiptoeing rises onto the toes before the first step and comes down after the last.
    heel_up = np.radians(gait.heel_up_deg) * easing.envelope(n, max(start - 6.0, 0.0), min(end + 6.0, n - 1.0), 6.0)
    toes = np.empty((n, 2, 3))
    foot_yaw = np.empty((n, 2))
    foot_pitch = np.empty((n, 2))
    initial, initial_yaw = _home_toes(stance, path, np.zeros(1))
    # Standing, the feet rest behind the pelvis (``Style.feet_back_m``); walking, the pelvis
    # passes over the supporting foot. Steps aim under the pelvis, except each foot's last one,
    # which returns to the rest position. (Version 6's first draft stepped at the rest
    # position too: the pelvis never rose over the foot, and the bob halved, 3.3 -> 1.7 cm.)
    striding = dataclasses.replace(stance, toes=stance.toes + np.array([0.0, 0.0, cue.style.feet_back_m]))
    for foot in (0, 1):
        mine = np.flatnonzero(foot_of_step == foot)
        own_lifts, own_lands = lifts[mine], lands[mine]
        # Each step aims at the rest position the pelvis reaches part-way through the stance it
        # starts (the last one of each foot at the final rest position).
        next_lifts = np.append(own_lifts[1:], np.inf)
        mid_stance = np.where(np.isfinite(next_lifts), own_lands + gait.plant_at * (next_lifts - own_lands), n - 1.0)
        at = np.clip(mid_stance, 0.0, n - 1.0)
        targets, target_yaw = _home_toes(striding, path, at)
        targets[-1:] = _home_toes(stance, path, at[-1:])[0]
        plants = np.concatenate((initial[:, foot], targets[:, foot]))
        plant_yaw = np.concatenate((initial_yaw[:, foot], target_yaw[:, foot]))
        toes[:, foot], foot_yaw[:, foot], foot_pitch[:, foot] = _foot_track(
            n, own_lifts, own_lands, plants, plant_yaw, gait, heel_up)
    flight = np.all(toes[..., 1] > rig.TOE_CLEARANCE + 0.01, axis=-1).astype(float)
    nominal = (stance.height - gait.drop * path.activity + ik.ankle_rise(heel_up)
               + gait.bounce * easing.smooth(flight, 1.5))
    swayed = _sway(path, toes, gait)
    height = _pelvis_height(toes, foot_yaw, foot_pitch, swayed, nominal)
    root = np.stack((swayed.xz[:, 0], height, swayed.xz[:, 1]), axis=-1)
    angles = _upper_body(cue, gait, stance, toes, path)
    # A low-pass rounds the corners where a foot lifts and lands (the piecewise curves above are
    # only C1 there; the knee's jerk came from them). Contacts and the pelvis are planned on the
    # sharp curves, and a planted foot stays put.
    toes, foot_pitch = easing.smooth(toes, gait.foot_smoothing), easing.smooth(foot_pitch, gait.foot_smoothing)
    return SegmentTrack(angles, root, path.yaw.copy(), toes, foot_yaw, foot_pitch, BodyState.STANDING, 0)


def _surge(path: Path, lifts: np.ndarray, lands: np.ndarray, gait: Gait) -> Path:
    """Re-time the pelvis along its path so it slows over each stance and surges between steps.

    A real pelvis vaults over the planted leg: slowest at mid-stance (the middle of the other
    foot's swing), fastest at the double support. The path's shape is unchanged; only when the
    pelvis passes each point moves, by a time warp whose derivative is the speed factor
    ``1 - surge * cos(phase)``.
    """
    if gait.surge <= 0 or len(lifts) < 2:
        return path
    n = len(path.yaw)
    t = easing.frames(n)
    mid_swing = 0.5 * (lifts + lands)
    interval = float(np.mean(np.diff(lifts)))
    # Phase 0 at every mid-swing, one cycle per step, interpolated between the scheduled steps.
    phase = 2.0 * np.pi * np.interp(t, mid_swing, np.arange(len(mid_swing)),
                                    left=np.nan, right=np.nan)
    outside = np.isnan(phase)
    phase[outside] = 2.0 * np.pi * (t[outside] - mid_swing[0]) / interval
    warp = t - gait.surge * interval / (2.0 * np.pi) * np.sin(phase) * easing.smooth(path.activity, 2.0)
    warp = np.clip(np.maximum.accumulate(warp), 0.0, n - 1.0)
    xz = np.stack([np.interp(warp, t, path.xz[:, axis]) for axis in (0, 1)], axis=-1)
    return Path(xz, np.interp(warp, t, path.yaw), path.activity)


def _sway(path: Path, toes: np.ndarray, gait: Gait) -> Path:
    """Shift the pelvis sideways towards the supporting foot (weight transfer), ``gait.sway`` metres."""
    if gait.sway <= 0:
        return path
    planted = (toes[..., 1] < rig.TOE_CLEARANCE + 0.01).astype(float)
    support = easing.smooth(planted[:, 0] - planted[:, 1], 2.5)  # +1 on the left foot alone
    left = np.stack((np.cos(path.yaw), -np.sin(path.yaw)), axis=-1)  # the body's +X (its left) on the floor
    shift = gait.sway * support * easing.smooth(path.activity, 2.0)
    return Path(path.xz + shift[:, None] * left, path.yaw, path.activity)


def _upper_body(cue: Cue, gait: Gait, stance: poses.Stance, toes: np.ndarray, path: Path) -> np.ndarray:
    """Trunk and arm channels: lean, arm swing and pelvis twist driven by which foot leads."""
    n = cue.frames
    forward = np.stack((np.sin(path.yaw), np.cos(path.yaw)), axis=-1)
    lead = ((toes[:, 0, [0, 2]] - toes[:, 1, [0, 2]]) * forward).sum(-1) + 1.5 * (toes[:, 0, 1] - toes[:, 1, 1])
    lead = lead / max(0.25, float(np.abs(lead).max()))
    activity = easing.smooth(path.activity, 2.0)
    swing = np.radians(gait.arm_swing_deg) * cue.style.arm_swing * cue.style.amplitude * lead
    angles = np.broadcast_to(stance.angles, (n, rig.NUM_JOINTS, 3)).copy()
    lean = np.radians(gait.lean_deg) * activity
    angles[:, list(rig.SPINE), 0] += lean[:, None] * np.array([0.3, 0.35, 0.35])
    angles[:, rig.NECK, 0] -= 0.6 * lean
    # The pelvis turns with the leading leg and the chest turns back against it.
    angles[:, rig.PELVIS, 1] = -np.radians(7.0) * lead * activity
    angles[:, rig.SPINE2, 1] += np.radians(5.0) * lead * activity
    angles[:, rig.SPINE3, 1] += np.radians(4.0) * lead * activity
    rest_elbow = np.radians(cue.style.elbow_rest_deg)
    elbow = rest_elbow + (np.radians(gait.elbow_deg) - rest_elbow) * activity
    for side, sign in ((0, 1.0), (1, -1.0)):
        # A left arm swings forward (negative x) when the right foot leads (lead < 0), and back.
        flex = sign * swing
        joints = rig.SHOULDERS[side]
        angles[:, joints, 0] = flex
        angles[:, rig.ELBOWS[side], 0] = -(elbow + np.radians(12.0) * np.maximum(-flex, 0.0))
    return angles


def _speed_of(cue: Cue, gait: Gait) -> float:
    return gait.speed * cue.tempo * cue.style.stride


def _ramp_frames(speed: float, interval: float) -> float:
    # Speed up and slow down at about 3 m/s^2, and over at least one step.
    return max(interval, speed / 3.0 * FPS)


def _active_window(cue: Cue, seconds_needed: float | None) -> tuple[float, float]:
    n = cue.frames
    start = float(min(cue.style.reaction_frames, 0.1 * n))
    latest = n - 4.0
    if seconds_needed is None:
        return start, latest
    return start, float(np.clip(start + seconds_needed * FPS, start + min(16.0, latest - start), latest))


def _travel(cue: Cue, gait: Gait, backward: bool, distance: float | None,
            heading_of_distance: Heading | None = None) -> SegmentTrack:
    """Walk ``distance`` metres (or for the whole segment) forward or backward.

    ``heading_of_distance(s)`` bends the path (travel direction after ``s`` metres, relative
    to the initial heading); the default is a straight line.
    """
    speed = _speed_of(cue, gait)
    interval = FPS / (gait.cadence * cue.tempo)
    if distance is None:
        start, end = _active_window(cue, None)
        distance = speed * (end - start - interval) / FPS
    elif cue.spans_segments:
        start, end = _active_window(cue, None)
    else:
        # Travel at the gait's speed; hurry (up to 1.6x) when the segment is too short.
        start, end = _active_window(cue, distance / speed + interval / FPS)
        distance = min(distance, 1.6 * speed * max(end - start - interval, 1.0) / FPS)
    body_offset = np.pi if backward else 0.0
    if heading_of_distance is None:
        def heading_of_distance(s: np.ndarray) -> np.ndarray:
            return np.full_like(s, body_offset)
    progress, activity = _progress(cue.frames, start, end, _ramp_frames(distance / max(end - start, 1.0) * FPS,
                                                                        interval))
    path = path_from_heading(progress, distance, heading_of_distance, body_offset, activity)
    steps = _step_count(end - start, interval, gait.swing, distance, gait.max_step)
    return walk_on_path(cue, gait, path, start, end, steps, cue.style.left_foot_first)


def turn_on_spot(cue: Cue, angle: float, gait: Gait | None = None) -> SegmentTrack:
    """Turn by ``angle`` radians (positive = left) with small steps, then stand."""
    gait = gait or GAITS["turn"]
    degrees_per_second = 130.0 * cue.tempo
    seconds = abs(np.degrees(angle)) / degrees_per_second + 0.4
    start, end = _active_window(cue, seconds)
    progress, activity = _progress(cue.frames, start, end, 0.3 * (end - start))
    xz = np.zeros((cue.frames, 2))
    path = Path(xz, angle * progress, activity)
    steps = int(np.clip(np.ceil(abs(np.degrees(angle)) / 45.0) + 1, 2, max(2, (end - start) / 5.0)))
    # Step first with the foot on the side of the turn so the legs never cross.
    return walk_on_path(cue, gait, path, start, end, steps, first_left=angle > 0)


def _speed_gait(cue: Cue, base: str) -> Gait:
    if cue.label.direction is Direction.BACKWARD and base == "walk":
        return GAITS["backward"]
    return GAITS[base]


def _goal_turn(cue: Cue) -> tuple[float, float]:
    """Heading change and distance to this segment's goal (walk back to a remembered point)."""
    goal = np.asarray(cue.goal, dtype=np.float64)
    distance = float(np.hypot(goal[0], goal[1]))
    heading = float(np.arctan2(goal[0], goal[1]))
    if cue.label.direction is Direction.BACKWARD and cue.family != "walk_sideways":
        heading = float(np.angle(np.exp(1j * (heading - np.pi))))
    return heading, distance


def _split_cue(cue: Cue, frames: int) -> tuple[Cue, Cue]:
    first = dataclasses.replace(cue, frames=frames)
    second = dataclasses.replace(cue, frames=cue.frames - frames)
    return first, second


def perform_travel(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """walk / jog / run / tiptoe: straight ahead or back, curving to a side first, or to a goal.

    ``direction`` LEFT / RIGHT curves round by 90 degrees over the first metre and goes on
    straight. A WALK_BACK label with a goal turns on the spot to face the goal (or to put it
    straight behind, for BACKWARD) and walks there; its own distance is ignored.
    """
    gait = _speed_gait(cue, cue.family)
    direction = cue.label.direction or Direction.FORWARD
    backward = direction is Direction.BACKWARD
    if cue.goal is not None and cue.label.reference is Reference.WALK_BACK:
        heading, distance = _goal_turn(cue)
        if abs(heading) > np.radians(15.0) and cue.frames >= 40:
            seconds = abs(np.degrees(heading)) / 130.0 + 0.6
            turn_frames = int(np.clip(seconds * FPS / cue.tempo, 14, cue.frames - 24))
            turn_cue, walk_cue = _split_cue(cue, turn_frames)
            return concatenate(turn_on_spot(turn_cue, heading), _travel(walk_cue, gait, backward, distance))
        return _travel(cue, gait, backward, distance)
    if direction in (Direction.LEFT, Direction.RIGHT):
        sign = 1.0 if direction is Direction.LEFT else -1.0

        def heading(s: np.ndarray) -> np.ndarray:
            return sign * 0.5 * np.pi * easing.smoothstep(s / 1.0)
        return _travel(cue, gait, False, cue.label.distance_m, heading)
    return _travel(cue, gait, backward, cue.label.distance_m)


def perform_sideways(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Side-step left or right; a WALK_BACK label with a goal first turns to have the goal at that side."""
    direction = cue.label.direction if cue.label.direction in (Direction.LEFT, Direction.RIGHT) else Direction.LEFT
    if cue.goal is not None and cue.label.reference is Reference.WALK_BACK:
        heading, distance = _goal_turn(cue)
        turn = float(np.angle(np.exp(1j * (heading - (0.5 if direction is Direction.LEFT else -0.5) * np.pi))))
        label = dataclasses.replace(cue.label, distance_m=distance, reference=None)
        if abs(turn) > np.radians(15.0) and cue.frames >= 40:
            seconds = abs(np.degrees(turn)) / 130.0 + 0.6
            turn_frames = int(np.clip(seconds * FPS / cue.tempo, 14, cue.frames - 24))
            turn_cue, step_cue = _split_cue(dataclasses.replace(cue, label=label), turn_frames)
            return concatenate(turn_on_spot(turn_cue, turn), perform_sideways(step_cue, rng))
        return perform_sideways(dataclasses.replace(cue, label=label), rng)
    gait = GAITS["sideways"]
    speed = _speed_of(cue, gait)
    interval = FPS / (gait.cadence * cue.tempo)
    distance = cue.label.distance_m
    needed = None if distance is None or cue.spans_segments else distance / speed + interval / FPS
    start, end = _active_window(cue, needed)
    if distance is None:
        distance = speed * (end - start - interval) / FPS
    sign = 1.0 if direction is Direction.LEFT else -1.0
    progress, activity = _progress(cue.frames, start, end, interval)
    xz = np.stack((sign * distance * progress, np.zeros(cue.frames)), axis=-1)
    path = Path(xz, np.zeros(cue.frames), activity)
    steps = _step_count(end - start, interval, gait.swing, distance, gait.max_step)
    # Lead with the foot on the side of travel.
    return walk_on_path(cue, gait, path, start, end, steps, first_left=direction is Direction.LEFT)


def perform_turn(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Turn on the spot by ``angle_deg`` (default 90) to the left, or right for RIGHT."""
    degrees = cue.label.angle_deg if cue.label.angle_deg is not None else 90.0
    sign = -1.0 if cue.label.direction is Direction.RIGHT else 1.0
    return turn_on_spot(cue, sign * np.radians(abs(degrees)))


def perform_circle(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """One full circle per segment, counter-clockwise (to the left) unless the label says right.

    A circle and its "keep going" segments are performed as one walk; with one circle for all of
    them (corpus version 4), each piece turned less than the label checker's 120 degrees.
    """
    gait = GAITS["walk"]
    speed = _speed_of(cue, gait) * 0.8
    start, end = _active_window(cue, None)
    length = speed * (end - start) / FPS
    circles = cue.segment_count
    radius = float(np.clip(length / (2.0 * np.pi * circles), 0.5, 2.0))
    length = min(length, 2.0 * np.pi * radius * circles)
    sign = -1.0 if cue.label.direction is Direction.RIGHT else 1.0
    interval = FPS / (gait.cadence * cue.tempo)
    progress, activity = _progress(cue.frames, start, end, interval)
    path = path_from_heading(progress, length, lambda s: sign * s / radius, 0.0, activity)
    steps = _step_count(end - start, interval, gait.swing, length, 0.6)
    return walk_on_path(cue, gait, path, start, end, steps, first_left=sign < 0)


def perform_s_shape(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Weave one full S: the heading swings 55 degrees to one side and then the other."""
    gait = GAITS["walk"]
    speed = _speed_of(cue, gait) * 0.9
    start, end = _active_window(cue, None)
    length = speed * (end - start) / FPS
    swing = np.radians(55.0) * (1.0 if rng.random() < 0.5 else -1.0)
    interval = FPS / (gait.cadence * cue.tempo)
    progress, activity = _progress(cue.frames, start, end, interval)

    def heading(s: np.ndarray) -> np.ndarray:
        return swing * np.sin(2.0 * np.pi * s / max(length, 1e-6))
    path = path_from_heading(progress, length, heading, 0.0, activity)
    steps = _step_count(end - start, interval, gait.swing, length, 0.7)
    return walk_on_path(cue, gait, path, start, end, steps, cue.style.left_foot_first)


def perform_march(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """March on the spot; ``repetitions`` counts steps (knee raises, legs alternating)."""
    gait = GAITS["march"]
    interval = FPS / (gait.cadence * cue.tempo)
    start, end = _active_window(cue, None)
    if cue.label.repetitions:
        steps = max(2, int(cue.label.repetitions))
        wanted = (steps - 1 + gait.swing) * interval
        end = float(np.clip(start + wanted, start + 5.0 * (steps - 1 + gait.swing), end))
    else:
        steps = _step_count(end - start, interval, gait.swing, 0.0, 1.0)
    _, activity = _progress(cue.frames, start, end, interval)
    path = Path(np.zeros((cue.frames, 2)), np.zeros(cue.frames), activity)
    return walk_on_path(cue, gait, path, start, end, steps, cue.style.left_foot_first)


def perform_skip(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Skip forward: bouncy steps with a flight phase and high knees."""
    return _travel(cue, GAITS["skip"], False, cue.label.distance_m)


PERFORMERS = {
    "walk": perform_travel,
    "jog": perform_travel,
    "run": perform_travel,
    "tiptoe": perform_travel,
    "walk_sideways": perform_sideways,
    "turn": perform_turn,
    "walk_circle": perform_circle,
    "walk_s_shape": perform_s_shape,
    "march": perform_march,
    "skip": perform_skip,
}
