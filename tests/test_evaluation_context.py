"""Known-answer tests of the context checker and transition fluency."""

from __future__ import annotations

import numpy as np
import pytest

from seqmotion import skeleton
from seqmotion.data.labels import BodyState, Reference, Side
from seqmotion.evaluation.context import ContextResult, acting_side, check_sequence, classify_state
from seqmotion.evaluation.transitions import transition_fluency
from seqmotion.representation import Normalizer, features_to_joints
from seqmotion.synth.corpus import generate_sequence, sequence_seeds


@pytest.fixture(scope="module")
def real_sequences():
    seeds, _ = sequence_seeds(11, 120)
    return [generate_sequence(i, seed, "test") for i, seed in enumerate(seeds)]


def test_checker_is_right_on_real_motions(real_sequences):
    """The checker must itself be trustworthy: on the corpus's own motions it is always right."""
    total = ContextResult()
    for seq in real_sequences:
        joints = features_to_joints(np.concatenate(seq.segment_features))
        total += check_sequence(joints, seq.boundaries, seq.labels)
    assert total.state_total >= 20 and total.side_total >= 3
    assert total.accuracy == 1.0, total.as_dict()


def test_checker_catches_wrong_states_and_sides(real_sequences):
    """Feeding each segment the motion of another state / the mirrored side is caught."""
    wrong_state = wrong_side = 0
    for seq in real_sequences:
        joints = seq.joints
        ends = [*seq.boundaries[1:], len(joints)]
        for k, label in enumerate(seq.labels):
            segment = joints[seq.boundaries[k]:ends[k]]
            if label.reference == Reference.OTHER_HAND and label.side in (Side.LEFT, Side.RIGHT):
                mirrored = segment * np.array([-1.0, 1.0, 1.0])
                from seqmotion import skeleton as sk

                mirrored = mirrored[:, list(sk.MIRROR_PERMUTATION)]
                assert acting_side(mirrored, label.family) != label.side
                wrong_side += 1
            if label.state_after == BodyState.SITTING:
                standing = seq.joints[:8]  # every sequence starts standing
                assert classify_state(standing) == BodyState.STANDING
                wrong_state += 1
    assert wrong_side > 0 and wrong_state > 0


def test_a_raised_arm_held_up_while_walking_is_the_acting_side():
    """The held arm moves less than the other one swinging with the gait; its height tells."""
    from seqmotion.data.labels import SegmentLabel, Speed
    from seqmotion.synth.animation import Style, animate_sequence

    for side in (Side.LEFT, Side.RIGHT):
        label = SegmentLabel("walk_and_raise_arm", 120, BodyState.STANDING, BodyState.STANDING, side=side,
                             speed=Speed.NORMAL)
        motion = animate_sequence([label], np.random.default_rng(0), Style())
        assert acting_side(motion.joints, "walk_and_raise_arm") is side
        mirrored = (motion.joints * np.array([-1.0, 1.0, 1.0]))[:, list(skeleton.MIRROR_PERMUTATION)]
        assert acting_side(mirrored, "walk_and_raise_arm") is not side


def test_transition_fluency_known_answer():
    norm = Normalizer(np.zeros(263), np.full(263, 2.0))
    features = np.zeros((10, 263))
    features[5:] = 1.0  # a jump of 1 (0.5 normalised) in every dim at frame 5
    assert transition_fluency(features, [0, 5], norm) == [pytest.approx(0.5)]
    assert transition_fluency(features, [0, 3], norm) == [pytest.approx(0.0)]
