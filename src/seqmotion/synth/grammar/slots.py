"""The slots of the caption grammar: words computed from the label, and the renderer that calls them.

A template item ``{slot}`` or ``{slot:arg}`` (see :mod:`.notation`) stands for words that
depend on the label: its side, speed, count, distance, body state... Each slot here decides
whether and how to word its parameter, never wrongly: without the parameter, or in a quiet
context (preludes, referential texts), it says nothing or something vague ("one hand", "some
steps"). Slots word themselves in the template notation (``"both {poss} arms"``), so the
renderer that fills a template's slots lives here too; :mod:`.engine` builds the sentence
around the rendered verb phrase.

The rng draws here are part of the corpus: reordering them, or drawing where nothing was
drawn before, changes the captions drawn after them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TypeVar

import numpy as np

from seqmotion.data.labels import BodyState, Direction, SegmentLabel, Side, Speed
from seqmotion.synth import lexicon as lx
from seqmotion.synth.grammar.notation import SLOT_NAMES, LiteralPart, Part, Piece, VerbPart, parse
from seqmotion.synth.grammar.rates import RATES

_T = TypeVar("_T")

# The verb form each voice takes ("a man waves", "is waving", "wave", "waving", "waved");
# engine.py picks the voice.
VOICE_VERB_FORM = {"third": "3s", "progressive": "ing", "imperative": "base", "gerund": "ing", "past": "past"}
_SMALL_AMPLITUDE = 0.85
_LARGE_AMPLITUDE = 1.15
_WALKING_STEP_M = 0.7  # only for "a few steps" / "several steps" / "many steps"


def pick(rng: np.random.Generator, options: Sequence[_T]) -> _T:
    return options[int(rng.integers(len(options)))]


@dataclasses.dataclass(frozen=True)
class Context:
    label: SegmentLabel
    state: BodyState  # the state the action is performed in (for a transition: starts from)
    voice: str
    pronouns: Mapping[str, lx.Word]
    rng: np.random.Generator
    quiet: bool = False  # word no optional parameter: preludes and referential texts

    def chance(self, probability: float) -> bool:
        """Whether to word an optional parameter."""
        return not self.quiet and self.rng.random() < probability


def render(parts: Iterable[Part], ctx: Context) -> list[Piece]:
    out: list[Piece] = []
    for part in parts:
        if isinstance(part, str):
            out.append(part)
        elif isinstance(part, LiteralPart):
            if part.optional and ctx.rng.random() < 0.5:
                continue
            out.append(pick(ctx.rng, part.choices))
        elif isinstance(part, VerbPart):
            verb = lx.VERBS[pick(ctx.rng, part.lemmas)]
            out.append(verb.form(part.form or VOICE_VERB_FORM[ctx.voice]))
        else:
            out.extend(SLOTS[part.name](ctx, part.arg))
    return out


def say(ctx: Context, text: str) -> list[Piece]:
    return render(parse(text), ctx)


def say_one_of(ctx: Context, options: Sequence[str]) -> list[Piece]:
    return say(ctx, pick(ctx.rng, options))


def _number(ctx: Context, value: int) -> list[Piece]:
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


def _slot_head_verb(ctx: Context, form: str | None) -> list[Piece]:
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
    verb = lx.VERBS[pick(ctx.rng, lemmas)]
    return [verb.form(form or VOICE_VERB_FORM[ctx.voice])]


def _slot_pronoun(name: str) -> Callable[[Context, str | None], list[Piece]]:
    def slot(ctx: Context, _arg: str | None) -> list[Piece]:
        return [ctx.pronouns[name]]

    return slot


def _limb_keys(family: str) -> tuple[str, ...]:
    return lx.FAMILY_LIMBS.get(family, ("side",))


def _slot_limb(ctx: Context, noun: str | None) -> list[Piece]:
    """{limb}: the sided limb as a noun phrase ("his left hand", "both arms")."""
    singular, plural = lx.LIMB_NOUNS[noun or pick(ctx.rng, _limb_keys(ctx.label.family))]
    side = None if ctx.quiet else ctx.label.side
    if side is None:
        return say(ctx, f"one {singular}")
    if side is Side.BOTH:
        if ctx.label.family in lx.ALTERNATING_FAMILIES:
            return say_one_of(ctx, (f"each {singular}", f"<alternate:ing> {plural}", f"both {plural}"))
        return say_one_of(ctx, (f"both {plural}", f"both {{poss}} {plural}", f"both of {{poss}} {plural}"))
    return say_one_of(ctx, (f"{{poss}} {side.value}/ADJ {singular}", f"the {side.value}/ADJ {singular}"))


def _slot_limb_pronoun(ctx: Context, _arg: str | None) -> list[Piece]:
    """{it}: "it" or "them" for the limb named before."""
    return [lx.lookup("them" if ctx.label.side is Side.BOTH and not ctx.quiet else "it")]


def _slot_other_limb(plural: bool) -> Callable[[Context, str | None], list[Piece]]:
    """{onoun}/{onouns}: the limb word of "the other hand" without naming a side."""

    def slot(ctx: Context, _arg: str | None) -> list[Piece]:
        keys = (*_limb_keys(ctx.label.family), "side")
        return say(ctx, lx.LIMB_NOUNS[pick(ctx.rng, keys)][1 if plural else 0])

    return slot


def _direction_slot(table: Mapping[Direction, Sequence[str]],
                    lateral_only: bool = False) -> Callable[[Context, str | None], list[Piece]]:
    """A direction slot: always worded for backward and sideways, often for forward."""

    def slot(ctx: Context, arg: str | None) -> list[Piece]:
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
        return say_one_of(ctx, options)

    return slot


def _slot_travel_direction(ctx: Context, arg: str | None) -> list[Piece]:
    """{dir}: where locomotion goes; side steps only say left or right."""
    sideways = ctx.label.family == "walk_sideways"
    return (_SIDEWAYS_DIRECTION if sideways else _TRAVEL_DIRECTION)(ctx, arg)


_TRAVEL_DIRECTION = _direction_slot(lx.TRAVEL_DIRECTIONS)
_SIDEWAYS_DIRECTION = _direction_slot(lx.TRAVEL_DIRECTIONS, lateral_only=True)


def _near(value: float, target: float, tolerance: float) -> bool:
    return abs(value - target) <= tolerance


def _degrees(ctx: Context, angle: float) -> list[Piece]:
    rounded = max(5, 5 * round(angle / 5))
    approx = [] if abs(angle - rounded) < 1.0 else say_one_of(ctx, ("about", "roughly", "approximately"))
    return [*approx, *_number(ctx, rounded), lx.lookup("degrees")]


def _slot_angle(ctx: Context, arg: str | None) -> list[Piece]:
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
        return say_one_of(ctx, named)
    return _degrees(ctx, angle)


def _slot_turn_noun(ctx: Context, _arg: str | None) -> list[Piece]:
    """{turn_np}: a turn as a noun phrase ("a quarter turn", "a 90 degree turn")."""
    if ctx.label.angle_deg is None or ctx.quiet:
        return say(ctx, "a turn")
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
        return say_one_of(ctx, named)
    if draw < 0.75 and abs(angle - 5 * round(angle / 5)) < 1.0:
        return [lx.lookup("a"), *_number(ctx, max(5, 5 * round(angle / 5))), lx.lookup("degree"),
                lx.lookup("turn")]
    return [*say(ctx, "a turn of"), *_degrees(ctx, angle)]


def _slot_distance(ctx: Context, _arg: str | None) -> list[Piece]:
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
        return say_one_of(ctx, qualitative)
    halves = round(distance * 2)
    whole, half = divmod(halves, 2)
    approx = (say_one_of(ctx, ("about", "roughly", "around", "approximately"))
              if abs(distance - halves / 2) > 0.05 else [])
    unit = pick(ctx.rng, ("meter", "metre"))
    if not half:
        return [*approx, *_number(ctx, whole), lx.lookup(unit if whole == 1 else unit + "s")]
    if whole == 0:
        return [*approx, *say(ctx, f"half a {unit}")]
    if ctx.rng.random() < RATES.digits:
        return [*approx, lx.digits(halves / 2), lx.lookup(unit + "s")]
    return [*approx, *lx.number_words(whole), *say(ctx, f"and a half/NOUN {unit}s")]


def _slot_steps(ctx: Context, _arg: str | None) -> list[Piece]:
    """{steps}: a vague step count that fits the distance."""
    if ctx.label.distance_m is None or ctx.quiet:
        return say(ctx, "some steps")
    steps = ctx.label.distance_m / _WALKING_STEP_M
    if steps <= 4.5:
        return say(ctx, "a few steps")
    return say(ctx, "several steps" if steps <= 9.5 else "many steps")


def _slot_speed(ctx: Context, _arg: str | None) -> list[Piece]:
    """{speed}: an adverb of the label's speed."""
    if "speed" not in ctx.label.spec.params:
        return []
    speed = ctx.label.speed
    if not ctx.chance(RATES.normal_speed if speed is Speed.NORMAL else RATES.marked_speed):
        return []
    return say_one_of(ctx, lx.SPEED_PHRASES[speed])


def _slot_repetitions(ctx: Context, _arg: str | None) -> list[Piece]:
    """{reps}: "once", "twice", "three times", "4 times", sometimes "several times"."""
    count = ctx.label.repetitions
    if count is None or not ctx.chance(RATES.repetitions):
        return []
    if ctx.rng.random() < RATES.vague_count:
        if count == 2:
            return say(ctx, "a couple of times")
        if count >= 3:
            return say_one_of(ctx, ("repeatedly", "several times" if count >= 5 else "a few times"))
    if count == 1:
        return say_one_of(ctx, ("once", "once", "one time"))
    if count == 2 and ctx.rng.random() < 0.5:
        return say(ctx, "twice")
    return [*_number(ctx, count), lx.lookup("times")]


def _slot_count(ctx: Context, noun: str | None) -> list[Piece]:
    """{count:noun}: repetitions as a counted noun ("three squats", "a single big jump")."""
    assert noun is not None  # the parser insists on {count:noun}
    singular, plural = lx.COUNT_NOUNS[noun]
    count = None if ctx.quiet else ctx.label.repetitions
    size = _slot_amplitude_adjective(ctx, None)
    if count is None:
        return [*say(ctx, "some"), *size, *say(ctx, plural)]
    if count == 1:
        return [*say_one_of(ctx, ("a", "one", "a single")), *size, *say(ctx, singular)]
    return [*_number(ctx, count), *size, *say(ctx, plural)]


def _slot_amplitude(ctx: Context, _arg: str | None) -> list[Piece]:
    """{amp}: how big the movement is, as an adverbial ("high above his head", "slightly")."""
    level = _amplitude_level(ctx.label)
    if level is None or not ctx.chance(RATES.amplitude):
        return []
    return say_one_of(ctx, lx.AMPLITUDE_PHRASES[lx.AMPLITUDE_KIND[ctx.label.family]][level])


def _slot_amplitude_adjective(ctx: Context, _arg: str | None) -> list[Piece]:
    """{amp_adj}: how big the movement is, as an adjective ("a deep bow")."""
    level = _amplitude_level(ctx.label)
    kind = lx.AMPLITUDE_KIND.get(ctx.label.family)
    if level is None or kind not in lx.AMPLITUDE_ADJECTIVES or not ctx.chance(RATES.amplitude):
        return []
    return say_one_of(ctx, lx.AMPLITUDE_ADJECTIVES[kind][level])


def _slot_duration(ctx: Context, _arg: str | None) -> list[Piece]:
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
        return say_one_of(ctx, qualitative)
    whole = max(1, round(seconds))
    approx = [] if abs(seconds - whole) < 0.05 else say_one_of(ctx, ("about", "around", "roughly"))
    return [lx.lookup("for"), *approx, *_number(ctx, whole), lx.lookup("second" if whole == 1 else "seconds")]


def _slot_posture(ctx: Context, _arg: str | None) -> list[Piece]:
    """{posture}: the verb of the current state ("stands", "sits", "lies")."""
    verb = lx.VERBS[lx.POSTURE_VERBS[ctx.state]]
    return [verb.form(VOICE_VERB_FORM[ctx.voice])]


def _slot_from_state(ctx: Context, _arg: str | None) -> list[Piece]:
    """{from_state}: where getting up starts ("from the chair", "from his knees")."""
    # Before an action ("stands up and walks forward") users rarely say where they get up from:
    # version 5 named it in 2 of 3 preludes, and the bare wording (the README demo's) was left
    # with 9 of 527 training texts that stand up to travel.
    if ctx.quiet and ctx.rng.random() < RATES.bare_prelude:
        return []
    return say_one_of(ctx, lx.FROM_STATE[ctx.state])


SLOTS: dict[str, Callable[[Context, str | None], list[Piece]]] = {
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
STATE_SLOTS = frozenset({"posture", "from_state"})  # a template with one already names the body state
if set(SLOTS) != SLOT_NAMES:
    raise RuntimeError(f"slots and the notation's slot names differ: {set(SLOTS) ^ SLOT_NAMES}")
