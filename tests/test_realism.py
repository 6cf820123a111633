"""The realism report compares motion on one skeleton: a performer's proportions are reported apart."""

from __future__ import annotations

import itertools

import numpy as np

from seqmotion import skeleton as sk
from seqmotion.evaluation.realism import OWN_PROPORTIONS, realism_report
from seqmotion.representation import uniform_skeleton


def _with_longer_limbs(joints: np.ndarray, factor: float) -> np.ndarray:
    """The same motion (every bone's direction) on a body whose arms and legs are ``factor`` as long."""
    out = joints.copy()
    limbs = set(sk.KINEMATIC_CHAINS[0][1:]) | set(sk.KINEMATIC_CHAINS[1][1:])
    limbs |= set(sk.KINEMATIC_CHAINS[3][2:]) | set(sk.KINEMATIC_CHAINS[4][2:])
    for chain in sk.KINEMATIC_CHAINS:
        for parent, child in itertools.pairwise(chain):
            bone = joints[:, child] - joints[:, parent]
            out[:, child] = out[:, parent] + bone * (factor if child in limbs else 1.0)
    return out


def test_proportions_alone_count_only_in_the_own_proportions_rows(golden_joints: np.ndarray) -> None:
    corpus_motion = uniform_skeleton(golden_joints.astype(np.float64))
    performer = _with_longer_limbs(corpus_motion, 1.2)
    half = len(performer) // 2
    reference = {"stand": [performer[:8], performer[half:half + 8]], "wave": [performer[:half], performer[half:]]}
    corpus = {"stand": [corpus_motion[:8], corpus_motion[half:half + 8]], "wave": [corpus_motion]}
    rows = {row.key: row for row in realism_report(reference, corpus, frames_per_set=200)}
    # Retargeted onto the corpus's skeleton the performer's motion is the corpus's: nothing to find.
    assert rows["standing_pose_cm"].corpus < 0.1 and rows["standing_pose_cm"].close
    assert rows["nearest_real_to_corpus_cm"].corpus < 0.1
    # On the performer's own body, the 20% longer limbs are centimetres from every corpus pose.
    own = rows["standing_pose_cm" + OWN_PROPORTIONS]
    assert own.corpus > 3.0 and not own.close
    assert rows["nearest_real_to_corpus_cm" + OWN_PROPORTIONS].corpus > 3.0
    assert "own proportions" in own.label


def test_the_standing_pose_is_taken_only_from_still_frames(golden_joints: np.ndarray) -> None:
    """Real arm-action clips start moving at once: frames after the first fast joint are no standing pose."""
    from seqmotion.evaluation.realism import STANDING_LEAD_FRAMES, group_reference, still_lead

    still = np.repeat(uniform_skeleton(golden_joints.astype(np.float64))[:1], 20, axis=0)
    waving = still.copy()
    wrist = sk.JOINT_INDEX["right_wrist"]
    # Frames 0-2 still, then the wrist rises 5 cm a frame (1 m/s) from frame 3 on.
    waving[3:, wrist, 1] += 0.05 * np.arange(1, 18)
    assert len(still_lead(still)) == STANDING_LEAD_FRAMES
    assert len(still_lead(waving)) == 3
    moving_at_once = still.copy()
    moving_at_once[:, wrist, 1] += 0.05 * np.arange(20)
    assert len(still_lead(moving_at_once)) == 1  # the first frame is all a clip that moves at once has
    groups = group_reference({"a": waving, "b": still}, {"a": "wave-right-hand", "b": "walk"})
    assert [len(c) for c in groups["stand"]] == [3]
    assert len(groups["wave"]) == 1 and len(groups["walk"]) == 1
    np.testing.assert_array_equal(groups["stand"][0], still[:3])


def test_the_per_joint_table_puts_the_joint_that_differs_first(golden_joints: np.ndarray) -> None:
    from seqmotion.evaluation.realism import standing_pose_by_joint

    corpus_pose = uniform_skeleton(golden_joints.astype(np.float64))[:4]
    performer = _with_longer_limbs(corpus_pose, 1.2)  # proportions alone: retargeted away
    moved = performer.copy()
    moved[:, sk.JOINT_INDEX["left_wrist"]] += np.array([0.0, 0.0, 0.05])  # the left hand 5 cm further forward
    same = standing_pose_by_joint([performer], [corpus_pose]).splitlines()
    assert len(same) == 2 + sk.NUM_JOINTS
    assert all(line.endswith("| 0.0 |") for line in same[2:])
    table = standing_pose_by_joint([moved], [corpus_pose]).splitlines()
    first = table[2].split("|")
    assert first[1].strip() == "left_wrist" and float(first[4]) > 1.0
    assert all(line.endswith("| 0.0 |") for line in table[3:])
