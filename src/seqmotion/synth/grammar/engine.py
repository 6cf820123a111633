"""Captions of the synthetic corpus: a structured label in, a HumanML3D-style caption out.

:func:`describe` picks one paraphrase template of the label's action family (or, for a
referential segment, of its reference kind), a subject and a grammatical voice, and fills
the template's slots from the label's parameters. Words come only from
:mod:`~seqmotion.synth.lexicon`, where each carries its POS tag and lemma, so the ``word/POS``
tokens are exact.

What a caption may say is bounded by the label: the side is always named for sided families,
the body state whenever it is not standing, the prelude whenever there is one; other
parameters are named often but not always, and never wrongly (no "left" for a right side, no
"slowly" for a fast one). Referential captions ("now with the other hand") name none of the
resolved parameters, so only the previous caption can resolve them.

About a fifth of each family's templates (the last ones listed) are reserved for the test
split, so a test caption can be worded in a way training never saw.

The templates are data (:mod:`.templates`, in the notation of :mod:`.notation`); the words
computed from the label are :mod:`.slots`. This module compiles the templates at import and
builds the sentence: subject, voice, prelude, body state, opener, articles.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from typing import Literal

import numpy as np

from seqmotion.data.labels import FAMILY_BY_NAME, BodyState, Category, SegmentLabel
from seqmotion.synth import lexicon as lx
from seqmotion.synth.grammar.notation import LiteralPart, Part, Piece, SlotPart, parse
from seqmotion.synth.grammar.rates import RATES
from seqmotion.synth.grammar.slots import STATE_SLOTS, Context, pick, render, say_one_of
from seqmotion.synth.grammar.templates import FAMILY_TEMPLATES, REFERENCE_TEMPLATES, TEMPLATE_WEIGHTS

Split = Literal["train", "val", "test"]
_SPLITS = ("train", "val", "test")


@dataclasses.dataclass(frozen=True)
class Description:
    """One caption: its text, its HumanML3D tokens and the template that produced it."""

    text: str  # "a person waves his right hand three times."
    tokens: tuple[str, ...]  # ("a/DET", "person/NOUN", "wave/VERB", ...)
    template_id: str  # "wave.0": which paraphrase template (for split bookkeeping)


# "a man waves", "a man is waving", "wave", "waving", "a man waved" (HumanML3D has a few).
_VOICES = ("third", "progressive", "imperative", "gerund", "past")
_VOICE_WEIGHTS = np.array([0.5, 0.14, 0.18, 0.1, 0.08])
_VOICES_WITH_SUBJECT = ("third", "progressive", "past")

# ---------------------------------------------------------------------------------------------
# Compiled templates


@dataclasses.dataclass(frozen=True)
class _Template:
    template_id: str
    parts: tuple[Part, ...]
    voices: tuple[str, ...]  # the voices it reads well in
    names_state: bool  # already says the body state ({posture}, {from_state})
    single_clause: bool  # no "and" of its own, so it can lead into the action as a prelude
    test_only: bool
    weight: float = 1.0  # relative chance of being drawn (templates.TEMPLATE_WEIGHTS)

    @property
    def imperative_only(self) -> bool:
        """A verbless phrase ("the same again"): never gets a subject or a prelude."""
        return self.voices == ("imperative",)


def _test_only_count(n_templates: int) -> int:
    """About a fifth of a family's templates, at least one."""
    return max(1, (n_templates + 2) // 5)


def _compile(kind: str, texts: Sequence[str]) -> tuple[_Template, ...]:
    first_reserved = len(texts) - _test_only_count(len(texts))
    weights = TEMPLATE_WEIGHTS.get(kind, {})
    if set(weights) - set(texts):
        raise RuntimeError(f"{kind}: weighted templates not in its tuple: {sorted(set(weights) - set(texts))}")
    templates = []
    for index, text in enumerate(texts):
        voices = _VOICES
        if text.startswith("!"):
            voices = ("imperative",)
        elif text.startswith("~"):
            voices = tuple(v for v in _VOICES if v not in ("progressive", "gerund"))
        parts = parse(text.lstrip("!~").strip())
        names_state = any(isinstance(p, SlotPart) and p.name in STATE_SLOTS for p in parts)
        single_clause = not any(isinstance(p, LiteralPart) and p.choices[0].surface == "and" for p in parts)
        templates.append(_Template(f"{kind}.{index}", parts, voices, names_state, single_clause,
                                   index >= first_reserved, weights.get(text, 1.0)))
    return tuple(templates)


_TEMPLATES: dict[str, tuple[_Template, ...]] = {
    **{family: _compile(family, texts) for family, texts in FAMILY_TEMPLATES.items()},
    **{ref.value: _compile(ref.value, texts) for ref, texts in REFERENCE_TEMPLATES.items()},
}
if set(FAMILY_TEMPLATES) != set(FAMILY_BY_NAME):
    raise RuntimeError(f"templates and label families differ: {set(FAMILY_TEMPLATES) ^ set(FAMILY_BY_NAME)}")
# Parse every lexicon phrase now, so a typo fails at import rather than in the millionth caption.
for _phrase in lx.all_phrases():
    parse(_phrase)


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
    if all(t.weight == 1.0 for t in candidates):
        return pick(rng, candidates)  # the draw of every unweighted family, as before weights existed
    chances = np.array([t.weight for t in candidates])
    return candidates[int(rng.choice(len(candidates), p=chances / chances.sum()))]


def _choose_voice(rng: np.random.Generator, allowed: tuple[str, ...]) -> str:
    weights = np.array([w if v in allowed else 0.0 for v, w in zip(_VOICES, _VOICE_WEIGHTS, strict=True)])
    return _VOICES[int(rng.choice(len(_VOICES), p=weights / weights.sum()))]


def _choose_subject(rng: np.random.Generator, previous: SegmentLabel | None) -> tuple[list[lx.Word], str]:
    """A subject noun phrase and the gender its pronouns take (m, f or n)."""
    draw = rng.random()
    pronoun_rate = RATES.pronoun_subject if previous is not None else RATES.pronoun_subject / 3
    if draw < pronoun_rate + RATES.indefinite_subject:
        surface, genders = pick(rng, lx.SUBJECT_PRONOUNS if draw < pronoun_rate else lx.INDEFINITE_SUBJECTS)
        return [lx.lookup(surface)], pick(rng, genders)
    noun, genders = pick(rng, lx.SUBJECT_NOUNS)
    words = [lx.lookup(pick(rng, ("a", "a", "the", "the", "this")))]
    if rng.random() < RATES.subject_adjective:
        adjectives = [a for a in lx.SUBJECT_ADJECTIVES if a not in lx.SUBJECT_CLASHES.get(noun, ())]
        words.append(lx.lookup(pick(rng, adjectives), "ADJ"))
    words += [lx.lookup(word) for word in noun.split()]
    return words, pick(rng, genders)


def _state_phrase(ctx: Context, template: _Template, body: list[Piece],
                  prefix_allowed: bool) -> tuple[list[Piece], list[Piece]]:
    """(prefix, suffix) naming the body state of a stationary action; both empty when not needed."""
    label = ctx.label
    if (label.reference is not None or label.prelude is not None or template.names_state
            or label.spec.category not in (Category.UPPER_BODY, Category.LOWER_BODY)):
        return [], []
    mention_rate = RATES.standing_state if ctx.state is BodyState.STANDING else RATES.other_state
    if ctx.rng.random() >= mention_rate:
        return [], []
    if prefix_allowed and ctx.rng.random() < RATES.state_prefix:
        return say_one_of(ctx, lx.STATE_PREFIXES[ctx.state]), []
    suffixes = lx.STATE_SUFFIXES[ctx.state]
    if body and isinstance(body[-1], lx.Word) and body[-1].surface == "while":  # not "for a while while seated"
        suffixes = tuple(s for s in suffixes if not s.startswith("while"))
    return [], say_one_of(ctx, suffixes)


def _with_prelude(ctx: Context, head: list[Piece], body: list[Piece], split: str) -> list[Piece]:
    """The prelude transition and the requested action: "stands up from the chair and walks"."""
    label = ctx.label
    assert label.prelude is not None
    template = _choose_template(label.prelude, ctx.rng, split, needs_clause=True, single_clause=True)
    # The prelude is worded without parameters: the label's speed, side, ... are the action's.
    prelude_label = dataclasses.replace(label, family=label.prelude, prelude=None, reference=None)
    frame = int(ctx.rng.integers(4)) if ctx.voice != "gerund" else 0
    prelude_ctx = dataclasses.replace(ctx, label=prelude_label, state=label.state_before, quiet=True,
                                      voice="gerund" if frame == 3 else ctx.voice)
    prelude = render(template.parts, prelude_ctx)
    if frame == 3:
        return [lx.lookup("after", "ADP"), *prelude, ",", *head, *body]
    joint = (["and"], ["and", "then"], [",", "then"])[frame]
    return [*head, *prelude, *(w if w == "," else lx.lookup(w) for w in joint), *body]


def _wants_an(surface: str) -> bool:
    if surface[0].isdigit():
        return surface.startswith("8") or surface.split(".")[0] in ("11", "18")
    return (surface[0] in "aeiou" and not surface.startswith("one")) or surface == "s"


def _fix_articles(pieces: list[Piece]) -> list[Piece]:
    """Templates always write "a"; make it "an" before a vowel sound ("an elderly man")."""
    out = list(pieces)
    for i, piece in enumerate(out):
        if isinstance(piece, lx.Word) and piece.surface in ("a", "an") and piece.pos == "DET":
            following = next((p for p in out[i + 1:] if isinstance(p, lx.Word)), None)
            if following is not None:
                out[i] = lx.lookup("an" if _wants_an(following.surface) else "a")
    return out


def _assemble(pieces: list[Piece]) -> tuple[str, tuple[str, ...]]:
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
    ctx = Context(label, action_state, voice, pronouns, rng, quiet=label.reference is not None)

    head: list[Piece] = []
    if voice in _VOICES_WITH_SUBJECT:
        head = [*subject, *([lx.lookup("is")] if voice == "progressive" else [])]
    body = render(template.parts, ctx)
    ends_with_adverb = bool(body) and isinstance(body[-1], lx.Word) and body[-1].pos == "ADV"
    if label.reference is None and label.family != "idle" and not ends_with_adverb and rng.random() < RATES.manner:
        body.append(lx.lookup(pick(rng, lx.MANNER_ADVERBS)))
    if label.prelude is not None:
        pieces = _with_prelude(ctx, head, body, split)
    else:
        prefix, suffix = _state_phrase(ctx, template, body, prefix_allowed=voice != "gerund")
        opener: list[Piece] = []
        if (previous is not None and label.reference is None and not prefix and voice != "gerund"
                and rng.random() < RATES.opener):
            opener = say_one_of(ctx, lx.OPENERS)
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
