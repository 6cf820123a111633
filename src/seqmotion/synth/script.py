"""Script logic of the built-in corpus: which actions a sequence shows, in which body state.

A sequence is a list of :class:`~seqmotion.data.labels.SegmentLabel` s. The script tracks the
body state across segments and makes the correct next motion depend on the context, as in
the paper's motivating example:

* a family that can be performed in the current state is performed there (a seated wave
  after "sit down", a standing wave after "kick");
* a family that needs another state gets the transition to it as ``prelude`` (a seated
  person asked to walk stands up first);
* about 15% of segments are referential ("now with the other hand", "do it again, faster",
  "walk back to where you started", "keep going"); their labels carry the resolved action;
* some sequences are scenes: sit down (kneel, crouch), act there once or twice, then get up,
  plainly or to set off at once ("he stands up and walks forward").

Everything here is about *what* happens. How it moves is ``animation``'s job and how it is
worded is ``grammar``'s, so parameters are sampled in the units the label defines (frames,
metres, degrees) and nothing else.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from seqmotion.data.labels import (
    FAMILIES,
    FAMILY_BY_NAME,
    BodyState,
    Category,
    Direction,
    Family,
    Reference,
    SegmentLabel,
    Side,
    Speed,
)
from seqmotion.errors import InputError

MIN_SEGMENTS = 2
MAX_SEGMENTS = 5
MIN_FRAMES = 40
MAX_FRAMES = 196


@dataclasses.dataclass(frozen=True)
class ScriptConfig:
    """Probabilities that shape a sequence. The defaults give ~15% referential segments."""

    # P(number of segments = 2, 3, 4, 5).
    segment_count_weights: tuple[float, float, float, float] = (0.35, 0.3, 0.2, 0.15)
    # Chance of each referential kind for a segment whose predecessor allows it (the rest
    # is a fresh segment). Tuned for ~15% referential segments overall with every kind well
    # represented: only segments after the first can refer back, and "again", possible after
    # almost anything, gets the smallest share.
    reference_probabilities: tuple[tuple[Reference, float], ...] = (
        (Reference.OTHER_HAND, 0.25),
        (Reference.AGAIN_FASTER, 0.12),
        (Reference.AGAIN, 0.06),
        (Reference.WALK_BACK, 0.4),
        (Reference.KEEP_GOING, 0.15),
    )
    # Outside the standing state, per state: the chance of explicitly leaving it and the
    # chance of an action the state allows (a seated wave); the rest is any family, which
    # may need a prelude. These keep transitions about as common as other families while
    # giving many in-state performances, which is where the context matters. Lying allows
    # little but lying still, so getting up is asked for more often.
    leave_or_stay: tuple[tuple[BodyState, float, float], ...] = (
        (BodyState.SITTING, 0.25, 0.6),
        (BodyState.KNEELING, 0.25, 0.6),
        (BodyState.CROUCHING, 0.25, 0.6),
        (BodyState.LYING, 0.55, 0.2),
    )
    # The same two chances when the previous segment was already an action in this state (a
    # seated wave): getting up after it is asked for more often. Version 3 used leave_or_stay's:
    # 62 stand-ups after a seated action in 4,320 training sequences, none after two (the demo),
    # and the models trained on it stayed seated there (docs/training.md, tenth try).
    leave_or_stay_after_action: tuple[tuple[BodyState, float, float], ...] = (
        (BodyState.SITTING, 0.45, 0.3),
        (BodyState.KNEELING, 0.45, 0.3),
        (BodyState.CROUCHING, 0.45, 0.3),
        (BodyState.LYING, 0.55, 0.2),
    )
    # Seated, kneeling or crouching, the chance (drawn after the two above) of asking to travel
    # at once, "stands up and walks forward": a travelling family, which gets the transition to
    # standing as its prelude, drawn with these weights. Version 3 left such requests to the
    # remainder ("any family"): 5 walks after sitting in 5,400 sequences. Not from lying: getting
    # up from the floor takes longer than a prelude is given.
    # Version 4 drew 0.15: 15 of its training get-up-and-go segments lasted 4.2 s or less (the
    # demo gives 4 s), and the model fine-tuned on it got up in the demo and then stood.
    get_up_and_go_probability: float = 0.25
    get_up_and_go_states: tuple[BodyState, ...] = (BodyState.SITTING, BodyState.KNEELING, BodyState.CROUCHING)
    get_up_and_go_families: tuple[tuple[str, float], ...] = (
        ("walk", 0.55), ("jog", 0.1), ("run", 0.05), ("tiptoe", 0.05), ("walk_sideways", 0.05),
        ("walk_circle", 0.05), ("walk_s_shape", 0.05), ("turn", 0.1),
    )
    # Weight of the transitions out of standing relative to other families (1.0), so that
    # enough segments happen seated, kneeling, crouching or lying.
    leave_standing_weight: float = 2.5
    # Chance that a sequence of 3 or more segments is a scene: sit down (kneel, crouch), one or
    # two actions there, then get up, plainly or to travel at once ("he stands up and walks
    # forward"), the README demo's pattern. Version 3 drew it only by chance: 20 times in 4,320
    # training sequences, and no model trained on it got up after two seated actions.
    scene_probability: float = 0.18
    scene_two_actions_probability: float = 0.6  # of a scene with room for two (4 or 5 segments)
    scene_states: tuple[tuple[BodyState, float], ...] = (
        (BodyState.SITTING, 0.6), (BodyState.KNEELING, 0.2), (BodyState.CROUCHING, 0.2),
    )
    scene_get_up_and_go_probability: float = 0.65  # version 4: 0.5


DEFAULT_SCRIPT = ScriptConfig()

# Ranges (low, mode, high) of the action's own frames per category; a prelude adds its own.
_ACTION_FRAMES: dict[Category, tuple[int, int, int]] = {
    Category.LOCOMOTION: (56, 76, 196),
    Category.COMPOSITE: (56, 84, 196),
    Category.UPPER_BODY: (40, 52, 136),
    Category.LOWER_BODY: (40, 60, 146),
    Category.TRANSITION: (40, 50, 90),
}
_TURN_FRAMES = (40, 48, 80)  # a turn on the spot takes one to four seconds
_PRELUDE_FRAMES = (36, 60)  # standing up / sitting down before the requested action
# Users give "stands up and walks forward" about as long as a walk alone (the demo: 4 s), so
# a get-up-and-go's action after its prelude is short: 1.5-5 s, most often 2.2 s. Its prelude is
# the quick rise of someone about to set off (animation.transitions.PRELUDE_BEFORE_TRAVEL_SECONDS:
# 1.5 s at normal tempo), not the 2.2 s rise to stay standing; version 4 budgeted the slow one
# (1.8-3 s) and left the walk 1.8 s: its 4-second get-up-and-walk segments covered a median
# 1.47 m, the rise included.
_GET_UP_AND_GO_ACTION_FRAMES = (30, 44, 100)
_GET_UP_AND_GO_PRELUDE_FRAMES = (28, 36)

# Repetitions (low, high, frames one repetition needs at normal speed).
_REPETITIONS: dict[str, tuple[int, int, int]] = {
    "march": (4, 16, 12),
    "hop": (2, 8, 14),
    "jump_forward": (1, 4, 26),
    "jump_in_place": (1, 6, 20),
    "jumping_jacks": (2, 8, 20),
    "wave": (1, 4, 20),
    "clap": (2, 8, 10),
    "punch": (1, 5, 16),
    "shrug": (1, 3, 24),
    "nod": (1, 4, 14),
    "shake_head": (1, 4, 16),
    "kick": (1, 3, 30),
    "squat": (1, 4, 36),
    "lunge": (1, 3, 40),
    "knee_raise": (1, 4, 24),
    "stomp": (1, 4, 18),
    "leg_swing_seated": (2, 6, 20),
}
# How long one repetition takes relative to normal speed.
_SPEED_TEMPO = {Speed.SLOW: 1.4, Speed.NORMAL: 1.0, Speed.FAST: 0.75}
_SPEEDS = (Speed.SLOW, Speed.NORMAL, Speed.FAST)
_SPEED_WEIGHTS = (0.25, 0.5, 0.25)

# Travel directions a family allows, with their weights.
_DIRECTIONS: dict[str, tuple[tuple[Direction, ...], tuple[float, ...]]] = {
    "walk": ((Direction.FORWARD, Direction.BACKWARD), (0.7, 0.3)),
    "jog": ((Direction.FORWARD, Direction.BACKWARD), (0.85, 0.15)),
    "run": ((Direction.FORWARD,), (1.0,)),
    "tiptoe": ((Direction.FORWARD, Direction.BACKWARD), (0.8, 0.2)),
    "walk_sideways": ((Direction.LEFT, Direction.RIGHT), (0.5, 0.5)),
    "turn": ((Direction.LEFT, Direction.RIGHT), (0.5, 0.5)),
    "walk_circle": ((Direction.LEFT, Direction.RIGHT), (0.5, 0.5)),
    "walk_and_wave": ((Direction.FORWARD, Direction.BACKWARD), (0.8, 0.2)),
    "reach": ((Direction.FORWARD, Direction.LEFT, Direction.RIGHT), (0.5, 0.25, 0.25)),
    "point": ((Direction.FORWARD, Direction.LEFT, Direction.RIGHT), (0.5, 0.25, 0.25)),
}
_OPPOSITE = {
    Direction.FORWARD: Direction.BACKWARD,
    Direction.BACKWARD: Direction.FORWARD,
    Direction.LEFT: Direction.RIGHT,
    Direction.RIGHT: Direction.LEFT,
}

# Ground speed (m/s) at normal speed, used to give a distance that fits the duration.
_GROUND_SPEED = {"walk": 1.15, "jog": 2.3, "run": 3.6, "tiptoe": 0.6, "walk_sideways": 0.6}
_SPEED_SCALE = {Speed.SLOW: 0.7, Speed.NORMAL: 1.0, Speed.FAST: 1.3}
_BACKWARD_SCALE = 0.6  # people step shorter and slower when they cannot see where they go
_DISTANCE_STEP_M = 0.5  # texts say "three metres", "two and a half metres"

# Sided families where "both hands" makes sense; the others are strictly one side.
_BOTH_SIDES = frozenset({"wave", "raise_arms", "reach", "touch_head", "touch_face", "walk_and_wave",
                         "walk_and_raise_arm"})
_BOTH_PROBABILITY = 0.25
_TURN_ANGLES = ((45.0, 90.0, 135.0, 180.0), (0.2, 0.4, 0.15, 0.25))

_FASTER = {Speed.SLOW: Speed.NORMAL, Speed.NORMAL: Speed.FAST}


def transition_between(start: BodyState, goal: BodyState) -> Family | None:
    """The single transition family that takes the body from ``start`` to ``goal``, if any."""
    for family in FAMILIES:
        if family.category is Category.TRANSITION and start in family.states and family.end_state is goal:
            return family
    return None


def performed_state(family: Family, state: BodyState) -> tuple[BodyState, str | None] | None:
    """Where ``family`` is performed when asked for in ``state``, and the prelude to get there.

    Returns ``(state, None)`` when the family is allowed in ``state``; ``(other, transition)``
    when one transition reaches a state the family allows; None when the request makes no
    sense (a seated person asked to sit down) or would need two transitions.
    """
    if family.category is Category.TRANSITION:
        if family.end_state is state:
            return None
        if state in family.states:
            return state, None
        prelude = transition_between(state, family.preferred_state)
        if prelude is None or family.preferred_state not in family.states:
            return None
        return family.preferred_state, prelude.name
    if state in family.states:
        return state, None
    goal = family.preferred_state if family.preferred_state in family.states else BodyState.STANDING
    prelude = transition_between(state, goal)
    return (goal, prelude.name) if prelude is not None else None


def sample_num_segments(rng: np.random.Generator, config: ScriptConfig = DEFAULT_SCRIPT) -> int:
    """Number of segments of one sequence (2..5)."""
    weights = np.asarray(config.segment_count_weights, dtype=np.float64)
    return int(MIN_SEGMENTS + rng.choice(len(weights), p=weights / weights.sum()))


def sample_sequence(
    rng: np.random.Generator, num_segments: int, config: ScriptConfig = DEFAULT_SCRIPT
) -> list[SegmentLabel]:
    """Labels of one continuous sequence of ``num_segments`` segments, starting standing.

    Each label's ``state_before`` is the previous label's ``state_after``. Referential labels
    (``reference`` set) hold the resolved action: for ``OTHER_HAND`` the previous sided
    action with the opposite side, for ``AGAIN_FASTER`` the previous action one speed step
    faster, for ``AGAIN`` an exact repeat, for ``WALK_BACK`` a walk that undoes the previous
    straight displacement, for ``KEEP_GOING`` more of the previous locomotion.
    """
    if not MIN_SEGMENTS <= num_segments <= MAX_SEGMENTS:
        raise InputError(f"a sequence has {MIN_SEGMENTS} to {MAX_SEGMENTS} segments, got {num_segments}")
    if num_segments >= 3 and rng.random() < config.scene_probability:
        return _sample_scene(rng, num_segments, config)
    labels: list[SegmentLabel] = []
    state = BodyState.STANDING
    for _ in range(num_segments):
        label = None
        if labels:
            label = _sample_reference(rng, labels[-1], config)
        if label is None:
            label = _sample_fresh(rng, state, labels[-1] if labels else None, config)
        labels.append(label)
        state = label.state_after
    return labels


def _sample_scene(rng: np.random.Generator, num_segments: int, config: ScriptConfig) -> list[SegmentLabel]:
    """Standing actions, then enter a state, act there once or twice, and get up at the end."""
    states, weights = zip(*config.scene_states, strict=True)
    chances = np.asarray(weights, dtype=np.float64)
    state = states[int(rng.choice(len(states), p=chances / chances.sum()))]
    in_state = 2 if num_segments > 3 and rng.random() < config.scene_two_actions_probability else 1
    labels: list[SegmentLabel] = []
    standing = [f for f in FAMILIES if BodyState.STANDING in f.states and f.category is not Category.TRANSITION]
    for _ in range(num_segments - 2 - in_state):
        family = standing[int(rng.integers(len(standing)))]
        labels.append(_sample_parameters(rng, family, BodyState.STANDING, BodyState.STANDING, None))
    enter = transition_between(BodyState.STANDING, state)
    assert enter is not None  # every scene state has a transition from standing
    labels.append(_sample_parameters(rng, enter, BodyState.STANDING, state, None))
    allowed = [f for f in FAMILIES if state in f.states and f.category is not Category.TRANSITION]
    for k in range(in_state):
        label = _sample_reference(rng, labels[-1], config) if k else None
        if label is None:
            family = allowed[int(rng.integers(len(allowed)))]
            label = _sample_parameters(rng, family, state, state, None)
        labels.append(label)
    if rng.random() < config.scene_get_up_and_go_probability:
        family = _get_up_and_go_family(rng, config)
        placement = performed_state(family, state)
        assert placement is not None  # every get-up-and-go family is performed standing
        performed, prelude = placement
        labels.append(_sample_parameters(rng, family, state, performed, prelude, short_action=True))
    else:
        leave = transition_between(state, BodyState.STANDING)
        assert leave is not None
        labels.append(_sample_parameters(rng, leave, state, BodyState.STANDING, None))
    return labels


# ---------------------------------------------------------------------------------------------
# Fresh (non-referential) segments


def _sample_fresh(rng: np.random.Generator, state: BodyState, previous: SegmentLabel | None,
                  config: ScriptConfig) -> SegmentLabel:
    while True:
        family, get_up_and_go = _pick_family(rng, state, previous, config)
        placement = performed_state(family, state)
        if placement is not None:
            break
    performed, prelude = placement
    state_after = family.end_state if family.end_state is not None else performed
    return _sample_parameters(rng, family, state, state_after, prelude, short_action=get_up_and_go)


def _pick_family(rng: np.random.Generator, state: BodyState, previous: SegmentLabel | None,
                 config: ScriptConfig) -> tuple[Family, bool]:
    """The next fresh family in ``state``, and whether it is a get-up-and-go request."""
    if state is not BodyState.STANDING:
        after_action = previous is not None and previous.state_before is state
        table = config.leave_or_stay_after_action if after_action else config.leave_or_stay
        exit_probability, stay_probability = next((leave, stay) for s, leave, stay in table if s is state)
        go_probability = config.get_up_and_go_probability if state in config.get_up_and_go_states else 0.0
        draw = rng.random()
        if draw < exit_probability:
            exit_family = transition_between(state, BodyState.STANDING)
            if exit_family is not None:
                return exit_family, False
        elif draw < exit_probability + stay_probability:
            allowed = [f for f in FAMILIES if state in f.states and f.category is not Category.TRANSITION]
            return allowed[int(rng.integers(len(allowed)))], False
        elif draw < exit_probability + stay_probability + go_probability:
            return _get_up_and_go_family(rng, config), True
    weights = np.array([config.leave_standing_weight if _leaves_standing(f) else 1.0 for f in FAMILIES])
    return FAMILIES[int(rng.choice(len(FAMILIES), p=weights / weights.sum()))], False


def _get_up_and_go_family(rng: np.random.Generator, config: ScriptConfig) -> Family:
    """The travelling family of a "stands up and walks forward" request."""
    names, weights = zip(*config.get_up_and_go_families, strict=True)
    chances = np.asarray(weights, dtype=np.float64)
    return FAMILY_BY_NAME[names[int(rng.choice(len(names), p=chances / chances.sum()))]]


def _leaves_standing(family: Family) -> bool:
    return family.category is Category.TRANSITION and BodyState.STANDING in family.states


def _triangular_frames(rng: np.random.Generator, low: int, mode: int, high: int) -> int:
    return round(rng.triangular(low, mode, high))


def _sample_parameters(
    rng: np.random.Generator, family: Family, state_before: BodyState, state_after: BodyState, prelude: str | None,
    *, short_action: bool = False,
) -> SegmentLabel:
    params = family.params
    low, mode, high = _TURN_FRAMES if family.name == "turn" else _ACTION_FRAMES[family.category]
    if short_action:
        low, mode, high = _GET_UP_AND_GO_ACTION_FRAMES
    action_frames = _triangular_frames(rng, low, mode, high)
    prelude_low, prelude_high = _GET_UP_AND_GO_PRELUDE_FRAMES if short_action else _PRELUDE_FRAMES
    prelude_frames = int(rng.integers(prelude_low, prelude_high + 1)) if prelude else 0
    duration = min(MAX_FRAMES, action_frames + prelude_frames)
    action_frames = duration - prelude_frames

    fields: dict[str, object] = {}
    if "side" in params:
        if family.name in _BOTH_SIDES and rng.random() < _BOTH_PROBABILITY:
            fields["side"] = Side.BOTH
        else:
            fields["side"] = Side.LEFT if rng.random() < 0.5 else Side.RIGHT
    speed = Speed.NORMAL
    if "speed" in params:
        speed = _SPEEDS[int(rng.choice(3, p=_SPEED_WEIGHTS))]
        fields["speed"] = speed
    direction = None
    if "direction" in params:
        choices, weights = _DIRECTIONS[family.name]
        direction = choices[int(rng.choice(len(choices), p=weights))]
        if short_action and direction is Direction.BACKWARD:
            # Straight back from a chair walks into it, and the stand-up itself carries the body
            # 0.3 m forward: a short backward walk after it did not cover its distance.
            direction = Direction.FORWARD
        fields["direction"] = direction
    if "angle_deg" in params:
        angles, weights = _TURN_ANGLES
        fields["angle_deg"] = angles[int(rng.choice(len(angles), p=weights))]
    if "distance_m" in params:
        assert direction is not None  # every family with a distance has a direction
        # Starting and stopping take about 0.8 s of the segment: a distance for the whole duration
        # made every walk hurry (1.4 m/s against 1.15 m/s in real mocap).
        seconds = max(action_frames / 20.0 - 0.8, 0.6 * action_frames / 20.0)
        jitter = rng.uniform(0.85, 1.15)
        fields["distance_m"] = _round_distance(_ground_speed(family.name, speed, direction) * seconds * jitter)
    if "amplitude" in params:
        fields["amplitude"] = round(float(rng.uniform(0.6, 1.4)), 2)
    if "repetitions" in params:
        low_reps, high_reps, frames_per_rep = _REPETITIONS[family.name]
        fitting = int(action_frames // (frames_per_rep * _SPEED_TEMPO[speed]))
        high_reps = max(low_reps, min(high_reps, fitting))
        fields["repetitions"] = int(rng.integers(low_reps, high_reps + 1))
    return SegmentLabel(
        family=family.name,
        duration=duration,
        state_before=state_before,
        state_after=state_after,
        prelude=prelude,
        **fields,  # type: ignore[arg-type]
    )


def _ground_speed(family: str, speed: Speed, direction: Direction) -> float:
    metres_per_second = _GROUND_SPEED[family] * _SPEED_SCALE[speed]
    return metres_per_second * (_BACKWARD_SCALE if direction is Direction.BACKWARD else 1.0)


def _round_distance(metres: float) -> float:
    return max(_DISTANCE_STEP_M, round(metres / _DISTANCE_STEP_M) * _DISTANCE_STEP_M)


# ---------------------------------------------------------------------------------------------
# Referential segments


def reference_options(previous: SegmentLabel) -> tuple[Reference, ...]:
    """Referential texts that ``previous`` can resolve (in the order of :class:`Reference`)."""
    spec = previous.spec
    if spec.category is Category.TRANSITION or spec.name == "idle":
        return ()  # "do that again" after "sit down" would need undoing the state first
    options = [Reference.AGAIN]
    if spec.has_side and previous.side in (Side.LEFT, Side.RIGHT):
        options.append(Reference.OTHER_HAND)
    if "speed" in spec.params and previous.speed in _FASTER:
        options.append(Reference.AGAIN_FASTER)
    if previous.distance_m is not None and _walk_back_label(previous) is not None:
        options.append(Reference.WALK_BACK)
    if spec.moves_root:
        options.append(Reference.KEEP_GOING)
    return tuple(ref for ref in Reference if ref in options)


def _sample_reference(rng: np.random.Generator, previous: SegmentLabel, config: ScriptConfig) -> SegmentLabel | None:
    """A referential label, or None (then the segment is a fresh one)."""
    allowed = reference_options(previous)
    options = [(ref, p) for ref, p in config.reference_probabilities if ref in allowed]
    draw = rng.random()
    for reference, probability in options:
        if draw < probability:
            return resolve_reference(reference, previous, rng)
        draw -= probability
    return None


def resolve_reference(reference: Reference, previous: SegmentLabel, rng: np.random.Generator) -> SegmentLabel:
    """The concrete label a referential text asks for, given the previous segment's label.

    The action happens in the state the previous segment ended in, without prelude.
    """
    state = previous.state_after
    base = dataclasses.replace(previous, state_before=state, state_after=state, prelude=None, reference=reference)
    if reference is Reference.OTHER_HAND:
        if previous.side not in (Side.LEFT, Side.RIGHT):
            raise InputError(f"'other hand' needs a one-sided previous action, got {previous.family}")
        return dataclasses.replace(base, side=Side.RIGHT if previous.side is Side.LEFT else Side.LEFT)
    if reference is Reference.AGAIN:
        return base
    if reference is Reference.AGAIN_FASTER:
        if previous.speed not in _FASTER:
            raise InputError(f"'again, faster' needs a previous action below fast speed, got {previous.speed}")
        faster = _FASTER[previous.speed]
        # Same action in less time: repetitions and distance stay, duration shrinks.
        duration = round(previous.duration * _SPEED_TEMPO[faster] / _SPEED_TEMPO[previous.speed])
        return dataclasses.replace(base, speed=faster, duration=max(MIN_FRAMES, duration))
    if reference is Reference.WALK_BACK:
        label = _walk_back_label(previous)
        if label is None:
            raise InputError(f"'walk back' needs a previous straight displacement, got {previous.family}")
        return dataclasses.replace(label, reference=reference)
    if reference is Reference.KEEP_GOING:
        if not previous.spec.moves_root:
            raise InputError(f"'keep going' needs a previous locomotion, got {previous.family}")
        return _keep_going_label(base, previous, rng)
    raise InputError(f"unknown reference {reference!r}")


def _walk_back_label(previous: SegmentLabel) -> SegmentLabel | None:
    """A walk that ends where ``previous`` started, facing the same way.

    The script only knows the previous displacement in the body frame (direction and
    distance), so "back" is the opposite direction by the same distance: after walking
    forward the person walks backward, after a side-step left a side-step right. Returns None
    when no walk can cover the distance within the longest segment.
    """
    if previous.distance_m is None or previous.direction is None:
        return None
    direction = _OPPOSITE[previous.direction]
    family = "walk_sideways" if direction in (Direction.LEFT, Direction.RIGHT) else "walk"
    for speed in _SPEEDS:
        frames = round(previous.distance_m / _ground_speed(family, speed, direction) * 20.0)
        if frames <= MAX_FRAMES:
            state = previous.state_after
            return SegmentLabel(family=family, duration=max(MIN_FRAMES, frames), state_before=state,
                                state_after=state, speed=speed, direction=direction,
                                distance_m=previous.distance_m)
    return None


def _keep_going_label(base: SegmentLabel, previous: SegmentLabel, rng: np.random.Generator) -> SegmentLabel:
    """Same locomotion, same speed and direction, for a new stretch of time."""
    low, mode, high = _ACTION_FRAMES[previous.spec.category]
    duration = _triangular_frames(rng, low, mode, high)
    distance = None
    if previous.distance_m is not None and previous.direction is not None:
        distance = _round_distance(_ground_speed(previous.family, previous.speed, previous.direction) * duration / 20.0)
    repetitions = previous.repetitions
    if repetitions is not None:
        _, _, frames_per_rep = _REPETITIONS[previous.family]
        repetitions = max(1, int(duration // (frames_per_rep * _SPEED_TEMPO[previous.speed])))
        repetitions = min(repetitions, _REPETITIONS[previous.family][1])
    return dataclasses.replace(base, duration=duration, distance_m=distance, repetitions=repetitions)
