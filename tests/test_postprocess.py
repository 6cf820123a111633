"""Skeleton-consistent output and foot locking: constant bones, the BVH agrees, planted feet stay."""

from __future__ import annotations

import numpy as np
import pytest

from seqmotion import skeleton as sk
from seqmotion.errors import InputError
from seqmotion.evaluation.metrics import foot_skating_ratio
from seqmotion.export.bvh import joints_to_bvh_motion
from seqmotion.pipeline.foot_lock import lock_feet
from seqmotion.representation import layout

_J = sk.JOINT_INDEX


def bone_lengths(joints: np.ndarray) -> np.ndarray:
    return np.linalg.norm(joints[:, 1:] - joints[:, list(sk.PARENTS[1:])], axis=-1)


def sliding_stance(frames: int = 30, slide: float = 0.005) -> tuple[np.ndarray, np.ndarray]:
    """A standing body gliding forward ``slide`` m per frame, feet and all, while its contacts say planted."""
    pose = np.zeros((sk.NUM_JOINTS, 3))
    pose[_J["pelvis"]] = [0, 0.9, 0]
    for side, x in (("left", 0.1), ("right", -0.1)):
        pose[_J[f"{side}_hip"]] = [x, 0.80, 0]  # knees bent: a planted foot stays within the leg's reach
        pose[_J[f"{side}_knee"]] = [x, 0.45, 0.08]
        pose[_J[f"{side}_ankle"]] = [x, 0.08, 0]
        pose[_J[f"{side}_foot"]] = [x, 0.02, 0.12]
    for name, y in (("spine1", 1.0), ("spine2", 1.1), ("spine3", 1.2), ("neck", 1.4), ("head", 1.5)):
        pose[_J[name]] = [0, y, 0]
    for side, x in (("left", 1), ("right", -1)):
        pose[_J[f"{side}_collar"]] = [0.07 * x, 1.35, 0]
        pose[_J[f"{side}_shoulder"]] = [0.18 * x, 1.35, 0]
        pose[_J[f"{side}_elbow"]] = [0.2 * x, 1.1, 0]
        pose[_J[f"{side}_wrist"]] = [0.2 * x, 0.85, 0]
    joints = np.repeat(pose[None], frames, axis=0)
    joints[..., 2] += slide * np.arange(frames)[:, None]  # the planted feet skate along with the body
    features = np.zeros((frames, layout.NUM_FEATURES))
    features[:, layout.CONTACTS] = 1.0  # every foot planted throughout
    return joints, features


def test_planted_foot_stops_sliding_with_bones_intact():
    joints, features = sliding_stance()
    locked, _ = lock_feet(joints, features)
    toe = locked[:, _J["left_foot"]][:, [0, 2]]
    assert np.abs(toe - toe[0]).max() < 1e-6
    np.testing.assert_allclose(locked[:, _J["left_hip"]], joints[:, _J["left_hip"]])
    np.testing.assert_allclose(bone_lengths(locked), bone_lengths(joints), atol=1e-9)
    assert foot_skating_ratio(locked) == 0.0


def test_lifted_foot_is_left_alone_and_the_correction_fades():
    joints, features = sliding_stance(frames=40)
    features[20:, 259:261] = 0.0  # the left foot (heel and toe channels) lifts at frame 20
    locked, _ = lock_feet(joints, features, blend=3)
    correction = np.linalg.norm((locked - joints)[:, _J["left_foot"]], axis=-1)
    assert correction[19] > 0.08 and correction[24:].max() < 1e-9
    steps = -np.diff(correction[19:24])
    assert np.all(steps > 0)  # fades out monotonically
    # Eased (smoothstep): it leaves the hold and reaches zero gently, with no corner in the knee's path.
    assert steps[0] < 0.6 * steps[1] and steps[-1] < 0.6 * steps[-2]


def test_streaming_pieces_lock_like_the_whole_motion():
    joints, features = sliding_stance(frames=40)
    features[12:18, 259:261] = 0.0  # the left foot lifts in the middle of the first piece
    whole, _ = lock_feet(joints, features)
    first, state = lock_feet(joints[:25], features[:25])
    second, _ = lock_feet(joints[25:], features[25:], state)
    np.testing.assert_allclose(np.concatenate([first, second]), whole, atol=1e-12)


def test_any_split_of_a_stream_locks_like_the_whole_motion():
    joints, features = sliding_stance(frames=36)
    pattern = np.random.default_rng(0).random((36, 4)) < 0.6  # contacts flickering on and off
    features[:, layout.CONTACTS] = pattern
    whole, _ = lock_feet(joints, features)
    for cut in range(1, 36):
        first, state = lock_feet(joints[:cut], features[:cut])
        second, _ = lock_feet(joints[cut:], features[cut:], state)
        np.testing.assert_allclose(np.concatenate([first, second]), whole, atol=1e-12, err_msg=f"cut {cut}")


def test_input_is_not_modified_and_bad_input_is_refused():
    joints, features = sliding_stance()
    before = joints.copy()
    lock_feet(joints, features)
    np.testing.assert_array_equal(joints, before)
    with pytest.raises(InputError):
        lock_feet(joints[:, :21], features)
    with pytest.raises(InputError):
        lock_feet(joints, features[:-1])
    with pytest.raises(InputError):
        lock_feet(joints, features, blend=-1)


@pytest.fixture(scope="module")
def shipped_motion():
    from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline

    pipe = SequentialMotionPipeline.from_pretrained("default", device="cpu")
    texts = ["a person walks forward", "the person sits down on a chair", "he waves with his right hand"]
    return pipe(texts, [4, 3, 3], GenerationOptions(seed=0)).motions[0]


def test_shipped_output_has_one_skeleton_and_the_bvh_agrees(shipped_motion):
    joints = shipped_motion.joints.astype(np.float64)
    lengths = bone_lengths(joints)
    assert (lengths.std(axis=0) / lengths.mean(axis=0)).max() <= 0.005
    bvh = joints_to_bvh_motion(shipped_motion.joints).joint_positions()
    assert np.linalg.norm(bvh - joints, axis=-1).max() < 1e-3


def test_a_gliding_figure_is_not_held_and_its_legs_stay_under_it():
    # The whole body travels 3 cm per frame with every contact on: no foot can be planted there.
    joints, features = sliding_stance(frames=60, slide=0.03)
    locked, _ = lock_feet(joints, features)
    correction = np.linalg.norm((locked - joints)[:, _J["left_foot"]][:, [0, 2]], axis=-1)
    assert correction.max() <= 0.15 + 1e-9  # never held farther than MAX_HOLD_M
    # The ankles stay near the floor instead of being pulled up towards a point left behind.
    assert np.abs(locked[:, _J["left_ankle"], 1] - joints[:, _J["left_ankle"], 1]).max() < 0.05
    np.testing.assert_allclose(bone_lengths(locked), bone_lengths(joints), atol=1e-9)


def test_any_split_of_a_glide_locks_like_the_whole_motion():
    joints, features = sliding_stance(frames=40, slide=0.03)
    features[25:31, 259:261] = 0.0  # and the left foot lifts for a while
    whole, _ = lock_feet(joints, features)
    for cut in range(1, 40):
        first, state = lock_feet(joints[:cut], features[:cut])
        second, _ = lock_feet(joints[cut:], features[cut:], state)
        np.testing.assert_allclose(np.concatenate([first, second]), whole, atol=1e-12, err_msg=f"cut {cut}")
