"""Golden and round-trip tests of the HumanML3D representation (the 263-d features, recovery, quirks)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from conftest import synthetic_motion
from seqmotion import skeleton as sk
from seqmotion.errors import InputError
from seqmotion.representation import (
    Normalizer,
    compute_mean_std,
    feature_weighted_std,
    features_to_joints,
    features_to_joints_torch,
    joints_to_features,
    layout,
    uniform_skeleton,
)


@pytest.mark.parametrize("method", ["ric", "rot"])
def test_golden_recovery_reproduces_new_joints(golden_features, golden_joints, method):
    joints = features_to_joints(golden_features, method=method)
    assert joints.shape == (170, 22, 3)
    assert np.abs(joints - golden_joints).max() < 1e-5


@pytest.mark.parametrize("method", ["ric", "rot"])
def test_torch_recovery_matches_numpy_and_is_batched(golden_features, method):
    expected = features_to_joints(golden_features, method=method)
    batch = torch.tensor(np.stack([golden_features, golden_features[::-1].copy()]), dtype=torch.float64)
    got = features_to_joints_torch(batch, method=method)
    assert got.shape == (2, 170, 22, 3)
    assert np.abs(got[0].numpy() - expected).max() < 1e-9
    assert np.abs(got[1].numpy() - features_to_joints(golden_features[::-1].copy(), method=method)).max() < 1e-9


def test_torch_recovery_is_differentiable(golden_features):
    feats = torch.tensor(golden_features[:40], dtype=torch.float64, requires_grad=True)
    features_to_joints_torch(feats, method="rot").square().sum().backward()
    assert feats.grad is not None and torch.isfinite(feats.grad).all()
    assert feats.grad[:, layout.ROT6D].abs().sum() > 0


def test_reextraction_matches_published_features(golden_features, golden_joints):
    """new_joints has one frame fewer than the raw clip: compare on the overlap, away from the
    end where the heading's Gaussian smoothing sees a different boundary."""
    feats = joints_to_features(golden_joints)
    assert feats.shape == (169, 263)
    # Row 0 carries the spurious yaw velocity of the identity-heading quirk.
    assert golden_features[0, 0] > 0.1
    assert abs(feats[0, 0] - golden_features[0, 0]) < 1e-5
    assert np.abs(feats[:90] - golden_features[:90]).max() < 2e-5


def test_foot_contacts_match_exactly(golden_features, golden_joints):
    feats = joints_to_features(golden_joints)
    # The last row's contact needs the raw clip's final frame, which new_joints lacks.
    np.testing.assert_array_equal(feats[:168, layout.CONTACTS], golden_features[:168, layout.CONTACTS])


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("clean", [False, True])
def test_joints_features_joints_round_trip(seed, clean):
    joints = synthetic_motion(seed, frames=200)
    feats = joints_to_features(joints, clean=clean)
    for method in ("ric", "rot"):
        recovered = features_to_joints(feats, method=method)
        assert np.abs(recovered - features_to_joints(feats, "ric")).max() < 1e-6
        again = joints_to_features(recovered, clean=clean)
        # Recovery drops the last frame; if that frame held the lowest joint the floor moves,
        # which shifts every height by one constant. Undo that before comparing.
        again[:, layout.ROOT_HEIGHT] -= again[0, 3] - feats[0, 3]
        again[:, 5:67:3] -= again[0, 5] - feats[0, 5]
        # Compare away from the end, where the heading's Gaussian smoothing (sigma 20) sees a
        # different boundary (radius 4 sigma = 80 frames); row 0 is special in quirk mode.
        assert np.abs(again[1:110] - feats[1:110]).max() < 1e-6


@pytest.mark.parametrize("seed", [3, 4])
def test_ric_and_rot_agree_on_rigid_motion(seed):
    feats = joints_to_features(synthetic_motion(seed))
    assert np.abs(features_to_joints(feats, "ric") - features_to_joints(feats, "rot")).max() < 1e-6


def test_recovered_motion_is_the_canonicalised_input():
    joints = synthetic_motion(5)
    recovered = features_to_joints(joints_to_features(joints))
    # Undo the canonical placement by aligning frame 0's root and the floor: then the motion
    # must be the input rotated about +Y.
    src = joints[:-1] - joints[0, 0] * np.array([1.0, 0.0, 1.0])
    src[..., 1] -= joints[..., 1].min()
    dst = recovered.copy()
    # Best yaw (Kabsch about Y) from frame 0.
    a, b = src[0][:, [0, 2]], dst[0][:, [0, 2]]
    angle = np.arctan2((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum(), (a * b).sum())
    c, s = np.cos(angle), np.sin(angle)
    rotated = src.copy()
    rotated[..., 0] = c * src[..., 0] - s * src[..., 2]
    rotated[..., 2] = s * src[..., 0] + c * src[..., 2]
    assert np.abs(rotated - dst).max() < 1e-6


def test_clean_variant_differs_only_where_documented(golden_joints):
    quirky = joints_to_features(golden_joints)
    clean = joints_to_features(golden_joints, clean=True)
    assert abs(clean[0, 0]) < 0.01 < abs(quirky[0, 0])  # no spurious row-0 yaw velocity
    np.testing.assert_array_equal(clean[:, layout.CONTACTS], quirky[:, layout.CONTACTS])
    assert np.abs(clean[:, layout.ROOT_HEIGHT] - quirky[:, layout.ROOT_HEIGHT]).max() < 1e-9


def test_uniform_skeleton_gives_target_bone_lengths():
    rng = np.random.default_rng(0)
    joints = synthetic_motion(6) * 1.3 + rng.normal(scale=0.01, size=(80, 22, 3))
    out = uniform_skeleton(joints)
    lengths = np.linalg.norm(out[:, 1:] - out[:, list(sk.PARENTS[1:])], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(sk.BONE_LENGTHS[1:], lengths.shape), atol=1e-12)
    assert joints.shape == (80, 22, 3)  # input untouched


def test_features_are_invariant_to_placement_and_heading():
    joints = synthetic_motion(7)
    moved = joints @ np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]).T + np.array([3.0, 0.5, -2.0])
    np.testing.assert_allclose(joints_to_features(moved), joints_to_features(joints), atol=1e-9)


@pytest.mark.parametrize(
    "bad",
    [np.zeros((10, 21, 3)), np.zeros((1, 22, 3)), np.full((5, 22, 3), np.nan), np.zeros((4, 22))],
)
def test_joints_to_features_rejects_bad_input(bad):
    with pytest.raises(InputError):
        joints_to_features(bad)


def test_features_to_joints_rejects_bad_input(golden_features):
    with pytest.raises(InputError):
        features_to_joints(golden_features[:, :200])
    with pytest.raises(InputError):
        features_to_joints(golden_features, method="fk")
    with pytest.raises(InputError):
        features_to_joints_torch(torch.zeros(5, 262))


def test_mean_std_group_averaging_and_golden_groups(golden_mean_std):
    rng = np.random.default_rng(0)
    arrays = [rng.normal(loc=2.0, scale=rng.uniform(0.5, 2.0, size=263), size=(50, 263)) for _ in range(4)]
    mean, std = compute_mean_std(arrays)
    stacked = np.concatenate(arrays)
    np.testing.assert_allclose(mean, stacked.mean(0))
    for group in layout.STD_GROUPS:
        assert np.allclose(std[group], stacked.std(0)[group].mean())
    # The shipped Std.npy has exactly this group structure.
    _, golden_std = golden_mean_std
    for group in layout.STD_GROUPS:
        assert np.ptp(golden_std[group]) < 1e-6


def test_feature_weighting_is_explicit_and_not_in_place(golden_mean_std):
    _, std = golden_mean_std
    original = std.copy()
    once = feature_weighted_std(std)
    twice = feature_weighted_std(std, reproduce_double_division=True)
    np.testing.assert_array_equal(std, original)
    np.testing.assert_allclose(once[layout.ROOT], std[layout.ROOT] / 5)
    np.testing.assert_allclose(twice[layout.CONTACTS], std[layout.CONTACTS] / 25)
    np.testing.assert_allclose(twice[layout.RIC], std[layout.RIC])


def test_double_division_matches_the_t2m_evaluator_stats(golden_mean_std):
    from conftest import REFERENCE_DIR

    t2m_std = np.load(REFERENCE_DIR / "t2m" / "t2m_std.npy")
    twice = feature_weighted_std(golden_mean_std[1], reproduce_double_division=True)
    ratio = twice / t2m_std
    assert np.all((ratio > 0.95) & (ratio < 1.05))  # evaluator stats came from a slightly different build


def test_normalizer_round_trip_and_validation(golden_features, golden_mean_std):
    norm = Normalizer(*golden_mean_std)
    z = norm.normalize(golden_features)
    np.testing.assert_allclose(norm.denormalize(z), golden_features, atol=1e-5)
    zt = norm.normalize_torch(torch.tensor(golden_features))
    np.testing.assert_allclose(zt.numpy(), z, atol=1e-5)
    with pytest.raises(InputError):
        Normalizer(np.zeros(263), np.zeros(263))
    with pytest.raises(InputError):
        Normalizer(np.zeros(262), np.ones(262))
