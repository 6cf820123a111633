"""The left/right mirror of HumanML3D features matches mirroring the joints."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from seqmotion import skeleton as sk
from seqmotion.representation import Normalizer, features_to_joints, joints_to_features
from seqmotion.representation.mirror import mirror_features, normalized_mirror
from seqmotion.rotations import quat_to_cont6d, quat_to_matrix

_FLIP_X = np.array([-1.0, 1.0, 1.0])


def _mirror_joints(joints: np.ndarray) -> np.ndarray:
    return (joints * _FLIP_X)[..., list(sk.MIRROR_PERMUTATION), :]


def test_recovered_joints_of_mirrored_features_are_the_mirrored_joints(golden_features: np.ndarray) -> None:
    mirrored = features_to_joints(mirror_features(golden_features))
    np.testing.assert_allclose(mirrored, _mirror_joints(features_to_joints(golden_features)), atol=1e-9)


def test_mirrored_rotations_give_mirrored_bone_directions(golden_features: np.ndarray) -> None:
    # The rotation recovery builds bones with the target skeleton's lengths, which differ a little
    # between left and right, so compare directions rather than positions.
    def directions(joints: np.ndarray) -> np.ndarray:
        bones = joints[:, 1:] - joints[:, list(sk.PARENTS[1:])]
        return bones / np.linalg.norm(bones, axis=-1, keepdims=True)

    mirrored = features_to_joints(mirror_features(golden_features), method="rot")
    expected = _mirror_joints(features_to_joints(golden_features, method="rot"))
    np.testing.assert_allclose(directions(mirrored), directions(expected), atol=1e-6)


def test_mirror_turns_a_left_turn_into_a_right_turn_and_swaps_the_feet(golden_joints: np.ndarray) -> None:
    features = joints_to_features(golden_joints)
    mirrored = mirror_features(features)
    np.testing.assert_array_equal(mirrored[:, 0], -features[:, 0])  # yaw velocity
    np.testing.assert_array_equal(mirrored[:, 1], -features[:, 1])  # sideways velocity
    np.testing.assert_array_equal(mirrored[:, 2:4], features[:, 2:4])  # forward velocity, height
    np.testing.assert_array_equal(mirrored[:, 259:263], features[:, [261, 262, 259, 260]])


def test_rotation_columns_follow_m_r_m() -> None:
    rng = np.random.default_rng(0)
    quats = rng.normal(size=(16, 4))
    quats /= np.linalg.norm(quats, axis=-1, keepdims=True)
    flip = np.diag(_FLIP_X)
    # Mirroring a rotation conjugates it by the reflection: its quaternion keeps w and x and
    # negates y and z.
    mirrored_quats = quats * np.array([1.0, 1.0, -1.0, -1.0])
    np.testing.assert_allclose(quat_to_matrix(mirrored_quats), flip @ quat_to_matrix(quats) @ flip, atol=1e-12)
    original = np.zeros((16, 263))
    original[:, 67:73] = quat_to_cont6d(quats)
    # Joint 1 (left hip) comes back from joint 2's slot (right hip): put the rotation there.
    swapped = np.zeros((16, 263))
    swapped[:, 73:79] = quat_to_cont6d(quats)
    np.testing.assert_allclose(mirror_features(swapped)[:, 67:73], quat_to_cont6d(mirrored_quats), atol=1e-12)
    np.testing.assert_array_equal(mirror_features(original)[:, 73:79], mirror_features(swapped)[:, 67:73])


def test_mirror_is_an_involution_in_numpy_and_torch(golden_features: np.ndarray) -> None:
    np.testing.assert_array_equal(mirror_features(mirror_features(golden_features)), golden_features)
    tensor = torch.from_numpy(golden_features).float()
    np.testing.assert_array_equal(mirror_features(tensor).numpy(), mirror_features(golden_features).astype(np.float32))
    assert not np.shares_memory(mirror_features(golden_features), golden_features)


def test_normalized_mirror_equals_denormalize_mirror_normalize(
        golden_features: np.ndarray, golden_mean_std: tuple[np.ndarray, np.ndarray]) -> None:
    normalizer = Normalizer(*golden_mean_std)
    index, scale, offset = normalized_mirror(normalizer)
    normalized = normalizer.normalize(golden_features)
    expected = normalizer.normalize(mirror_features(golden_features))
    np.testing.assert_allclose(normalized[..., index] * scale + offset, expected, atol=1e-9)


def test_mirror_refuses_other_widths() -> None:
    with pytest.raises(ValueError, match="263"):
        mirror_features(np.zeros((4, 262)))
