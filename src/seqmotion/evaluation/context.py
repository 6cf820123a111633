"""Did the motion do what the *previous* text implied? Checks from joints and corpus labels.

The built-in corpus stores a structured label for every segment (family, side, body state
before and after). Two kinds of segment can only be right if the model used the previous
text (the paper's motivating case):

* **state-dependent**: the body state carries over or changes ("wave" while seated, "walk"
  after sitting, which needs standing up first). Checked from the pose at the segment's end:
  pelvis height, knee height and thigh angle classify standing / sitting / kneeling /
  crouching / lying.
* **other hand** (or foot): "now with the other hand" names no side; the acting limb must be the
  opposite of the previous text's. The acting wrist (or ankle, for leg actions) is the one that
  moves more relative to the body; for one-legged stances and hops, whose side names the leg
  the body stands on, it is the lower foot; for raised arms, which are held up, the wrist
  higher above its shoulder; for kneeling, the knee lower over the segment's last quarter.

The same checks run on the real motions first; their accuracy there says how much to trust
the checker (it should be near 1).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from seqmotion import skeleton as sk
from seqmotion.data.labels import BodyState, Reference, SegmentLabel, Side

_J = sk.JOINT_INDEX
# Frames at the end of a segment whose median pose decides its final state.
STATE_WINDOW = 8

# Pose thresholds (metres, degrees), chosen from the corpus's real motions (see the tests).
LYING_MAX_PELVIS = 0.32
STANDING_MIN_PELVIS = 0.72
KNEELING_MAX_KNEE = 0.16
# Seated feet are in front of the chair; crouched feet are under the pelvis.
SITTING_MIN_FEET_OFFSET = 0.26

# Families whose side names a leg, and those where that leg is the supporting one.
LEG_FAMILIES = frozenset({"kick", "stomp", "lunge", "knee_raise", "leg_swing_seated", "hop", "stand_on_one_leg",
                          "kneel_down"})
SUPPORTING_LEG_FAMILIES = frozenset({"hop", "stand_on_one_leg"})
# Families whose side names the knee that goes to the floor. Which ankle travels more reads the
# front foot's step as the acting leg once the feet rest behind the pelvis (corpus version 6:
# 0 of its kneel_down segments read right that way).
KNEELING_FAMILIES = frozenset({"kneel_down"})
# Families whose side names an arm held up: while walking, the other arm swings with the gait
# and travels further than the raised one (corpus version 4 holds the raise for the whole
# walk, and 25 of its 44 test walks with a raised arm read as the wrong side by movement).
RAISED_ARM_FAMILIES = frozenset({"raise_arms", "walk_and_raise_arm"})


def classify_state(joints: np.ndarray) -> BodyState:
    """Body state of a short window of poses (W, 22, 3), from its median pose."""
    pose = np.median(joints, axis=0)
    pelvis = pose[_J["pelvis"], 1]
    if pelvis < LYING_MAX_PELVIS:
        return BodyState.LYING
    if pelvis > STANDING_MIN_PELVIS:
        return BodyState.STANDING
    knees = min(pose[_J["left_knee"], 1], pose[_J["right_knee"], 1])
    if knees < KNEELING_MAX_KNEE:
        return BodyState.KNEELING
    feet = 0.5 * (pose[_J["left_ankle"]] + pose[_J["right_ankle"]])
    feet_offset = float(np.linalg.norm((pose[_J["pelvis"]] - feet)[[0, 2]]))
    return BodyState.SITTING if feet_offset > SITTING_MIN_FEET_OFFSET else BodyState.CROUCHING


def limb_activity(joints: np.ndarray, limb: str = "wrist") -> tuple[float, float]:
    """Path length (m) of the left and right ``limb`` joint relative to the pelvis and its heading.

    Relative to the pelvis so a walk's translation doesn't count; the horizontal heading is
    removed with the hip line so turning in place doesn't either.
    """
    hips = joints[:, _J["left_hip"]] - joints[:, _J["right_hip"]]
    yaw = np.arctan2(hips[:, 2], hips[:, 0])
    cos, sin = np.cos(-yaw), np.sin(-yaw)
    result = []
    for joint in (f"left_{limb}", f"right_{limb}"):
        rel = joints[:, _J[joint]] - joints[:, _J["pelvis"]]
        x = cos * rel[:, 0] - sin * rel[:, 2]
        z = sin * rel[:, 0] + cos * rel[:, 2]
        local = np.stack((x, rel[:, 1], z), axis=-1)
        result.append(float(np.linalg.norm(np.diff(local, axis=0), axis=-1).sum()))
    return result[0], result[1]


def acting_side(joints: np.ndarray, family: str) -> Side:
    """Which side performs ``family`` in this segment (see the module docstring)."""
    if family in KNEELING_FAMILIES:  # the knee lower over the last quarter: the one on the floor
        tail = joints[-max(len(joints) // 4, 1):]
        left, right = (float(tail[:, _J[f"{side}_knee"], 1].mean()) for side in ("left", "right"))
        return Side.LEFT if left < right else Side.RIGHT
    if family in SUPPORTING_LEG_FAMILIES:
        left = joints[:, _J["left_ankle"], 1].mean()
        right = joints[:, _J["right_ankle"], 1].mean()
        return Side.LEFT if left < right else Side.RIGHT
    if family in RAISED_ARM_FAMILIES:
        left, right = (float((joints[:, _J[f"{side}_wrist"], 1] - joints[:, _J[f"{side}_shoulder"], 1]).mean())
                       for side in ("left", "right"))
        return Side.LEFT if left > right else Side.RIGHT
    left, right = limb_activity(joints, "ankle" if family in LEG_FAMILIES else "wrist")
    return Side.LEFT if left > right else Side.RIGHT


def is_state_dependent(label: SegmentLabel) -> bool:
    """The right performance depends on the state left by the previous segments.

    True when the segment starts outside the default standing state (a seated wave, standing
    up from a chair) or needs a transition first because of that state (``prelude``). A plain
    "sit down" from standing is decided by its own text and is not counted.
    """
    return label.prelude is not None or label.state_before != BodyState.STANDING


@dataclasses.dataclass(frozen=True)
class ContextResult:
    """Per-kind counts of correct context-dependent segments."""

    state_correct: int = 0
    state_total: int = 0
    side_correct: int = 0
    side_total: int = 0

    @property
    def total(self) -> int:
        return self.state_total + self.side_total

    @property
    def accuracy(self) -> float:
        return (self.state_correct + self.side_correct) / self.total if self.total else float("nan")

    def __add__(self, other: ContextResult) -> ContextResult:
        pairs = zip(dataclasses.astuple(self), dataclasses.astuple(other), strict=True)
        return ContextResult(*(a + b for a, b in pairs))

    def as_dict(self) -> dict[str, float]:
        return {
            "state_accuracy": self.state_correct / self.state_total if self.state_total else float("nan"),
            "state_segments": self.state_total,
            "other_hand_accuracy": self.side_correct / self.side_total if self.side_total else float("nan"),
            "other_hand_segments": self.side_total,
            "context_accuracy": self.accuracy,
        }


def check_sequence(joints: np.ndarray, boundaries: Sequence[int], labels: Sequence[SegmentLabel]) -> ContextResult:
    """Check every context-dependent segment of one continuous motion.

    ``boundaries`` are the segments' first frames (the first is 0), ``labels`` their labels.
    Segment 0 has no previous text, so it is never counted.
    """
    ends = [*boundaries[1:], len(joints)]
    state_correct = state_total = side_correct = side_total = 0
    for k in range(1, len(labels)):
        label = labels[k]
        start, end = boundaries[k], ends[k]
        if end - start < STATE_WINDOW:
            continue
        segment = joints[start:end]
        if label.reference == Reference.OTHER_HAND and label.side in (Side.LEFT, Side.RIGHT):
            side_total += 1
            side_correct += acting_side(segment, label.family) == label.side
        elif is_state_dependent(label):
            state_total += 1
            state_correct += classify_state(segment[-STATE_WINDOW:]) == label.state_after
    return ContextResult(state_correct, state_total, side_correct, side_total)
