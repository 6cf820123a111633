"""Script logic of the built-in corpus: states, context-dependent placement, referential labels."""

from __future__ import annotations

import collections
import dataclasses
import itertools

import numpy as np
import pytest

from seqmotion.data.labels import FAMILIES, BodyState, Category, Direction, Reference, SegmentLabel, Side, Speed
from seqmotion.errors import InputError
from seqmotion.synth.script import (
    MAX_SEGMENTS,
    MIN_SEGMENTS,
    performed_state,
    reference_options,
    resolve_reference,
    sample_num_segments,
    sample_sequence,
    transition_between,
)

FAMILY = {f.name: f for f in FAMILIES}


def _sample_many(count: int, seed: int = 7) -> list[list[SegmentLabel]]:
    sequences = []
    for child in np.random.SeedSequence(seed).spawn(count):
        rng = np.random.default_rng(child)
        sequences.append(sample_sequence(rng, sample_num_segments(rng)))
    return sequences


@pytest.fixture(scope="module")
def many() -> list[list[SegmentLabel]]:
    return _sample_many(3000)


def test_sequences_are_continuous_in_state_and_within_limits(many):
    counts = collections.Counter(len(s) for s in many)
    assert set(counts) == set(range(MIN_SEGMENTS, MAX_SEGMENTS + 1))
    for labels in many:
        assert labels[0].state_before is BodyState.STANDING
        assert labels[0].reference is None  # nothing to refer back to
        for previous, current in itertools.pairwise(labels):
            assert current.state_before is previous.state_after
        for label in labels:
            assert 40 <= label.duration <= 196
            expected = performed_state(label.spec, label.state_before)
            if label.reference is None:
                assert expected is not None
                assert label.prelude == expected[1]
            end = label.spec.end_state if label.spec.end_state is not None else (
                expected[0] if expected is not None else label.state_before)
            assert label.state_after is end


def test_statistics_referential_fraction_durations_and_balance(many):
    labels = [label for s in many for label in s]
    referential = sum(label.reference is not None for label in labels) / len(labels)
    assert 0.12 <= referential <= 0.18
    kinds = collections.Counter(label.reference for label in labels if label.reference is not None)
    assert set(kinds) == set(Reference)  # every kind of referential text occurs
    assert min(kinds.values()) / sum(kinds.values()) > 0.05

    durations = np.array([label.duration for label in labels])
    assert durations.min() >= 40 and durations.max() <= 196
    assert 70 <= durations.mean() <= 110  # ~4.5 s segments: ~20 h over ~5,400 sequences
    assert (durations > 150).mean() > 0.02  # long segments exist, not only the mode

    families = collections.Counter(label.family for label in labels)
    assert set(families) == {f.name for f in FAMILIES}
    # Roughly balanced: no action more than 4x rarer than the most common one. The walk ("walk
    # back", "stands up and walks") and the transitions (the sit-act-get-up scenes) are
    # commoner on purpose, but not overwhelming.
    actions = [count for name, count in families.items()
               if name != "walk" and FAMILY[name].category is not Category.TRANSITION]
    assert max(actions) / min(actions) < 4.0
    assert max(families.values()) / min(actions) < 6.0

    states = collections.Counter(label.state_before for label in labels)
    assert set(states) == set(BodyState)
    assert states[BodyState.SITTING] / len(labels) > 0.03


def test_getting_up_after_acting_seated_is_common_and_comes_plain_or_with_a_walk(many):
    # The README demo's pattern: sit down, act seated (twice), then "he stands up and walks
    # forward". Version 3 drew it by chance, 20 times in 4,320 sequences (docs/training.md).
    def seated_run_then_up(sequence: list[SegmentLabel], k: int) -> bool:
        label = sequence[k]
        return (label.state_before is BodyState.SITTING and label.state_after is BodyState.STANDING
                and k >= 2 and sequence[k - 1].state_before is BodyState.SITTING
                and sequence[k - 2].state_before is BodyState.SITTING)
    ups = [s[k] for s in many for k in range(len(s)) if seated_run_then_up(s, k)]
    assert len(ups) / len(many) > 0.02  # ~80 of 3,000 sequences
    walks = [label for label in ups if label.family == "walk"]
    assert len(walks) > 0.2 * len(ups) and sum(label.family == "stand_up" for label in ups) > 0.2 * len(ups)
    assert all(label.prelude == "stand_up" for label in walks)
    assert all(label.distance_m is not None and label.distance_m >= 0.5 for label in walks)
    # As short as users ask for it: the demo's last text has 4 s. Version 4 had 15 such walks in
    # its 4,320 training sequences, and the model trained on it stood after the demo's stand-up.
    all_get_up_walks = [label for s in many for label in s if label.prelude == "stand_up" and label.family == "walk"]
    assert sum(label.duration <= 84 for label in all_get_up_walks) > 0.3 * len(all_get_up_walks) > 30


def test_context_decides_where_an_action_is_performed():
    # A wave is performed seated when seated, standing when standing.
    assert performed_state(FAMILY["wave"], BodyState.SITTING) == (BodyState.SITTING, None)
    assert performed_state(FAMILY["wave"], BodyState.STANDING) == (BodyState.STANDING, None)
    # A seated person asked to walk stands up first; lying, they get up from the floor.
    assert performed_state(FAMILY["walk"], BodyState.SITTING) == (BodyState.STANDING, "stand_up")
    assert performed_state(FAMILY["walk"], BodyState.LYING) == (BodyState.STANDING, "get_up_from_floor")
    # A standing person asked for a seated leg swing sits down first.
    assert performed_state(FAMILY["leg_swing_seated"], BodyState.STANDING) == (BodyState.SITTING, "sit_down")
    # Kneeling -> seated needs two transitions, and sitting down while seated is meaningless.
    assert performed_state(FAMILY["leg_swing_seated"], BodyState.KNEELING) is None
    assert performed_state(FAMILY["sit_down"], BodyState.SITTING) is None
    assert performed_state(FAMILY["stand_up"], BodyState.STANDING) is None
    # A transition asked for from another state gets the transition that makes it possible.
    assert performed_state(FAMILY["lie_down"], BodyState.SITTING) == (BodyState.STANDING, "stand_up")
    assert transition_between(BodyState.CROUCHING, BodyState.STANDING).name == "stand_up"
    assert transition_between(BodyState.KNEELING, BodyState.SITTING) is None


def test_sampled_sequences_show_seated_and_standing_versions_of_the_same_family(many):
    seen = collections.defaultdict(set)
    for labels in many:
        for label in labels:
            if label.prelude is None and label.spec.end_state is None:
                seen[label.family].add(label.state_before)
    assert {BodyState.SITTING, BodyState.STANDING} <= seen["wave"]
    assert {BodyState.SITTING, BodyState.STANDING} <= seen["touch_face"]
    assert BodyState.KNEELING in seen["punch"]


def _label(family: str, **fields) -> SegmentLabel:
    defaults = {"duration": 80, "state_before": BodyState.STANDING, "state_after": BodyState.STANDING}
    return SegmentLabel(family=family, **{**defaults, **fields})


def test_other_hand_flips_the_side_and_keeps_everything_else():
    rng = np.random.default_rng(0)
    previous = _label("wave", side=Side.LEFT, repetitions=3, speed=Speed.FAST,
                      state_before=BodyState.SITTING, state_after=BodyState.SITTING)
    resolved = resolve_reference(Reference.OTHER_HAND, previous, rng)
    assert resolved.side is Side.RIGHT
    assert resolved.reference is Reference.OTHER_HAND
    assert resolved.state_before is BodyState.SITTING and resolved.prelude is None
    assert dataclasses.replace(resolved, side=Side.LEFT, reference=None) == previous
    both = _label("wave", side=Side.BOTH)
    assert Reference.OTHER_HAND not in reference_options(both)
    with pytest.raises(InputError):
        resolve_reference(Reference.OTHER_HAND, both, rng)


def test_again_faster_speeds_up_in_less_time():
    rng = np.random.default_rng(0)
    previous = _label("jog", speed=Speed.NORMAL, direction=Direction.FORWARD, distance_m=6.0, duration=120)
    resolved = resolve_reference(Reference.AGAIN_FASTER, previous, rng)
    assert resolved.speed is Speed.FAST
    assert resolved.duration == 90 and resolved.distance_m == 6.0
    assert Reference.AGAIN_FASTER not in reference_options(dataclasses.replace(previous, speed=Speed.FAST))
    again = resolve_reference(Reference.AGAIN, previous, rng)
    assert dataclasses.replace(again, reference=None) == previous


def test_walk_back_undoes_the_previous_displacement():
    rng = np.random.default_rng(0)
    forward = _label("walk", direction=Direction.FORWARD, distance_m=3.0, speed=Speed.NORMAL)
    back = resolve_reference(Reference.WALK_BACK, forward, rng)
    assert (back.family, back.direction, back.distance_m) == ("walk", Direction.BACKWARD, 3.0)
    side = _label("walk_sideways", direction=Direction.LEFT, distance_m=2.0)
    back = resolve_reference(Reference.WALK_BACK, side, rng)
    assert (back.family, back.direction, back.distance_m) == ("walk_sideways", Direction.RIGHT, 2.0)
    # A 30 m run cannot be walked back in 9.8 s, so "walk back" is not offered.
    run = _label("run", direction=Direction.FORWARD, distance_m=30.0, duration=180)
    assert Reference.WALK_BACK not in reference_options(run)
    assert Reference.KEEP_GOING in reference_options(run)


def test_keep_going_continues_with_the_same_parameters():
    rng = np.random.default_rng(3)
    previous = _label("walk", direction=Direction.BACKWARD, distance_m=2.5, speed=Speed.SLOW, duration=100)
    resolved = resolve_reference(Reference.KEEP_GOING, previous, rng)
    assert (resolved.family, resolved.speed, resolved.direction) == ("walk", Speed.SLOW, Direction.BACKWARD)
    # The same pace: slow backward walking is 1.15 * 0.7 * 0.6 = 0.483 m/s.
    assert resolved.distance_m == pytest.approx(max(0.5, round(0.483 * resolved.duration / 20 / 0.5) * 0.5))
    assert Reference.KEEP_GOING not in reference_options(_label("wave", side=Side.LEFT))


def test_sampled_referential_labels_resolve_against_their_predecessor(many):
    checked = collections.Counter()
    for labels in many:
        for previous, current in itertools.pairwise(labels):
            if current.reference is None:
                continue
            assert current.reference in reference_options(previous)
            assert current.prelude is None and current.state_before is previous.state_after
            if current.reference is Reference.OTHER_HAND:
                assert current.family == previous.family and {current.side, previous.side} == {Side.LEFT, Side.RIGHT}
            elif current.reference is Reference.AGAIN_FASTER:
                assert current.family == previous.family
                assert [Speed.SLOW, Speed.NORMAL, Speed.FAST].index(current.speed) == \
                    [Speed.SLOW, Speed.NORMAL, Speed.FAST].index(previous.speed) + 1
            elif current.reference is Reference.WALK_BACK:
                assert current.distance_m == previous.distance_m
                assert {current.direction, previous.direction} in (
                    {Direction.FORWARD, Direction.BACKWARD}, {Direction.LEFT, Direction.RIGHT})
            elif current.reference is Reference.KEEP_GOING:
                assert (current.family, current.speed, current.direction) == \
                    (previous.family, previous.speed, previous.direction)
            checked[current.reference] += 1
    assert set(checked) == set(Reference)


def test_same_generator_state_gives_the_same_script_and_labels_round_trip_json():
    first = _sample_many(50, seed=11)
    second = _sample_many(50, seed=11)
    assert first == second
    assert first != _sample_many(50, seed=12)
    for labels in first:
        for label in labels:
            assert SegmentLabel.from_json(label.to_json()) == label


def test_bad_segment_count_is_an_input_error():
    with pytest.raises(InputError, match="2 to 5 segments"):
        sample_sequence(np.random.default_rng(0), 6)
