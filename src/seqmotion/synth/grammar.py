"""Captions of the synthetic corpus: a structured label in, a HumanML3D-style caption out.

:func:`describe` picks one paraphrase template of the label's action family (or, for a
referential segment, of its reference kind), a subject and a grammatical voice, and fills
the template's slots from the label's parameters. Words come only from :mod:`lexicon`, where
each carries its POS tag and lemma, so the ``word/POS`` tokens are exact.

What a caption may say is bounded by the label: the side is always named for sided families,
the body state whenever it is not standing, the prelude whenever there is one; other
parameters are named often but not always, and never wrongly (no "left" for a right side, no
"slowly" for a fast one). Referential captions ("now with the other hand") name none of the
resolved parameters, so only the previous caption can resolve them.

About a fifth of each family's templates (the last ones listed) are reserved for the test
split, so a test caption can be worded in a way training never saw.

Template notation, one space-separated item at a time:

* ``word`` or ``word/POS``: a lexicon word (``/POS`` picks one of several tags);
  ``word|other`` picks one at random; a trailing ``?`` makes it optional.
* ``<lemma>``: a verb inflected for the sentence's voice ("waves", "is waving", "wave",
  "waving"); ``<a|b>`` picks one; ``<lemma:form>`` fixes the form (base, 3s, ing, past).
* ``{slot}`` / ``{slot:arg}``: words computed from the label (see ``_SLOTS``).
* ``,``: a comma.

A template starting with ``!`` has no verb phrase of its own ("the same again") and is used
only on its own, as an imperative. One starting with ``~`` has a verb that governs a gerund
("keep going", "start running") and skips the progressive and gerund voices, which would
stack two gerunds ("keeping going").
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Literal, TypeVar

import numpy as np

from seqmotion.synth import lexicon as lx
from seqmotion.synth.labels import (
    FAMILY_BY_NAME,
    BodyState,
    Category,
    Direction,
    Reference,
    SegmentLabel,
    Side,
    Speed,
)

Split = Literal["train", "val", "test"]
_SPLITS = ("train", "val", "test")
_T = TypeVar("_T")


@dataclasses.dataclass(frozen=True)
class Description:
    """One caption: its text, its HumanML3D tokens and the template that produced it."""

    text: str  # "a person waves his right hand three times."
    tokens: tuple[str, ...]  # ("a/DET", "person/NOUN", "wave/VERB", ...)
    template_id: str  # "wave.0": which paraphrase template (for split bookkeeping)


@dataclasses.dataclass(frozen=True)
class MentionRates:
    """How often optional wording is used (1.0 = always)."""

    marked_speed: float = 0.85  # slow or fast
    normal_speed: float = 0.25
    repetitions: float = 0.8
    amplitude: float = 0.85  # small or large; a normal amplitude is never worded
    forward: float = 0.7  # forward is the default way to move, so it often goes unsaid
    distance: float = 0.6
    duration: float = 0.5
    standing_state: float = 0.1  # "while standing"
    # A carried-over non-standing state is named only part of the time, so the same text
    # ("a man waves") is seen seated and standing and only the previous text tells which
    # (the paper's motivating case). Templates that name the state themselves always do.
    other_state: float = 0.4
    state_prefix: float = 0.35  # "sitting on a chair, a man waves" rather than "... while seated"
    opener: float = 0.25  # "then", "next", ... when there is a previous segment
    digits: float = 0.3  # "4 times" rather than "four times"
    vague_count: float = 0.1  # "several times"
    pronoun_subject: float = 0.15  # "he", "she" after a previous segment
    indefinite_subject: float = 0.1  # "someone"
    subject_adjective: float = 0.25  # "a tall woman"
    manner: float = 0.1  # "gracefully", "stiffly": how, not how fast


RATES = MentionRates()

# "a man waves", "a man is waving", "wave", "waving", "a man waved" (HumanML3D has a few).
_VOICES = ("third", "progressive", "imperative", "gerund", "past")
_VOICE_WEIGHTS = np.array([0.5, 0.14, 0.18, 0.1, 0.08])
_VOICE_VERB_FORM = {"third": "3s", "progressive": "ing", "imperative": "base", "gerund": "ing", "past": "past"}
_VOICES_WITH_SUBJECT = ("third", "progressive", "past")
_SMALL_AMPLITUDE = 0.85
_LARGE_AMPLITUDE = 1.15
_WALKING_STEP_M = 0.7  # only for "a few steps" / "several steps" / "many steps"


def _pick(rng: np.random.Generator, options: Sequence[_T]) -> _T:
    return options[int(rng.integers(len(options)))]


# ---------------------------------------------------------------------------------------------
# Template parsing


@dataclasses.dataclass(frozen=True)
class _Literal:
    choices: tuple[lx.Word, ...]
    optional: bool = False


@dataclasses.dataclass(frozen=True)
class _VerbRef:
    lemmas: tuple[str, ...]
    form: str | None  # None: the sentence's voice decides


@dataclasses.dataclass(frozen=True)
class _Slot:
    name: str
    arg: str | None


_Part = _Literal | _VerbRef | _Slot | str  # str: punctuation
_Piece = lx.Word | str


def _literal_word(item: str) -> lx.Word:
    surface, _, pos = item.partition("/")
    return lx.lookup(surface, pos or None)


@functools.cache
def _parse(text: str) -> tuple[_Part, ...]:
    """Template text -> parts; raises ValueError naming the bad item."""
    parts: list[_Part] = []
    for item in text.split():
        try:
            if item == ",":
                parts.append(item)
            elif item.startswith("<") and item.endswith(">"):
                lemmas, _, form = item[1:-1].partition(":")
                for lemma in lemmas.split("|"):
                    if lemma not in lx.VERBS:
                        raise KeyError(f"unknown verb {lemma!r}")
                if form and form not in lx.VERB_FORMS:
                    raise KeyError(f"unknown verb form {form!r}")
                parts.append(_VerbRef(tuple(lemmas.split("|")), form or None))
            elif item.startswith("{") and item.endswith("}"):
                name, _, arg = item[1:-1].partition(":")
                if name not in _SLOTS:
                    raise KeyError(f"unknown slot {name!r}")
                allowed = _SLOT_ARGUMENTS.get(name, ())
                if (arg and arg not in allowed) or (not arg and name in _SLOTS_NEEDING_AN_ARGUMENT):
                    raise KeyError(f"slot {name!r} takes {sorted(allowed) or 'no argument'}, got {arg!r}")
                parts.append(_Slot(name, arg or None))
            else:
                optional = item.endswith("?")
                choices = tuple(_literal_word(choice) for choice in item.rstrip("?").split("|"))
                parts.append(_Literal(choices, optional))
        except KeyError as error:
            raise ValueError(f"bad template item {item!r} in {text!r}: {error.args[0]}") from None
    return tuple(parts)


# ---------------------------------------------------------------------------------------------
# Rendering context and slots


@dataclasses.dataclass(frozen=True)
class _Context:
    label: SegmentLabel
    state: BodyState  # the state the action is performed in (for a transition: starts from)
    voice: str
    pronouns: Mapping[str, lx.Word]
    rng: np.random.Generator
    quiet: bool = False  # word no optional parameter: preludes and referential texts

    def chance(self, probability: float) -> bool:
        """Whether to word an optional parameter."""
        return not self.quiet and self.rng.random() < probability


def _render(parts: Iterable[_Part], ctx: _Context) -> list[_Piece]:
    out: list[_Piece] = []
    for part in parts:
        if isinstance(part, str):
            out.append(part)
        elif isinstance(part, _Literal):
            if part.optional and ctx.rng.random() < 0.5:
                continue
            out.append(_pick(ctx.rng, part.choices))
        elif isinstance(part, _VerbRef):
            verb = lx.VERBS[_pick(ctx.rng, part.lemmas)]
            out.append(verb.form(part.form or _VOICE_VERB_FORM[ctx.voice]))
        else:
            out.extend(_SLOTS[part.name](ctx, part.arg))
    return out


def _say(ctx: _Context, text: str) -> list[_Piece]:
    return _render(_parse(text), ctx)


def _say_one_of(ctx: _Context, options: Sequence[str]) -> list[_Piece]:
    return _say(ctx, _pick(ctx.rng, options))


def _number(ctx: _Context, value: int) -> list[_Piece]:
    """A count in words or digits; HumanML3D drops digits from the tokens, so both occur."""
    if ctx.rng.random() < RATES.digits:
        return [lx.digits(value)]
    return list(lx.number_words(value))


def _amplitude_level(label: SegmentLabel) -> str | None:
    if "amplitude" not in label.spec.params:
        return None
    if label.amplitude < _SMALL_AMPLITUDE:
        return "small"
    if label.amplitude > _LARGE_AMPLITUDE:
        return "large"
    return None


def _slot_head_verb(ctx: _Context, form: str | None) -> list[_Piece]:
    """{V}: the family's main verb; speed- or size-specific synonyms only where they fit."""
    table = lx.HEAD_VERBS.get(ctx.label.family)
    if table is None:
        lemmas: list[str] = list(lx.FALLBACK_HEAD_VERBS)
    else:
        lemmas = list(table["any"])
        if not ctx.quiet:
            if "speed" in ctx.label.spec.params:
                lemmas += table.get(ctx.label.speed.value, ())
            lemmas += table.get(_amplitude_level(ctx.label) or "", ())
    verb = lx.VERBS[_pick(ctx.rng, lemmas)]
    return [verb.form(form or _VOICE_VERB_FORM[ctx.voice])]


def _slot_pronoun(name: str) -> Callable[[_Context, str | None], list[_Piece]]:
    def slot(ctx: _Context, _arg: str | None) -> list[_Piece]:
        return [ctx.pronouns[name]]

    return slot


def _limb_keys(family: str) -> tuple[str, ...]:
    return lx.FAMILY_LIMBS.get(family, ("side",))


def _slot_limb(ctx: _Context, noun: str | None) -> list[_Piece]:
    """{limb}: the sided limb as a noun phrase ("his left hand", "both arms")."""
    singular, plural = lx.LIMB_NOUNS[noun or _pick(ctx.rng, _limb_keys(ctx.label.family))]
    side = None if ctx.quiet else ctx.label.side
    if side is None:
        return _say(ctx, f"one {singular}")
    if side is Side.BOTH:
        if ctx.label.family in lx.ALTERNATING_FAMILIES:
            return _say_one_of(ctx, (f"each {singular}", f"<alternate:ing> {plural}", f"both {plural}"))
        return _say_one_of(ctx, (f"both {plural}", f"both {{poss}} {plural}", f"both of {{poss}} {plural}"))
    return _say_one_of(ctx, (f"{{poss}} {side.value}/ADJ {singular}", f"the {side.value}/ADJ {singular}"))


def _slot_limb_pronoun(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{it}: "it" or "them" for the limb named before."""
    return [lx.lookup("them" if ctx.label.side is Side.BOTH and not ctx.quiet else "it")]


def _slot_other_limb(plural: bool) -> Callable[[_Context, str | None], list[_Piece]]:
    """{onoun}/{onouns}: the limb word of "the other hand" without naming a side."""

    def slot(ctx: _Context, _arg: str | None) -> list[_Piece]:
        keys = (*_limb_keys(ctx.label.family), "side")
        return _say(ctx, lx.LIMB_NOUNS[_pick(ctx.rng, keys)][1 if plural else 0])

    return slot


def _direction_slot(table: Mapping[Direction, Sequence[str]],
                    lateral_only: bool = False) -> Callable[[_Context, str | None], list[_Piece]]:
    """A direction slot: always worded for backward and sideways, often for forward."""

    def slot(ctx: _Context, arg: str | None) -> list[_Piece]:
        direction = ctx.label.direction
        if direction is None or ctx.quiet or direction not in table:
            return []
        if lateral_only and direction not in (Direction.LEFT, Direction.RIGHT):
            return []
        if direction is Direction.FORWARD and not ctx.chance(RATES.forward):
            return []
        options = table[direction]
        if arg == "plain":  # after a verb that already has "out": no "out to the left"
            options = [option for option in options if not option.startswith("out")]
        return _say_one_of(ctx, options)

    return slot


def _slot_travel_direction(ctx: _Context, arg: str | None) -> list[_Piece]:
    """{dir}: where locomotion goes; side steps only say left or right."""
    sideways = ctx.label.family == "walk_sideways"
    return (_SIDEWAYS_DIRECTION if sideways else _TRAVEL_DIRECTION)(ctx, arg)


_TRAVEL_DIRECTION = _direction_slot(lx.TRAVEL_DIRECTIONS)
_SIDEWAYS_DIRECTION = _direction_slot(lx.TRAVEL_DIRECTIONS, lateral_only=True)


def _near(value: float, target: float, tolerance: float) -> bool:
    return abs(value - target) <= tolerance


def _degrees(ctx: _Context, angle: float) -> list[_Piece]:
    rounded = max(5, 5 * round(angle / 5))
    approx = [] if abs(angle - rounded) < 1.0 else _say_one_of(ctx, ("about", "roughly", "approximately"))
    return [*approx, *_number(ctx, rounded), lx.lookup("degrees")]


def _slot_angle(ctx: _Context, arg: str | None) -> list[_Piece]:
    """{angle}: how far a turn goes ("ninety degrees", "around"); {angle:num}: degrees only."""
    if ctx.label.angle_deg is None or ctx.quiet:
        return []
    angle = abs(ctx.label.angle_deg)
    named: tuple[str, ...] = ()
    if arg != "num":
        if _near(angle, 180, 10):
            named = ("around", "halfway around")
        elif _near(angle, 360, 15):
            named = ("all the way around/ADV", "in a full circle", "a full circle")
    if named and ctx.rng.random() < 0.5:
        return _say_one_of(ctx, named)
    return _degrees(ctx, angle)


def _slot_turn_noun(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{turn_np}: a turn as a noun phrase ("a quarter turn", "a 90 degree turn")."""
    if ctx.label.angle_deg is None or ctx.quiet:
        return _say(ctx, "a turn")
    angle = abs(ctx.label.angle_deg)
    named: tuple[str, ...] = ()
    if _near(angle, 90, 7):
        named = ("a quarter turn",)
    elif _near(angle, 180, 10):
        named = ("a half turn", "a half/ADJ turn")
    elif _near(angle, 360, 15):
        named = ("a full turn", "a complete turn", "a full circle")
    draw = ctx.rng.random()
    if named and draw < 0.5:
        return _say_one_of(ctx, named)
    if draw < 0.75 and abs(angle - 5 * round(angle / 5)) < 1.0:
        return [lx.lookup("a"), *_number(ctx, max(5, 5 * round(angle / 5))), lx.lookup("degree"),
                lx.lookup("turn")]
    return [*_say(ctx, "a turn of"), *_degrees(ctx, angle)]


def _slot_distance(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{dist}: how far ("three meters", "two and a half metres", "a short distance")."""
    distance = ctx.label.distance_m
    if distance is None or not ctx.chance(RATES.distance):
        return []
    qualitative: tuple[str, ...] = ()
    if distance <= 2.0:
        qualitative = ("a short distance", "a little way", "a short way")
    elif distance >= 6.0:
        qualitative = ("a long way", "a long distance", "quite far")
    if qualitative and ctx.rng.random() < 0.25:
        return _say_one_of(ctx, qualitative)
    halves = round(distance * 2)
    whole, half = divmod(halves, 2)
    approx = (_say_one_of(ctx, ("about", "roughly", "around", "approximately"))
              if abs(distance - halves / 2) > 0.05 else [])
    unit = _pick(ctx.rng, ("meter", "metre"))
    if not half:
        return [*approx, *_number(ctx, whole), lx.lookup(unit if whole == 1 else unit + "s")]
    if whole == 0:
        return [*approx, *_say(ctx, f"half a {unit}")]
    if ctx.rng.random() < RATES.digits:
        return [*approx, lx.digits(halves / 2), lx.lookup(unit + "s")]
    return [*approx, *lx.number_words(whole), *_say(ctx, f"and a half/NOUN {unit}s")]


def _slot_steps(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{steps}: a vague step count that fits the distance."""
    if ctx.label.distance_m is None or ctx.quiet:
        return _say(ctx, "some steps")
    steps = ctx.label.distance_m / _WALKING_STEP_M
    if steps <= 4.5:
        return _say(ctx, "a few steps")
    return _say(ctx, "several steps" if steps <= 9.5 else "many steps")


def _slot_speed(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{speed}: an adverb of the label's speed."""
    if "speed" not in ctx.label.spec.params:
        return []
    speed = ctx.label.speed
    if not ctx.chance(RATES.normal_speed if speed is Speed.NORMAL else RATES.marked_speed):
        return []
    return _say_one_of(ctx, lx.SPEED_PHRASES[speed])


def _slot_repetitions(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{reps}: "once", "twice", "three times", "4 times", sometimes "several times"."""
    count = ctx.label.repetitions
    if count is None or not ctx.chance(RATES.repetitions):
        return []
    if ctx.rng.random() < RATES.vague_count:
        if count == 2:
            return _say(ctx, "a couple of times")
        if count >= 3:
            return _say_one_of(ctx, ("repeatedly", "several times" if count >= 5 else "a few times"))
    if count == 1:
        return _say_one_of(ctx, ("once", "once", "one time"))
    if count == 2 and ctx.rng.random() < 0.5:
        return _say(ctx, "twice")
    return [*_number(ctx, count), lx.lookup("times")]


def _slot_count(ctx: _Context, noun: str | None) -> list[_Piece]:
    """{count:noun}: repetitions as a counted noun ("three squats", "a single big jump")."""
    assert noun is not None  # the parser insists on {count:noun}
    singular, plural = lx.COUNT_NOUNS[noun]
    count = None if ctx.quiet else ctx.label.repetitions
    size = _slot_amplitude_adjective(ctx, None)
    if count is None:
        return [*_say(ctx, "some"), *size, *_say(ctx, plural)]
    if count == 1:
        return [*_say_one_of(ctx, ("a", "one", "a single")), *size, *_say(ctx, singular)]
    return [*_number(ctx, count), *size, *_say(ctx, plural)]


def _slot_amplitude(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{amp}: how big the movement is, as an adverbial ("high above his head", "slightly")."""
    level = _amplitude_level(ctx.label)
    if level is None or not ctx.chance(RATES.amplitude):
        return []
    return _say_one_of(ctx, lx.AMPLITUDE_PHRASES[lx.AMPLITUDE_KIND[ctx.label.family]][level])


def _slot_amplitude_adjective(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{amp_adj}: how big the movement is, as an adjective ("a deep bow")."""
    level = _amplitude_level(ctx.label)
    kind = lx.AMPLITUDE_KIND.get(ctx.label.family)
    if level is None or kind not in lx.AMPLITUDE_ADJECTIVES or not ctx.chance(RATES.amplitude):
        return []
    return _say_one_of(ctx, lx.AMPLITUDE_ADJECTIVES[kind][level])


def _slot_duration(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{dur}: how long ("for about five seconds", "briefly"); never with a prelude, whose
    frames the duration includes."""
    if ctx.label.prelude is not None or not ctx.chance(RATES.duration):
        return []
    seconds = ctx.label.duration / 20.0
    qualitative: tuple[str, ...] = ()
    if seconds < 3.0:
        qualitative = ("briefly", "for a moment", "for a short while/NOUN")
    elif seconds > 7.0:
        qualitative = ("for a while/NOUN", "for a long time", "for quite a while/NOUN")
    if qualitative and ctx.rng.random() < 0.4:
        return _say_one_of(ctx, qualitative)
    whole = max(1, round(seconds))
    approx = [] if abs(seconds - whole) < 0.05 else _say_one_of(ctx, ("about", "around", "roughly"))
    return [lx.lookup("for"), *approx, *_number(ctx, whole), lx.lookup("second" if whole == 1 else "seconds")]


def _slot_posture(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{posture}: the verb of the current state ("stands", "sits", "lies")."""
    verb = lx.VERBS[lx.POSTURE_VERBS[ctx.state]]
    return [verb.form(_VOICE_VERB_FORM[ctx.voice])]


def _slot_from_state(ctx: _Context, _arg: str | None) -> list[_Piece]:
    """{from_state}: where getting up starts ("from the chair", "from his knees")."""
    return _say_one_of(ctx, lx.FROM_STATE[ctx.state])


_SLOTS: dict[str, Callable[[_Context, str | None], list[_Piece]]] = {
    "V": _slot_head_verb,
    "Ving": lambda ctx, _arg: _slot_head_verb(ctx, "ing"),
    "poss": _slot_pronoun("poss"),
    "obj": _slot_pronoun("obj"),
    "refl": _slot_pronoun("refl"),
    "pro": _slot_pronoun("pro"),
    "limb": _slot_limb,
    "it": _slot_limb_pronoun,
    "onoun": _slot_other_limb(plural=False),
    "onouns": _slot_other_limb(plural=True),
    "dir": _slot_travel_direction,
    "tdir": _direction_slot(lx.TURN_DIRECTIONS),
    "cdir": _direction_slot(lx.CIRCLE_DIRECTIONS),
    "rdir": _direction_slot(lx.REACH_DIRECTIONS),
    "angle": _slot_angle,
    "turn_np": _slot_turn_noun,
    "dist": _slot_distance,
    "steps": _slot_steps,
    "speed": _slot_speed,
    "reps": _slot_repetitions,
    "count": _slot_count,
    "amp": _slot_amplitude,
    "amp_adj": _slot_amplitude_adjective,
    "dur": _slot_duration,
    "posture": _slot_posture,
    "from_state": _slot_from_state,
}
_SLOT_ARGUMENTS: dict[str, frozenset[str]] = {
    "V": frozenset(lx.VERB_FORMS), "count": frozenset(lx.COUNT_NOUNS), "limb": frozenset(lx.LIMB_NOUNS),
    "angle": frozenset({"num"}), "rdir": frozenset({"plain"}),
}
_SLOTS_NEEDING_AN_ARGUMENT = frozenset({"count"})
_STATE_SLOTS = frozenset({"posture", "from_state"})

# ---------------------------------------------------------------------------------------------
# Templates: verb phrases without a subject. The last ~20% of each tuple are test-only.

_FAMILY_TEMPLATES: dict[str, tuple[str, ...]] = {
    # Locomotion
    "walk": (
        "{V} {dir} {dist} {speed}",
        "{V} {speed} {dir} {dist}",
        "{V} {dist} {dir}",
        "<begin|start> to/PART <walk:base> {dir} {speed}",
        "<take> {steps} {dir} {speed}",
        "<walk> {dir} {speed} {dist} and <stop>",
        "{V} {dir} {speed} in a straight/ADJ line",
        "<make> {poss} way {dir} {speed}",
        "<move> {dir} on foot {speed} {dist}",
    ),
    "walk_sideways": (
        "<step|move|walk|shuffle> sideways {dir} {dist} {speed}",
        "<sidestep> {dir} {dist} {speed}",
        "<take> {steps} sideways {dir}",
        "<shuffle|slide> {dir} {speed} with side steps",
        "<move> {dir} {speed} by <step:ing> sideways",
        "<strafe> {dir} {dist} {speed}",
    ),
    "turn": (
        "{V} {angle} {tdir} {speed}",
        "{V} {tdir} {angle:num}",
        "<make|do> {turn_np} {tdir} {speed}",
        "{V} {tdir} {speed}",
        "<rotate> {poss} body {angle:num} {tdir} {speed}",
        "<turn> on the spot {tdir} {angle:num} {speed}",
        "<change> direction by <turn:ing> {angle:num} {tdir}",
        "<swivel|pivot> {tdir} {angle:num} on the spot",
    ),
    "walk_circle": (
        "{V} in a circle {cdir} {speed}",
        "{V} around in a circle {cdir}",
        "<walk|trace> a circle {cdir} {speed}",
        "<circle> {cdir} {speed}",
        "<walk> in a circular path {cdir} {dur}",
        "<go> around in a loop {cdir} {speed}",
        "<make> a circle on foot {cdir} {speed}",
    ),
    "walk_s_shape": (
        "<walk> in a s shape {speed}",
        "{V} {speed} along/ADP a winding path",
        "<weave> from side to side while <walk:ing> {speed}",
        "{V} in a wavy line {speed} {dur}",
        "<follow> a curvy path <shape:past> like the letter s",
        "<walk> in a serpentine pattern {speed}",
        "<zigzag|snake> {speed} from one side to the other",
    ),
    "jog": (
        "{V} {dir} {dist} {speed}",
        "<jog> {speed} {dir} {dist}",
        "<run> {dir} at a <jog:ing> pace {dist}",
        "{V} {dist} {dir} {speed}",
        "<break> into a jog {dir} {speed}",
        "<jog> {dir} {speed} and <stop>",
        "<jog> lightly {dir} {dist}",
        "<move> {dir} at a jog {speed}",
    ),
    "run": (
        "{V} {dir} {dist} {speed}",
        "<run> {speed} {dir} {dist}",
        "{V} {dist} {dir}",
        "<break> into a run {dir} {speed}",
        "~ <start> <run:ing> {dir} {speed}",
        "<run> {dir} {speed} and then <stop>",
        "<move> {dir} at a run {speed}",
        "<run> {dir} with long strides {speed}",
    ),
    "tiptoe": (
        "{V} {dir} {dist} {speed}",
        "<walk> {dir} on tiptoe {speed}",
        "<walk> on {poss} toes {dir} {dist}",
        "<sneak> {dir} on {poss} tiptoes {speed}",
        "<move> {dir} {speed} on the tips of {poss} toes",
        "{V} {dir} quietly on tiptoe",
    ),
    "march": (
        "<march> in place {reps} {speed}",
        "<march> on the spot {speed} {reps}",
        "<march> in place for {count:step} {speed}",
        "<lift> {poss} knees high and <march> in place {speed}",
        "<take> {count:marching_step} in place",
        "<march> {speed} without <move:ing> forward",
        "<march> {speed} , <raise:ing> {poss} knees",
        "<perform> a <march:ing> motion in place {reps}",
    ),
    "hop": (
        "<hop> in place on {limb} {reps}",
        "<hop> {reps} on {limb}",
        "<do> {count:hop} on {limb}",
        "<jump> up and down on {limb} {reps}",
        "<balance> on {limb} and <hop> {reps}",
        "<bounce> on {limb} {reps}",
    ),
    "skip": (
        "<skip> along {speed}",
        "<skip> {speed} {dur}",
        "<skip> along happily",
        "<move> along with a skip in {poss} step",
        "<skip> lightly on {poss} feet {speed}",
        "~ <go> <skip:ing> along {speed}",
        "<hop> from foot to foot while <move:ing> along",
    ),
    "jump_forward": (
        "<jump> forward {amp} {reps}",
        "<leap> forward {reps}",
        "<do> {count:jump} forward",
        "{V} ahead {amp} {reps}",
        "<take> {count:leap} forward",
        "<make> {count:jump} forward with both feet",
        "<bound> forward {reps} {amp}",
    ),
    "jump_in_place": (
        "<jump> {amp} in place {reps}",
        "<jump> up and down {reps}",
        "<do> {count:jump} in place",
        "<jump> straight up {amp} {reps}",
        "<hop> up and down on both feet {reps}",
        "<leap> into the air {reps}",
        "<spring> up {reps} on the spot",
    ),
    "jumping_jacks": (
        "<do> {count:jumping_jack} {speed}",
        "<perform> {count:jumping_jack}",
        "<do> <jump:ing> jacks {speed}",
        "<jump> while <spread:ing> {poss} arms and legs {speed}",
        "<do> {count:star_jump} {speed}",
        "<complete> a set of {count:jumping_jack}",
    ),
    # Upper body
    "wave": (
        "<wave> {limb} {reps} {speed}",
        "<wave> with {limb} {speed} {reps}",
        "<raise> {limb} and <wave> {reps}",
        "<wave> hello with {limb}",
        "<wave> goodbye {speed} with {limb}",
        "<greet> someone by <wave:ing> {limb}",
        "<wave> {limb} back and forth {reps}",
        "<wave> {limb} in the air {speed}",
        "<lift> {limb} and <wave> {it} {speed}",
        "<give> a wave with {limb}",
        "<signal> to someone with a wave of {limb}",
    ),
    "raise_arms": (
        "<raise> {limb} {amp}",
        "<lift> {limb} {amp}",
        "<put> {limb} up in the air",
        "<hold> {limb} up {dur}",
        "<raise> {limb} {amp} and <lower> {it} again",
        "<reach> up with {limb}",
        "<extend> {limb} upward",
        "<lift> {limb} into the air",
        "<shoot> {limb} up into the air",
    ),
    "clap": (
        "<clap> {reps} {speed}",
        "<clap> {poss} hands {reps} {speed}",
        "<clap> {poss} hands together? {speed} {reps}",
        "<applaud> {speed}",
        "<give> {count:clap}",
        "<bring> {poss} hands together {reps}",
        "<clap> along to a beat {speed}",
        "<slap> {poss} palms together {reps}",
        "<give> a round of applause {speed}",
    ),
    "punch": (
        "<punch> with {limb} {reps} {speed}",
        "<punch> forward with {limb} {reps}",
        "<throw> {count:punch} with {limb}",
        "<jab> {speed} with {limb} {reps}",
        "<punch> the air with {limb} {speed}",
        "<box> with {limb} {reps}",
        "<strike> forward with {limb} {reps} {speed}",
        "<hit> a imaginary target with {limb}",
        "<deliver> {count:punch} <use:ing> {limb}",
    ),
    "throw": (
        "{V} a ball with {limb} {amp}",
        "{V} something {amp} with {limb}",
        "{V} a object {amp} <use:ing> {limb}",
        "<make> a {amp_adj} <throw:ing> motion with {limb}",
        "<pretend> to/PART <throw:base> a ball with {limb} {amp}",
        "<wind> up and {V} a ball with {limb}",
        "<pitch> a ball {amp} with {limb}",
    ),
    "reach": (
        "<reach> {rdir} with {limb}",
        "<reach> out {rdir:plain} with {limb}",
        "<extend> {limb} {rdir}",
        "<reach> for something {rdir} with {limb}",
        "<use> {limb} to/PART <reach:base> {rdir}",
        "<reach> {limb} out {rdir:plain}",
        "<grab> for a object {rdir} <use:ing> {limb}",
        "<stretch> {limb} {rdir} as/SCONJ if <reach:ing> for something",
    ),
    "point": (
        "<point> {rdir} with {limb}",
        "<point> {rdir} <use:ing> {limb}",
        "<use> {limb} to/PART <point:base> {rdir}",
        "<point> at something|someone {rdir} with {limb}",
        "<extend> {limb} and <point> {rdir}",
        "<raise> {limb} and <point> {rdir}",
        "<indicate> a spot {rdir} with {limb}",
        "<gesture> {rdir} with {limb}",
    ),
    "salute": (
        "<salute> with {limb}",
        "<give> a salute with {limb}",
        "<raise> {limb} to {poss} forehead in a salute",
        "<make> a military salute with {limb}",
        "<salute> someone <use:ing> {limb}",
        "<bring> {limb} up to {poss} brow and <salute>",
    ),
    "touch_face": (
        "<touch> {poss} face|cheek|chin with {limb}",
        "<bring> {limb} to {poss} face",
        "<put> {limb} on {poss} face",
        "<rub> {poss} face with {limb}",
        "<scratch> {poss} chin with {limb}",
        "<wipe> {poss} face with {limb}",
        "<rest> {poss} chin on {limb}",
        "<touch> {poss} cheek with {limb}",
    ),
    "touch_head": (
        "<touch> {poss} head with {limb}",
        "<put> {limb} on top of {poss} head",
        "<pat> {poss} head with {limb}",
        "<scratch> {poss} head with {limb}",
        "<place> {limb} on {poss} head",
        "<rub> the top of {poss} head with {limb}",
        "<run> {limb} through {poss} hair",
    ),
    "touch_knees": (
        "<touch> {poss} knees {dur}",
        "<bend> down and <touch> {poss} knees",
        "<put> {poss} hands on {poss} knees {dur}",
        "<reach> down to {poss} knees",
        "<pat> {poss} knees with both hands",
        "<lean> forward and <touch> {poss} knees",
        "<rest> {poss} hands on {poss} knees {dur}",
    ),
    "cross_arms": (
        "<cross> {poss} arms {dur}",
        "<fold> {poss} arms {dur}",
        "<cross> {poss} arms over {poss} chest",
        "{posture} with {poss} arms <cross:past> {dur}",
        "<keep> {poss} arms <fold:past> {dur}",
        "<wait> with {poss} arms <fold:past> {dur}",
        "<fold> {poss} arms across {poss} chest",
    ),
    "stretch": (
        "<stretch> {amp}",
        "<stretch> {poss} arms {amp}",
        "<stretch> {poss} arms up over {poss} head",
        "<do> a {amp_adj} stretch",
        "<reach> up and <stretch> {poss} whole body {amp}",
        "<extend> {poss} arms and <stretch> {amp}",
        "<stretch> out {poss} arms and back/NOUN",
        "<loosen> up with a {amp_adj} stretch",
    ),
    "shrug": (
        "<shrug> {reps}",
        "<shrug> {poss} shoulders {reps}",
        "<give> {count:shrug}",
        "<lift> {poss} shoulders in a shrug {reps}",
        "<raise> and <drop> {poss} shoulders {reps}",
        "<shrug> {poss} shoulders in confusion",
    ),
    "bow": (
        "<bow> {amp}",
        "<take> a {amp_adj} bow",
        "<bend> forward {amp} at the waist",
        "<bow> {poss} head and upper body {amp}",
        "<give> a {amp_adj} bow to someone",
        "<bow> politely",
        "<lean> forward into a {amp_adj} bow",
    ),
    "nod": (
        "<nod> {reps}",
        "<nod> {poss} head {reps}",
        "<nod> yes {reps}",
        "<give> {count:nod}",
        "<nod> in agreement {reps}",
        "<move> {poss} head up and down {reps}",
        "<bob> {poss} head up and down {reps}",
    ),
    "shake_head": (
        "<shake> {poss} head {reps}",
        "<shake> {poss} head no {reps}",
        "<shake> {poss} head from side to side {reps}",
        "<turn> {poss} head from side to side {reps}",
        "<shake> {poss} head in disagreement {reps}",
        "<signal> no by <shake:ing> {poss} head {reps}",
    ),
    "look_around": (
        "<look> around {dur}",
        "<glance> around {dur}",
        "<look> around/ADP the room {dur}",
        "<scan> {poss} surroundings {dur}",
        "<turn> {poss} head to/PART <look:base> around",
        "<look> about curiously {dur}",
        "<peer> around as/SCONJ if <search:ing> for something",
    ),
    "idle": (
        "{posture} still {dur}",
        "<wait> {dur}",
        "<rest> {dur}",
        "<stay> still/ADJ {dur}",
        "<do> nothing {dur}",
        "<pause> {dur}",
        "<remain> motionless {dur}",
        "{posture} quietly {dur}",
        "<hold> still {dur}",
        "<stay> in place without <move:ing> {dur}",
    ),
    # Lower body
    "kick": (
        "<kick> {amp} with {limb} {reps}",
        "<kick> {limb} forward {amp} {reps}",
        "<do> {count:kick} with {limb}",
        "<kick> the air with {limb} {reps}",
        "<kick> a ball|target {amp} with {limb}",
        "<swing> {limb} forward in a kick",
        "<deliver> {count:kick} <use:ing> {limb}",
        "<lift> {limb} and <kick> out {amp}",
    ),
    "squat": (
        "<squat> {amp} {reps} {speed}",
        "<squat> down {reps} {speed}",
        "<do> {count:squat} {speed}",
        "<bend> {poss} knees into a squat {reps}",
        "<squat> down and <stand> back up {reps} {speed}",
        "<perform> {count:squat}",
        "<drop> into a {amp_adj} squat {speed}",
        "<lower> {poss} hips into a squat and <rise> again {reps}",
    ),
    "lunge": (
        "<lunge> forward with {limb} {reps}",
        "<do> {count:lunge} with {limb}",
        "<step> forward into a lunge with {limb} {reps}",
        "<lunge> {reps} <lead:ing> with {limb}",
        "<perform> {count:lunge} on {limb}",
        "<take> a big step forward with {limb} and <bend> {poss} knees",
    ),
    "knee_raise": (
        "<raise> {limb} {reps}",
        "<lift> {limb:knee} up toward {poss} chest {reps}",
        "<do> {count:knee_raise} with {limb:leg}",
        "<bring> {limb:knee} up {reps}",
        "<pull> {limb:knee} up high {reps}",
        "<raise> {limb:knee} to hip height {reps}",
    ),
    "stand_on_one_leg": (
        "<stand> on {limb} {dur}",
        "<balance> on {limb} {dur}",
        "<lift> one foot off the ground and <balance> on {limb}",
        "<hold> {poss} balance on {limb} {dur}",
        "<stand> on {limb} only {dur}",
        "<keep> {poss} balance on {limb} {dur}",
    ),
    "stomp": (
        "<stomp> {limb} {reps}",
        "<stomp> with {limb} {reps}",
        "<stamp> {limb} on the ground|floor {reps}",
        "<stomp> {limb} hard on the floor {reps}",
        "<give> {count:stomp} with {limb}",
        "<bang> {limb} against the floor {reps}",
    ),
    "leg_swing_seated": (
        "<swing> {limb} {reps}",
        "<swing> {limb} back and forth {reps}",
        "<swing> {limb} forward and back {reps}",
        "<move> {limb} back and forth {reps}",
        "<lift> {limb} and <swing> {it} {reps}",
        "<dangle> {limb} and <swing> {it} gently",
    ),
    # Transitions
    "sit_down": (
        "<sit> down on a chair {speed}",
        "<sit> down {speed}",
        "<take> a seat {speed}",
        "<sit> on the chair {speed}",
        "<lower> {refl} into a chair {speed}",
        "<sit> down? in a chair|seat {speed}",
        "<settle> into a chair {speed}",
        "<bend> {poss} knees and <sit> down on the chair",
    ),
    "stand_up": (
        "<stand> up {from_state} {speed}",
        "<get> up {from_state} {speed}",
        "<rise> {from_state} {speed}",
        "<rise> to {poss} feet {from_state}",
        "<push> {refl} up {from_state} {speed}",
        "<return> to a <stand:ing> position {from_state}",
        "<stand> back up {from_state} {speed}",
        "<get> back on {poss} feet {from_state}",
    ),
    "kneel_down": (
        "<kneel> down on {limb} {speed}",
        "<go> down on {limb}",
        "<drop> to {limb} {speed}",
        "<get> down on {limb} {speed}",
        "<kneel> on {limb}",
        "<lower> {refl} onto {limb} {speed}",
        "<bend> down and <kneel> on {limb}",
    ),
    "crouch_down": (
        "<crouch> down {speed}",
        "<crouch> low {speed}",
        "<get> into a crouch {speed}",
        "<drop> into a crouch {speed}",
        "<duck> down low {speed}",
        "<bend> {poss} knees and <crouch> {speed}",
        "<hunker> down {speed}",
        "<lower> {refl} into a <crouch:ing> position",
    ),
    "lie_down": (
        "<lie> down on the floor|ground {speed}",
        "<lie> down on {poss} back/NOUN {speed}",
        "<lie> down {speed}",
        "<get> down and <lie> on the floor",
        "<lay> {refl} down on the ground {speed}",
        "<lower> {refl} to the floor and <lie> on {poss} back/NOUN",
        "<lie> flat on {poss} back/NOUN on the ground",
    ),
    "get_up_from_floor": (
        "<get> up from the floor|ground {speed}",
        "<stand> up from the floor {speed}",
        "<rise> from the ground {speed}",
        "<get> up off the ground {speed}",
        "<pick> {refl} up off the floor {speed}",
        "<stand> up from <lie:ing> on {poss} back/NOUN",
        "<push> {refl} up from the floor and <stand>",
        "<get> back on {poss} feet from the floor",
    ),
    # Composites
    "walk_and_wave": (
        "{V} {dir} while <wave:ing> {limb}",
        "{V} {dir} {speed} and <wave> {limb}",
        "<wave> {limb} while <walk:ing> {dir} {speed}",
        "{V} {speed} {dir} , <wave:ing> {limb}",
        "<greet> someone with {limb} while <walk:ing> {dir}",
        "<continue> to/PART <wave:base> {limb} while <walk:ing> {dir} {speed}",
        "<wave> {limb} in the air while <move:ing> {dir}",
        "{V} {dir} and <wave> hello with {limb}",
    ),
    "walk_and_raise_arm": (
        "{V} {speed} with {limb} <raise:past>",
        "<walk> while <hold:ing> {limb} up {speed}",
        "<raise> {limb} and <walk> {speed}",
        "{V} along with {limb} up in the air",
        "<keep> {limb} <raise:past> while <walk:ing> {speed}",
        "<lift> {limb} while <walk:ing> {speed}",
        "<walk> {speed} , <hold:ing> {limb} high above {poss} head",
    ),
    "walk_and_clap": (
        "{V} {speed} while <clap:ing> {poss} hands",
        "<clap> {poss} hands while <walk:ing> {speed}",
        "{V} {speed} and <clap>",
        "{V} along <clap:ing> {poss} hands",
        "<walk> {speed} , <clap:ing> along",
        "<applaud> while <walk:ing> {speed}",
    ),
    "jog_and_punch": (
        "<jog> while <punch:ing> with {limb}",
        "<jog> and <throw> punches with {limb}",
        "<punch> with {limb} while <jog:ing>",
        "<jog> along , <jab:ing> with {limb}",
        "<jog> and <punch> the air with {limb}",
        "<shadowbox> with {limb} while <jog:ing>",
    ),
}

# Referential texts: they name what changes relative to the previous text ("other", "faster",
# "back"), never the resolved side, speed, direction or distance.
_REFERENCE_TEMPLATES: dict[Reference, tuple[str, ...]] = {
    Reference.OTHER_HAND: (
        "now <do> it with {poss} other {onoun}",
        "<repeat> that with the other {onoun}",
        "<do> the same with the opposite {onoun}",
        "<switch> {onouns} and <do> it again",
        "! now the other {onoun}",
        "<use> the other {onoun} this time",
        "! same thing , other {onoun}",
        "<do> it again , this time with the other {onoun}",
        "<repeat> the movement on the other side",
        "! and now with the other {onoun}",
    ),
    Reference.AGAIN_FASTER: (
        "<do> it again , faster",
        "<repeat> that , but faster",
        "<do> the same thing more quickly",
        "! again , but faster",
        "<speed> up and <do> it again",
        "<repeat> the movement at a faster/ADJ pace",
        "! one more time , quicker",
        "<do> it once more , this time faster",
        "<go> again , only faster",
    ),
    Reference.AGAIN: (
        "<do> it again",
        "<repeat> that",
        "! the same again",
        "! once more",
        "<do> that one more time",
        "<repeat> the same movement",
        "! again",
        "<do> the same thing again",
        "<repeat> the previous action",
        "! one more time",
    ),
    Reference.WALK_BACK: (
        "{V} back to where {pro} <start:past>",
        "<go> back to the <start:ing> point",
        "<return> to the start",
        "<head> back to where {pro} <begin:past>",
        "<retrace> {poss} steps",
        "{V} back the way {pro} <come:past>",
        "<return> to the <start:ing> position",
        "<make> {poss} way back to the start",
    ),
    Reference.KEEP_GOING: (
        "~ <keep> <go:ing>",
        "~ <keep> {Ving}",
        "~ <continue> {Ving}",
        "<carry> on",
        "~ <carry> on {Ving}",
        "<continue> in the same direction",
        "~ <keep> <move:ing>",
        "<go> on a bit further",
        "! do/AUX not <stop:base>",
    ),
}


@dataclasses.dataclass(frozen=True)
class _Template:
    template_id: str
    parts: tuple[_Part, ...]
    voices: tuple[str, ...]  # the voices it reads well in
    names_state: bool  # already says the body state ({posture}, {from_state})
    single_clause: bool  # no "and" of its own, so it can lead into the action as a prelude
    test_only: bool

    @property
    def imperative_only(self) -> bool:
        """A verbless phrase ("the same again"): never gets a subject or a prelude."""
        return self.voices == ("imperative",)


def _test_only_count(n_templates: int) -> int:
    """About a fifth of a family's templates, at least one."""
    return max(1, (n_templates + 2) // 5)


def _compile(kind: str, texts: Sequence[str]) -> tuple[_Template, ...]:
    first_reserved = len(texts) - _test_only_count(len(texts))
    templates = []
    for index, text in enumerate(texts):
        voices = _VOICES
        if text.startswith("!"):
            voices = ("imperative",)
        elif text.startswith("~"):
            voices = tuple(v for v in _VOICES if v not in ("progressive", "gerund"))
        parts = _parse(text.lstrip("!~").strip())
        names_state = any(isinstance(p, _Slot) and p.name in _STATE_SLOTS for p in parts)
        single_clause = not any(isinstance(p, _Literal) and p.choices[0].surface == "and" for p in parts)
        templates.append(_Template(f"{kind}.{index}", parts, voices, names_state, single_clause,
                                   index >= first_reserved))
    return tuple(templates)


_TEMPLATES: dict[str, tuple[_Template, ...]] = {
    **{family: _compile(family, texts) for family, texts in _FAMILY_TEMPLATES.items()},
    **{ref.value: _compile(ref.value, texts) for ref, texts in _REFERENCE_TEMPLATES.items()},
}
if set(_FAMILY_TEMPLATES) != set(FAMILY_BY_NAME):
    raise RuntimeError(f"templates and label families differ: {set(_FAMILY_TEMPLATES) ^ set(FAMILY_BY_NAME)}")
# Parse every lexicon phrase now, so a typo fails at import rather than in the millionth caption.
for _phrase in lx.all_phrases():
    _parse(_phrase)


# ---------------------------------------------------------------------------------------------
# Sentences


def template_ids(family: str) -> tuple[str, ...]:
    """All template ids of an action family, or of a reference kind (``"other_hand"``, ...)."""
    if family not in _TEMPLATES:
        raise ValueError(f"unknown family or reference kind {family!r}")
    return tuple(t.template_id for t in _TEMPLATES[family])


def test_only_template_ids(family: str) -> tuple[str, ...]:
    """The template ids of ``family`` that only the test split uses."""
    if family not in _TEMPLATES:
        raise ValueError(f"unknown family or reference kind {family!r}")
    return tuple(t.template_id for t in _TEMPLATES[family] if t.test_only)


def _choose_template(kind: str, rng: np.random.Generator, split: str, needs_clause: bool,
                     single_clause: bool = False) -> _Template:
    candidates = [t for t in _TEMPLATES[kind]
                  if (split == "test" or not t.test_only) and not (needs_clause and t.imperative_only)
                  and (t.single_clause or not single_clause)]
    return _pick(rng, candidates)


def _choose_voice(rng: np.random.Generator, allowed: tuple[str, ...]) -> str:
    weights = np.array([w if v in allowed else 0.0 for v, w in zip(_VOICES, _VOICE_WEIGHTS, strict=True)])
    return _VOICES[int(rng.choice(len(_VOICES), p=weights / weights.sum()))]


def _choose_subject(rng: np.random.Generator, previous: SegmentLabel | None) -> tuple[list[lx.Word], str]:
    """A subject noun phrase and the gender its pronouns take (m, f or n)."""
    draw = rng.random()
    pronoun_rate = RATES.pronoun_subject if previous is not None else RATES.pronoun_subject / 3
    if draw < pronoun_rate + RATES.indefinite_subject:
        surface, genders = _pick(rng, lx.SUBJECT_PRONOUNS if draw < pronoun_rate else lx.INDEFINITE_SUBJECTS)
        return [lx.lookup(surface)], _pick(rng, genders)
    noun, genders = _pick(rng, lx.SUBJECT_NOUNS)
    words = [lx.lookup(_pick(rng, ("a", "a", "the", "the", "this")))]
    if rng.random() < RATES.subject_adjective:
        adjectives = [a for a in lx.SUBJECT_ADJECTIVES if a not in lx.SUBJECT_CLASHES.get(noun, ())]
        words.append(lx.lookup(_pick(rng, adjectives), "ADJ"))
    words += [lx.lookup(word) for word in noun.split()]
    return words, _pick(rng, genders)


def _state_phrase(ctx: _Context, template: _Template, body: list[_Piece],
                  prefix_allowed: bool) -> tuple[list[_Piece], list[_Piece]]:
    """(prefix, suffix) naming the body state of a stationary action; both empty when not needed."""
    label = ctx.label
    if (label.reference is not None or label.prelude is not None or template.names_state
            or label.spec.category not in (Category.UPPER_BODY, Category.LOWER_BODY)):
        return [], []
    mention_rate = RATES.standing_state if ctx.state is BodyState.STANDING else RATES.other_state
    if ctx.rng.random() >= mention_rate:
        return [], []
    if prefix_allowed and ctx.rng.random() < RATES.state_prefix:
        return _say_one_of(ctx, lx.STATE_PREFIXES[ctx.state]), []
    suffixes = lx.STATE_SUFFIXES[ctx.state]
    if body and isinstance(body[-1], lx.Word) and body[-1].surface == "while":  # not "for a while while seated"
        suffixes = tuple(s for s in suffixes if not s.startswith("while"))
    return [], _say_one_of(ctx, suffixes)


def _with_prelude(ctx: _Context, head: list[_Piece], body: list[_Piece], split: str) -> list[_Piece]:
    """The prelude transition and the requested action: "stands up from the chair and walks"."""
    label = ctx.label
    assert label.prelude is not None
    template = _choose_template(label.prelude, ctx.rng, split, needs_clause=True, single_clause=True)
    # The prelude is worded without parameters: the label's speed, side, ... are the action's.
    prelude_label = dataclasses.replace(label, family=label.prelude, prelude=None, reference=None)
    frame = int(ctx.rng.integers(4)) if ctx.voice != "gerund" else 0
    prelude_ctx = dataclasses.replace(ctx, label=prelude_label, state=label.state_before, quiet=True,
                                      voice="gerund" if frame == 3 else ctx.voice)
    prelude = _render(template.parts, prelude_ctx)
    if frame == 3:
        return [lx.lookup("after", "ADP"), *prelude, ",", *head, *body]
    joint = (["and"], ["and", "then"], [",", "then"])[frame]
    return [*head, *prelude, *(w if w == "," else lx.lookup(w) for w in joint), *body]


def _wants_an(surface: str) -> bool:
    if surface[0].isdigit():
        return surface.startswith("8") or surface.split(".")[0] in ("11", "18")
    return (surface[0] in "aeiou" and not surface.startswith("one")) or surface == "s"


def _fix_articles(pieces: list[_Piece]) -> list[_Piece]:
    """Templates always write "a"; make it "an" before a vowel sound ("an elderly man")."""
    out = list(pieces)
    for i, piece in enumerate(out):
        if isinstance(piece, lx.Word) and piece.surface in ("a", "an") and piece.pos == "DET":
            following = next((p for p in out[i + 1:] if isinstance(p, lx.Word)), None)
            if following is not None:
                out[i] = lx.lookup("an" if _wants_an(following.surface) else "a")
    return out


def _assemble(pieces: list[_Piece]) -> tuple[str, tuple[str, ...]]:
    pieces = _fix_articles(pieces)
    words: list[str] = []
    for piece in pieces:
        if isinstance(piece, str):
            words[-1] += piece
        else:
            words.append(piece.surface)
    tokens = tuple(token for piece in pieces if isinstance(piece, lx.Word) and (token := piece.token()))
    return " ".join(words) + ".", tokens


def describe(label: SegmentLabel, previous: SegmentLabel | None, rng: np.random.Generator,
             split: Split) -> Description:
    """A caption of ``label``, deterministic given ``rng``'s state.

    ``previous`` is the label of the segment before (None for a sequence's first segment); a
    referential label needs it. ``split`` decides whether test-only templates may be used.
    Raises ValueError for a referential label without ``previous``, an unknown split or a
    prelude that is not a transition family (programming errors of the caller).
    """
    if split not in _SPLITS:
        raise ValueError(f"split must be one of {_SPLITS}, got {split!r}")
    if label.reference is not None and previous is None:
        raise ValueError(f"a referential label ({label.reference.value}) needs the previous label")
    if label.prelude is not None and (label.prelude not in FAMILY_BY_NAME
                                      or FAMILY_BY_NAME[label.prelude].category is not Category.TRANSITION):
        raise ValueError(f"prelude must be a transition family, got {label.prelude!r}")

    kind = label.reference.value if label.reference is not None else label.family
    template = _choose_template(kind, rng, split, needs_clause=label.prelude is not None)
    voice = _choose_voice(rng, template.voices)
    subject, gender = _choose_subject(rng, previous)
    pronouns = lx.PRONOUNS[{"imperative": "you", "gerund": "n"}.get(voice, gender)]
    action_state = label.state_before
    if label.prelude is not None:
        action_state = FAMILY_BY_NAME[label.prelude].end_state or action_state
    ctx = _Context(label, action_state, voice, pronouns, rng, quiet=label.reference is not None)

    head: list[_Piece] = []
    if voice in _VOICES_WITH_SUBJECT:
        head = [*subject, *([lx.lookup("is")] if voice == "progressive" else [])]
    body = _render(template.parts, ctx)
    ends_with_adverb = bool(body) and isinstance(body[-1], lx.Word) and body[-1].pos == "ADV"
    if label.reference is None and label.family != "idle" and not ends_with_adverb and rng.random() < RATES.manner:
        body.append(lx.lookup(_pick(rng, lx.MANNER_ADVERBS)))
    if label.prelude is not None:
        pieces = _with_prelude(ctx, head, body, split)
    else:
        prefix, suffix = _state_phrase(ctx, template, body, prefix_allowed=voice != "gerund")
        opener: list[_Piece] = []
        if (previous is not None and label.reference is None and not prefix and voice != "gerund"
                and rng.random() < RATES.opener):
            opener = _say_one_of(ctx, lx.OPENERS)
        pieces = [*opener, *prefix, *head, *body, *suffix]
    text, tokens = _assemble(pieces)
    return Description(text, tokens, template.template_id)


def _surface_words(text: str) -> list[str]:
    """The caption's words as HumanML3D sees them: '-' deleted, non-alphabetic words dropped."""
    words = (raw.strip(",.").replace("-", "") for raw in text.split())
    return [word for word in words if word.isalpha()]


def vocabulary_size(descriptions: Iterable[Description]) -> int:
    """Number of distinct alphabetic surface words over the captions (digits not counted)."""
    return len({word for description in descriptions for word in _surface_words(description.text)})
