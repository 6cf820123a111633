"""Structured labels of the built-in corpus: what each segment *is*, independent of wording.

This module is the contract between the three parts of the generator (:mod:`seqmotion.synth`):

* the script logic (:mod:`~seqmotion.synth.script`) decides a sequence of
  :class:`SegmentLabel` s, tracking the body state across segments;
* the animation vocabulary (:mod:`~seqmotion.synth.animation`) turns a label into joint
  rotations and a root trajectory;
* the text grammar (:mod:`~seqmotion.synth.grammar`) turns a label (and the previous one, for
  referential texts) into a caption with ``word/POS`` tokens.

Labels are also written next to every segment so metrics can check what a generated motion
should be (state, side, direction). It lives in :mod:`seqmotion.data`, not in the generator,
because training and evaluation read labels too and must not import the generator; it
imports nothing from :mod:`seqmotion.synth`.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Any


class BodyState(enum.StrEnum):
    """Persistent body states. A segment starts in one and ends in one (often the same)."""

    STANDING = "standing"
    SITTING = "sitting"  # on a chair
    KNEELING = "kneeling"
    CROUCHING = "crouching"
    LYING = "lying"  # on the floor, on the back


class Category(enum.StrEnum):
    LOCOMOTION = "locomotion"
    UPPER_BODY = "upper_body"
    LOWER_BODY = "lower_body"
    TRANSITION = "transition"  # changes the body state
    COMPOSITE = "composite"  # locomotion with an upper-body action layered on top


class Side(enum.StrEnum):
    LEFT = "left"
    RIGHT = "right"
    BOTH = "both"


class Speed(enum.StrEnum):
    SLOW = "slow"
    NORMAL = "normal"
    FAST = "fast"


class Direction(enum.StrEnum):
    FORWARD = "forward"
    BACKWARD = "backward"
    LEFT = "left"
    RIGHT = "right"


class Reference(enum.StrEnum):
    """Kinds of referential text that only the previous text can resolve."""

    OTHER_HAND = "other_hand"  # "now with the other hand": same action, opposite side
    AGAIN_FASTER = "again_faster"  # "do it again, faster": same action, faster
    AGAIN = "again"  # "do that again": same action, same parameters
    WALK_BACK = "walk_back"  # "walk back to where you started": undo the last displacement
    KEEP_GOING = "keep_going"  # "keep going": continue the previous locomotion


ALL_STATES = frozenset(BodyState)
UPRIGHT = frozenset({BodyState.STANDING})
SEATED_OR_STANDING = frozenset({BodyState.STANDING, BodyState.SITTING})
UPPER_BODY_STATES = frozenset({BodyState.STANDING, BodyState.SITTING, BodyState.KNEELING})


@dataclasses.dataclass(frozen=True)
class Family:
    """An action family: one kind of motion with its parameters.

    ``states`` are the states it can be performed in; a text asking for it in another state
    first includes the transition to ``states``' preferred member (the first listed in
    ``preferred_state``). ``params`` names which :class:`SegmentLabel` fields vary.
    """

    name: str
    category: Category
    states: frozenset[BodyState]
    params: tuple[str, ...] = ()
    preferred_state: BodyState = BodyState.STANDING
    end_state: BodyState | None = None  # for transitions: the state it ends in
    moves_root: bool = False  # displaces the pelvis horizontally
    has_side: bool = False


def _f(name: str, category: Category, states: frozenset[BodyState], params: tuple[str, ...] = (), **kw: Any) -> Family:
    return Family(name, category, states, params, **kw)


_LOCO = ("speed", "direction", "distance_m", "duration")
FAMILIES: tuple[Family, ...] = (
    # Locomotion (standing only; the script inserts "stand up" when needed).
    _f("walk", Category.LOCOMOTION, UPRIGHT, _LOCO, moves_root=True),
    _f("walk_sideways", Category.LOCOMOTION, UPRIGHT, _LOCO, moves_root=True),
    _f("turn", Category.LOCOMOTION, UPRIGHT, ("angle_deg", "direction", "speed", "duration")),
    _f("walk_circle", Category.LOCOMOTION, UPRIGHT, ("direction", "speed", "duration"), moves_root=True),
    _f("walk_s_shape", Category.LOCOMOTION, UPRIGHT, ("speed", "duration"), moves_root=True),
    _f("jog", Category.LOCOMOTION, UPRIGHT, _LOCO, moves_root=True),
    _f("run", Category.LOCOMOTION, UPRIGHT, _LOCO, moves_root=True),
    _f("tiptoe", Category.LOCOMOTION, UPRIGHT, _LOCO, moves_root=True),
    _f("march", Category.LOCOMOTION, UPRIGHT, ("speed", "repetitions", "duration")),
    _f("hop", Category.LOCOMOTION, UPRIGHT, ("side", "repetitions", "duration"), has_side=True),
    _f("skip", Category.LOCOMOTION, UPRIGHT, ("speed", "duration"), moves_root=True),
    _f("jump_forward", Category.LOCOMOTION, UPRIGHT, ("repetitions", "amplitude", "duration"), moves_root=True),
    _f("jump_in_place", Category.LOCOMOTION, UPRIGHT, ("repetitions", "amplitude", "duration")),
    _f("jumping_jacks", Category.LOCOMOTION, UPRIGHT, ("repetitions", "speed", "duration")),
    # Upper body (standing, seated or kneeling variants).
    _f("wave", Category.UPPER_BODY, UPPER_BODY_STATES, ("side", "repetitions", "speed", "duration"), has_side=True),
    _f("raise_arms", Category.UPPER_BODY, UPPER_BODY_STATES, ("side", "amplitude", "duration"), has_side=True),
    _f("clap", Category.UPPER_BODY, UPPER_BODY_STATES, ("repetitions", "speed", "duration")),
    _f("punch", Category.UPPER_BODY, UPRIGHT | {BodyState.KNEELING}, ("side", "repetitions", "speed", "duration"),
       has_side=True),
    _f("throw", Category.UPPER_BODY, UPRIGHT, ("side", "amplitude", "duration"), has_side=True),
    _f("reach", Category.UPPER_BODY, UPPER_BODY_STATES, ("side", "direction", "duration"), has_side=True),
    _f("point", Category.UPPER_BODY, UPPER_BODY_STATES, ("side", "direction", "duration"), has_side=True),
    _f("salute", Category.UPPER_BODY, SEATED_OR_STANDING, ("side", "duration"), has_side=True),
    _f("touch_face", Category.UPPER_BODY, UPPER_BODY_STATES, ("side", "duration"), has_side=True),
    _f("touch_head", Category.UPPER_BODY, UPPER_BODY_STATES, ("side", "duration"), has_side=True),
    _f("touch_knees", Category.UPPER_BODY, SEATED_OR_STANDING, ("duration",)),
    _f("cross_arms", Category.UPPER_BODY, UPPER_BODY_STATES, ("duration",)),
    _f("stretch", Category.UPPER_BODY, UPPER_BODY_STATES, ("amplitude", "duration")),
    _f("shrug", Category.UPPER_BODY, UPPER_BODY_STATES, ("repetitions", "duration")),
    _f("bow", Category.UPPER_BODY, SEATED_OR_STANDING, ("amplitude", "duration")),
    _f("nod", Category.UPPER_BODY, ALL_STATES - {BodyState.LYING}, ("repetitions", "duration")),
    _f("shake_head", Category.UPPER_BODY, ALL_STATES - {BodyState.LYING}, ("repetitions", "duration")),
    _f("look_around", Category.UPPER_BODY, ALL_STATES - {BodyState.LYING}, ("duration",)),
    # Lower body (standing).
    _f("kick", Category.LOWER_BODY, UPRIGHT, ("side", "repetitions", "amplitude", "duration"), has_side=True),
    _f("squat", Category.LOWER_BODY, UPRIGHT, ("repetitions", "amplitude", "speed", "duration")),
    _f("lunge", Category.LOWER_BODY, UPRIGHT, ("side", "repetitions", "duration"), has_side=True),
    _f("knee_raise", Category.LOWER_BODY, UPRIGHT, ("side", "repetitions", "duration"), has_side=True),
    _f("stand_on_one_leg", Category.LOWER_BODY, UPRIGHT, ("side", "duration"), has_side=True),
    _f("stomp", Category.LOWER_BODY, UPRIGHT, ("side", "repetitions", "duration"), has_side=True),
    _f("leg_swing_seated", Category.LOWER_BODY, frozenset({BodyState.SITTING}), ("side", "repetitions", "duration"),
       preferred_state=BodyState.SITTING, has_side=True),
    _f("idle", Category.UPPER_BODY, ALL_STATES, ("duration",)),
    # Transitions between body states.
    _f("sit_down", Category.TRANSITION, UPRIGHT, ("speed", "duration"), end_state=BodyState.SITTING),
    _f("stand_up", Category.TRANSITION,
       frozenset({BodyState.SITTING, BodyState.KNEELING, BodyState.CROUCHING}), ("speed", "duration"),
       preferred_state=BodyState.SITTING, end_state=BodyState.STANDING),
    _f("kneel_down", Category.TRANSITION, UPRIGHT, ("side", "speed", "duration"), end_state=BodyState.KNEELING,
       has_side=True),
    _f("crouch_down", Category.TRANSITION, UPRIGHT, ("speed", "duration"), end_state=BodyState.CROUCHING),
    _f("lie_down", Category.TRANSITION, UPRIGHT, ("speed", "duration"), end_state=BodyState.LYING),
    _f("get_up_from_floor", Category.TRANSITION, frozenset({BodyState.LYING}), ("speed", "duration"),
       preferred_state=BodyState.LYING, end_state=BodyState.STANDING),
    # Composites: locomotion with an upper-body action layered over it (``secondary``).
    _f("walk_and_wave", Category.COMPOSITE, UPRIGHT, ("side", "speed", "direction", "duration"), moves_root=True,
       has_side=True),
    _f("walk_and_raise_arm", Category.COMPOSITE, UPRIGHT, ("side", "speed", "duration"), moves_root=True,
       has_side=True),
    _f("walk_and_clap", Category.COMPOSITE, UPRIGHT, ("speed", "duration"), moves_root=True),
    _f("jog_and_punch", Category.COMPOSITE, UPRIGHT, ("side", "duration"), moves_root=True, has_side=True),
)
FAMILY_BY_NAME: dict[str, Family] = {f.name: f for f in FAMILIES}


@dataclasses.dataclass(frozen=True)
class SegmentLabel:
    """What one segment of a sequence shows. Written as JSON beside the segment.

    Only the fields named in the family's ``params`` are meaningful; the rest keep their
    defaults. ``duration`` is in frames (40..196 at 20 fps). ``state_before`` / ``state_after``
    are the body states at the segment's first and last frame. ``prelude`` names a
    transition family performed first because the text needs another state (for example a
    seated person asked to walk stands up first); it is part of the same segment.
    ``reference`` is set when the text is referential, and then ``resolved`` fields hold the
    concrete action (so a "now with the other hand" segment has the opposite ``side``).
    """

    family: str
    duration: int
    state_before: BodyState
    state_after: BodyState
    side: Side | None = None
    speed: Speed = Speed.NORMAL
    direction: Direction | None = None
    angle_deg: float | None = None
    distance_m: float | None = None
    amplitude: float = 1.0  # relative: 0.6 small .. 1.4 large
    repetitions: int | None = None
    prelude: str | None = None
    reference: Reference | None = None

    def __post_init__(self) -> None:
        if self.family not in FAMILY_BY_NAME:
            raise ValueError(f"unknown action family {self.family!r}")
        if not 40 <= self.duration <= 196:
            raise ValueError(f"segment duration must be 40..196 frames, got {self.duration}")

    @property
    def spec(self) -> Family:
        return FAMILY_BY_NAME[self.family]

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            out[field.name] = value.value if isinstance(value, enum.Enum) else value
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> SegmentLabel:
        enums = {"state_before": BodyState, "state_after": BodyState, "side": Side, "speed": Speed,
                 "direction": Direction, "reference": Reference}
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown label fields: {sorted(unknown)}")
        kwargs = {k: (enums[k](v) if k in enums and v is not None else v) for k, v in data.items()}
        return cls(**kwargs)
