"""Reading "now with the other hand" as the explicit text it stands for, before the model sees it.

A text such as "now do it with the other hand" names neither the action nor the side: both
come from the previous text, and the side is the opposite of the one it named. The paper's model
has to infer that from the previous text's sentence embedding and the previous motion's codes;
the shipped small model does not learn the flip (it follows an explicit side 80% of the time,
but "the other hand" comes out on the same side as before about as often as not; see
docs/training.md). So by default the pipeline rewrites a *pure* side reference into the
previous text with its sides swapped:

    "a woman touches her head with the left hand" -> "now the other hand"
    is generated as "a woman touches her head with the right hand"

Only texts that do nothing but refer back are rewritten, so "pick up the cup with the other
hand" (which says what to do) stays as it is. A text is a pure side reference when

* it contains a side-reference phrase ("other / opposite hand, arm, foot, leg, side...",
  "switch / swap hands, feet, sides"; "the other side of" is a place, not a limb),
* it names no side itself, and
* every word after its first generic verb ("do", "repeat", "use", "switch"...) is a function
  word, a limb, or a referring word ("it", "same", "again", "this time"); without such a verb,
  every word is (words before the verb are the subject: "the tall dancer does it again...").

The previous text must name a side on a limb ("left hand", "right foot", "the left index
finger"); those words are swapped, other uses of left/right ("turn left", "point to the left
side") are kept. Otherwise
the text is left as it is and the model reads it as trained. Resolution chains: the previous
text is the previous *resolved* text, so a second "now the other hand" swaps back.

Switch it off (``resolve_references=False``, ``--no-resolve-references``) to measure the model
alone; the paper-protocol evaluation (``seqmotion evaluate``) never rewrites texts.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

_LIMBS = r"hand|arm|foot|feet|leg|side|fist|finger|knee|elbow|wrist|shoulder|palm|heel|toe|thumb|one"
_LIMB_WORDS = frozenset({*(_LIMBS.split("|")), "hands", "arms", "legs", "sides", "fists", "fingers", "knees",
                         "elbows", "wrists", "shoulders", "palms", "heels", "toes", "thumbs", "ones", "index"})

# "the other hand", "his opposite leg", "the other side" (but not "the other side of the room").
_OTHER_LIMB = re.compile(rf"\b(?:other|opposite)\s+(?:index\s+)?(?:{_LIMBS})s?\b(?!\s+of\b)", re.IGNORECASE)
# "switch hands", "swapping feet", "change sides".
_SWITCH_LIMBS = re.compile(
    r"\b(?:switch|switches|switched|switching|swap|swaps|swapped|swapping|change|changes|changed|changing)\s+"
    r"(?:index\s+)?(?:hands|arms|feet|legs|sides|fists|fingers|knees)\b",
    re.IGNORECASE,
)
_ANY_SIDE = re.compile(r"\b(?:left|right)\b", re.IGNORECASE)
# A side that qualifies a limb: "left hand", "right-hand", "left index finger", "his left side";
# but "(point) to the left side" is a direction.
_LIMB_SIDE = re.compile(
    rf"\b(?:left|right)(?=[\s-]+(?:index\s+)?(?:{_LIMBS.replace('side|', '')})s?\b)"
    r"|(?<!to the )(?<!toward the )(?<!towards the )\b(?:left|right)(?=\s+sides?\b)",
    re.IGNORECASE,
)

# Verbs that only refer to "the action before" and the words that may follow them in a pure reference.
_GENERIC_VERBS = frozenset({
    "do", "does", "did", "doing", "done", "repeat", "repeats", "repeated", "repeating", "use", "uses", "used",
    "using", "switch", "switches", "switched", "switching", "swap", "swaps", "swapped", "swapping", "change",
    "changes", "changed", "changing", "try", "tries", "tried", "trying", "perform", "performs", "performed",
    "performing",
})
_REFERRING_WORDS = frozenset({
    "a", "an", "the", "it", "that", "this", "these", "those", "them", "same", "thing", "movement", "motion",
    "action", "move", "again", "now", "then", "time", "once", "more", "too", "also", "instead", "with", "on",
    "and", "but", "other", "opposite", "his", "her", "their", "your", "its", "my", "our", "is", "are", "was",
    "please", "just", "one", "next",
})
_ALLOWED = _GENERIC_VERBS | _REFERRING_WORDS | _LIMB_WORDS
_WORD = re.compile(r"[a-z]+(?:'[a-z]+)?")
_SWAP = {"left": "right", "right": "left"}


def is_side_reference(text: str) -> bool:
    """Whether ``text`` does nothing but ask for the previous action on the other side (module docstring)."""
    if _ANY_SIDE.search(text) or not (_OTHER_LIMB.search(text) or _SWITCH_LIMBS.search(text)):
        return False
    words = _WORD.findall(text.lower())
    verb = next((i for i, word in enumerate(words) if word in _GENERIC_VERBS), None)
    rest = words if verb is None else words[verb:]
    return all(word in _ALLOWED for word in rest)


def swap_limb_sides(text: str) -> str | None:
    """``text`` with every limb's side swapped ("left hand" <-> "right hand"); None if it names none."""
    if not _LIMB_SIDE.search(text):
        return None

    def swap(match: re.Match[str]) -> str:
        word = match.group(0)
        other = _SWAP[word.lower()]
        return other.capitalize() if word[0].isupper() else other

    return _LIMB_SIDE.sub(swap, text)


def resolve_side_reference(text: str, previous: str | None) -> str | None:
    """The explicit text a pure side reference stands for after ``previous``; None if there is none.

    None when ``text`` is not a pure side reference, when there is no previous text, or when
    the previous text names no side on a limb; the caller then keeps ``text``.
    """
    if previous is None or not is_side_reference(text):
        return None
    return swap_limb_sides(previous)


def resolve_texts(texts: Sequence[str]) -> list[str]:
    """What the pipeline's model reads for ``texts`` in order: each side reference resolved against the one before."""
    resolved: list[str] = []
    for text in texts:
        previous = resolved[-1] if resolved else None
        resolved.append(resolve_side_reference(text, previous) or text)
    return resolved
