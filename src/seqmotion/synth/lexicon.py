"""Words of the caption grammar, each with the Universal POS tag and lemma HumanML3D would give it.

HumanML3D tokenises its captions with spaCy (``text_process.py``). The synthetic corpus has no
tagger: every word the grammar can emit is listed here with its surface form, POS and lemma,
so the ``word/POS`` tokens are exact by construction. The tags follow what spaCy 2 writes in
the released HumanML3D texts: possessive pronouns are DET ("his/DET"), verb particles are ADP
("stand/VERB up/ADP"), "then" and "around" are ADV, "someone" is PRON.

The module holds the words (and how to look them up and spell numbers); :mod:`seqmotion.synth.grammar` turns
them into sentences. Phrase tables are plain
strings in the grammar's template notation (see :mod:`seqmotion.synth.grammar.notation`): a bare word is looked up in
:data:`LEXICON`, ``word/POS`` picks one tag of a word that has several, ``<lemma:form>`` is a
fixed verb form, ``{poss}``/``{obj}``/``{refl}``/``{pro}`` are the subject's pronouns.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping, Sequence

from seqmotion.data.labels import BodyState, Direction, Speed

# The 17 Universal POS tags (spaCy's ``token.pos_`` values, less SPACE).
UPOS = frozenset({"ADJ", "ADP", "ADV", "AUX", "CCONJ", "DET", "INTJ", "NOUN", "NUM", "PART", "PRON", "PROPN",
                  "PUNCT", "SCONJ", "SYM", "VERB", "X"})

VERB_FORMS = ("base", "3s", "ing", "past")


@dataclasses.dataclass(frozen=True)
class Word:
    """One word of a caption: what is written, its Universal POS tag, and its lemma."""

    surface: str
    pos: str
    lemma: str

    def token(self) -> str | None:
        """The HumanML3D ``word/POS`` token of this word, or None where HumanML3D drops it.

        ``text_process.py`` deletes '-' before tagging, drops tokens that are not purely
        alphabetic (digits, punctuation) and replaces NOUN and VERB tokens by their lemma,
        except the word 'left' (spaCy would lemmatise it to 'leave').
        """
        text = self.surface.replace("-", "")
        if not text.isalpha():
            return None
        if self.pos in ("NOUN", "VERB") and text != "left":
            text = self.lemma.replace("-", "")
        return f"{text}/{self.pos}"


@dataclasses.dataclass(frozen=True)
class Verb:
    """A verb with the four forms the grammar writes; every form has the base as lemma."""

    base: str
    third: str  # "waves": third person singular present
    gerund: str  # "waving": progressive and gerund
    past: str  # "raised": past tense; also the participle of the regular verbs used so ("arms crossed")

    def form(self, name: str) -> Word:
        """The verb as a VERB word in one of :data:`VERB_FORMS`."""
        surface = {"base": self.base, "3s": self.third, "ing": self.gerund, "past": self.past}[name]
        return Word(surface, "VERB", self.base)


def _ends_consonant_y(word: str) -> bool:
    return word.endswith("y") and len(word) > 1 and word[-2] not in "aeiou"


def _make_verb(spec: str) -> Verb:
    """A :class:`Verb` from ``base``, ``base*`` (doubles its last consonant) or ``base=past``."""
    base, _, past = spec.partition("=")
    double = base.endswith("*")
    base = base.rstrip("*")
    if base.endswith(("s", "sh", "ch", "x", "z", "o")):
        third = base + "es"
    elif _ends_consonant_y(base):
        third = base[:-1] + "ies"
    else:
        third = base + "s"
    stem = base + base[-1] if double else base
    if base.endswith("ie"):
        gerund = base[:-2] + "ying"
    elif base.endswith("e") and not base.endswith(("ee", "oe", "ye")):
        gerund = base[:-1] + "ing"
    else:
        gerund = stem + "ing"
    if not past:
        if base.endswith("e"):
            past = base + "d"
        elif _ends_consonant_y(base):
            past = base[:-1] + "ied"
        else:
            past = stem + "ed"
    return Verb(base, third, gerund, past)


# Regular inflection is derived; '*' doubles the final consonant (hop -> hopping), '=x' gives
# an irregular past.
_VERB_SPECS = """
    alternate amble applaud balance bang begin*=began bend=bent bob* bounce bound bow box break=broke
    bring=brought carry change circle clap* come=came complete continue creep=crept cross crouch curve
    dangle dash deliver do=did drop* duck extend fling=flung fold follow gesture get*=got give=gave glance
    go=went grab* greet head hit*=hit hoist hold=held hop* hunker hurl hurry indicate jab* jog* jump
    keep=kept kick kneel=knelt lay=laid lead=led lean leap=leapt lie=lay lift lob* look loosen lower lunge
    make=made march meander mirror move nod* pat* pause peer perform pick pitch pivot place point pretend
    proceed pull punch push put*=put race raise reach remain repeat rest retrace return rise=rose rotate
    rub* run*=ran rush salute saunter scan* scratch search seat settle shadowbox shake=shook shape
    shoot=shot shrug* shuffle sidestep* signal sit*=sat skip* slap* slide=slid snake sneak speed=sped
    spin*=spun spread=spread spring=sprang sprint squat* stamp stand=stood start stay step* stomp stop*
    strafe stretch stride=strode strike=struck stroll swing=swung switch swivel take=took tap* throw=threw
    tiptoe toss touch trace trot* turn twist use wait walk wave weave=wove whirl wind=wound wipe zigzag*
"""
VERBS: dict[str, Verb] = {verb.base: verb for verb in map(_make_verb, _VERB_SPECS.split())}

# Non-verb words, one tag per line. A word listed under several tags ("left" ADV, ADJ and
# NOUN) must be written ``word/POS`` in templates unless its first listing here is meant:
# the ADV line comes first because "turns left", "looks around", "about three metres" are
# the common uses.
_CLOSED_CLASS = """
ADV   forward forwards backward backwards ahead sideways around away back again now then next afterwards
      once twice still slightly very really quite just only more faster quicker together apart straight
      overhead upward upwards downward outward left right leftward leftwards rightward rightwards clockwise
      counterclockwise anticlockwise counter-clockwise high low far hard fast about roughly approximately
      exactly halfway partway fully deeply repeatedly briefly quietly politely curiously happily cheerfully
      lightly gently softly powerfully forth further alternately first along much flat as
      slowly leisurely gradually unhurriedly lazily sluggishly carefully cautiously
      quickly rapidly swiftly briskly hastily hurriedly speedily energetically vigorously
      steadily normally casually calmly naturally smoothly comfortably
      confidently gracefully playfully proudly nervously awkwardly stiffly clumsily elegantly firmly loosely
      precisely neatly boldly shyly rhythmically later subsequently upright
DET   a an the this each both every some another all
PRON  it that him them you he she they himself herself themselves yourself someone somebody something nothing
ADP   with to on in from into onto at by for of over above behind toward towards across off through like
      near under up down out after before without against around about as along
CCONJ and or but
SCONJ while where if as
PART  to not
AUX   is do
INTJ  hello goodbye yes no
ADJ   left right other opposite same small big large huge tiny little short long high low deep shallow full
      half slight partial straight slow quick fast brisk steady normal moderate regular even comfortable
      easy gentle soft light powerful forceful strong wide few several entire whole previous imaginary
      military upper winding wavy serpentine circular curvy young old elderly tall slim thin fit athletic
      sporty happy cheerful calm relaxed confident friendly shy curious focused possible motionless still
      single complete leisurely great faster many bald bearded blond muscular skinny slender elegant serious sad
      angry bored playful clumsy older younger rapid ordinary usual medium relaxed
"""

# Count nouns as ``singular`` or ``singular=plural``; regular plurals are derived.
_COUNT_NOUNS = """
    person=people man=men woman=women guy lady boy girl gentleman=gentlemen individual figure character human
    dancer athlete actor actress performer player adult teenager avatar kid child=children youngster student
    worker senior male female fellow stick mannequin
    hand arm leg foot=feet knee head face chin cheek forehead brow nose shoulder fist finger toe tiptoe chest
    waist hip body back palm elbow thigh heel index
    chair seat floor ground room spot place start position point line path circle shape s zigzag curve loop
    pattern direction way side distance step meter metre degree turn quarter half time second moment pace
    speed tempo rhythm beat motion movement action gesture ball object target wave clap punch kick jump leap
    hop squat lunge nod bow shrug stomp jack star salute stretch crouch jog run stride raise letter set round
    front top height bit tip couple skip thing care
"""
# Nouns used only in the singular (or only in the plural form given).
_MASS_NOUNS = """
    air hair applause agreement disagreement confusion balance force reverse while left right
    surroundings=surrounding
"""


def _plural(noun: str) -> str:
    if noun.endswith(("s", "sh", "ch", "x", "z")):
        return noun + "es"
    if _ends_consonant_y(noun):
        return noun[:-1] + "ies"
    return noun + "s"


def _number_words() -> dict[int, str]:
    units = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven",
             "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen")
    tens = ("twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety")
    words = dict(enumerate(units))
    words.update({20 + 10 * i: word for i, word in enumerate(tens)})
    words[100] = "hundred"
    return words


_NUMBERS = _number_words()


def _build_lexicon() -> dict[str, tuple[Word, ...]]:
    entries: dict[str, list[Word]] = {}

    def add(word: Word) -> None:
        if word not in entries.setdefault(word.surface, []):
            entries[word.surface].append(word)

    for line in _CLOSED_CLASS.strip().splitlines():
        head, *rest = line.split()
        if head.isupper():
            pos, surfaces = head, rest
        else:  # a continuation line of the tag above
            surfaces = [head, *rest]
        for surface in surfaces:
            add(Word(surface, pos, surface))
    for spec in _COUNT_NOUNS.split():
        singular, _, plural = spec.partition("=")
        add(Word(singular, "NOUN", singular))
        add(Word(plural or _plural(singular), "NOUN", singular))
    for spec in _MASS_NOUNS.split():
        surface, _, lemma = spec.partition("=")
        add(Word(surface, "NOUN", lemma or surface))
    for word in _NUMBERS.values():
        add(Word(word, "NUM", word))
    return {surface: tuple(words) for surface, words in entries.items()}


LEXICON: dict[str, tuple[Word, ...]] = _build_lexicon()


def lookup(surface: str, pos: str | None = None) -> Word:
    """The lexicon entry of ``surface`` (with tag ``pos``, or its first tag when None)."""
    if surface not in LEXICON:
        if surface in VERBS or any(surface in (v.third, v.gerund, v.past) for v in VERBS.values()):
            raise KeyError(f"{surface!r} is a verb form: write it as <lemma:form>")
        raise KeyError(f"{surface!r} is not in the lexicon")
    words = LEXICON[surface]
    if pos is None:
        return words[0]
    for word in words:
        if word.pos == pos:
            return word
    raise KeyError(f"{surface!r} is not listed as {pos} (only {[w.pos for w in words]})")


def number_words(n: int) -> tuple[Word, ...]:
    """``n`` (0..999) spelled out as NUM words: 45 -> forty five, 180 -> one hundred and eighty.

    Compound numbers are written without the hyphen ("forty five") because HumanML3D deletes
    '-' before tokenising, which would glue them into one unknown word.
    """
    if not 0 <= n <= 999:
        raise ValueError(f"can only spell 0..999, got {n}")
    number = LEXICON["one"][0]  # any NUM word; used for its tag

    def num(value: int) -> Word:
        return Word(_NUMBERS[value], number.pos, _NUMBERS[value])

    words: list[Word] = []
    hundreds, rest = divmod(n, 100)
    if hundreds:
        words += [num(hundreds), num(100)]
        if rest:
            words.append(lookup("and"))
    if rest or not hundreds:
        if rest < 20:
            words.append(num(rest))
        else:
            tens, units = divmod(rest, 10)
            words.append(num(10 * tens))
            if units:
                words.append(num(units))
    return tuple(words)


def digits(value: float) -> Word:
    """A number written in digits ("4", "2.5"); HumanML3D keeps it in the caption, not the tokens."""
    text = f"{value:g}"
    return Word(text, "NUM", text)


# ---------------------------------------------------------------------------------------------
# Subjects and pronouns

# (noun, genders it may be referred to with: m -> his, f -> her, n -> their)
SUBJECT_NOUNS: tuple[tuple[str, str], ...] = (
    ("person", "mfn"), ("person", "mfn"), ("person", "mfn"), ("man", "m"), ("man", "m"), ("woman", "f"),
    ("woman", "f"), ("guy", "m"), ("lady", "f"), ("boy", "m"), ("girl", "f"), ("gentleman", "m"),
    ("individual", "mfn"), ("figure", "mfn"), ("character", "mfn"), ("human", "mfn"), ("dancer", "mf"),
    ("athlete", "mf"), ("actor", "m"), ("actress", "f"), ("performer", "mfn"), ("player", "mf"),
    ("adult", "mfn"), ("teenager", "mf"), ("avatar", "n"), ("kid", "mf"), ("child", "mfn"), ("youngster", "mf"),
    ("student", "mfn"), ("worker", "mf"), ("senior", "mf"), ("male", "m"), ("female", "f"), ("fellow", "m"),
    ("stick figure", "mfn"), ("mannequin", "n"),
)
# Adjectives that describe who moves, never how (no speed or size words: those are parameters).
SUBJECT_ADJECTIVES = ("young", "old", "elderly", "tall", "slim", "thin", "fit", "athletic", "sporty", "happy",
                      "cheerful", "calm", "relaxed", "confident", "friendly", "shy", "curious", "focused", "bald",
                      "bearded", "blond", "muscular", "skinny", "slender", "elegant", "serious", "sad", "angry",
                      "bored", "playful", "clumsy", "older", "younger")
_OLD = ("old", "elderly", "older")
_YOUNG = ("young", "younger")
# Adjectives that contradict a noun ("an elderly kid").
SUBJECT_CLASHES: dict[str, tuple[str, ...]] = {
    "kid": _OLD, "child": _OLD, "youngster": _OLD, "boy": _OLD, "girl": _OLD, "teenager": _OLD,
    "senior": _YOUNG, "mannequin": (*_OLD, *_YOUNG),
}
# How someone moves, never how fast or how far (those are parameters with their own words).
MANNER_ADVERBS = ("confidently", "gracefully", "playfully", "proudly", "nervously", "awkwardly", "stiffly",
                  "clumsily", "elegantly", "firmly", "loosely", "precisely", "neatly", "boldly", "shyly", "happily",
                  "cheerfully", "rhythmically")
SUBJECT_PRONOUNS: tuple[tuple[str, str], ...] = (("he", "m"), ("she", "f"))
INDEFINITE_SUBJECTS: tuple[tuple[str, str], ...] = (("someone", "mfn"), ("somebody", "mfn"))


def _pronoun_set(pro: str, poss: str, obj: str, refl: str) -> dict[str, Word]:
    return {"pro": lookup(pro), "poss": Word(poss, "DET", poss), "obj": Word(obj, "PRON", obj),
            "refl": lookup(refl)}


# Keyed by gender; "you" is the imperative's addressee.
PRONOUNS: dict[str, dict[str, Word]] = {
    "m": _pronoun_set("he", "his", "him", "himself"),
    "f": _pronoun_set("she", "her", "her", "herself"),
    "n": _pronoun_set("they", "their", "them", "themselves"),
    "you": _pronoun_set("you", "your", "you", "yourself"),
}

OPENERS = ("then", "then", "next", "now", "after that", "afterwards", "subsequently", "later", "and then",
           "at this point", "<follow:ing> that")

# ---------------------------------------------------------------------------------------------
# Verbs that carry a family's action; "any" always fits, the other keys only at that speed
# or amplitude level, so a fast run may be a sprint but a slow one never is.

HEAD_VERBS: dict[str, dict[str, tuple[str, ...]]] = {
    "walk": {"any": ("walk", "walk", "move", "go", "proceed", "head"), "slow": ("stroll", "amble", "saunter"),
             "fast": ("hurry", "stride", "rush")},
    "walk_sideways": {"any": ("step", "move", "shuffle", "walk", "slide")},
    "turn": {"any": ("turn", "turn", "rotate", "pivot"), "fast": ("spin", "whirl")},
    "walk_circle": {"any": ("walk", "walk", "move", "go"), "slow": ("stroll",), "fast": ("hurry",)},
    "walk_s_shape": {"any": ("walk", "walk", "move"), "slow": ("stroll", "meander"), "fast": ("hurry",)},
    "jog": {"any": ("jog", "jog", "trot")},
    "run": {"any": ("run",), "fast": ("sprint", "dash", "race")},
    "tiptoe": {"any": ("tiptoe", "tiptoe", "sneak"), "slow": ("creep",)},
    "skip": {"any": ("skip",)},
    "jump_forward": {"any": ("jump", "leap", "bound")},
    "throw": {"any": ("throw", "throw"), "small": ("toss", "lob"), "large": ("hurl", "fling")},
    "walk_and_wave": {"any": ("walk", "walk", "move"), "slow": ("stroll",), "fast": ("hurry",)},
    "walk_and_raise_arm": {"any": ("walk", "walk", "move"), "slow": ("stroll",), "fast": ("hurry",)},
    "walk_and_clap": {"any": ("walk", "walk", "move"), "slow": ("stroll",), "fast": ("hurry",)},
    "jog_and_punch": {"any": ("jog",)},
}
# Used by referential texts about a locomotion family that has no entry above.
FALLBACK_HEAD_VERBS = ("move", "go")

POSTURE_VERBS: dict[BodyState, str] = {
    BodyState.STANDING: "stand", BodyState.SITTING: "sit", BodyState.KNEELING: "kneel",
    BodyState.CROUCHING: "crouch", BodyState.LYING: "lie",
}

# ---------------------------------------------------------------------------------------------
# Sides: which limb a sided family uses, and how the side is named.
#
# Side conventions (the animation must agree): the side names the limb that acts. For hop
# and stand_on_one_leg it is the leg the body stands on; for kneel_down the knee that goes
# down; for lunge the leg that steps forward; for kick, knee_raise, stomp and the seated leg
# swing the leg that moves.

LIMB_NOUNS: dict[str, tuple[str, str]] = {
    "hand": ("hand", "hands"), "arm": ("arm", "arms"), "fist": ("fist", "fists"), "leg": ("leg", "legs"),
    "foot": ("foot", "feet"), "knee": ("knee", "knees"), "finger": ("index finger", "index fingers"),
    "side": ("side", "sides"),
}
FAMILY_LIMBS: dict[str, tuple[str, ...]] = {
    "wave": ("hand", "hand", "arm"), "raise_arms": ("arm", "arm", "hand"), "punch": ("fist", "hand", "arm"),
    "throw": ("hand", "arm"), "reach": ("hand", "arm"), "point": ("hand", "arm", "finger"),
    "salute": ("hand",), "touch_face": ("hand",), "touch_head": ("hand",), "walk_and_wave": ("hand", "arm"),
    "walk_and_raise_arm": ("arm", "hand"), "jog_and_punch": ("fist", "hand"), "hop": ("foot", "leg"),
    "kick": ("leg", "foot"), "lunge": ("leg", "foot"), "knee_raise": ("knee", "leg"),
    "stand_on_one_leg": ("leg", "foot"), "stomp": ("foot",), "leg_swing_seated": ("leg",),
    "kneel_down": ("knee",),
}
# Sided families where "both" means one limb after the other rather than both at once.
ALTERNATING_FAMILIES = frozenset({"punch", "jog_and_punch", "kick", "lunge", "knee_raise", "stomp",
                                  "stand_on_one_leg", "leg_swing_seated"})

# ---------------------------------------------------------------------------------------------
# Parameter phrases

SPEED_PHRASES: dict[Speed, tuple[str, ...]] = {
    Speed.SLOW: ("slowly", "slowly", "very slowly", "leisurely", "gradually", "unhurriedly", "lazily",
                 "carefully", "cautiously", "at a slow/ADJ pace", "at a leisurely/ADJ pace",
                 "in slow/ADJ motion", "sluggishly", "with great care",
                 "<take:ing> {poss} time", "with slow/ADJ movements", "at a relaxed pace"),
    Speed.NORMAL: ("steadily", "at a normal pace", "at a steady pace", "at a moderate pace",
                   "at a regular pace", "at a even/ADJ pace", "casually", "calmly", "naturally",
                   "at a comfortable pace", "at a easy pace", "normally", "smoothly", "at a ordinary pace",
                   "at a usual pace", "at medium speed"),
    Speed.FAST: ("quickly", "quickly", "very quickly", "fast", "rapidly", "swiftly", "briskly", "hastily",
                 "hurriedly", "speedily", "energetically", "vigorously", "at a fast/ADJ pace",
                 "at a quick/ADJ pace", "at a brisk pace", "at great speed", "as/ADV fast as/ADP possible",
                 "at a rapid pace", "with quick/ADJ movements", "at top speed"),
}

# Amplitude wording by kind of movement; "small" is amplitude < 0.85, "large" > 1.15.
AMPLITUDE_PHRASES: dict[str, dict[str, tuple[str, ...]]] = {
    "raise": {"large": ("high above {poss} head", "all the way up/ADP", "as/ADV high/ADV as/ADP possible",
                        "up/ADP high", "straight up/ADP", "high into the air"),
              "small": ("slightly", "a little", "halfway", "partway", "only a little", "just slightly")},
    "jump_height": {"large": ("high", "very high", "as/ADV high/ADV as/ADP possible", "high into the air"),
                    "small": ("a little", "slightly", "only slightly", "just a little")},
    "jump_length": {"large": ("far", "a long way", "as/ADV far as/ADP possible", "very far"),
                    "small": ("a short distance", "a little", "only a little", "just slightly")},
    "kick": {"large": ("high", "hard", "as/ADV high/ADV as/ADP possible", "powerfully", "very high"),
             "small": ("gently", "softly", "lightly", "only a little")},
    "throw": {"large": ("hard", "far", "with great force", "as/ADV far as/ADP possible", "with full force",
                        "powerfully"),
              "small": ("gently", "softly", "lightly", "a short distance")},
    "stretch": {"large": ("as/ADV far as/ADP possible", "fully", "deeply", "as/ADV much as/ADP possible"),
                "small": ("slightly", "a little", "gently", "lightly")},
    "bow": {"large": ("deeply", "very deeply", "low", "all the way down/ADP"),
            "small": ("slightly", "a little", "just slightly", "only a little")},
    "squat": {"large": ("deeply", "low", "all the way down/ADP", "as/ADV low/ADV as/ADP possible"),
              "small": ("slightly", "halfway", "a little", "only partway")},
}
AMPLITUDE_ADJECTIVES: dict[str, dict[str, tuple[str, ...]]] = {
    "jump_height": {"large": ("high/ADJ", "big", "huge"), "small": ("small", "little", "tiny")},
    "jump_length": {"large": ("big", "long", "huge"), "small": ("small", "short", "little")},
    "kick": {"large": ("high/ADJ", "powerful", "big"), "small": ("soft", "gentle", "small")},
    "throw": {"large": ("big", "powerful", "strong", "forceful"), "small": ("gentle", "soft", "light", "small")},
    "stretch": {"large": ("big", "long", "deep", "full"), "small": ("small", "light", "gentle", "short")},
    "bow": {"large": ("deep", "low/ADJ", "big"), "small": ("slight", "small", "little")},
    "squat": {"large": ("deep", "full", "low/ADJ"), "small": ("shallow", "half", "partial", "small")},
}
AMPLITUDE_KIND: dict[str, str] = {
    "raise_arms": "raise", "jump_in_place": "jump_height", "jump_forward": "jump_length", "kick": "kick",
    "throw": "throw", "stretch": "stretch", "bow": "bow", "squat": "squat",
}

# Travel directions of locomotion. Left/right words appear only where the label says so.
TRAVEL_DIRECTIONS: dict[Direction, tuple[str, ...]] = {
    Direction.FORWARD: ("forward", "forward", "forwards", "ahead", "straight/ADV ahead", "straight/ADV forward"),
    Direction.BACKWARD: ("backward", "backward", "backwards", "in reverse"),
    Direction.LEFT: ("to the left/NOUN", "to {poss} left/NOUN", "leftward", "leftwards", "towards the left/NOUN",
                     "toward the left/NOUN"),
    Direction.RIGHT: ("to the right/NOUN", "to {poss} right/NOUN", "rightward", "rightwards",
                      "towards the right/NOUN", "toward the right/NOUN"),
}
# Turning on the spot: a right turn is clockwise seen from above.
TURN_DIRECTIONS: dict[Direction, tuple[str, ...]] = {
    Direction.LEFT: ("left/ADV", "left/ADV", "to the left/NOUN", "to {poss} left/NOUN", "counterclockwise",
                     "anticlockwise", "counter-clockwise"),
    Direction.RIGHT: ("right/ADV", "right/ADV", "to the right/NOUN", "to {poss} right/NOUN", "clockwise",
                      "clockwise"),
}
CIRCLE_DIRECTIONS: dict[Direction, tuple[str, ...]] = {
    Direction.LEFT: ("counterclockwise", "anticlockwise", "counter-clockwise", "to the left/NOUN",
                     "<turn:ing> left/ADV"),
    Direction.RIGHT: ("clockwise", "clockwise", "to the right/NOUN", "<turn:ing> right/ADV"),
}
# Where a hand reaches or points.
REACH_DIRECTIONS: dict[Direction, tuple[str, ...]] = {
    Direction.FORWARD: ("forward", "straight/ADV ahead", "out/ADP in front/NOUN", "in front of {obj}", "ahead"),
    Direction.BACKWARD: ("behind {obj}", "backward", "back behind {obj}", "backwards"),
    Direction.LEFT: ("to the left/NOUN", "to {poss} left/NOUN", "out/ADP to the left/NOUN",
                     "to the left/ADJ side", "off to the left/NOUN", "toward the left/NOUN"),
    Direction.RIGHT: ("to the right/NOUN", "to {poss} right/NOUN", "out/ADP to the right/NOUN",
                      "to the right/ADJ side", "off to the right/NOUN", "toward the right/NOUN"),
}

# The body state an action is performed in, after the verb phrase or before the subject.
STATE_SUFFIXES: dict[BodyState, tuple[str, ...]] = {
    BodyState.STANDING: ("while <stand:ing>", "while <stand:ing> upright", "from a <stand:ing> position",
                         "while on {poss} feet"),
    BodyState.SITTING: ("while <seat:past>", "while <sit:ing>", "from the chair", "while <sit:ing> on the chair",
                        "while <sit:ing> in a chair", "from {poss} seat", "while <seat:past> on a chair",
                        "in the chair"),
    BodyState.KNEELING: ("while <kneel:ing>", "on {poss} knees", "while on {poss} knees",
                         "from a <kneel:ing> position", "while <kneel:ing> on the floor"),
    BodyState.CROUCHING: ("while <crouch:ing>", "in a crouch", "while <crouch:past> down/ADP",
                          "from a <crouch:ing> position", "while <stay:ing> low"),
    BodyState.LYING: ("while <lie:ing> on the floor", "on {poss} back/NOUN", "while <lie:ing> on {poss} back/NOUN",
                      "on the floor", "while <lie:ing> on the ground"),
}
STATE_PREFIXES: dict[BodyState, tuple[str, ...]] = {
    BodyState.STANDING: ("<stand:ing> upright ,", "<stand:ing> in place ,", "while <stand:ing> ,"),
    BodyState.SITTING: ("<sit:ing> on a chair ,", "<seat:past> in the chair ,", "while <sit:ing> ,",
                        "still/ADV <seat:past> ,", "from the chair ,"),
    BodyState.KNEELING: ("<kneel:ing> on the floor ,", "while <kneel:ing> ,", "still/ADV on {poss} knees ,",
                         "from a <kneel:ing> position ,"),
    BodyState.CROUCHING: ("<crouch:ing> low ,", "while <crouch:past> ,", "still/ADV <crouch:ing> ,",
                          "from a <crouch:ing> position ,"),
    BodyState.LYING: ("<lie:ing> on the floor ,", "<lie:ing> on {poss} back/NOUN ,", "still/ADV <lie:ing> down/ADP ,"),
}
# Where "stand up" starts from.
FROM_STATE: dict[BodyState, tuple[str, ...]] = {
    BodyState.STANDING: ("",),
    # The empty phrases give plain "he stands up", what users write once the context says where
    # they are; version 3 always named the chair, knees or floor.
    BodyState.SITTING: ("from the chair", "from {poss} seat", "out of the chair", "from <sit:ing>",
                        "from a <seat:past> position", "from the chair", "", "", ""),
    BodyState.KNEELING: ("from <kneel:ing>", "from {poss} knees", "from a <kneel:ing> position", "off {poss} knees",
                         "", ""),
    BodyState.CROUCHING: ("from the crouch", "from <crouch:ing>", "from a <crouch:ing> position",
                          "out of the crouch", "", ""),
    BodyState.LYING: ("from the floor", "off the floor", "from the ground", ""),
}

# Nouns a repetition can be counted in: key -> (singular, plural).
COUNT_NOUNS: dict[str, tuple[str, str]] = {
    "hop": ("hop", "hops"), "jump": ("jump", "jumps"), "leap": ("leap", "leaps"),
    "jumping_jack": ("<jump:ing> jack", "<jump:ing> jacks"), "star_jump": ("star jump", "star jumps"),
    "clap": ("clap", "claps"), "punch": ("punch", "punches"), "shrug": ("shrug", "shrugs"),
    "nod": ("nod", "nods"), "kick": ("kick", "kicks"), "squat": ("squat", "squats"),
    "lunge": ("lunge", "lunges"), "knee_raise": ("knee raise/NOUN", "knee raises"), "stomp": ("stomp", "stomps"),
    "step": ("step", "steps"), "marching_step": ("<march:ing> step", "<march:ing> steps"),
}


def all_phrases() -> Iterator[str]:
    """Every phrase string of the tables above (the grammar parses them all at import)."""
    flat_tables: tuple[Mapping[object, Sequence[str]], ...] = (
        SPEED_PHRASES, TRAVEL_DIRECTIONS, TURN_DIRECTIONS, CIRCLE_DIRECTIONS, REACH_DIRECTIONS, STATE_SUFFIXES,
        STATE_PREFIXES, FROM_STATE, COUNT_NOUNS, LIMB_NOUNS,
    )
    for table in flat_tables:
        for options in table.values():
            yield from options
    for leveled in (AMPLITUDE_PHRASES, AMPLITUDE_ADJECTIVES):
        for levels in leveled.values():
            for options in levels.values():
                yield from options
    yield from OPENERS
    yield from MANNER_ADVERBS
