"""Physical plausibility of generated motions, measured on joint positions.

Each continuous sequence is measured once (:func:`measure_sequence`) and the results are
summed over the corpus (:class:`PlausibilityTotals`) into ``manifest.json``. Everything is
computed from joints alone, so the same checks apply to any motion, generated or captured:

* bone lengths against the target skeleton (max absolute error);
* feet below the floor (y = 0): the lowest foot joint, and the fraction of frames where a foot
  joint is more than 1 cm under it;
* skating: the mean horizontal slide per frame of foot joints that stay below 5 cm, i.e. feet
  that should be planted (target below 1 cm per frame);
* hinge limits: knee flexion within [-5, 160] degrees (negative = hyperextension; the few
  degrees of slack absorb the noise of a sign taken from positions on a nearly straight
  leg) and elbow flexion at most 160 degrees. Elbow hyperextension cannot be told from
  positions without the upper arm's twist, so only the upper limit is checked there;
* the median pelvis height of every segment that stays in one body state, per state.

Totals are plain sums and extrema combined in sequence order, so the manifest does not depend
on how sequences were split between worker processes.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from seqmotion import skeleton as sk
from seqmotion.data.labels import BodyState, Category, SegmentLabel

FOOT_JOINTS = sk.LEFT_FOOT_JOINTS + sk.RIGHT_FOOT_JOINTS  # ankles and toes
BELOW_FLOOR_TOLERANCE_M = 0.01
CONTACT_HEIGHT_M = 0.05
SKATING_TARGET_M = 0.01
BONE_ERROR_TARGET_M = 1e-5
KNEE_FLEXION_RANGE_DEG = (-5.0, 160.0)
ELBOW_FLEXION_MAX_DEG = 160.0

_J = sk.JOINT_INDEX
# (upper joint, hinge joint, lower joint) of each limb; left first.
_KNEES = ((_J["left_hip"], _J["left_knee"], _J["left_ankle"]), (_J["right_hip"], _J["right_knee"], _J["right_ankle"]))
_ELBOWS = (
    (_J["left_shoulder"], _J["left_elbow"], _J["left_wrist"]),
    (_J["right_shoulder"], _J["right_elbow"], _J["right_wrist"]),
)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def bone_length_error(joints: np.ndarray) -> float:
    """Largest absolute difference (m) between any bone's length and the target length."""
    parents = np.array(sk.PARENTS[1:])
    lengths = np.linalg.norm(joints[:, 1:] - joints[:, parents], axis=-1)
    return float(np.abs(lengths - sk.BONE_LENGTHS[1:]).max())


def hinge_angles(joints: np.ndarray, limbs: tuple[tuple[int, int, int], ...]) -> np.ndarray:
    """Unsigned flexion (T, len(limbs)) in degrees: 0 for a straight limb."""
    angles = []
    for upper, hinge, lower in limbs:
        proximal = _unit(joints[:, hinge] - joints[:, upper])
        distal = _unit(joints[:, lower] - joints[:, hinge])
        cosine = np.clip((proximal * distal).sum(-1), -1.0, 1.0)
        angles.append(np.degrees(np.arccos(cosine)))
    return np.stack(angles, axis=-1)


def knee_flexion(joints: np.ndarray) -> np.ndarray:
    """Signed knee flexion (T, 2) in degrees [left, right]; negative means hyperextended.

    A knee bends the shin backwards about the pelvis' left-right axis, so the sign is that of
    (thigh x shin) . (left hip - right hip). That axis stays valid seated, kneeling or lying.
    """
    lateral = joints[:, _J["left_hip"]] - joints[:, _J["right_hip"]]
    flexion = hinge_angles(joints, _KNEES)
    signs = []
    for hip, knee, ankle in _KNEES:
        bend = np.cross(joints[:, knee] - joints[:, hip], joints[:, ankle] - joints[:, knee])
        signs.append(np.where((bend * lateral).sum(-1) < 0.0, -1.0, 1.0))
    return flexion * np.stack(signs, axis=-1)


def elbow_flexion(joints: np.ndarray) -> np.ndarray:
    """Unsigned elbow flexion (T, 2) in degrees [left, right]."""
    return hinge_angles(joints, _ELBOWS)


def foot_slides(joints: np.ndarray) -> np.ndarray:
    """Horizontal slide (m) of every foot joint between consecutive frames where it stays below 5 cm.

    Returns a flat array of slides, one per (frame step, foot joint) that is planted in both frames.
    """
    feet = joints[:, list(FOOT_JOINTS)]
    low = feet[..., 1] < CONTACT_HEIGHT_M
    planted = low[1:] & low[:-1]
    step = np.linalg.norm((feet[1:] - feet[:-1])[..., [0, 2]], axis=-1)
    return step[planted]


def _is_steady(label: SegmentLabel) -> bool:
    return label.prelude is None and label.spec.category is not Category.TRANSITION


@dataclasses.dataclass(frozen=True)
class SequencePlausibility:
    """Measurements of one sequence, in a form that sums over sequences."""

    frames: int
    bone_error_max: float
    min_foot_height: float
    min_joint_height: float
    frames_foot_below: int
    planted_steps: int
    planted_slide_sum: float
    planted_slide_max: float
    knee_flexion_min: float
    knee_flexion_max: float
    elbow_flexion_max: float
    knee_violation_frames: int
    elbow_violation_frames: int
    # Median pelvis height of every steady segment (no state change inside), per state.
    pelvis_heights: tuple[tuple[BodyState, float], ...]


def measure_sequence(
    joints: np.ndarray, labels: Sequence[SegmentLabel], boundaries: Sequence[int]
) -> SequencePlausibility:
    """Measure one continuous sequence; ``boundaries`` are the first frames of its segments."""
    feet_y = joints[:, list(FOOT_JOINTS), 1]
    slides = foot_slides(joints)
    knees = knee_flexion(joints)
    elbows = elbow_flexion(joints)
    low, high = KNEE_FLEXION_RANGE_DEG
    ends = (*boundaries[1:], len(joints))
    pelvis = tuple(
        (label.state_before, float(np.median(joints[start:end, 0, 1])))
        for label, start, end in zip(labels, boundaries, ends, strict=True)
        if _is_steady(label)
    )
    return SequencePlausibility(
        frames=len(joints),
        bone_error_max=bone_length_error(joints),
        min_foot_height=float(feet_y.min()),
        min_joint_height=float(joints[..., 1].min()),
        frames_foot_below=int((feet_y < -BELOW_FLOOR_TOLERANCE_M).any(axis=1).sum()),
        planted_steps=int(slides.size),
        planted_slide_sum=float(slides.sum()),
        planted_slide_max=float(slides.max()) if slides.size else 0.0,
        knee_flexion_min=float(knees.min()),
        knee_flexion_max=float(knees.max()),
        elbow_flexion_max=float(elbows.max()),
        knee_violation_frames=int(((knees < low) | (knees > high)).any(axis=1).sum()),
        elbow_violation_frames=int((elbows > ELBOW_FLEXION_MAX_DEG).any(axis=1).sum()),
        pelvis_heights=pelvis,
    )


def _significant(value: float) -> float:
    # Six significant digits keep the manifest readable without hiding a 1e-7 error.
    return float(f"{value:.6g}")


@dataclasses.dataclass
class PlausibilityTotals:
    """Running corpus totals of :class:`SequencePlausibility`; :meth:`summary` is the manifest entry."""

    sequences: int = 0
    frames: int = 0
    bone_error_max: float = 0.0
    min_foot_height: float = np.inf
    min_joint_height: float = np.inf
    frames_foot_below: int = 0
    planted_steps: int = 0
    planted_slide_sum: float = 0.0
    planted_slide_max: float = 0.0
    knee_flexion_min: float = np.inf
    knee_flexion_max: float = -np.inf
    elbow_flexion_max: float = -np.inf
    knee_violation_frames: int = 0
    elbow_violation_frames: int = 0
    pelvis_by_state: dict[BodyState, list[float]] = dataclasses.field(default_factory=dict)

    def add(self, seq: SequencePlausibility) -> None:
        """Fold one sequence in (call in sequence order for reproducible sums)."""
        self.sequences += 1
        self.frames += seq.frames
        self.bone_error_max = max(self.bone_error_max, seq.bone_error_max)
        self.min_foot_height = min(self.min_foot_height, seq.min_foot_height)
        self.min_joint_height = min(self.min_joint_height, seq.min_joint_height)
        self.frames_foot_below += seq.frames_foot_below
        self.planted_steps += seq.planted_steps
        self.planted_slide_sum += seq.planted_slide_sum
        self.planted_slide_max = max(self.planted_slide_max, seq.planted_slide_max)
        self.knee_flexion_min = min(self.knee_flexion_min, seq.knee_flexion_min)
        self.knee_flexion_max = max(self.knee_flexion_max, seq.knee_flexion_max)
        self.elbow_flexion_max = max(self.elbow_flexion_max, seq.elbow_flexion_max)
        self.knee_violation_frames += seq.knee_violation_frames
        self.elbow_violation_frames += seq.elbow_violation_frames
        for state, height in seq.pelvis_heights:
            self.pelvis_by_state.setdefault(state, []).append(height)

    @property
    def mean_planted_slide(self) -> float:
        return self.planted_slide_sum / max(self.planted_steps, 1)

    def summary(self) -> dict[str, object]:
        """The corpus' plausibility figures and whether each meets its target (JSON-ready)."""
        frames = max(self.frames, 1)
        low, high = KNEE_FLEXION_RANGE_DEG
        pelvis = {
            state.value: {
                "segments": len(heights),
                "mean_m": _significant(float(np.mean(heights))),
                "min_m": _significant(float(np.min(heights))),
                "max_m": _significant(float(np.max(heights))),
            }
            for state in BodyState
            if (heights := self.pelvis_by_state.get(state))
        }
        hinge_ok = self.knee_violation_frames == 0 and self.elbow_violation_frames == 0
        return {
            "frames": self.frames,
            "bone_length_max_abs_error_m": _significant(self.bone_error_max),
            "min_foot_height_m": _significant(self.min_foot_height),
            "min_joint_height_m": _significant(self.min_joint_height),
            "frames_foot_below_floor_fraction": _significant(self.frames_foot_below / frames),
            "skating_mean_slide_m_per_frame": _significant(self.mean_planted_slide),
            "skating_max_slide_m_per_frame": _significant(self.planted_slide_max),
            "skating_planted_samples": self.planted_steps,
            "knee_flexion_deg": {
                "min": _significant(self.knee_flexion_min),
                "max": _significant(self.knee_flexion_max),
            },
            "elbow_flexion_deg": {"max": _significant(self.elbow_flexion_max)},
            "hinge_violation_frames": {
                "knee": self.knee_violation_frames,
                "elbow": self.elbow_violation_frames,
                "fraction": _significant((self.knee_violation_frames + self.elbow_violation_frames) / frames),
            },
            "pelvis_height_by_state": pelvis,
            "targets": {
                "bone_length_max_abs_error_m": BONE_ERROR_TARGET_M,
                "foot_below_floor_m": BELOW_FLOOR_TOLERANCE_M,
                "skating_mean_slide_m_per_frame": SKATING_TARGET_M,
                "skating_contact_height_m": CONTACT_HEIGHT_M,
                "knee_flexion_deg": [low, high],
                "elbow_flexion_max_deg": ELBOW_FLEXION_MAX_DEG,
            },
            "meets_targets": {
                "bone_lengths": self.bone_error_max < BONE_ERROR_TARGET_M,
                "feet_above_floor": self.min_foot_height >= -BELOW_FLOOR_TOLERANCE_M,
                "skating": self.mean_planted_slide < SKATING_TARGET_M,
                "hinge_limits": hinge_ok,
            },
        }
