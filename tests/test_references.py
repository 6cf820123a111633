"""Reading "now with the other hand" as the previous text with its sides swapped."""

from __future__ import annotations

import numpy as np
import pytest

from seqmotion.data.labels import Reference, Side
from seqmotion.pipeline import references
from seqmotion.pipeline.references import is_side_reference, resolve_side_reference, resolve_texts, swap_limb_sides
from seqmotion.synth import grammar
from seqmotion.synth.script import sample_num_segments, sample_sequence

PREVIOUS = "a woman touches her head with the left hand."


@pytest.mark.parametrize("text", [
    "now the other hand",
    "Now do it with your other hand.",
    "the tall dancer does it again, this time with the other arm.",
    "same thing, other arm.",
    "he repeats that with the opposite fist",
    "the avatar is now doing it with the other-hand",
    "switch to the other hand",
    "swap the hands",
    "switch hands and do it again",
    "she switches index fingers and does it again.",
    "use the other one this time",
    "repeat the movement on the other side.",
])
def test_pure_side_references_are_recognised(text: str) -> None:
    assert is_side_reference(text)
    assert resolve_side_reference(text, PREVIOUS) == "a woman touches her head with the right hand."


def test_leg_references_need_a_leg_before() -> None:
    for text in ("same thing, other leg.", "he repeats that with the opposite foot", "switch feet"):
        assert is_side_reference(text)
        assert resolve_side_reference(text, "he kicks with the left foot") == "he kicks with the right foot"
        assert resolve_side_reference(text, PREVIOUS) is None  # a hand action has no foot side to swap
    # "side" and "one" name no body part, so they follow any previous limb.
    assert resolve_side_reference("now the other side", "he kicks with the left foot") == "he kicks with the right foot"


@pytest.mark.parametrize("text", [
    "pick up the cup with the other hand",  # says what to do: not only a reference
    "he holds the rail with the other hand and climbs",
    "walk to the other side of the room",  # a place, not a limb
    "turn to the other side",
    "now with the left hand",  # names its side
    "do it again",  # no side asked for
    "switch on the light",
    "wave with the right hand",
    "she turns around and repeats it with the other hand",  # an action before the verb
    "he sits down and does the same with his other hand",
    "a person walks forward and uses the other hand",
    "he sits down using the other hand",
    "he keeps clapping, switching hands",
    "don't use the other hand",  # negated
    "other hand on the knee",  # a place for the hand
    "now the other hand, then the other foot",
])
def test_texts_that_say_more_than_the_other_side_are_kept(text: str) -> None:
    assert not is_side_reference(text)
    assert resolve_side_reference(text, PREVIOUS) is None


def test_only_limb_sides_are_swapped_and_case_is_kept() -> None:
    assert swap_limb_sides("Turn left and raise the Right arm") == "Turn left and raise the Left arm"
    assert swap_limb_sides("kick with the left foot, then the right-hand punch") == \
        "kick with the right foot, then the left-hand punch"
    assert swap_limb_sides("touch the left index finger to the nose") == "touch the right index finger to the nose"
    assert swap_limb_sides("point to the left side with the right arm") == "point to the left side with the left arm"
    assert swap_limb_sides("lie on your left side") == "lie on your right side"
    assert swap_limb_sides("raise the left and right hands") == "raise the right and left hands"
    assert swap_limb_sides("touch the left ear with the right hand") == "touch the right ear with the left hand"
    assert swap_limb_sides("LEFT HAND UP") == "RIGHT HAND UP"
    assert swap_limb_sides("walk to the right hand side of the room") is None
    assert swap_limb_sides("he left the room, right hand raised") == "he left the room, left hand raised"
    assert swap_limb_sides("walk to the left") is None


def test_no_previous_side_or_text_leaves_the_reference_alone() -> None:
    assert resolve_side_reference("now the other hand", None) is None
    assert resolve_side_reference("now the other hand", "a person waves with both hands") is None
    assert resolve_side_reference("now the other hand", "turn left") is None


def test_references_chain_through_resolved_texts() -> None:
    texts = ["wave with the left hand", "now the other hand", "and again with the other hand", "sit down"]
    assert resolve_texts(texts) == ["wave with the left hand", "wave with the right hand", "wave with the left hand",
                                    "sit down"]
    assert resolve_texts(["now the other hand"]) == ["now the other hand"]  # nothing before it


@pytest.mark.parametrize("split", ["train", "test"])
def test_every_corpus_side_reference_is_found_and_resolves_to_the_labelled_side(split: str) -> None:
    # The built-in corpus's own grammar: every "other hand" caption is detected, no other caption
    # is, and after an explicit side the resolved text names the side the label says.
    found = resolved = 0
    for child in np.random.SeedSequence(11).spawn(400):
        rng = np.random.default_rng(child)
        labels = sample_sequence(rng, sample_num_segments(rng))
        previous_label, previous_text = None, None
        for label in labels:
            text = grammar.describe(label, previous_label, rng, split).text
            other_hand = label.reference is Reference.OTHER_HAND
            assert is_side_reference(text) == other_hand, text
            model_text = resolve_side_reference(text, previous_text)
            if other_hand:
                found += 1
                if previous_label.reference is None and previous_label.side in (Side.LEFT, Side.RIGHT):
                    assert model_text is not None, (previous_text, text)
                if model_text is not None:
                    resolved += 1
                    sides = {word.lower() for word in references._LIMB_SIDE.findall(model_text)}
                    assert sides == {label.side.value}, (previous_text, text, model_text)
            previous_label, previous_text = label, model_text or text
    assert found > 50 and resolved > 0.8 * found
