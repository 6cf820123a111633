"""Reading "now with the other hand" as the explicit text it stands for, before the model sees it.

A text such as "now do it with the other hand" names neither the action nor the side: both
come from the previous text, and the side is the opposite of the one it named. The paper's model
has to infer that from the previous text's sentence embedding and the previous motion's codes;
a small model may not learn the flip reliably (docs/generation.md and docs/training.md measure
how often the shipped one does). So by default the pipeline rewrites a *pure* side reference into the previous
text with its sides swapped:

    "a woman touches her head with the left hand" -> "now the other hand"
    is generated as "a woman touches her head with the right hand"

Only texts that do nothing but refer back are rewritten, so "pick up the cup with the other
hand" (which says what to do) stays as it is. A text is a pure side reference when

* it contains a side-reference phrase ("other / opposite hand, arm, foot, leg, side...",
  "switch / swap hands, feet, sides"; "the other side of" is a place, not a limb), all of one
  kind of body part;
* it names no side itself and has no negation ("don't use the other hand");
* apart from the reference phrases, every word from its first generic verb on ("do", "repeat",
  "use", "switch"...) is a function word or a referring word ("it", "same", "again", "this
  time"); the words before that verb are its subject and must end in a pronoun or a person noun
  ("the tall dancer does it again ..."), so "he sits down and does the same with the other hand"
  is not a pure reference. Without such a verb every word must be of that kind.

The previous text must name a side on a body part of the kind asked for ("the other foot" needs
a foot or leg; "the other side" takes any): "left hand", "right foot", "the left index finger",
"left and right arms". Those words are swapped; other uses of left/right ("turn left", "point to
the left side", "the right hand side of the room") are kept. Otherwise the text is left as it is
and the model reads it as trained. Resolution chains: the previous text is the previous
*resolved* text, so a second "now the other hand" swaps back.

Switch it off (``resolve_references=False``, ``--no-resolve-references``) to measure the model
alone; the paper-protocol evaluation (``seqmotion evaluate``) never rewrites texts.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

# Body parts a side can name, in two groups: "the other foot" must not resolve against a hand.
_UPPER_LIMBS = ("hand", "arm", "fist", "finger", "thumb", "palm", "wrist", "elbow", "shoulder", "ear", "eye",
                "cheek", "temple")
_LOWER_LIMBS = ("foot", "feet", "leg", "knee", "heel", "toe", "ankle", "hip", "thigh", "calf", "shin")
_GROUP = {**dict.fromkeys(_UPPER_LIMBS, "upper"), **dict.fromkeys(_LOWER_LIMBS, "lower")}
_LIMB = "|".join(_UPPER_LIMBS + _LOWER_LIMBS)
_PLURAL = "|".join(("hands", "arms", "feet", "legs", "sides", "fists", "fingers", "knees", "thumbs", "palms", "wrists",
                    "elbows", "shoulders", "heels", "ankles", "hips"))

# "the other hand", "his opposite leg", "the other-hand", "the other side" (not "the other side of the room").
_OTHER_LIMB = re.compile(rf"\b(?:other|opposite)[\s-]+(?:index\s+)?((?:{_LIMB}|side|one)s?)\b(?!\s+of\b)",
                         re.IGNORECASE)
_SWITCH_VERB = r"switch|switches|switched|switching|swap|swaps|swapped|swapping|change|changes|changed|changing"
# "switch hands", "swapping the feet", "change sides".
_SWITCH_LIMBS = re.compile(rf"\b(?:{_SWITCH_VERB})\s+(?:(?:the|your|his|her|their)\s+)?(?:index\s+)?({_PLURAL})\b",
                           re.IGNORECASE)
_ANY_SIDE = re.compile(r"\b(?:left|right)\b", re.IGNORECASE)
# A side that qualifies a body part: "left hand", "right-hand", "left index finger", "left and right
# arms", "his left side". Directions stay: "the right hand side of the room", "(point) to the left side".
_LIMB_SIDE = re.compile(
    rf"\b(?:left|right)(?=(?:\s+(?:and|or)\s+(?:left|right))?[\s-]+(?:index\s+)?(?:{_LIMB})s?\b)"
    r"(?![\s-]+hand[\s-]+side)"
    r"|(?<!to the )(?<!toward the )(?<!towards the )\b(?:left|right)(?=\s+sides?\b)",
    re.IGNORECASE,
)
_SIDED_LIMB = re.compile(rf"\b(?:left|right)[\s-]+(?:index\s+)?({_LIMB})", re.IGNORECASE)

# Verbs that only refer to "the action before", and the words that may go with them in a pure reference.
_GENERIC_VERBS = frozenset({
    *_SWITCH_VERB.split("|"), "do", "does", "did", "doing", "done", "repeat", "repeats", "repeated", "repeating",
    "use", "uses", "used", "using", "try", "tries", "tried", "trying", "perform", "performs", "performed",
    "performing",
})
_REFERRING_WORDS = frozenset({
    "a", "an", "the", "it", "it's", "that", "this", "these", "those", "them", "same", "thing", "movement", "motion",
    "action", "move", "again", "now", "then", "time", "once", "more", "too", "also", "as", "well", "instead",
    "with", "on", "to", "and", "but", "his", "her", "their", "your", "its", "my", "our", "is", "are", "was",
    "please", "just", "next",
})
# A subject before the verb ends in a pronoun or a person noun ("the tall dancer does it again ..."),
# so "he sits down using the other hand", which says what to do, is not a reference.
_SUBJECT_HEADS = frozenset({
    "i", "you", "he", "she", "they", "we", "it", "someone", "somebody", "one", "person", "people", "man", "men",
    "woman", "women", "guy", "lady", "gentleman", "boy", "girl", "kid", "child", "adult", "human", "individual",
    "figure", "avatar", "character", "mannequin", "actor", "actress", "performer", "dancer", "player", "athlete",
    "student", "worker", "teenager", "youngster", "senior", "fellow", "male", "female", "robot", "model",
})
# Words between the subject and the verb: "the avatar is now using ...".
_BEFORE_VERB = frozenset({"now", "then", "also", "again", "just", "please", "is", "are", "was", "were", "will",
                          "can", "should", "must", "let's"})
_NEGATIONS = frozenset({"not", "never", "don't", "doesn't", "didn't", "dont", "without", "no"})
_WORD = re.compile(r"[a-z]+(?:'[a-z]+)?")
_SWAP = {"left": "right", "right": "left"}


def _reference_spans(text: str) -> list[re.Match[str]]:
    return [*_OTHER_LIMB.finditer(text), *_SWITCH_LIMBS.finditer(text)]


def _asked_groups(references: list[re.Match[str]]) -> set[str]:
    """The body-part groups the reference phrases name ("other foot": lower; "other side": none)."""
    return {_limb_group(m.group(1)) for m in references} - {None}


def is_side_reference(text: str) -> bool:
    """Whether ``text`` does nothing but ask for the previous action on the other side (module docstring)."""
    references = _reference_spans(text)
    # "now the other hand, then the other foot" asks for two things.
    if not references or _ANY_SIDE.search(text) or len(_asked_groups(references)) > 1:
        return False
    lowered = text.lower()
    words = [(m.start(), m.group()) for m in _WORD.finditer(lowered)]
    if any(word in _NEGATIONS for _, word in words):
        return False
    verb = next((i for i, (_, word) in enumerate(words) if word in _GENERIC_VERBS), None)
    if verb is not None and verb > 0:
        subject = [word for _, word in words[:verb]]
        while subject and subject[-1] in _BEFORE_VERB:
            subject.pop()
        if subject and (subject[-1] not in _SUBJECT_HEADS or "," in lowered[: words[verb][0]]):
            return False
    inside = [(m.start(), m.end()) for m in references]
    rest = [word for start, word in words[verb or 0:] if not any(a <= start < b for a, b in inside)]
    return all(word in _GENERIC_VERBS or word in _REFERRING_WORDS for word in rest)


def swap_limb_sides(text: str) -> str | None:
    """``text`` with every body part's side swapped ("left hand" <-> "right hand"); None if it names none."""
    if not _LIMB_SIDE.search(text):
        return None

    def swap(match: re.Match[str]) -> str:
        word = match.group(0)
        other = _SWAP[word.lower()]
        if word.isupper():
            return other.upper()
        return other.capitalize() if word[0].isupper() else other

    return _LIMB_SIDE.sub(swap, text)


def _limb_group(word: str) -> str | None:
    """"upper" / "lower" for a body part (singular or plural), None for "side", "one" and unknown words."""
    word = word.lower()
    return _GROUP.get(word) or _GROUP.get(word[:-1] if word.endswith("s") else word)


def resolve_side_reference(text: str, previous: str | None) -> str | None:
    """The explicit text a pure side reference stands for after ``previous``; None if there is none.

    None when ``text`` is not a pure side reference, when there is no previous text, or when
    the previous text names no side on a limb; the caller then keeps ``text``.
    """
    if previous is None or not is_side_reference(text):
        return None
    # "now the other foot" after a hand action has no side to take from it.
    asked = _asked_groups(_reference_spans(text))
    named = {_limb_group(m.group(1)) for m in _SIDED_LIMB.finditer(previous)} - {None}
    if asked and named and not asked & named:
        return None
    return swap_limb_sides(previous)


def resolve_texts(texts: Sequence[str]) -> list[str]:
    """What the pipeline's model reads for ``texts`` in order: each side reference resolved against the one before."""
    resolved: list[str] = []
    for text in texts:
        previous = resolved[-1] if resolved else None
        resolved.append(resolve_side_reference(text, previous) or text)
    return resolved
