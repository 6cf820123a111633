"""The template notation of the caption grammar: what an item may be, and its parser.

Templates (:mod:`.templates`) and the phrase tables of :mod:`~seqmotion.synth.lexicon` are
written in this notation; the parser turns one into parts that :mod:`.slots` renders. It sits
below both users: :mod:`.engine` compiles the templates with it and the slots render their
own phrases with it, so neither has to import the other to parse.

Template notation, one space-separated item at a time:

* ``word`` or ``word/POS``: a lexicon word (``/POS`` picks one of several tags);
  ``word|other`` picks one at random; a trailing ``?`` makes it optional.
* ``<lemma>``: a verb inflected for the sentence's voice ("waves", "is waving", "wave",
  "waving"); ``<a|b>`` picks one; ``<lemma:form>`` fixes the form (base, 3s, ing, past).
* ``{slot}`` / ``{slot:arg}``: words computed from the label (see ``slots.SLOTS``).
* ``,``: a comma.

A template starting with ``!`` has no verb phrase of its own ("the same again") and is used
only on its own, as an imperative. One starting with ``~`` has a verb that governs a gerund
("keep going", "start running") and skips the progressive and gerund voices, which would
stack two gerunds ("keeping going"). The engine reads these marks; :func:`parse` takes the
text after them.
"""

from __future__ import annotations

import dataclasses
import functools

from seqmotion.synth import lexicon as lx


@dataclasses.dataclass(frozen=True)
class LiteralPart:
    choices: tuple[lx.Word, ...]
    optional: bool = False


@dataclasses.dataclass(frozen=True)
class VerbPart:
    lemmas: tuple[str, ...]
    form: str | None  # None: the sentence's voice decides


@dataclasses.dataclass(frozen=True)
class SlotPart:
    name: str
    arg: str | None


Part = LiteralPart | VerbPart | SlotPart | str  # str: punctuation
Piece = lx.Word | str

# The slots a template may name and the arguments they take belong to the notation, so a
# template is checked when it is parsed rather than when a label first renders it.
# slots.SLOTS implements each one and checks at import that it implements exactly these.
SLOT_NAMES = frozenset({
    "V", "Ving", "poss", "obj", "refl", "pro", "limb", "it", "onoun", "onouns", "dir", "tdir", "cdir", "rdir",
    "angle", "turn_np", "dist", "steps", "speed", "reps", "count", "amp", "amp_adj", "dur", "posture", "from_state",
})
SLOT_ARGUMENTS: dict[str, frozenset[str]] = {
    "V": frozenset(lx.VERB_FORMS), "count": frozenset(lx.COUNT_NOUNS), "limb": frozenset(lx.LIMB_NOUNS),
    "angle": frozenset({"num"}), "rdir": frozenset({"plain"}),
}
SLOTS_NEEDING_AN_ARGUMENT = frozenset({"count"})


def _literal_word(item: str) -> lx.Word:
    surface, _, pos = item.partition("/")
    return lx.lookup(surface, pos or None)


@functools.cache
def parse(text: str) -> tuple[Part, ...]:
    """Template text -> parts; raises ValueError naming the bad item."""
    parts: list[Part] = []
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
                parts.append(VerbPart(tuple(lemmas.split("|")), form or None))
            elif item.startswith("{") and item.endswith("}"):
                name, _, arg = item[1:-1].partition(":")
                if name not in SLOT_NAMES:
                    raise KeyError(f"unknown slot {name!r}")
                allowed = SLOT_ARGUMENTS.get(name, ())
                if (arg and arg not in allowed) or (not arg and name in SLOTS_NEEDING_AN_ARGUMENT):
                    raise KeyError(f"slot {name!r} takes {sorted(allowed) or 'no argument'}, got {arg!r}")
                parts.append(SlotPart(name, arg or None))
            else:
                optional = item.endswith("?")
                choices = tuple(_literal_word(choice) for choice in item.rstrip("?").split("|"))
                parts.append(LiteralPart(choices, optional))
        except KeyError as error:
            raise ValueError(f"bad template item {item!r} in {text!r}: {error.args[0]}") from None
    return tuple(parts)
