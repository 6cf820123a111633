"""Performers of the in-place actions: upper body, lower body, jumps and composites.

Each performer starts from the resting stance the segment begins in, moves into the action,
performs its cycles and returns to the same stance by the last frame, so segments chain
without pops. Timings scale with the cue's tempo; ``repetitions`` fixes the number of cycles
(the action then takes as long as those cycles need, and the body rests for the remaining
frames); ``amplitude`` scales the range of motion.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from seqmotion.data.labels import BodyState, Direction
from seqmotion.skeleton import FPS
from seqmotion.synth.animation import easing, gait, ik, poses, rig
from seqmotion.synth.animation.poses import LEFT, RIGHT, arm, arm_of, arm_to, put_arm, spine_bend
from seqmotion.synth.animation.track import Cue, SegmentTrack, hold

_SIGN = (1.0, -1.0)  # +X is the left side


@dataclasses.dataclass(frozen=True)
class Timing:
    """Frames where an action starts, reaches its pose, starts to leave it and has left it."""

    start: float
    peak: float
    release: float
    end: float

    def envelope(self, n: int) -> np.ndarray:
        return easing.envelope(n, self.start, self.end, self.peak - self.start, self.end - self.release)


def timing(cue: Cue, rise_s: float = 0.5, fall_s: float = 0.5, body_s: float | None = None) -> Timing:
    """Action timing in ``cue.frames``: eased rise and fall around a body of ``body_s`` seconds.

    Without ``body_s`` the action fills the segment. Rise and fall shrink for short segments.
    """
    n = cue.frames
    start = float(min(cue.style.reaction_frames, 0.08 * n))
    end = n - 3.0
    rise = min(rise_s * FPS / cue.tempo, 0.3 * (end - start))
    fall = min(fall_s * FPS / cue.tempo, 0.3 * (end - start))
    if body_s is not None:
        end = min(end, start + rise + fall + body_s * FPS / cue.tempo)
    return Timing(start, start + rise, end - fall, end)


def cycles_and_timing(cue: Cue, period_s: float, rise_s: float = 0.5, fall_s: float = 0.5,
                      default_cycles: int | None = None) -> tuple[int, Timing]:
    """Number of cycles (the label's repetitions, else as many as fit) and the timing they need."""
    period = period_s / cue.tempo
    if cue.label.repetitions:
        count = int(cue.label.repetitions)
        return count, timing(cue, rise_s, fall_s, count * period_s)
    full = timing(cue, rise_s, fall_s)
    fits = max(1, round((full.release - full.peak) / (period * FPS)))
    count = min(fits, default_cycles) if default_cycles else fits
    return count, timing(cue, rise_s, fall_s, count * period_s)


def oscillation(n: int, when: Timing, cycles: int, sharp: float = 0.0) -> np.ndarray:
    """0 -> 1 -> 0 ``cycles`` times between the peak and the release; ``sharp`` > 0 snaps out faster."""
    phase = easing.cycle_phase(n, when.peak, when.release, cycles)
    wave = 0.5 - 0.5 * np.cos(2.0 * np.pi * phase)
    if sharp > 0:
        wave = wave ** (1.0 / (1.0 + sharp))
    return wave


def _start(cue: Cue) -> SegmentTrack:
    return hold(cue.start, cue.frames)


def _arm_sides(cue: Cue, default: int = RIGHT) -> tuple[int, ...]:
    return (LEFT, RIGHT) if cue.both_sides else (cue.side(default),)


def _move_arm(track: SegmentTrack, side: int, series: np.ndarray, weight: np.ndarray) -> None:
    track.angles = put_arm(track.angles, side, series, weight)


# The head joint in the chest (spine3) frame of the bind pose: hands are keyed relative to it.
HEAD = rig.BIND_OFFSETS[rig.NECK] + rig.BIND_OFFSETS[rig.HEAD]


@functools.cache
def _reach_pose(target: tuple[float, float, float], hint: tuple[float, float, float], shrug: float = 0.0
                ) -> np.ndarray:
    pose = arm_to(target, hint, shrug)
    pose.setflags(write=False)  # cached and shared
    return pose


def _pose(target: np.ndarray, hint: tuple[float, float, float], shrug: float = 0.0) -> np.ndarray:
    return _reach_pose(tuple(np.round(target, 4)), hint, shrug)


# --- upper body -------------------------------------------------------------------------

def perform_wave(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Raise the forearm beside the head and sway it side to side."""
    track = _start(cue)
    cycles, when = cycles_and_timing(cue, 0.55, 0.45, 0.4)
    n = cue.frames
    amp = cue.amplitude
    # People wave anywhere from shoulder height to high overhead, with a bent or an almost
    # straight arm (real mocap: the wrist's peak height spreads by 0.18 m std).
    elevation = float(rng.uniform(50.0, 165.0)) + 10.0 * (amp - 1.0)
    bend = float(rng.uniform(55.0, 95.0))
    outward = arm(elevation, float(rng.uniform(5.0, 30.0)), 90.0, bend - 28.0 * amp)
    inward = arm(elevation, 15.0, 90.0, bend + 22.0 * amp)
    sway = oscillation(n, when, cycles)
    raised = outward + (inward - outward) * sway[:, None, None]
    for side in _arm_sides(cue):
        _move_arm(track, side, raised, when.envelope(n))
    return track


def perform_raise_arms(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Raise the arm(s) overhead, hold, lower; amplitude sets how high."""
    return _raise_arms(cue, rng, hold_whole_segment=False)


def _raise_arms(cue: Cue, rng: np.random.Generator, *, hold_whole_segment: bool) -> SegmentTrack:
    """The raise, held for 1.2-2 s or, with ``hold_whole_segment``, until the segment ends."""
    track = _start(cue)
    hold_s = 1.2 + 0.8 * rng.random()  # drawn either way: a plain raise keeps its version 3 draws
    when = timing(cue, 0.6, 0.6, None if hold_whole_segment else hold_s)
    # Anything from a raise to shoulder height to straight overhead (see perform_wave).
    up = arm(min(178.0, float(rng.uniform(95.0, 178.0)) * cue.amplitude), float(rng.uniform(10.0, 45.0)), 0.0,
             float(rng.uniform(4.0, 30.0)))
    for side in _arm_sides(cue):
        _move_arm(track, side, up, when.envelope(cue.frames))
    return track


def perform_clap(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Clap in front of the chest, ``repetitions`` times (else as many as fit)."""
    track = _start(cue)
    cycles, when = cycles_and_timing(cue, 0.45, 0.4, 0.4)
    n = cue.frames
    apart = _pose(np.array([0.20 * cue.amplitude, -0.12, 0.30]), (0.6, -1.0, -0.1))
    together = _pose(np.array([0.025, -0.10, 0.34]), (0.6, -1.0, -0.1))
    clap = oscillation(n, when, cycles, sharp=1.0)
    series = apart + (together - apart) * clap[:, None, None]
    for side in (LEFT, RIGHT):
        _move_arm(track, side, series, when.envelope(n))
    return track


def perform_punch(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Fists up in guard, then straight punches (alternating when both hands punch)."""
    track = _start(cue)
    cycles, when = cycles_and_timing(cue, 0.6, 0.4, 0.4)
    n = cue.frames
    guard = _pose(np.array([0.10, 0.0, 0.22]), (0.4, -1.0, -0.3))
    strike = _pose(np.array([0.04, 0.06, 0.33 + 0.35 * cue.amplitude]), (0.6, -1.0, 0.0))
    env = when.envelope(n)
    first = cue.side(RIGHT)
    phase = easing.cycle_phase(n, when.peak, when.release, cycles)
    # Fast out, a little slower back: one punch per cycle, alternating hands for BOTH.
    strike_curve = np.sin(np.pi * (phase % 1.0)) ** 0.6
    count = np.floor(phase).astype(int)
    for side in (LEFT, RIGHT):
        mine = count % 2 == (0 if side == first else 1) if cue.both_sides else np.full(n, side == first)
        punch = np.where(mine & (phase < cycles), strike_curve, 0.0)
        series = guard + (strike - guard) * punch[:, None, None]
        _move_arm(track, side, series, env)
        # The trunk turns into the punch.
        track.angles[:, list(rig.SPINE), 1] += (-_SIGN[side] * np.radians(14.0) * punch * env)[:, None] / 3.0
    return track


def perform_throw(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Overarm throw: wind up behind the head, whip forward across the body, follow through."""
    track = _start(cue)
    n = cue.frames
    side = cue.side(RIGHT)
    when = timing(cue, 0.7, 0.6, 0.8)
    amp = cue.amplitude
    rest = arm_of(track.angles[:1], side)[0]
    windup = arm(150.0, -40.0, 80.0, 95.0, shrug=8.0)
    release = arm(100.0, 100.0, 10.0, 15.0)
    follow = arm(55.0, 130.0, 0.0, 25.0)
    span = when.release - when.peak
    times = np.array([when.start, when.peak, when.peak + 0.45 * span, when.peak + 0.62 * span,
                      when.release, when.end])
    keys = np.stack((rest, windup, windup, release, follow, rest))
    keys[1:5] = rest + (keys[1:5] - rest) * amp
    series = easing.interpolate_keys(times, keys, n, tension=0.3)
    _move_arm(track, side, series, 1.0)
    twist = easing.interpolate_keys(times, np.array([0.0, 25.0, 25.0, -20.0, -30.0, 0.0]) * amp, n, 0.3)
    lean = easing.interpolate_keys(times, np.array([0.0, -6.0, -6.0, 12.0, 15.0, 0.0]) * amp, n, 0.3)
    track.angles[:, list(rig.SPINE)] += spine_bend(1.0, 0.0, 0.0)[None] * lean[:, None, None]
    track.angles[:, list(rig.SPINE), 1] += (_SIGN[side] * np.radians(twist) / 3.0)[:, None]
    return track


_REACH_PLANES = {Direction.FORWARD: 90.0, Direction.BACKWARD: -70.0, Direction.LEFT: 0.0, Direction.RIGHT: 0.0}


def _pointing_arm(side: int, direction: Direction, elevation: float, elbow: float) -> tuple[np.ndarray, float]:
    """Arm pose pointing ``direction`` with arm ``side``, and the trunk twist (deg, + left) it needs."""
    same_side = (direction is Direction.LEFT and side == LEFT) or (direction is Direction.RIGHT and side == RIGHT)
    if direction in (Direction.FORWARD, Direction.BACKWARD):
        plane = _REACH_PLANES[direction]
        twist = 0.0 if direction is Direction.FORWARD else 30.0 * _SIGN[side]
    elif same_side:
        plane, twist = 0.0, 0.0
    else:
        plane, twist = 135.0, 35.0 * (1.0 if direction is Direction.LEFT else -1.0)
    return arm(elevation, plane, 0.0, elbow), twist


def perform_reach(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Reach out in ``direction`` (a far side is reached across the body with a twist)."""
    return _reach_or_point(cue, rng, reach=True)


def perform_point(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Point in ``direction`` and look there."""
    return _reach_or_point(cue, rng, reach=False)


def _reach_or_point(cue: Cue, rng: np.random.Generator, reach: bool) -> SegmentTrack:
    track = _start(cue)
    n = cue.frames
    direction = cue.label.direction or Direction.FORWARD
    when = timing(cue, 0.6, 0.6, (1.0 if reach else 1.4) + 0.6 * rng.random())
    env = when.envelope(n)
    twists = []
    for side in _arm_sides(cue):
        pose, twist = _pointing_arm(side, direction, 100.0 if reach else 88.0, 4.0 if reach else 8.0)
        _move_arm(track, side, pose, env)
        twists.append(twist)
    twist = float(np.mean(twists))
    track.angles[:, list(rig.SPINE), 1] += (np.radians(twist) * env / 3.0)[:, None]
    # Reaching leans into it; pointing turns the head towards the target.
    if reach:
        lean = 15.0 if direction is Direction.FORWARD else 6.0
        side_lean = {Direction.LEFT: 10.0, Direction.RIGHT: -10.0}.get(direction, 0.0)
        track.angles[:, list(rig.SPINE)] += spine_bend(lean, side_lean)[None] * env[:, None, None]
    else:
        look = {Direction.LEFT: 40.0, Direction.RIGHT: -40.0}.get(direction, 0.0) - 0.7 * twist
        track.angles[:, rig.NECK, 1] += np.radians(look) * env
    return track


def perform_salute(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Hand to the brow, elbow out, hold."""
    track = _start(cue)
    when = timing(cue, 0.5, 0.5, 1.2 + 0.6 * rng.random())
    brow = _pose(HEAD + np.array([0.05, 0.04, 0.09]), (1.0, 0.2, 0.3))
    for side in _arm_sides(cue):
        _move_arm(track, side, brow, when.envelope(cue.frames))
    return track


def perform_touch_face(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Hand to the chin (both hands to the cheeks), head tipping into it."""
    track = _start(cue)
    when = timing(cue, 0.6, 0.6, 1.0 + 0.8 * rng.random())
    # One hand on the chin; both hands go to the cheeks.
    spot = np.array([0.085, -0.03, 0.09]) if cue.both_sides else np.array([0.04, -0.07, 0.11])
    chin = _pose(HEAD + spot, (0.3, -1.0, 0.2))
    env = when.envelope(cue.frames)
    for side in _arm_sides(cue):
        _move_arm(track, side, chin, env)
    track.angles[:, rig.NECK, 0] += np.radians(8.0) * env
    return track


def perform_touch_head(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Hand (or hands) on top of the head."""
    track = _start(cue)
    when = timing(cue, 0.6, 0.6, 1.0 + 0.8 * rng.random())
    crown = _pose(HEAD + np.array([0.05 if cue.both_sides else 0.04, 0.13, -0.01]), (1.0, 0.4, 0.1))
    for side in _arm_sides(cue):
        _move_arm(track, side, crown, when.envelope(cue.frames))
    return track


def perform_touch_knees(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Bend forward and put both hands on the knees (seated: lean forward onto them)."""
    track = _start(cue)
    n = cue.frames
    when = timing(cue, 0.8, 0.8, 1.0 + 0.6 * rng.random())
    env = when.envelope(n)
    seated = cue.start.state is BodyState.SITTING
    # The upright spine of the rig needs more bend than a curved one to bring the hands down.
    pelvis_pitch, trunk = (0.0, 40.0) if seated else (58.0, 40.0)
    bent = np.array(cue.start.angles)
    bent[rig.PELVIS, 0] += np.radians(pelvis_pitch)
    bent[list(rig.SPINE)] += spine_bend(trunk)
    bent[rig.NECK, 0] -= np.radians(15.0)
    # Knee caps relative to the pelvis once it has sunk and gone back (standing) or as seated.
    knee = np.array([0.11, 0.02, 0.40]) if seated else np.array([0.11, -0.40, 0.13])
    side_poses = []
    for side in (LEFT, RIGHT):
        target = poses.to_chest(bent, knee * np.array([_SIGN[side], 1.0, 1.0]))
        side_poses.append(_pose(target * np.array([_SIGN[side], 1.0, 1.0]), (0.6, -0.2, -0.6)))
    track.angles = track.angles + (bent - cue.start.angles)[None] * env[:, None, None]
    for side in (LEFT, RIGHT):
        _move_arm(track, side, side_poses[side], env)
    if not seated:
        # Knees give a little and the hips go back to keep the weight over the feet.
        track.root[:, 1] -= 0.06 * env
        track.root[:, 2] -= 0.12 * env
    return track


def perform_cross_arms(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Fold the arms across the chest and hold."""
    track = _start(cue)
    when = timing(cue, 0.7, 0.7, 1.5 + rng.random())
    env = when.envelope(cue.frames)
    # The forearms fold across the chest, each hand at the other arm's elbow.
    left = _pose(np.array([-0.13, -0.16, 0.17]), (0.3, -1.0, 0.2))
    right = _pose(np.array([-0.12, -0.10, 0.21]), (0.3, -1.0, 0.2))
    _move_arm(track, LEFT, left, env)
    _move_arm(track, RIGHT, right, env)
    return track


def perform_stretch(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Both arms up overhead with the back arched a little."""
    track = _start(cue)
    when = timing(cue, 0.9, 0.8, 1.2 + rng.random())
    env = when.envelope(cue.frames)
    up = arm(min(178.0, 165.0 * cue.amplitude), 15.0, 0.0, 6.0, shrug=10.0)
    for side in (LEFT, RIGHT):
        _move_arm(track, side, up, env)
    track.angles[:, list(rig.SPINE)] += spine_bend(-10.0 * cue.amplitude)[None] * env[:, None, None]
    track.angles[:, rig.NECK, 0] -= np.radians(12.0) * env
    return track


def perform_shrug(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Palms up, shoulders lift and drop ``repetitions`` times."""
    track = _start(cue)
    cycles, when = cycles_and_timing(cue, 0.9, 0.4, 0.4, default_cycles=2)
    n = cue.frames
    palms_up = arm(18.0, 40.0, 50.0, 80.0)
    shrugged = arm(22.0, 40.0, 50.0, 85.0, shrug=16.0 * cue.amplitude)
    lift = oscillation(n, when, cycles)
    series = palms_up + (shrugged - palms_up) * lift[:, None, None]
    for side in (LEFT, RIGHT):
        _move_arm(track, side, series, when.envelope(n))
    track.angles[:, rig.NECK, 0] -= np.radians(6.0) * lift
    return track


def perform_bow(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Bow from the hips (seated: from the waist); amplitude sets the depth."""
    track = _start(cue)
    n = cue.frames
    when = timing(cue, 0.8, 0.9, 0.6 + 0.5 * rng.random())
    env = when.envelope(n)
    depth = cue.amplitude
    seated = cue.start.state is BodyState.SITTING
    pelvis = 0.0 if seated else 28.0 * depth
    trunk = (30.0 if seated else 22.0) * depth
    track.angles[:, rig.PELVIS, 0] += np.radians(pelvis) * env
    track.angles[:, list(rig.SPINE)] += spine_bend(trunk)[None] * env[:, None, None]
    track.angles[:, rig.NECK, 0] += np.radians(10.0) * env
    # Arms keep hanging under gravity while the trunk tips forward.
    for side in (LEFT, RIGHT):
        track.angles[:, rig.SHOULDERS[side], 0] -= np.radians(0.7 * (pelvis + trunk)) * env
    if not seated:
        track.root[:, 2] -= 0.08 * depth * env
    return track


def perform_nod(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Nod ``repetitions`` times."""
    track = _start(cue)
    cycles, when = cycles_and_timing(cue, 0.6, 0.25, 0.25, default_cycles=3)
    nod = oscillation(cue.frames, when, cycles)
    track.angles[:, rig.NECK, 0] += np.radians(22.0 * cue.amplitude) * nod
    track.angles[:, rig.SPINE3, 0] += np.radians(5.0 * cue.amplitude) * nod
    return track


def perform_shake_head(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Shake the head no, ``repetitions`` times."""
    track = _start(cue)
    cycles, when = cycles_and_timing(cue, 0.55, 0.3, 0.3, default_cycles=3)
    phase = easing.cycle_phase(cue.frames, when.peak, when.release, cycles)
    shake = np.sin(2.0 * np.pi * phase) * when.envelope(cue.frames)
    track.angles[:, rig.NECK, 1] += np.radians(40.0 * cue.amplitude) * shake
    track.angles[:, rig.SPINE3, 1] += np.radians(6.0 * cue.amplitude) * shake
    return track


def perform_look_around(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Look to one side, then the other, then ahead again."""
    track = _start(cue)
    n = cue.frames
    when = timing(cue, 0.3, 0.3)
    first = 1.0 if rng.random() < 0.5 else -1.0
    times = np.linspace(when.start, when.end, 6)
    turns = np.array([0.0, 55.0, 50.0, -55.0, -50.0, 0.0]) * first * cue.amplitude
    turn = np.radians(easing.interpolate_keys(times, turns, n, tension=0.4))
    track.angles[:, rig.NECK, 1] += 0.65 * turn
    track.angles[:, list(rig.SPINE), 1] += (0.35 * turn / 3.0)[:, None]
    track.angles[:, rig.NECK, 0] -= np.radians(6.0) * np.abs(np.sin(turn))
    return track


def perform_idle(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Stand (sit, kneel, lie) still but alive: breathing and a slow shift of weight."""
    track = _start(cue)
    n = cue.frames
    t = easing.frames(n)
    breathing = np.sin(2.0 * np.pi * t / (4.0 * FPS) + rng.uniform(0, 2 * np.pi))
    track.angles[:, rig.SPINE2, 0] -= np.radians(1.5) * breathing
    track.angles[:, rig.NECK, 0] += np.radians(1.0) * breathing
    if cue.start.state is BodyState.STANDING:
        shift = easing.interpolate_keys(np.linspace(0, n - 1, 4), np.array([0.0, 1.0, -0.6, 0.0]), n, 0.5)
        track.root[:, 0] += 0.03 * rng.choice((-1.0, 1.0)) * shift
    return track


# --- lower body -------------------------------------------------------------------------

def _foot_series(n: int, times: np.ndarray, offsets: np.ndarray, pitches: np.ndarray, tension: float = 0.3
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Toe offset ``(n, 3)`` and pitch ``(n,)`` from keyed offsets (relative to the rest toe)."""
    return (easing.interpolate_keys(times, offsets, n, tension),
            easing.interpolate_keys(times, pitches, n, tension))


def _lift_foot(track: SegmentTrack, foot: int, offset: np.ndarray, pitch: np.ndarray) -> None:
    track.toes[:, foot] += offset * np.array([_SIGN[foot], 1.0, 1.0])
    track.foot_pitch[:, foot] += pitch


def _shift_weight(track: SegmentTrack, onto: int, amount: np.ndarray) -> None:
    """Move the pelvis over foot ``onto`` (amount 0..1 of the way to 6 cm)."""
    track.root[:, 0] += _SIGN[onto] * 0.06 * amount


def cycle_keys(when: Timing, cycles: int, fractions: np.ndarray, values: np.ndarray, rest: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Keyframes of ``cycles`` repetitions of one keyed cycle, between rest keys at start and end.

    ``fractions (F,)`` place the cycle's keys ``values (F, ...)`` within each repetition (0..1)
    of the span from ``when.peak`` to ``when.release``. A key that would land on the previous
    one (the end of a cycle is the start of the next) is dropped.
    """
    span = (when.release - when.peak) / cycles
    times, keys = [when.start], [rest]
    for cycle in range(cycles):
        for fraction, value in zip(fractions, values, strict=True):
            t = when.peak + span * (cycle + fraction)
            if t > times[-1] + 1e-6:
                times.append(t)
                keys.append(value)
    if when.end > times[-1] + 1e-6:
        times.append(when.end)
        keys.append(rest)
    return np.asarray(times), np.asarray(keys, dtype=np.float64)


def _leg_action(cue: Cue, cycles: int, when: Timing, fractions: np.ndarray, offsets: np.ndarray,
                pitches: np.ndarray, foot: int, tension: float = 0.3) -> SegmentTrack:
    """Repeated moves of one foot (toe offsets and heel pitch keyed per cycle), weight on the other."""
    track = _start(cue)
    n = cue.frames
    keyed = np.concatenate((offsets, pitches[:, None]), axis=1)
    times, keys = cycle_keys(when, cycles, fractions, keyed, np.zeros(4))
    series = easing.interpolate_keys(times, keys, n, tension)
    _lift_foot(track, foot, series[:, :3], series[:, 3])
    _shift_weight(track, 1 - foot, when.envelope(n))
    return track


def perform_kick(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Front kick with the named leg: chamber, extend, retract, put the foot back down."""
    foot = cue.side(RIGHT)
    cycles, when = cycles_and_timing(cue, 1.0, 0.5, 0.4, default_cycles=2)
    amp = cue.amplitude
    fractions = np.array([0.0, 0.08, 0.3, 0.5, 0.7, 0.92, 1.0])
    extended = [0.0, 0.25 + 0.30 * amp, 0.45 + 0.2 * amp]
    offsets = np.array([[0.0, 0.0, 0.0], [0.0, 0.08, 0.02], [0.0, 0.32, 0.14], extended, [0.0, 0.32, 0.14],
                        [0.0, 0.08, 0.02], [0.0, 0.0, 0.0]])
    pitches = np.radians([0.0, 15.0, 25.0, 60.0, 25.0, 10.0, 0.0])
    track = _leg_action(cue, cycles, when, fractions, offsets, pitches, foot)
    n = cue.frames
    kick = np.clip(track.toes[:, foot, 1] - track.toes[0, foot, 1], 0.0, None)
    track.angles[:, list(rig.SPINE)] -= spine_bend(12.0)[None] * (kick / 0.6)[:, None, None]
    for side in (LEFT, RIGHT):
        track.angles[:, rig.SHOULDERS[side], 2] += _SIGN[side] * np.radians(20.0) * when.envelope(n)
    return track


def perform_knee_raise(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Raise the named knee to hip height and lower it, ``repetitions`` times."""
    foot = cue.side(RIGHT)
    cycles, when = cycles_and_timing(cue, 1.1, 0.4, 0.4, default_cycles=3)
    fractions = np.array([0.0, 0.08, 0.4, 0.6, 0.92, 1.0])
    height = 0.34 + 0.1 * cue.amplitude
    offsets = np.array([[0.0, 0.0, 0.0], [0.0, 0.07, 0.02], [0.0, height, 0.22], [0.0, height, 0.22],
                        [0.0, 0.07, 0.02], [0.0, 0.0, 0.0]])
    pitches = np.radians([0.0, 10.0, 30.0, 30.0, 10.0, 0.0])
    return _leg_action(cue, cycles, when, fractions, offsets, pitches, foot)


def perform_stomp(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Lift the named foot and bring it down hard on the same spot."""
    foot = cue.side(RIGHT)
    cycles, when = cycles_and_timing(cue, 0.8, 0.3, 0.3, default_cycles=3)
    fractions = np.array([0.0, 0.5, 0.62, 0.8, 1.0])
    offsets = np.array([[0.0, 0.0, 0.0], [0.0, 0.26, 0.06], [0.0, 0.24, 0.05], [0.0, 0.0, 0.0],
                        [0.0, 0.0, 0.0]])
    pitches = np.radians([0.0, 10.0, 10.0, 0.0, 0.0])
    return _leg_action(cue, cycles, when, fractions, offsets, pitches, foot, tension=0.6)


def perform_stand_on_one_leg(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Balance on the named leg with the other foot raised behind, arms out for balance."""
    stand = cue.side(LEFT)
    foot = 1 - stand
    when = timing(cue, 0.6, 0.6, 1.5 + 1.5 * rng.random())
    offsets = np.array([[0.0, 0.0, 0.0], [0.0, 0.34, -0.12], [0.0, 0.34, -0.12], [0.0, 0.0, 0.0]])
    times = np.array([when.start, when.peak, when.release, when.end])
    pitches = np.radians([0.0, 45.0, 45.0, 0.0])
    track = _start(cue)
    n = cue.frames
    offset, pitch = _foot_series(n, times, offsets, pitches)
    _lift_foot(track, foot, offset, pitch)
    env = when.envelope(n)
    _shift_weight(track, stand, easing.envelope(n, when.start - 4, when.end + 4, when.peak - when.start + 4))
    for side in (LEFT, RIGHT):
        _move_arm(track, side, arm(45.0, 10.0, 0.0, 20.0), env)
    return track


def perform_squat(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Squat down (hips back, arms forward) and up; amplitude sets the depth."""
    cycles, when = cycles_and_timing(cue, 1.7, 0.3, 0.3, default_cycles=3)
    track = _start(cue)
    n = cue.frames
    depth = np.clip(0.36 * cue.amplitude, 0.15, 0.45)
    down = oscillation(n, when, cycles)
    track.root[:, 1] -= depth * down
    track.root[:, 2] -= 0.12 * down * depth / 0.36
    track.angles[:, rig.PELVIS, 0] += np.radians(30.0) * down * depth / 0.36
    track.angles[:, list(rig.SPINE)] += spine_bend(10.0)[None] * down[:, None, None]
    track.angles[:, rig.NECK, 0] -= np.radians(25.0) * down
    forward = arm(85.0, 90.0, 0.0, 10.0)
    for side in (LEFT, RIGHT):
        _move_arm(track, side, forward, down)
    return track


def perform_lunge(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Step forward with the named leg, sink, push back to standing."""
    front = cue.side(RIGHT)
    back = 1 - front
    cycles, when = cycles_and_timing(cue, 1.8, 0.3, 0.3, default_cycles=2)
    track = _start(cue)
    n = cue.frames
    # The front foot lands ``reach`` ahead of where a foot under the pelvis would start; the feet
    # rest ``feet_back_m`` behind the pelvis (version 6), so the step is that much longer.
    reach = 0.62
    step = reach + cue.style.feet_back_m
    fractions = np.array([0.0, 0.06, 0.2, 0.3, 0.7, 0.8, 0.94, 1.0])
    # Columns: toe offset (x, y, z) of the front foot, then how deep the body sinks (0..1).
    keyed = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.1, 0.02, 0.0], [0.0, 0.1, step - 0.02, 0.1],
                      [0.0, 0.0, step, 0.3], [0.0, 0.0, step, 1.0], [0.0, 0.0, step, 0.3],
                      [0.0, 0.1, 0.02, 0.0], [0.0, 0.0, 0.0, 0.0]])
    times, keys = cycle_keys(when, cycles, fractions, keyed, np.zeros(4))
    series = easing.interpolate_keys(times, keys, n, 0.6)
    _lift_foot(track, front, series[:, :3], np.zeros(n))
    sink = series[:, 3]
    # The pelvis moves half a step forward with the foot and drops; the back heel comes up.
    track.root[:, 2] += 0.45 * reach * series[:, 2] / step
    track.root[:, 1] -= 0.33 * sink
    track.foot_pitch[:, back] += np.radians(40.0) * sink
    track.angles[:, list(rig.SPINE)] -= spine_bend(4.0)[None] * sink[:, None, None]
    return track


def perform_leg_swing_seated(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Seated: straighten the named leg forward and let it swing back down."""
    foot = cue.side(RIGHT)
    cycles, when = cycles_and_timing(cue, 1.1, 0.3, 0.3, default_cycles=3)
    amp = cue.amplitude
    fractions = np.array([0.0, 0.12, 0.5, 0.88, 1.0])
    offsets = np.array([[0.0, 0.0, 0.0], [0.0, 0.06, 0.02], [0.0, 0.30 * amp, 0.36 * amp], [0.0, 0.06, 0.02],
                        [0.0, 0.0, 0.0]])
    pitches = np.radians([0.0, 0.0, -20.0, 0.0, 0.0])
    track = _start(cue)
    keyed = np.concatenate((offsets, pitches[:, None]), axis=1)
    times, keys = cycle_keys(when, cycles, fractions, keyed, np.zeros(4))
    series = easing.interpolate_keys(times, keys, cue.frames, 0.3)
    _lift_foot(track, foot, series[:, :3], series[:, 3])
    return track


# --- jumps --------------------------------------------------------------------------------

_GRAVITY = 9.81


@dataclasses.dataclass
class Jumps:
    """A track of repeated jumps and, per frame, where each jump is."""

    track: SegmentTrack
    airborne: np.ndarray  # (n,) bool
    cycle: np.ndarray  # (n,) phase within the current jump's cycle, 0..1 (-1 outside the jumps)
    flight: np.ndarray  # (n,) progress of the current flight, 0 before take-off .. 1 after landing
    rise: np.ndarray  # (n,) height gained in flight, m


def _ballistic(cue: Cue, count: int, when: Timing, height: float, crouch: float, feet: tuple[int, ...],
               advance: float = 0.0) -> Jumps:
    """``count`` jumps on ``feet``: dip, push off the toes, fly a parabola, land toes first and absorb.

    ``advance`` is the distance travelled forward per jump; only airborne frames travel, so
    planted feet never slide.
    """
    track = _start(cue)
    n = cue.frames
    cycle_frames = (when.release - when.peak) / count
    flight_frames = min(2.0 * np.sqrt(2.0 * height / _GRAVITY) * FPS, 0.55 * cycle_frames)
    phase = (easing.frames(n) - when.peak) / cycle_frames
    inside = (phase >= 0) & (phase < count)
    cycle = np.where(inside, phase - np.floor(np.clip(phase, 0, count - 1)), -1.0)
    takeoff = 0.5 - 0.5 * flight_frames / cycle_frames
    landing = 0.5 + 0.5 * flight_frames / cycle_frames
    airborne = (cycle >= takeoff) & (cycle <= landing)
    flight = np.where(inside, np.clip((cycle - takeoff) / (landing - takeoff), 0.0, 1.0), 0.0)
    rise = np.where(airborne, 4.0 * height * flight * (1.0 - flight), 0.0)
    before = inside & (cycle < takeoff)
    after = inside & (cycle > landing)
    dip = np.zeros(n)
    dip[before] = np.sin(np.pi * cycle[before] / takeoff) ** 2
    dip[after] = np.sin(np.pi * (cycle[after] - landing) / (1.0 - landing)) ** 2
    track.root[:, 1] += rise - crouch * dip
    # Heels rise through the push-off, stay up in the air and come down after the landing.
    edge = 0.12
    heel = np.radians(40.0) * np.where(
        inside, easing.smoothstep((cycle - takeoff + edge) / edge) * easing.smoothstep((landing + edge - cycle) / edge),
        0.0)
    # Feet tuck up in the air, clear of the floor even on small hops.
    tuck = max(0.5 * height, 0.08) * np.sin(np.pi * flight) ** 2 * airborne
    for foot in feet:
        track.toes[:, foot, 1] += np.maximum(rise - ik.ankle_rise(heel), 0.0) + tuck
        track.foot_pitch[:, foot] += heel
    if advance:
        travelled = np.cumsum(airborne.astype(float))
        distance = advance * count * travelled / max(travelled[-1], 1.0)
        track.root[:, 2] += distance
        track.toes[:, :, 2] += distance[:, None]
    return Jumps(track, airborne, cycle, flight, rise)


def _jump_arms(jumps: Jumps, when: Timing, n: int) -> None:
    # Arms swing back in the dip and forward-up through the take-off.
    swing = np.where(jumps.cycle >= 0, 0.5 - 0.5 * np.cos(2.0 * np.pi * np.clip(jumps.cycle, 0, 1)), 0.0)
    back, up = arm(35.0, -90.0, 0.0, 15.0), arm(110.0, 80.0, 0.0, 20.0)
    series = back + (up - back) * swing[:, None, None]
    for side in (LEFT, RIGHT):
        _move_arm(jumps.track, side, series, when.envelope(n))


def perform_jump_in_place(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Jump straight up ``repetitions`` times; amplitude sets the height."""
    count, when = cycles_and_timing(cue, 1.1, 0.3, 0.3, default_cycles=2)
    jumps = _ballistic(cue, count, when, 0.12 + 0.12 * cue.amplitude, 0.12, (LEFT, RIGHT))
    _jump_arms(jumps, when, cue.frames)
    return jumps.track


def perform_jump_forward(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Two-footed jumps forward, about half a metre each (scaled by amplitude)."""
    count, when = cycles_and_timing(cue, 1.3, 0.3, 0.3, default_cycles=1)
    jumps = _ballistic(cue, count, when, 0.15 + 0.1 * cue.amplitude, 0.14, (LEFT, RIGHT),
                       advance=0.55 * cue.amplitude)
    _jump_arms(jumps, when, cue.frames)
    return jumps.track


def perform_hop(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Hop on the named foot with the other one held up behind."""
    stand = cue.side(RIGHT)
    raised = 1 - stand
    count, when = cycles_and_timing(cue, 0.6, 0.4, 0.4, default_cycles=4)
    jumps = _ballistic(cue, count, when, 0.08 + 0.04 * cue.amplitude, 0.06, (stand,))
    track = jumps.track
    n = cue.frames
    env = when.envelope(n)
    track.toes[:, raised, 1] += 0.30 * env + jumps.rise
    track.toes[:, raised, 2] -= 0.10 * env
    track.foot_pitch[:, raised] += np.radians(40.0) * env
    _shift_weight(track, stand, env)
    for side in (LEFT, RIGHT):
        _move_arm(track, side, arm(35.0, 20.0, 0.0, 40.0), env)
    return track


def perform_jumping_jacks(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Jump the feet apart with the arms overhead, then back together: one repetition."""
    count, when = cycles_and_timing(cue, 1.0, 0.3, 0.3, default_cycles=4)
    jumps = _ballistic(cue, 2 * count, when, 0.1, 0.05, (LEFT, RIGHT))
    track = jumps.track
    n = cue.frames
    hop = np.floor(np.clip((easing.frames(n) - when.peak) / ((when.release - when.peak) / (2 * count)),
                           0, 2 * count - 1)).astype(int)
    opening = hop % 2 == 0
    # Feet open (close) in the middle of the even (odd) hops' flights, when they are clear of the floor.
    feet_moving = easing.smoothstep((jumps.flight - 0.25) / 0.5)
    feet = np.where(jumps.cycle < 0, 0.0, np.where(opening, feet_moving, 1.0 - feet_moving))
    for foot in (LEFT, RIGHT):
        track.toes[:, foot, 0] += _SIGN[foot] * 0.22 * cue.amplitude * feet
    # Arms sweep up (down) over the whole hop.
    arms_moving = easing.smoothstep(jumps.cycle)
    arms = np.where(jumps.cycle < 0, 0.0, np.where(opening, arms_moving, 1.0 - arms_moving))
    up = arm(170.0, 0.0, 0.0, 10.0)
    down = poses.hanging_arm(cue.style)
    for side in (LEFT, RIGHT):
        _move_arm(track, side, down + (up - down) * arms[:, None, None], 1.0)
    return track


# --- composites ------------------------------------------------------------------------------

def _walk_cue(cue: Cue, family: str) -> Cue:
    return dataclasses.replace(cue, family=family)


def _layer_arm(track: SegmentTrack, cue: Cue, action: SegmentTrack, sides: tuple[int, ...]) -> SegmentTrack:
    """Put ``action``'s arms over the gait's: fully while the action is away from rest."""
    rest = cue.start.angles
    for side in sides:
        moved = arm_of(action.angles, side)
        distance = np.linalg.norm((moved - arm_of(rest[None], side)).reshape(len(moved), -1), axis=-1)
        weight = easing.smoothstep(distance / max(float(distance.max()), 1e-6) / 0.5)
        track.angles = put_arm(track.angles, side, moved, weight)
    track.angles[:, rig.NECK] += action.angles[:, rig.NECK] - rest[rig.NECK]
    return track


def _in_place(cue: Cue) -> Cue:
    return dataclasses.replace(cue, start=poses.stance(BodyState.STANDING, cue.style))


def perform_walk_and_wave(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Walk while waving the named hand."""
    walking = gait.perform_travel(_walk_cue(cue, "walk"), rng)
    return _layer_arm(walking, cue, perform_wave(_in_place(cue), rng), _arm_sides(cue))


def perform_walk_and_raise_arm(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Walk with the named arm raised overhead, kept up until the walk ends.

    Held for the whole segment, not for a raise's 1.2-2 s: the texts say "keeps his left arm
    raised while walking", and a "keep going" segment performed in one run with it showed the
    walk with the arm down (corpus version 3).
    """
    walking = gait.perform_travel(_walk_cue(cue, "walk"), rng)
    raised = _raise_arms(_in_place(cue), rng, hold_whole_segment=True)
    return _layer_arm(walking, cue, raised, _arm_sides(cue))


def perform_walk_and_clap(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Walk while clapping."""
    walking = gait.perform_travel(_walk_cue(cue, "walk"), rng)
    return _layer_arm(walking, cue, perform_clap(_in_place(cue), rng), (LEFT, RIGHT))


def perform_jog_and_punch(cue: Cue, rng: np.random.Generator) -> SegmentTrack:
    """Jog while throwing punches."""
    jogging = gait.perform_travel(_walk_cue(cue, "jog"), rng)
    return _layer_arm(jogging, cue, perform_punch(_in_place(cue), rng), (LEFT, RIGHT))


PERFORMERS = {
    "wave": perform_wave,
    "raise_arms": perform_raise_arms,
    "clap": perform_clap,
    "punch": perform_punch,
    "throw": perform_throw,
    "reach": perform_reach,
    "point": perform_point,
    "salute": perform_salute,
    "touch_face": perform_touch_face,
    "touch_head": perform_touch_head,
    "touch_knees": perform_touch_knees,
    "cross_arms": perform_cross_arms,
    "stretch": perform_stretch,
    "shrug": perform_shrug,
    "bow": perform_bow,
    "nod": perform_nod,
    "shake_head": perform_shake_head,
    "look_around": perform_look_around,
    "idle": perform_idle,
    "kick": perform_kick,
    "squat": perform_squat,
    "lunge": perform_lunge,
    "knee_raise": perform_knee_raise,
    "stand_on_one_leg": perform_stand_on_one_leg,
    "stomp": perform_stomp,
    "leg_swing_seated": perform_leg_swing_seated,
    "hop": perform_hop,
    "jump_forward": perform_jump_forward,
    "jump_in_place": perform_jump_in_place,
    "jumping_jacks": perform_jumping_jacks,
    "walk_and_wave": perform_walk_and_wave,
    "walk_and_raise_arm": perform_walk_and_raise_arm,
    "walk_and_clap": perform_walk_and_clap,
    "jog_and_punch": perform_jog_and_punch,
}
