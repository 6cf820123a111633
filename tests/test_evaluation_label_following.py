"""The label-following checker: right on the corpus's own motions, wrong on motions that don't follow."""

from __future__ import annotations

import numpy as np
import pytest

from seqmotion import skeleton as sk
from seqmotion.data import load_sequential
from seqmotion.data.labels import FAMILIES, Category, Direction, Side
from seqmotion.evaluation.label_following import (
    ATTRIBUTES,
    SIGNATURES,
    LabelFollowing,
    applicable,
    check_motion,
    check_segment,
    evaluate_label_following,
    heading_angles,
    held_out_segments,
)
from seqmotion.representation import features_to_joints
from seqmotion.synth.corpus import generate_sequence, sequence_seeds


@pytest.fixture(scope="module")
def real_sequences():
    seeds, _ = sequence_seeds(5, 150)
    return [generate_sequence(i, seed, "test") for i, seed in enumerate(seeds)]


def _segments(seq):
    joints = features_to_joints(np.concatenate(seq.segment_features))
    ends = [*seq.boundaries[1:], len(joints)]
    for k, label in enumerate(seq.labels):
        yield joints[seq.boundaries[k]:ends[k]], label


def test_every_family_has_a_signature():
    assert {f.name for f in FAMILIES} == set(SIGNATURES)


def test_checker_is_right_on_real_motions(real_sequences):
    """The check of the checker: the corpus's own motions score at least 0.98 on every attribute."""
    total = LabelFollowing()
    for seq in real_sequences:
        joints = features_to_joints(np.concatenate(seq.segment_features))
        everything, _ = check_motion(joints, list(seq.boundaries), seq.labels)
        total.merge(everything)
    accuracy = total.accuracies()
    assert total.total["overall"] > 400 and total.total["side"] > 100 and total.total["distance"] > 30
    for key in ("overall", *ATTRIBUTES):
        assert accuracy[key] >= 0.98, (key, accuracy[key], total.total[key])


def test_checker_is_right_on_every_family_of_real_motions(real_sequences):
    """Per family too: an overall 0.98 can hide a family whose threshold misses the corpus's own
    performances (touch_knees and low waves did, at 0.60 and 0.88 on the version 3 test split)."""
    total = LabelFollowing()
    for seq in real_sequences:
        joints = features_to_joints(np.concatenate(seq.segment_features))
        everything, _ = check_motion(joints, list(seq.boundaries), seq.labels)
        total.merge(everything)
    counted = {family: n for family, n in total.family_total.items() if n >= 5}
    assert len(counted) >= 30
    low = {family: round(total.family_accuracies()[family], 3) for family in counted
           if total.family_accuracies()[family] < 0.9}
    # Version 4 had one low family here, walk_circle: a circle and its "keep going" pieces were
    # performed as one circle, so a short piece turned less than 120°. Version 5 walks one circle
    # per segment (synth.animation.gait.perform_circle).
    assert not low, low


def test_a_still_figure_fails_every_action_that_moves(real_sequences):
    """Holding the first pose of a segment for its whole length must fail its action check."""
    failed = checked = 0
    for seq in real_sequences:
        for segment, label in _segments(seq):
            if label.family == "idle" or label.prelude is not None or label.spec.category is Category.TRANSITION:
                continue
            still = np.repeat(segment[:1], len(segment), axis=0)
            checked += 1
            failed += not check_segment(still, label)["action"]
    assert checked > 100
    assert failed == checked


def test_mirrored_motion_fails_side_and_direction(real_sequences):
    """Mirroring left and right swaps the acting limb, sideways travel and the turn sign."""
    sided = directed = 0
    for seq in real_sequences:
        for segment, label in _segments(seq):
            checks = check_segment(segment, label)
            mirrored = (segment * np.array([-1.0, 1.0, 1.0]))[:, list(sk.MIRROR_PERMUTATION)]
            flipped = check_segment(mirrored, label)
            if checks.get("side"):
                sided += 1
                assert not flipped["side"], label
            lateral = label.direction in (Direction.LEFT, Direction.RIGHT)
            if "direction" in checks and checks["direction"] and lateral:
                directed += 1
                assert not flipped["direction"], label
    assert sided > 50 and directed > 10


def test_turning_left_increases_the_heading():
    pose = np.zeros((1, sk.NUM_JOINTS, 3))
    pose[0, sk.JOINT_INDEX["left_hip"]] = [0.1, 0.0, 0.0]
    pose[0, sk.JOINT_INDEX["right_hip"]] = [-0.1, 0.0, 0.0]
    angle = np.radians(30.0)  # facing rotated from +Z toward +X, the body's left
    turned = pose.copy()
    for joint in ("left_hip", "right_hip"):
        x, _, z = pose[0, sk.JOINT_INDEX[joint]]
        turned[0, sk.JOINT_INDEX[joint]] = [np.cos(angle) * x + np.sin(angle) * z, 0.0,
                                            -np.sin(angle) * x + np.cos(angle) * z]
    headings = heading_angles(np.concatenate([pose, turned]))
    assert headings[0] == pytest.approx(0.0)
    assert headings[1] == pytest.approx(angle)


def test_applicable_attributes_follow_the_label(real_sequences):
    labels = [label for seq in real_sequences for label in seq.labels]
    for label in labels:
        attributes = applicable(label)
        assert "final_state" in attributes and "action" in attributes
        assert ("side" in attributes) == (label.spec.has_side and label.side in (Side.LEFT, Side.RIGHT))
        if "angle" in attributes:
            assert label.family == "turn"


def test_report_over_seeds_and_held_out_templates(corpus):
    samples = load_sequential(corpus, "test")
    flags = [held_out_segments(corpus, sample) for sample in samples]
    assert all(f is not None and len(f) == s.num_segments for f, s in zip(flags, samples, strict=True))
    assert any(any(f) for f in flags), "the tiny corpus's test split uses some test-only templates"

    def replay(sample, seed):  # a "model" that returns the real motion: scores like the real rows
        bounds = [0, *np.cumsum(sample.segment_lengths)[:-1].tolist()]
        return features_to_joints(sample.concatenated_features()), bounds

    report = evaluate_label_following(samples, corpus, replay, seeds=[0, 100])
    assert report.seeds == 2
    assert report.generated["overall"].mean == pytest.approx(report.real["overall"])
    assert report.generated["overall"].half_width == pytest.approx(0.0)
    assert report.held_out_checks["overall"] > 0
    assert "| overall |" in report.table()
    # Per family: the replayed real motion scores what the real rows do, family by family.
    assert set(report.family_generated) == set(report.family_real) == set(report.family_segments)
    assert sum(report.family_segments.values()) == report.checks["overall"]
    for family, value in report.family_generated.items():
        assert value.mean == pytest.approx(report.family_real[family])
    table = report.family_table().splitlines()
    assert len(table) == 2 + len(report.family_generated)
    means = [float(line.split("|")[4].split("±")[0]) for line in table[2:]]
    assert means == sorted(means), "the worst-followed family comes first"
    as_dict = report.as_dict()
    assert set(as_dict["generated"]) == set(report.generated)
    assert set(as_dict["families"]) == set(report.family_generated)
