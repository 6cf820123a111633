"""Per-performance variation: who is moving and how, sampled once per sequence.

Two performances of the same labels differ through a :class:`Style` (tempo, ranges of
motion, posture, stance) and a smooth, low-frequency wobble of the trunk, head and arms
drawn from the style's own seed, so the same style always gives the same wobble.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from seqmotion.skeleton import FPS
from seqmotion.synth.animation import easing, rig


@dataclasses.dataclass(frozen=True)
class Style:
    """How one performer moves. All fields are plain numbers so a style is hashable and printable."""

    tempo: float = 1.0  # >1: quicker cadence and quicker actions
    amplitude: float = 1.0  # scales every range of motion
    stride: float = 1.0  # scales step length
    arm_swing: float = 1.0  # scales arm swing while walking
    lean_deg: float = 2.0  # forward lean of the trunk when upright
    stance_width: float = 0.11  # half distance between the ankles when standing (m)
    toe_out_deg: float = 6.0  # feet turned out from the heading
    knee_bend_deg: float = 5.0  # knee flexion when standing
    elbow_rest_deg: float = 12.0  # elbow flexion of relaxed arms
    head_pitch_deg: float = 0.0  # head up (<0) or down (>0)
    noise_deg: float = 1.5  # size of the smooth wobble
    noise_seed: int = 0
    weight_shift_m: float = 0.02  # size of the slow sideways / fore-aft drift of the pelvis when upright
    left_foot_first: bool = True  # which foot starts a gait
    reaction_frames: int = 3  # delay before an action starts
    feet_back_m: float = 0.05  # ankles behind the pelvis when standing (weight over the forefoot)


def sample_style(rng: np.random.Generator) -> Style:
    """Draw a plausible performer from ``rng``."""
    return Style(
        tempo=float(rng.uniform(0.88, 1.14)),
        amplitude=float(rng.uniform(0.85, 1.15)),
        stride=float(rng.uniform(0.9, 1.1)),
        arm_swing=float(rng.uniform(0.6, 1.4)),
        lean_deg=float(rng.uniform(-1.0, 5.0)),
        stance_width=float(rng.uniform(0.095, 0.13)),
        toe_out_deg=float(rng.uniform(2.0, 12.0)),
        knee_bend_deg=float(rng.uniform(6.0, 16.0)),  # version 5: 3-9; real knees stand 6 cm in front of the hips
        elbow_rest_deg=float(rng.uniform(12.0, 30.0)),  # version 5: 6-20; real hands hang 4 cm further forward
        head_pitch_deg=float(rng.uniform(-5.0, 8.0)),
        noise_deg=float(rng.uniform(0.8, 2.2)),
        noise_seed=int(rng.integers(0, 2**31 - 1)),
        weight_shift_m=float(rng.uniform(0.012, 0.035)),
        left_foot_first=bool(rng.integers(0, 2)),
        reaction_frames=int(rng.integers(1, 6)),
        # Drawn last so that the draws above keep their values. Real standing: the ankles 7 cm
        # behind the pelvis (Bandai clips), 4 cm in SMPL's template; version 5 had them under it.
        feet_back_m=float(rng.uniform(0.03, 0.08)),
    )


# Joints that wobble, with a relative weight (the arms sway more than the spine).
_NOISY_JOINTS = np.array([rig.PELVIS, *rig.SPINE, rig.NECK, *rig.COLLARS, *rig.SHOULDERS, *rig.ELBOWS])
_NOISE_WEIGHTS = np.array([0.4, 0.6, 0.6, 0.6, 1.8, 0.5, 0.5, 1.6, 1.6, 1.6, 1.6])
_KNOT_SECONDS = 1.5  # spacing of the random knots: the wobble has no faster component


def smooth_noise(style: Style, num_frames: int) -> np.ndarray:
    """Low-frequency angle offsets ``(num_frames, 22, 3)`` in radians for ``style``.

    A Catmull-Rom spline through random knots 1.5 s apart: smooth, small (``noise_deg``
    sets the spread) and different for every style seed.
    """
    noise_rng = np.random.default_rng(style.noise_seed)
    spacing = _KNOT_SECONDS * FPS
    count = int(np.ceil(num_frames / spacing)) + 2
    knots = noise_rng.normal(0.0, 1.0, size=(count, len(_NOISY_JOINTS), 3))
    # Start the spline at a random point between knots so styles do not all wobble in step.
    times = (np.arange(count) - noise_rng.uniform(0.0, 1.0)) * spacing
    wobble = easing.interpolate_keys(times, knots, num_frames)
    out = np.zeros((num_frames, rig.NUM_JOINTS, 3))
    out[:, _NOISY_JOINTS, :] = wobble * (np.radians(style.noise_deg) * _NOISE_WEIGHTS)[:, None]
    return out


_SHIFT_KNOT_SECONDS = 1.2


def weight_shift(style: Style, num_frames: int) -> np.ndarray:
    """Slow horizontal pelvis drift ``(num_frames, 2)`` (x, z) in metres for ``style``.

    Nobody stands still: the weight moves between the feet and the body sways over them, so
    the trunk and head move even while only an arm acts (real mocap: 0.03-0.3 m/s p95, where a
    corpus without this layer had 0.02). Drawn like :func:`smooth_noise`, from its own stream
    of the style's seed.
    """
    rng = np.random.default_rng([style.noise_seed, 1])
    spacing = _SHIFT_KNOT_SECONDS * FPS
    count = int(np.ceil(num_frames / spacing)) + 2
    knots = rng.normal(0.0, style.weight_shift_m, size=(count, 2))
    times = (np.arange(count) - rng.uniform(0.0, 1.0)) * spacing
    return easing.interpolate_keys(times, knots, num_frames)
