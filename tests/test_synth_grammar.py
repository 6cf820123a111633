"""Tests of the caption grammar of the synthetic corpus (seqmotion.synth.grammar / lexicon)."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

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
from seqmotion.synth import grammar
from seqmotion.synth import lexicon as lx
from seqmotion.synth.grammar import notation

# ---------------------------------------------------------------------------------------------
# Random labels: every family, in every state it allows, sometimes reached through a prelude.

_TRANSITION_BY_STATES = {
    (state, family.end_state): family.name
    for family in FAMILIES if family.category is Category.TRANSITION
    for state in family.states
}
_LATERAL_FAMILIES = ("turn", "walk_sideways", "walk_circle")


def _prelude_starts(spec: Family) -> list[tuple[BodyState, str]]:
    """States outside the family's own from which one transition reaches its preferred state."""
    return [(state, _TRANSITION_BY_STATES[(state, spec.preferred_state)]) for state in BodyState
            if state not in spec.states and (state, spec.preferred_state) in _TRANSITION_BY_STATES]


def random_label(rng: np.random.Generator, spec: Family | None = None, **fixed: object) -> SegmentLabel:
    """A label with random parameters in the units labels.py defines; ``fixed`` overrides fields."""
    spec = spec or FAMILIES[int(rng.integers(len(FAMILIES)))]
    states = sorted(spec.states, key=lambda s: s.value)
    state_before, prelude = states[int(rng.integers(len(states)))], None
    starts = _prelude_starts(spec)
    if starts and rng.random() < 0.2:
        state_before, prelude = starts[int(rng.integers(len(starts)))]
    performed = spec.preferred_state if prelude else state_before
    fields: dict[str, object] = {
        "family": spec.name, "duration": int(rng.integers(40, 197)), "state_before": state_before,
        "state_after": spec.end_state or performed, "prelude": prelude,
    }
    params = spec.params
    if spec.has_side:
        fields["side"] = list(Side)[int(rng.integers(3))]
    if "speed" in params:
        fields["speed"] = list(Speed)[int(rng.integers(3))]
    if "direction" in params:
        lateral = spec.name in _LATERAL_FAMILIES
        options = [Direction.LEFT, Direction.RIGHT] if lateral else list(Direction)
        fields["direction"] = options[int(rng.integers(len(options)))]
    if "angle_deg" in params:
        angles = (45.0, 90.0, 135.0, 180.0, 270.0, 360.0, round(float(rng.uniform(20, 360)), 1))
        fields["angle_deg"] = angles[int(rng.integers(len(angles)))]
    if "distance_m" in params:
        fields["distance_m"] = round(float(rng.uniform(0.3, 15.0)), 2 if rng.random() < 0.3 else 0) or 0.5
    if "amplitude" in params:
        fields["amplitude"] = round(float(rng.uniform(0.6, 1.4)), 2)
    if "repetitions" in params:
        fields["repetitions"] = int(rng.integers(1, 13))
    fields.update(fixed)
    return SegmentLabel(**fields)  # type: ignore[arg-type]


def _reference_kinds(previous: SegmentLabel) -> list[Reference]:
    kinds = [Reference.AGAIN]
    if previous.side in (Side.LEFT, Side.RIGHT):
        kinds.append(Reference.OTHER_HAND)
    if "speed" in previous.spec.params and previous.speed is not Speed.FAST:
        kinds.append(Reference.AGAIN_FASTER)
    if previous.distance_m is not None:
        kinds.append(Reference.WALK_BACK)
    if previous.spec.moves_root:
        kinds.append(Reference.KEEP_GOING)
    return kinds


def resolve(previous: SegmentLabel, kind: Reference) -> SegmentLabel:
    """The resolved label of a referential text, as the script would make it."""
    state = previous.state_after
    base = dataclasses.replace(previous, state_before=state, state_after=state, prelude=None, reference=kind)
    if kind is Reference.OTHER_HAND:
        return dataclasses.replace(base, side=Side.RIGHT if previous.side is Side.LEFT else Side.LEFT)
    if kind is Reference.AGAIN_FASTER:
        return dataclasses.replace(base, speed=Speed.FAST)
    if kind is Reference.WALK_BACK:
        opposite = {Direction.FORWARD: Direction.BACKWARD, Direction.BACKWARD: Direction.FORWARD,
                    Direction.LEFT: Direction.RIGHT, Direction.RIGHT: Direction.LEFT}[previous.direction]
        family = "walk_sideways" if opposite in (Direction.LEFT, Direction.RIGHT) else "walk"
        return SegmentLabel(family=family, duration=previous.duration, state_before=state, state_after=state,
                            direction=opposite, distance_m=previous.distance_m, reference=kind)
    return base


def random_pairs(rng: np.random.Generator, n: int) -> list[tuple[SegmentLabel, SegmentLabel | None]]:
    """(label, previous) pairs: about half with a previous segment, ~15% referential."""
    pairs: list[tuple[SegmentLabel, SegmentLabel | None]] = []
    while len(pairs) < n:
        label = random_label(rng)
        previous = random_label(rng) if rng.random() < 0.5 else None
        if rng.random() < 0.15 and label.spec.category is not Category.TRANSITION and label.family != "idle":
            kinds = _reference_kinds(label)
            pairs.append((resolve(label, kinds[int(rng.integers(len(kinds)))]), label))
        else:
            pairs.append((label, previous))
    return pairs


def words_of(text: str) -> list[str]:
    """Caption words as HumanML3D sees them: punctuation stripped, '-' deleted, digits dropped."""
    words = (raw.strip(",.").replace("-", "") for raw in text.split())
    return [word for word in words if word.isalpha()]


def describe_many(label: SegmentLabel, previous: SegmentLabel | None = None, n: int = 200,
                  split: str = "test", seed: int = 0) -> list[grammar.Description]:
    rng = np.random.default_rng(seed)
    return [grammar.describe(label, previous, rng, split) for _ in range(n)]  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Templates and splits

_KINDS = [f.name for f in FAMILIES] + [r.value for r in Reference]


@pytest.mark.parametrize("kind", _KINDS)
def test_every_kind_has_templates_and_a_test_only_share(kind: str) -> None:
    ids = grammar.template_ids(kind)
    reserved = grammar.test_only_template_ids(kind)
    assert len(ids) >= 4
    assert len(ids) == len(set(ids))
    assert 1 <= len(reserved) <= 0.34 * len(ids) + 0.5  # about a fifth, at least one
    assert set(reserved) < set(ids)


def test_template_typos_fail_loudly() -> None:
    # Templates are parsed at import; these are the errors a typo would raise there.
    with pytest.raises(ValueError, match="unknown verb"):
        notation.parse("<fly> away")
    with pytest.raises(ValueError, match="verb form"):  # must be written <wave:ing>
        notation.parse("waving")
    with pytest.raises(ValueError, match="not in the lexicon"):
        notation.parse("<wave> {limb} enthusiastically-ish")
    with pytest.raises(ValueError, match="slot 'count' takes"):
        notation.parse("<do> {count}")


def test_template_ids_are_unique_across_kinds_and_unknown_kinds_raise() -> None:
    everything = [i for kind in _KINDS for i in grammar.template_ids(kind)]
    assert len(everything) == len(set(everything))
    assert sum(len(grammar.template_ids(f.name)) for f in FAMILIES) >= 6 * len(FAMILIES)
    with pytest.raises(ValueError, match="unknown family"):
        grammar.template_ids("moonwalk")


def test_train_and_val_never_use_test_only_templates_and_test_does() -> None:
    reserved = {i for kind in _KINDS for i in grammar.test_only_template_ids(kind)}
    rng = np.random.default_rng(1)
    pairs = random_pairs(rng, 3000)
    for split in ("train", "val"):
        used = {grammar.describe(label, prev, rng, split).template_id for label, prev in pairs}
        assert not used & reserved
    test_used = [grammar.describe(label, prev, rng, "test").template_id for label, prev in pairs]
    share = np.mean([i in reserved for i in test_used])
    assert 0.1 < share < 0.3


def _labels_for_kind(rng: np.random.Generator, kind: str) -> tuple[SegmentLabel, SegmentLabel | None]:
    if kind in FAMILY_BY_NAME:
        return random_label(rng, FAMILY_BY_NAME[kind]), None
    reference = Reference(kind)
    while True:
        previous = random_label(rng)
        if (previous.spec.category is not Category.TRANSITION and previous.family != "idle"
                and reference in _reference_kinds(previous)):
            return resolve(previous, reference), previous


@pytest.mark.parametrize("kind", _KINDS)
def test_every_template_renders(kind: str) -> None:
    rng = np.random.default_rng(2)
    wanted, seen = set(grammar.template_ids(kind)), set()
    for _ in range(1500):
        label, previous = _labels_for_kind(rng, kind)
        seen.add(grammar.describe(label, previous, rng, "test").template_id)
        if seen == wanted:
            break
    assert seen == wanted


# ---------------------------------------------------------------------------------------------
# The text agrees with the label

_LEFT_WORDS = {"left", "leftward", "leftwards", "counterclockwise", "anticlockwise"}
_RIGHT_WORDS = {"right", "rightward", "rightwards", "clockwise"}
_LIMB_WORDS = {"hand", "arm", "fist", "leg", "foot", "knee", "index"}


def _side_and_lateral_words(description: grammar.Description) -> tuple[list[str], list[str]]:
    """(side adjectives before a limb noun, every other left/right word) of a caption."""
    tokens = [t.split("/") for t in description.tokens]
    sides, lateral = [], []
    for i, (word, pos) in enumerate(tokens):
        following = tokens[i + 1][0] if i + 1 < len(tokens) else ""
        if word in ("left", "right") and pos == "ADJ" and following in _LIMB_WORDS:
            sides.append(word)
        elif word in _LEFT_WORDS | _RIGHT_WORDS:
            lateral.append(word)
    return sides, lateral


@pytest.mark.parametrize("spec", [f for f in FAMILIES if f.has_side or "direction" in f.params],
                         ids=lambda f: f.name)
def test_side_and_direction_words_agree_with_the_label(spec: Family) -> None:
    rng = np.random.default_rng(3)
    for _ in range(300):
        label = random_label(rng, spec)
        text = grammar.describe(label, None, rng, "test")
        sides, lateral = _side_and_lateral_words(text)
        words = set(words_of(text.text))
        if label.side in (Side.LEFT, Side.RIGHT):
            assert sides and set(sides) == {label.side.value}, text.text
        elif label.side is Side.BOTH:
            assert not sides and words & {"both", "each", "alternating"}, text.text
        allowed = {Direction.LEFT: _LEFT_WORDS, Direction.RIGHT: _RIGHT_WORDS}.get(label.direction, set())
        assert set(lateral) <= allowed, text.text
        if label.direction in (Direction.LEFT, Direction.RIGHT):
            assert lateral, text.text  # sideways directions are always worded
        if label.direction is Direction.FORWARD:
            assert not words & {"backward", "backwards", "behind", "reverse"}, text.text
        if label.direction is Direction.BACKWARD:
            assert words & {"backward", "backwards", "behind", "reverse"}, text.text
            assert not words & {"forward", "forwards", "ahead"}, text.text


def test_families_without_side_or_direction_never_say_left_or_right() -> None:
    rng = np.random.default_rng(4)
    for spec in FAMILIES:
        if spec.has_side or "direction" in spec.params:
            continue
        for _ in range(60):
            words = set(words_of(grammar.describe(random_label(rng, spec), None, rng, "test").text))
            assert not words & (_LEFT_WORDS | _RIGHT_WORDS), (spec.name, words)


_SLOW_WORDS = {"slowly", "slow", "leisurely", "unhurriedly", "sluggishly", "lazily", "stroll", "strolls",
               "strolling", "strolled", "amble", "ambles", "ambling", "saunter", "saunters", "creep", "creeps",
               "creeping", "crept", "meander", "meanders", "meandering", "carefully", "cautiously", "gradually"}
_FAST_WORDS = {"quickly", "quick", "fast", "rapidly", "swiftly", "briskly", "brisk", "hastily", "hurriedly",
               "speedily", "sprint", "sprints", "sprinting", "dash", "dashes", "dashing", "race", "races",
               "racing", "hurry", "hurries", "hurrying", "rush", "rushes", "rushing", "spin", "spins", "spinning",
               "vigorously", "energetically", "rapid"}


@pytest.mark.parametrize("spec", [f for f in FAMILIES if "speed" in f.params], ids=lambda f: f.name)
def test_speed_words_agree_with_the_label(spec: Family) -> None:
    rng = np.random.default_rng(5)
    worded = 0
    for speed, forbidden, expected in ((Speed.SLOW, _FAST_WORDS, _SLOW_WORDS),
                                       (Speed.FAST, _SLOW_WORDS, _FAST_WORDS),
                                       (Speed.NORMAL, _SLOW_WORDS | _FAST_WORDS, set())):
        for _ in range(80):
            words = set(words_of(grammar.describe(random_label(rng, spec, speed=speed), None, rng, "test").text))
            assert not words & forbidden, (speed, words)
            worded += bool(words & expected)
    assert worded > 40  # slow and fast are worded most of the time


_LARGE_WORDS = {"high", "far", "deeply", "deep", "big", "huge", "powerful", "powerfully", "hard", "fully", "full",
                "forceful", "strong", "force"}
_SMALL_WORDS = {"slightly", "slight", "little", "small", "tiny", "halfway", "partway", "shallow", "partial",
                "gentle", "gently", "softly", "soft", "lightly", "light"}


@pytest.mark.parametrize("spec", [f for f in FAMILIES if "amplitude" in f.params], ids=lambda f: f.name)
def test_amplitude_words_agree_with_the_label(spec: Family) -> None:
    rng = np.random.default_rng(6)
    for amplitude, forbidden in ((0.65, _LARGE_WORDS), (1.35, _SMALL_WORDS), (1.0, _LARGE_WORDS | _SMALL_WORDS)):
        for _ in range(80):
            label = random_label(rng, spec, amplitude=amplitude)
            text = grammar.describe(label, None, rng, "test").text
            words = set(words_of(text))
            assert not words & forbidden, (amplitude, text)


_NUMBER_VALUES = {word: value for value, word in enumerate(
    ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve"))}


@pytest.mark.parametrize("spec", [f for f in FAMILIES if "repetitions" in f.params], ids=lambda f: f.name)
def test_repetition_counts_agree_with_the_label(spec: Family) -> None:
    # These families word no distance, angle or duration, so every number is the count.
    rng = np.random.default_rng(7)
    counted = 0
    for _ in range(300):
        label = random_label(rng, spec)
        description = grammar.describe(label, None, rng, "test")
        text, n = description.text, label.repetitions
        numbers = [int(d) for d in re.findall(r"\d+", text)]
        numbers += [_NUMBER_VALUES[t.split("/")[0]] for t in description.tokens if t.endswith("/NUM")]
        assert all(value == n for value in numbers), text
        counted += bool(numbers)
        vague = {"once": n == 1, "twice": n == 2, "couple": n == 2, "few": 3 <= n <= 4, "several": n >= 5,
                 "repeatedly": n >= 3}
        for word in set(words_of(text)) & set(vague):
            assert vague[word], text
    assert counted > 60  # the count is worded in about a third of the texts


_STATE_CUES = {
    BodyState.SITTING: {"seated", "sitting", "chair", "seat", "sits", "sat", "sit"},
    BodyState.KNEELING: {"kneeling", "knees", "kneels", "knelt", "kneel"},
    BodyState.CROUCHING: {"crouch", "crouching", "crouched", "crouches", "low"},
    BodyState.LYING: {"lying", "floor", "lies", "lay", "ground", "lie", "back"},
}
_STANDING_WORDS = {"standing", "stands", "stand", "stood"}


@pytest.mark.parametrize("spec", [f for f in FAMILIES if f.category in (Category.UPPER_BODY, Category.LOWER_BODY)],
                         ids=lambda f: f.name)
def test_the_body_state_is_named_only_sometimes_and_never_wrongly(spec: Family) -> None:
    rng = np.random.default_rng(8)
    for state in spec.states:
        named = 0
        for _ in range(60):
            label = random_label(rng, spec, state_before=state, state_after=state, prelude=None)
            words = set(words_of(grammar.describe(label, None, rng, "test").text))
            if state is BodyState.STANDING:
                assert not words & {"seated", "sitting", "kneeling", "crouching", "lying"}, (state, words)
            else:
                named += bool(words & _STATE_CUES[state])
                assert not words & _STANDING_WORDS, (state, words)
        if state is not BodyState.STANDING:
            # Unnamed states make the text context dependent; named ones keep it readable alone.
            assert 5 <= named <= 55, (state, named)


@pytest.mark.parametrize("state", [BodyState.SITTING, BodyState.KNEELING, BodyState.CROUCHING])
def test_standing_up_says_where_from_or_plainly_stands_up(state: BodyState) -> None:
    # Mostly "stands up from the chair"; sometimes plain "stands up", as users write it once the
    # context says where they are (version 3 always named the place).
    label = SegmentLabel("stand_up", 60, state, BodyState.STANDING)
    cues = _STATE_CUES[state] - {"sit", "kneel", "low"}
    named = sum(bool(set(words_of(d.text)) & cues) for d in describe_many(label, n=200))
    assert 100 <= named <= 180, named


_PRELUDE_VERBS = {"stand_up": {"stand", "get", "rise", "push", "return"},
                  "get_up_from_floor": {"get", "stand", "rise", "pick", "push"},
                  "sit_down": {"sit", "take", "lower", "settle", "bend"},
                  "lie_down": {"lie", "get", "lay", "lower"}}


def test_the_prelude_is_worded_before_the_action() -> None:
    rng = np.random.default_rng(9)
    checked = 0
    for spec in FAMILIES:
        for start, prelude in _prelude_starts(spec):
            label = random_label(rng, spec, state_before=start, prelude=prelude)
            for description in describe_many(label, n=30, seed=checked):
                verbs = [t.split("/")[0] for t in description.tokens if t.endswith("/VERB")]
                assert verbs and set(verbs) & _PRELUDE_VERBS[prelude], description.text
                assert len(verbs) >= 2, description.text  # the transition and the action
                assert "seconds" not in description.text  # the duration includes the prelude
                checked += 1
    assert checked > 300
    # "stands up from the chair and walks forward."
    label = SegmentLabel("walk", 120, BodyState.SITTING, BodyState.STANDING, direction=Direction.FORWARD,
                         distance_m=3.0, prelude="stand_up")
    texts = [d.text for d in describe_many(label, n=200)]
    named = sum(bool(re.search(r"(chair|seat|sitting|seated)", t)) for t in texts)
    # ... and, more often since version 6, plain "stands up and walks forward", the README
    # demo's last text (the chair named in 2 of 3 preludes before).
    assert 0.2 * len(texts) < named < 0.5 * len(texts)
    assert sum(bool(re.search(r"stands up (and |and then )walks (forward|ahead|straight ahead)", t))
               for t in texts) >= 5


# ---------------------------------------------------------------------------------------------
# Referential texts

_RESOLVED_WORDS = _LEFT_WORDS | _RIGHT_WORDS | {"forward", "forwards", "backward", "backwards", "ahead",
                                                "sideways", "meters", "metres", "slowly"}


def test_referential_texts_never_restate_the_resolved_parameters() -> None:
    rng = np.random.default_rng(10)
    kinds_seen = set()
    for reference in Reference:
        for _ in range(300):
            label, previous = _labels_for_kind(rng, reference.value)
            description = grammar.describe(label, previous, rng, "test")
            words = set(words_of(description.text))
            assert not words & _RESOLVED_WORDS, description.text
            assert not re.search(r"\d", description.text), description.text
            if reference is Reference.OTHER_HAND:
                assert "other" in words or "opposite" in words or "switches" in words or "switch" in words \
                    or "switching" in words or "switched" in words, description.text
            if reference is Reference.AGAIN_FASTER:
                assert words & {"faster", "quickly", "quicker", "speed", "speeds", "sped", "speeding"}, \
                    description.text
            kinds_seen.add(description.template_id.split(".")[0])
    assert kinds_seen == {r.value for r in Reference}


def test_verbs_that_take_a_gerund_never_stack_two_gerunds() -> None:
    rng = np.random.default_rng(14)
    for kind in ("keep_going", "run", "skip"):
        for _ in range(300):
            label, previous = _labels_for_kind(rng, kind)
            text = grammar.describe(label, previous, rng, "test").text
            assert not re.search(r"\b(keeping|continuing|carrying on|starting|going) \w+ing\b", text), text


def test_referential_label_without_previous_raises() -> None:
    previous = SegmentLabel("wave", 60, BodyState.STANDING, BodyState.STANDING, side=Side.LEFT, repetitions=2)
    label = resolve(previous, Reference.OTHER_HAND)
    with pytest.raises(ValueError, match="previous"):
        grammar.describe(label, None, np.random.default_rng(0), "train")


def test_bad_split_and_bad_prelude_raise() -> None:
    label = SegmentLabel("wave", 60, BodyState.STANDING, BodyState.STANDING, side=Side.LEFT)
    with pytest.raises(ValueError, match="split"):
        grammar.describe(label, None, np.random.default_rng(0), "training")  # type: ignore[arg-type]
    walk = SegmentLabel("walk", 60, BodyState.SITTING, BodyState.STANDING, prelude="wave")
    with pytest.raises(ValueError, match="prelude"):
        grammar.describe(walk, None, np.random.default_rng(0), "train")


# ---------------------------------------------------------------------------------------------
# Tokens


def test_word_token_follows_the_humanml3d_rule() -> None:
    assert lx.Word("runs", "VERB", "run").token() == "run/VERB"
    assert lx.Word("feet", "NOUN", "foot").token() == "foot/NOUN"
    assert lx.Word("left", "VERB", "leave").token() == "left/VERB"  # the one exception to lemmatising
    assert lx.Word("quickly", "ADV", "quick").token() == "quickly/ADV"  # only NOUN and VERB are lemmatised
    assert lx.Word("counter-clockwise", "ADV", "counter-clockwise").token() == "counterclockwise/ADV"
    assert lx.Word("4", "NUM", "4").token() is None
    assert lx.Word("2.5", "NUM", "2.5").token() is None


def test_number_words() -> None:
    assert [w.surface for w in lx.number_words(7)] == ["seven"]
    assert [w.surface for w in lx.number_words(45)] == ["forty", "five"]
    assert [w.surface for w in lx.number_words(180)] == ["one", "hundred", "and", "eighty"]
    assert [w.surface for w in lx.number_words(300)] == ["three", "hundred"]
    assert [w.pos for w in lx.number_words(135)] == ["NUM", "NUM", "CCONJ", "NUM", "NUM"]
    with pytest.raises(ValueError):
        lx.number_words(1000)


_TOKEN = re.compile(r"^[a-z]+/[A-Z]+$")
_IRREGULAR = {"feet": "foot", "men": "man", "women": "woman", "children": "child", "gentlemen": "gentleman",
              "ran": "run", "sat": "sit", "stood": "stand", "lay": "lie", "knelt": "kneel", "began": "begin",
              "came": "come", "went": "go", "did": "do", "got": "get", "gave": "give", "held": "hold",
              "kept": "keep", "made": "make", "took": "take", "threw": "throw", "rose": "rise", "shook": "shake",
              "swung": "swing", "spun": "spin", "bent": "bend", "crept": "creep", "leapt": "leap", "led": "lead",
              "laid": "lay", "slid": "slide", "sprang": "spring", "strode": "stride", "struck": "strike",
              "wound": "wind", "wove": "weave", "sped": "speed", "flung": "fling", "broke": "break",
              "brought": "bring", "shot": "shoot", "surroundings": "surrounding", "lying": "lie"}


def _lemma_candidates(surface: str) -> set[str]:
    """Lemmas a surface word may have, by plain English suffix rules (independent of lexicon.py)."""
    candidates = {surface, _IRREGULAR.get(surface, surface)}
    for suffix in ("s", "es", "d", "ed", "ing"):
        if surface.endswith(suffix):
            stem = surface[: -len(suffix)]
            candidates |= {stem, stem + "e"}
            if len(stem) > 2 and stem[-1] == stem[-2]:
                candidates.add(stem[:-1])
    if surface.endswith(("ies", "ied")):
        candidates.add(surface[:-3] + "y")
    return candidates


def test_tokens_are_valid_and_align_with_the_caption_words() -> None:
    rng = np.random.default_rng(11)
    pairs = random_pairs(rng, 4000)
    lemmas: dict[str, set[str]] = {}
    for label, previous in pairs:
        description = grammar.describe(label, previous, rng, "test")
        text = description.text
        assert text.endswith(".") and text == text.lower() and "  " not in text and " ," not in text, text
        assert text.count(".") == 1 + len(re.findall(r"\d\.\d", text)), text
        words = words_of(text)
        assert len(words) == len(description.tokens), (text, description.tokens)
        for word, token in zip(words, description.tokens, strict=True):
            assert _TOKEN.match(token), token
            lemma, pos = token.split("/")
            assert pos in lx.UPOS, token
            if pos in ("NOUN", "VERB") and word != "left":
                assert lemma in _lemma_candidates(word), (word, token, text)
                lemmas.setdefault(word, set()).add(lemma)
            else:
                assert lemma == word, (word, token, text)
    # Irregular and regular inflections the corpus uses all the time.
    expected = {"runs": "run", "waves": "wave", "sits": "sit", "feet": "foot", "lies": "lie", "lying": "lie",
                "times": "time", "degrees": "degree", "knees": "knee", "hopping": "hop", "stood": "stand",
                "hands": "hand", "jogging": "jog", "punches": "punch", "squats": "squat"}
    for surface, lemma in expected.items():
        assert lemmas.get(surface) == {lemma}, (surface, lemmas.get(surface))


def test_tagging_conventions_match_humanml3d() -> None:
    label = SegmentLabel("kick", 80, BodyState.STANDING, BodyState.STANDING, side=Side.LEFT, repetitions=3)
    pairs = {t for d in describe_many(label, n=300) for t in d.tokens}
    assert {"left/ADJ", "leg/NOUN", "kick/VERB"} <= pairs
    assert pairs & {"his/DET", "her/DET", "their/DET", "your/DET"}
    get_up = SegmentLabel("stand_up", 60, BodyState.SITTING, BodyState.STANDING)
    pairs = {t for d in describe_many(get_up, n=300) for t in d.tokens}
    assert {"stand/VERB", "up/ADP", "chair/NOUN"} <= pairs


# ---------------------------------------------------------------------------------------------
# Corpus-level properties


def test_vocabulary_of_5000_random_labels_is_at_least_600_words() -> None:
    rng = np.random.default_rng(12)
    descriptions = [grammar.describe(label, prev, rng, "train") for label, prev in random_pairs(rng, 5000)]
    assert grammar.vocabulary_size(descriptions) >= 600
    assert len({d.template_id for d in descriptions}) > 250


def test_vocabulary_size_counts_distinct_alphabetic_words() -> None:
    descriptions = [grammar.Description("a man walks 4 meters, then stops.", (), "walk.0"),
                    grammar.Description("a man turns counter-clockwise.", (), "turn.0")]
    # a man walks meters then stops turns counterclockwise
    assert grammar.vocabulary_size(descriptions) == 8


def test_describe_is_deterministic_given_the_rng() -> None:
    pairs = random_pairs(np.random.default_rng(13), 300)

    def run(seed: int) -> list[grammar.Description]:
        rng = np.random.default_rng(seed)
        return [grammar.describe(label, prev, rng, "train") for label, prev in pairs]

    assert run(0) == run(0)
    assert run(0) != run(1)


def test_standing_up_is_mostly_worded_as_users_write_it() -> None:
    # "stands up" and "gets up" are drawn 4x and 2x as often as the other wordings: drawn evenly,
    # "stands up and walks forward" came 4 times in 4,320 training sequences, and the model took
    # it for a plain "stands up" (docs/training.md, twelfth try).
    plain = SegmentLabel("stand_up", 60, BodyState.SITTING, BodyState.STANDING)
    go = SegmentLabel("walk", 80, BodyState.SITTING, BodyState.STANDING, direction=Direction.FORWARD,
                      speed=Speed.NORMAL, distance_m=2.0, prelude="stand_up")
    for label in (plain, go):
        texts = [d.text for d in describe_many(label, n=400, split="train")]
        stands = sum(bool(re.search(r"\bstand(s|ing)? up\b", t)) for t in texts) / len(texts)
        gets = sum(bool(re.search(r"\b(get|gets|getting|got) up\b", t)) for t in texts) / len(texts)
        assert 0.3 < stands < 0.55 and 0.12 < gets < 0.35, (label.family, stands, gets)
    go_texts = [d.text for d in describe_many(go, n=400, split="train")]
    assert any(re.search(r"stands up (and|then)", t) and "walk" in t for t in go_texts)


def test_weighted_templates_must_exist() -> None:
    from seqmotion.synth.grammar import engine
    with pytest.raises(RuntimeError, match="not in its tuple"), pytest.MonkeyPatch.context() as patch:
        patch.setattr(engine, "TEMPLATE_WEIGHTS", {"stand_up": {"<stand> upp": 2.0}})
        engine._compile("stand_up", ("<stand> up",))
