"""Does each segment do what its label says? Attribute checks from joints and corpus labels.

The built-in corpus labels every segment with what it shows (family, side, direction, distance,
turn angle, body states). :func:`check_segment` measures a generated segment's joints and checks
every attribute its label fixes:

* **action**: the family's signature: locomotion travels (a circle also turns), a turn turns,
  jumps are airborne, a wave or a raise lifts the acting wrist above the shoulder, a touch
  brings the wrist to the head, knees or face, a squat or a lunge lowers the pelvis, a kick
  swings the foot forward, a bow tilts the trunk, a transition ends in its state, and so on
  (:data:`SIGNATURES`);
* **direction**: forward / backward / left / right travel relative to the facing at the
  segment's first frame, the sign of a turn or a circle, the side a reach or a point goes to;
* **side**: which limb moves more (the acting wrist or ankle; for one-legged stances and hops,
  the supporting leg, see :func:`~seqmotion.evaluation.context.acting_side`), for labels that
  name left or right;
* **distance**: the travelled distance is at least :data:`MIN_DISTANCE_FRACTION` of the labelled
  one (and not more than :data:`MAX_DISTANCE_FACTOR` times it);
* **angle**: the turn angle is within :data:`ANGLE_TOLERANCE_DEG` of the labelled one;
* **final state**: the body state at the segment's end (pelvis height, knees, feet).

Head actions have no face joint to look at (HumanML3D has none): nodding, shaking the head and
looking around are checked by the head joint's path relative to the neck in the body frame, which
the corpus's neck rotation moves by at least 9 cm and a still head by at most 6.

The same checker runs on the corpus's real motions; how close they score to 1 bounds what it
can tell (the tests require at least 0.98).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from seqmotion import skeleton as sk
from seqmotion.data import SequentialSample
from seqmotion.data.sequential import TEMPLATE_DIR
from seqmotion.errors import DataFormatError, InputError
from seqmotion.evaluation.context import STATE_WINDOW, acting_side, classify_state
from seqmotion.evaluation.metrics import Estimate, confidence_interval
from seqmotion.fileio import read_json
from seqmotion.representation import features_to_joints
from seqmotion.synth.grammar import test_only_template_ids

if TYPE_CHECKING:
    from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline
from seqmotion.data.labels import BodyState, Category, Direction, Reference, SegmentLabel, Side

_J = sk.JOINT_INDEX

ATTRIBUTES = ("action", "direction", "side", "distance", "angle", "final_state")

# Distance: the labelled distance is a target the animation reaches within a few percent.
MIN_DISTANCE_FRACTION = 0.7
MAX_DISTANCE_FACTOR = 1.5
ANGLE_TOLERANCE_DEG = 30.0


# Measurements ----------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SegmentMeasures:
    """What the checks read off one segment's joints (metres, degrees)."""

    forward_m: float  # pelvis displacement along the first frame's facing
    leftward_m: float  # ... and to the first frame's left
    path_m: float  # horizontal pelvis path length
    turn_deg: float  # facing change, first to last frame (left positive)
    peak_turn_deg: float  # the facing change of largest magnitude, with its sign
    airborne_m: float  # highest the lower foot gets above the segment's floor
    wrist_above_shoulder_m: tuple[float, float]  # (left, right) peak wrist height over its shoulder
    wrist_reach_m: tuple[float, float]  # (left, right) peak horizontal wrist distance from its shoulder
    wrist_reach_lateral_m: tuple[float, float]  # ... its body-frame x (left positive) at that peak
    wrist_to_head_m: tuple[float, float]  # (left, right) closest wrist-head distance
    wrist_to_knee_m: float  # closest either wrist gets to either knee
    wrists_apart_min_m: float  # closest the wrists get to each other
    wrists_crossed_m: float  # largest (right wrist x - left wrist x) in the body frame (crossing)
    wrists_above_head_m: float  # peak height of the lower wrist over the head
    shoulder_rise_m: float  # peak rise of the shoulders over the spine, from the first frame
    trunk_tilt_deg: float  # peak forward tilt of pelvis->neck from the first frame's
    pelvis_drop_m: float  # largest fall of the pelvis below an earlier height
    pelvis_rise_m: float  # largest rise of the pelvis above an earlier height
    ankle_forward_m: tuple[float, float]  # (left, right) peak ankle distance in front of the pelvis
    knee_rise_m: tuple[float, float]  # (left, right) peak knee rise over its first-frame height
    foot_lift_m: tuple[float, float]  # (left, right) peak foot height over the floor
    ankle_path_m: tuple[float, float]  # (left, right) ankle path relative to the pelvis
    wrist_path_m: tuple[float, float]  # (left, right) wrist path relative to the pelvis
    head_path_m: float  # head path relative to the neck, in the body frame


def _body_frame(joints: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Joints relative to the pelvis, rotated so each frame faces +Z (left is +X)."""
    rel = joints - joints[:, _J["pelvis"] : _J["pelvis"] + 1]
    cos, sin = np.cos(heading)[:, None], np.sin(heading)[:, None]
    x = cos * rel[..., 0] - sin * rel[..., 2]
    z = sin * rel[..., 0] + cos * rel[..., 2]
    return np.stack((x, rel[..., 1], z), axis=-1)


def _path(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=-1).sum()) if len(points) > 1 else 0.0


def measure_segment(joints: np.ndarray) -> SegmentMeasures:
    """Measure one segment (T, 22, 3) in metres, Y up; see :class:`SegmentMeasures`."""
    joints = np.asarray(joints, dtype=np.float64)
    heading = heading_angles(joints)
    local = _body_frame(joints, heading)
    pelvis = joints[:, _J["pelvis"]]
    start_heading = float(np.mean(heading[: min(3, len(heading))]))
    displacement = (pelvis[-1] - pelvis[0])[[0, 2]]
    forward = np.array([np.sin(start_heading), np.cos(start_heading)])
    left = np.array([np.cos(start_heading), -np.sin(start_heading)])
    turn = np.degrees(heading - start_heading)

    feet = {side: np.minimum(joints[:, _J[f"{side}_ankle"], 1], joints[:, _J[f"{side}_foot"], 1])
            for side in ("left", "right")}
    floor = min(feet["left"].min(), feet["right"].min())
    lower_foot = np.minimum(feet["left"], feet["right"]) - floor

    def per_side(fn: Callable[[str], float]) -> tuple[float, float]:
        return fn("left"), fn("right")

    def above_shoulder(side: str) -> float:
        return float(np.max(joints[:, _J[f"{side}_wrist"], 1] - joints[:, _J[f"{side}_shoulder"], 1]))

    def reach(side: str) -> tuple[float, float]:
        offset = local[:, _J[f"{side}_wrist"]] - local[:, _J[f"{side}_shoulder"]]
        horizontal = np.linalg.norm(offset[:, [0, 2]], axis=-1)
        peak = int(np.argmax(horizontal))
        return float(horizontal[peak]), float(offset[peak, 0])

    def to_head(side: str) -> float:
        return float(np.min(np.linalg.norm(joints[:, _J[f"{side}_wrist"]] - joints[:, _J["head"]], axis=-1)))

    wrists = [joints[:, _J[f"{s}_wrist"]] for s in ("left", "right")]
    knees = [joints[:, _J[f"{s}_knee"]] for s in ("left", "right")]
    wrist_to_knee = min(float(np.min(np.linalg.norm(w - k, axis=-1))) for w in wrists for k in knees)
    shoulders = 0.5 * (joints[:, _J["left_shoulder"], 1] + joints[:, _J["right_shoulder"], 1])
    shoulder_height = shoulders - joints[:, _J["spine3"], 1]
    trunk_local = local[:, _J["neck"]]
    forward_tilt = np.degrees(np.arctan2(trunk_local[:, 2], trunk_local[:, 1]))
    reaches = per_side(lambda s: reach(s)[0])
    lateral = per_side(lambda s: reach(s)[1])
    head_local = local[:, _J["head"]] - local[:, _J["neck"]]
    return SegmentMeasures(
        forward_m=float(displacement @ forward),
        leftward_m=float(displacement @ left),
        path_m=_path(pelvis[:, [0, 2]]),
        turn_deg=float(turn[-1]),
        peak_turn_deg=float(turn[int(np.argmax(np.abs(turn)))]),
        airborne_m=float(np.max(lower_foot)),
        wrist_above_shoulder_m=per_side(above_shoulder),
        wrist_reach_m=reaches,
        wrist_reach_lateral_m=lateral,
        wrist_to_head_m=per_side(to_head),
        wrist_to_knee_m=wrist_to_knee,
        wrists_apart_min_m=float(np.min(np.linalg.norm(wrists[0] - wrists[1], axis=-1))),
        wrists_crossed_m=float(np.max(local[:, _J["right_wrist"], 0] - local[:, _J["left_wrist"], 0])),
        wrists_above_head_m=float(np.max(np.minimum(wrists[0][:, 1], wrists[1][:, 1]) - joints[:, _J["head"], 1])),
        shoulder_rise_m=float(np.max(shoulder_height - shoulder_height[0])),
        trunk_tilt_deg=float(max(np.max(forward_tilt - forward_tilt[0]), 0.0)),
        pelvis_drop_m=float(np.max(np.maximum.accumulate(pelvis[:, 1]) - pelvis[:, 1])),
        pelvis_rise_m=float(np.max(pelvis[:, 1] - np.minimum.accumulate(pelvis[:, 1]))),
        ankle_forward_m=per_side(lambda s: float(np.max(local[:, _J[f"{s}_ankle"], 2]))),
        knee_rise_m=per_side(lambda s: float(np.max(joints[:, _J[f"{s}_knee"], 1] - joints[0, _J[f"{s}_knee"], 1]))),
        foot_lift_m=per_side(lambda s: float(np.max(feet[s] - floor))),
        ankle_path_m=per_side(lambda s: _path(local[:, _J[f"{s}_ankle"]])),
        wrist_path_m=per_side(lambda s: _path(local[:, _J[f"{s}_wrist"]])),
        head_path_m=_path(head_local),
    )


def heading_angles(joints: np.ndarray) -> np.ndarray:
    """Facing angle per frame (radians, unwrapped; turning left increases it).

    Forward is the horizontal perpendicular to the hip line: the left hip minus the right hip
    points to the body's left (+X at rest), forward is left × up (+Z at rest).
    """
    across = joints[:, _J["left_hip"]] - joints[:, _J["right_hip"]]
    # forward = left x up = (-across_z, 0, across_x); its angle from +Z toward +X:
    return np.unwrap(np.arctan2(-across[:, 2], across[:, 0]))


# Checks ----------------------------------------------------------------------------------------

# Pelvis travel (m) that a locomotion segment shows at least; a still figure shows ~0.
MIN_TRAVEL_M = 0.5


def _acting(label: SegmentLabel, pair: tuple[float, float], combine: Callable[[float, float], float] = max) -> float:
    """The value of the labelled side (both sides combined with ``combine`` for BOTH or no side)."""
    if label.side is Side.LEFT:
        return pair[0]
    if label.side is Side.RIGHT:
        return pair[1]
    return combine(*pair)


def _other(label: SegmentLabel, pair: tuple[float, float]) -> float:
    """The value of the side opposite the labelled one (the larger one without a side)."""
    if label.side is Side.LEFT:
        return pair[1]
    if label.side is Side.RIGHT:
        return pair[0]
    return max(pair)


def _both(label: SegmentLabel, pair: tuple[float, float]) -> float:
    return _acting(label, pair, min if label.side is Side.BOTH else max)


Signature = Callable[[SegmentMeasures, SegmentLabel], bool]

WAVE_WRIST_ABOVE_SHOULDER_M = -0.05

# What each family shows in the joints (thresholds in metres and degrees). Each was set between
# what a still figure shows and what every real corpus performance of the family shows (the
# tests check both).
SIGNATURES: Mapping[str, Signature] = {
    **{name: (lambda m, lab: m.path_m >= MIN_TRAVEL_M) for name in ("walk", "jog", "run", "tiptoe", "walk_sideways",
                                                                     "skip", "walk_s_shape")},
    "turn": lambda m, lab: abs(m.peak_turn_deg) >= 30.0,
    "walk_circle": lambda m, lab: m.path_m >= 1.0 and abs(m.peak_turn_deg) >= 120.0,
    "march": lambda m, lab: max(m.foot_lift_m) >= 0.2,
    "hop": lambda m, lab: m.airborne_m >= 0.08,
    "jump_forward": lambda m, lab: m.airborne_m >= 0.1 and m.path_m >= 0.3,
    "jump_in_place": lambda m, lab: m.airborne_m >= 0.1,
    "jumping_jacks": lambda m, lab: m.airborne_m >= 0.06 and m.wrists_above_head_m >= 0.1,
    # Corpus version 3 draws a wave's elevation per performance: the lowest real waves hold the
    # wrist 2 cm above the shoulder, a hanging arm 41-53 cm below it.
    "wave": lambda m, lab: _both(lab, m.wrist_above_shoulder_m) >= WAVE_WRIST_ABOVE_SHOULDER_M,
    "raise_arms": lambda m, lab: _both(lab, m.wrist_reach_m) >= 0.4,
    "clap": lambda m, lab: m.wrists_apart_min_m <= 0.12,
    "punch": lambda m, lab: _both(lab, m.wrist_reach_m) >= 0.45,
    "throw": lambda m, lab: _both(lab, m.wrist_above_shoulder_m) >= 0.1 and _both(lab, m.wrist_reach_m) >= 0.4,
    "reach": lambda m, lab: _both(lab, m.wrist_reach_m) >= 0.45,
    "point": lambda m, lab: _both(lab, m.wrist_reach_m) >= 0.45,
    "salute": lambda m, lab: _acting(lab, m.wrist_to_head_m, min) <= 0.18,
    "touch_face": lambda m, lab: _acting(lab, m.wrist_to_head_m, min) <= 0.2,
    "touch_head": lambda m, lab: _acting(lab, m.wrist_to_head_m, min) <= 0.22,
    # Real touches end 2-11 cm from the knee joint (the joint is inside the leg); a still
    # figure's wrists are 14-43 cm from it.
    "touch_knees": lambda m, lab: m.wrist_to_knee_m <= 0.12,
    "cross_arms": lambda m, lab: m.wrists_crossed_m >= 0.1,
    "stretch": lambda m, lab: min(m.wrist_above_shoulder_m) >= 0.1,
    "shrug": lambda m, lab: m.shoulder_rise_m >= 0.02,
    "bow": lambda m, lab: m.trunk_tilt_deg >= 10.0,
    "nod": lambda m, lab: m.head_path_m >= 0.075,
    "shake_head": lambda m, lab: m.head_path_m >= 0.075,
    "look_around": lambda m, lab: m.head_path_m >= 0.075,
    "kick": lambda m, lab: _acting(lab, m.ankle_forward_m) >= 0.5 and _acting(lab, m.foot_lift_m) >= 0.3,
    "squat": lambda m, lab: m.pelvis_drop_m >= 0.15,
    "lunge": lambda m, lab: m.pelvis_drop_m >= 0.15 and _acting(lab, m.ankle_forward_m) >= 0.3,
    "knee_raise": lambda m, lab: _acting(lab, m.knee_rise_m) >= 0.3,
    "stand_on_one_leg": lambda m, lab: _other(lab, m.foot_lift_m) >= 0.25,
    "stomp": lambda m, lab: _acting(lab, m.foot_lift_m) >= 0.15,
    "leg_swing_seated": lambda m, lab: _acting(lab, m.ankle_forward_m) >= 0.6 and _acting(lab, m.foot_lift_m) >= 0.15,
    "idle": lambda m, lab: m.path_m <= 0.6 and abs(m.peak_turn_deg) <= 30.0 and m.airborne_m <= 0.1,
    "sit_down": lambda m, lab: m.pelvis_drop_m >= 0.2,
    "kneel_down": lambda m, lab: m.pelvis_drop_m >= 0.2,
    "crouch_down": lambda m, lab: m.pelvis_drop_m >= 0.2,
    "lie_down": lambda m, lab: m.pelvis_drop_m >= 0.3,
    "stand_up": lambda m, lab: m.pelvis_rise_m >= 0.2,
    "get_up_from_floor": lambda m, lab: m.pelvis_rise_m >= 0.3,
    # Composites: the travel and the upper-body action on top of it.
    "walk_and_wave": lambda m, lab: (m.path_m >= MIN_TRAVEL_M
                                     and _both(lab, m.wrist_above_shoulder_m) >= WAVE_WRIST_ABOVE_SHOULDER_M),
    "walk_and_raise_arm": lambda m, lab: m.path_m >= MIN_TRAVEL_M and _both(lab, m.wrist_reach_m) >= 0.4,
    "walk_and_clap": lambda m, lab: m.path_m >= MIN_TRAVEL_M and m.wrists_apart_min_m <= 0.12,
    "jog_and_punch": lambda m, lab: m.path_m >= MIN_TRAVEL_M and _both(lab, m.wrist_reach_m) >= 0.45,
}

# Families whose label direction is a travel direction, and how it is read.
_TRAVEL_DIRECTION = frozenset({"walk", "jog", "run", "tiptoe", "walk_and_wave", "walk_sideways"})
_TURN_DIRECTION = frozenset({"turn", "walk_circle"})
_ARM_DIRECTION = frozenset({"reach", "point"})
# A reach or point to the side ends with the wrist this far (m) to that side of its shoulder.
SIDE_REACH_M = 0.2


def _direction_right(m: SegmentMeasures, label: SegmentLabel) -> bool:
    direction = label.direction
    if label.family in _TRAVEL_DIRECTION:
        along = {Direction.FORWARD: m.forward_m, Direction.BACKWARD: -m.forward_m,
                 Direction.LEFT: m.leftward_m, Direction.RIGHT: -m.leftward_m}[direction]  # type: ignore[index]
        across = abs(m.leftward_m if direction in (Direction.FORWARD, Direction.BACKWARD) else m.forward_m)
        return along > 0 and along > across
    if label.family in _TURN_DIRECTION:
        return (m.peak_turn_deg > 0) == (direction is Direction.LEFT)
    lateral = _acting(label, m.wrist_reach_lateral_m)
    if direction is Direction.FORWARD:
        return abs(lateral) < SIDE_REACH_M
    return lateral >= SIDE_REACH_M if direction is Direction.LEFT else lateral <= -SIDE_REACH_M


def applicable(label: SegmentLabel) -> tuple[str, ...]:
    """The attributes of :data:`ATTRIBUTES` that ``label`` fixes."""
    out = ["action"] if label.family in SIGNATURES else []
    if label.direction is not None and label.family in _TRAVEL_DIRECTION | _TURN_DIRECTION | _ARM_DIRECTION:
        out.append("direction")
    if label.spec.has_side and label.side in (Side.LEFT, Side.RIGHT):
        out.append("side")
    # A walk back goes to where the walk started, a distance its label only estimates.
    walk_back = label.reference is Reference.WALK_BACK
    if label.distance_m is not None and label.family in _TRAVEL_DIRECTION and not walk_back:
        out.append("distance")
    if label.angle_deg is not None and label.family == "turn":
        out.append("angle")
    out.append("final_state")
    return tuple(out)


def check_segment(joints: np.ndarray, label: SegmentLabel) -> dict[str, bool]:
    """Every attribute ``label`` fixes (see :func:`applicable`), checked on the segment's joints (T, 22, 3)."""
    m = measure_segment(joints)
    result: dict[str, bool] = {}
    for attribute in applicable(label):
        if attribute == "action":
            ok = SIGNATURES[label.family](m, label)
        elif attribute == "direction":
            ok = _direction_right(m, label)
        elif attribute == "side":
            ok = acting_side(joints, label.family) == label.side
        elif attribute == "distance":
            travelled = float(np.hypot(m.forward_m, m.leftward_m))
            ok = MIN_DISTANCE_FRACTION * label.distance_m <= travelled <= MAX_DISTANCE_FACTOR * label.distance_m
        elif attribute == "angle":
            ok = abs(abs(m.peak_turn_deg) - float(label.angle_deg)) <= ANGLE_TOLERANCE_DEG
        else:
            ok = classify_state(joints[-STATE_WINDOW:]) == label.state_after
        result[attribute] = bool(ok)
    return result


# Aggregation -----------------------------------------------------------------------------------

# Named views of the checks, each a (attribute, segment filter) pair, for the figures users ask
# about most. "overall" (every check of a segment right) and each attribute are always reported.
def _is(family: str) -> Callable[[SegmentLabel], bool]:
    return lambda label: label.family == family


VIEWS: Mapping[str, tuple[str, Callable[[SegmentLabel], bool]]] = {
    "locomotion_distance": ("distance", lambda label: True),
    "turn_sign": ("direction", _is("turn")),
    "turn_angle": ("angle", _is("turn")),
    "explicit_side": ("side", lambda label: label.reference is None),
    "other_side": ("side", lambda label: label.reference is Reference.OTHER_HAND),
    "stand_up_after_sitting": ("final_state", lambda label: label.state_before is BodyState.SITTING
                               and label.state_after is BodyState.STANDING),
}


@dataclasses.dataclass
class LabelFollowing:
    """Counts of right checks per attribute and view, and of segments with every check right."""

    right: dict[str, int] = dataclasses.field(default_factory=dict)
    total: dict[str, int] = dataclasses.field(default_factory=dict)
    # Per action family: segments with every check right, out of how many. The overall figure
    # is an average over ~50 families of very different difficulty; this says which ones fail.
    family_right: dict[str, int] = dataclasses.field(default_factory=dict)
    family_total: dict[str, int] = dataclasses.field(default_factory=dict)

    def add(self, label: SegmentLabel, checks: Mapping[str, bool]) -> None:
        def count(key: str, ok: bool) -> None:
            self.right[key] = self.right.get(key, 0) + int(ok)
            self.total[key] = self.total.get(key, 0) + 1

        every = all(checks.values())
        count("overall", every)
        self.family_right[label.family] = self.family_right.get(label.family, 0) + int(every)
        self.family_total[label.family] = self.family_total.get(label.family, 0) + 1
        for attribute, ok in checks.items():
            count(attribute, ok)
        for view, (attribute, applies) in VIEWS.items():
            if attribute in checks and applies(label):
                count(view, checks[attribute])
        if label.spec.category in (Category.LOCOMOTION, Category.COMPOSITE) and "action" in checks:
            count("locomotion_action", checks["action"])

    def merge(self, other: LabelFollowing) -> None:
        for key, count in other.total.items():
            self.total[key] = self.total.get(key, 0) + count
            self.right[key] = self.right.get(key, 0) + other.right.get(key, 0)
        for family, count in other.family_total.items():
            self.family_total[family] = self.family_total.get(family, 0) + count
            self.family_right[family] = self.family_right.get(family, 0) + other.family_right.get(family, 0)

    def accuracies(self) -> dict[str, float]:
        """Share of right checks per key (NaN where nothing was checked), ``overall`` first."""
        keys = ["overall", *ATTRIBUTES, *VIEWS, "locomotion_action"]
        return {key: (self.right.get(key, 0) / self.total[key] if self.total.get(key) else float("nan"))
                for key in keys}

    def family_accuracies(self) -> dict[str, float]:
        """Per action family, the share of its segments with every check right (families seen only)."""
        return {family: self.family_right.get(family, 0) / total for family, total in sorted(self.family_total.items())}

    def as_dict(self) -> dict[str, dict[str, float]]:
        accuracy = self.accuracies()
        return {key: {"accuracy": value, "checks": self.total.get(key, 0)} for key, value in accuracy.items()}


def check_motion(joints: np.ndarray, boundaries: Sequence[int], labels: Sequence[SegmentLabel],
                 held_out: Sequence[bool] | None = None) -> tuple[LabelFollowing, LabelFollowing]:
    """Check every segment of one continuous motion; (all segments, held-out-template segments).

    ``boundaries`` are the segments' first frames (the first is 0). ``held_out[k]`` says whether
    segment k's caption was worded by a template the training split never uses.
    """
    if len(boundaries) != len(labels):
        raise ValueError(f"{len(boundaries)} boundaries for {len(labels)} labels")
    ends = [*boundaries[1:], len(joints)]
    everything, unseen = LabelFollowing(), LabelFollowing()
    for k, label in enumerate(labels):
        segment = joints[boundaries[k]:ends[k]]
        if len(segment) < STATE_WINDOW:
            continue
        checks = check_segment(segment, label)
        everything.add(label, checks)
        if held_out is not None and held_out[k]:
            unseen.add(label, checks)
    return everything, unseen


# Over a test split -------------------------------------------------------------------------------


def held_out_segments(data_root: str | os.PathLike[str], sample: SequentialSample) -> list[bool] | None:
    """Per segment of ``sample``: was its caption worded by a test-only grammar template?

    Read from the corpus's ``templates/<name>.json``; None for data without it (corpora written
    before it existed, other datasets).
    """
    path = Path(data_root) / TEMPLATE_DIR / f"{sample.name}.json"
    if not path.is_file():
        return None
    ids = read_json(path, what="template file")
    if not isinstance(ids, list) or len(ids) != sample.num_segments or not all(isinstance(i, str) for i in ids):
        raise DataFormatError(f"{path} must list one template id per segment ({sample.num_segments})")
    return [i in test_only_template_ids(i.rsplit(".", 1)[0]) for i in ids]


def sample_labels(sample: SequentialSample) -> list[SegmentLabel]:
    """The structured labels of every segment; InputError for data without them."""
    labels = [segment.label for segment in sample.segments]
    if any(label is None for label in labels):
        raise InputError(f"sample {sample.name} has no structured labels; label checks need the built-in corpus")
    return [SegmentLabel.from_json(label) for label in labels]  # type: ignore[arg-type]


@dataclasses.dataclass(frozen=True)
class LabelFollowingReport:
    """Label following of real and generated motion; generated figures as mean ± 95% CI over seeds."""

    real: dict[str, float]
    real_held_out: dict[str, float]
    generated: dict[str, Estimate]
    generated_held_out: dict[str, Estimate]
    checks: dict[str, int]  # checks per key, per seed
    held_out_checks: dict[str, int]
    seeds: int
    # Per action family (all templates): segments per seed, real and generated overall.
    family_segments: dict[str, int] = dataclasses.field(default_factory=dict)
    family_real: dict[str, float] = dataclasses.field(default_factory=dict)
    family_generated: dict[str, Estimate] = dataclasses.field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        def estimates(values: Mapping[str, Estimate]) -> dict[str, dict[str, float]]:
            return {k: {"mean": v.mean, "ci95": v.half_width} for k, v in values.items()}
        return {"seeds": self.seeds, "checks": self.checks, "held_out_checks": self.held_out_checks,
                "real": self.real, "real_held_out": self.real_held_out,
                "generated": estimates(self.generated), "generated_held_out": estimates(self.generated_held_out),
                "families": {family: {"segments": self.family_segments[family], "real": self.family_real[family],
                                      "generated": {"mean": value.mean, "ci95": value.half_width}}
                             for family, value in self.family_generated.items()}}

    def table(self) -> str:
        """Markdown: one row per key; columns real, generated (all templates) and held-out templates."""
        lines = ["| check | segments | real | generated | held-out templates: real | generated |",
                 "|---|---|---|---|---|---|"]
        for key, value in self.generated.items():
            held = self.generated_held_out.get(key)
            lines.append(f"| {key} | {self.checks.get(key, 0)} | {self.real[key]:.3f} | {value.format()} | "
                         f"{self.real_held_out.get(key, float('nan')):.3f} | "
                         f"{held.format() if held is not None else 'n/a'} |")
        return "\n".join(lines)

    def family_table(self) -> str:
        """Markdown: every check of a segment right, per action family, the worst-followed first."""
        lines = ["| family | segments | real | generated |", "|---|---|---|---|"]
        for family, value in sorted(self.family_generated.items(), key=lambda item: (item[1].mean, item[0])):
            lines.append(f"| {family} | {self.family_segments[family]} | {self.family_real[family]:.3f} | "
                         f"{value.format()} |")
        return "\n".join(lines)


GenerateFn = Callable[[SequentialSample, int], tuple[np.ndarray, list[int]]]


def pipeline_generator(pipeline: SequentialMotionPipeline, options: GenerationOptions) -> GenerateFn:
    """A :data:`GenerateFn` that gives ``pipeline`` each sample's real texts and durations,
    generated with ``options`` at the seed the caller asks for."""
    def generate(sample: SequentialSample, seed: int) -> tuple[np.ndarray, list[int]]:
        texts = [segment.caption.text for segment in sample.segments]
        seconds = [segment.length / pipeline.fps for segment in sample.segments]
        motion = pipeline(texts, seconds, options.replace(seed=seed)).motions[0]
        return motion.joints, [span.start for span in motion.spans]

    return generate


def evaluate_label_following(samples: Sequence[SequentialSample], data_root: str | os.PathLike[str] | None,
                             generate: GenerateFn, seeds: Sequence[int]) -> LabelFollowingReport:
    """Label following of ``generate(sample, seed) -> (joints, segment starts)`` over ``seeds``.

    Sequence i is generated with seed ``s + i`` for each s of ``seeds``. The real motions (their
    own features, recovered to joints) are checked once: how close they come to 1 is how far
    the checker can be trusted. ``data_root`` (the corpus folder) supplies the held-out template
    flags; without it the held-out rows are empty.
    """
    if not seeds:
        raise InputError("label following needs at least one seed")
    real, real_unseen = LabelFollowing(), LabelFollowing()
    per_seed: list[tuple[LabelFollowing, LabelFollowing]] = []
    prepared = []
    for sample in samples:
        labels = sample_labels(sample)
        held_out = None if data_root is None else held_out_segments(data_root, sample)
        bounds = [0, *np.cumsum(sample.segment_lengths)[:-1].tolist()]
        everything, unseen = check_motion(features_to_joints(sample.concatenated_features()), bounds, labels,
                                          held_out)
        real.merge(everything)
        real_unseen.merge(unseen)
        prepared.append((sample, labels, held_out))
    for seed in seeds:
        everything, unseen = LabelFollowing(), LabelFollowing()
        for index, (sample, labels, held_out) in enumerate(prepared):
            joints, starts = generate(sample, seed + index)
            a, b = check_motion(joints, starts, labels, held_out)
            everything.merge(a)
            unseen.merge(b)
        per_seed.append((everything, unseen))

    def estimates(which: int) -> dict[str, Estimate]:
        keys = per_seed[0][which].accuracies()
        return {key: confidence_interval([run[which].accuracies()[key] for run in per_seed]) for key in keys}

    # A generated segment too short to check is skipped, so a family counts where every seed has it.
    per_seed_families = [run[0].family_accuracies() for run in per_seed]
    families = {family: value for family, value in real.family_accuracies().items()
                if all(family in seen for seen in per_seed_families)}
    family_generated = {family: confidence_interval([seen[family] for seen in per_seed_families])
                        for family in families}
    return LabelFollowingReport(real=real.accuracies(), real_held_out=real_unseen.accuracies(),
                                generated=estimates(0), generated_held_out=estimates(1),
                                checks=dict(per_seed[0][0].total), held_out_checks=dict(per_seed[0][1].total),
                                seeds=len(seeds), family_segments=dict(real.family_total),
                                family_real=families, family_generated=family_generated)
