"""Known-answer tests of the evaluation metrics (T2M text-motion metrics, jerk, foot skating)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seqmotion import skeleton as sk
from seqmotion.errors import InputError
from seqmotion.evaluation.metrics import (
    Estimate,
    MatchingResult,
    activation_statistics,
    area_under_jerk,
    confidence_interval,
    diversity,
    euclidean_distance_matrix,
    fid,
    foot_skating_ratio,
    frechet_distance,
    jerk_magnitude,
    mean_jerk,
    multimodality,
    peak_jerk,
    r_precision,
    transition_jerk_curve,
)


def _read_only(arr: np.ndarray) -> np.ndarray:
    """A copy that raises on any in-place write, to prove the metrics never mutate their inputs."""
    out = np.array(arr, dtype=np.float64)
    out.setflags(write=False)
    return out


# --------------------------------------------------------------------------------------------
# Distances and R-precision
# --------------------------------------------------------------------------------------------


def test_distance_matrix_matches_direct_norms_and_never_nan():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(5, 7)), rng.normal(size=(3, 7))
    direct = np.linalg.norm(a[:, None] - b[None], axis=-1)
    np.testing.assert_allclose(euclidean_distance_matrix(a, b), direct, rtol=1e-10)
    # Large identical rows: a² + b² − 2ab rounds to tiny negatives, which T2M turns into NaN.
    big = rng.normal(size=(20, 512)) * 1e4
    self_distances = euclidean_distance_matrix(big, big)
    assert np.all(np.isfinite(self_distances))
    assert np.all(np.diagonal(self_distances) < 1e-2 * np.median(self_distances))


def test_identical_embeddings_give_perfect_r_precision_and_zero_matching_score():
    embeddings = _read_only(np.random.default_rng(1).normal(size=(64, 16)))
    result = r_precision(embeddings, embeddings)
    assert isinstance(result, MatchingResult)
    assert result.top_k == (1.0, 1.0, 1.0)
    assert result.num_samples == 64
    assert abs(result.matching_score) < 1e-6


def test_unrelated_pairing_gives_chance_r_precision():
    rng = np.random.default_rng(2)
    motions = rng.normal(size=(32 * 200, 16))
    texts = motions[rng.permutation(motions.shape[0])]
    result = r_precision(texts, motions)
    n = result.num_samples
    assert n == 6400
    # With the true motion at a uniform rank among 32, top-k is Binomial(n, k/32) / n; allow 4 std.
    for k, fraction in enumerate(result.top_k, start=1):
        p = k / 32
        assert abs(fraction - p) < 4 * math.sqrt(p * (1 - p) / n), (k, fraction)
    # Mean distance of two independent N(0, I_16) points is √2 · E‖z‖ ≈ √2 · 3.94 ≈ 5.57.
    assert result.matching_score == pytest.approx(math.sqrt(2) * 3.938, rel=0.02)


def test_hand_made_batch_gives_exact_hits():
    # One-dimensional embeddings: the distances are |text - motion|, ranked by hand.
    motions = np.array([[0.0], [1.0], [2.0], [3.0]])
    texts = np.array([[0.0],   # own motion nearest: rank 0
                      [2.1],   # 0.1 to motion 2, 0.9 to motion 3, 1.1 to its own: rank 2
                      [1.9],   # 0.1 to its own motion 2: rank 0
                      [2.4]])  # 0.4 to motion 2, 0.6 to its own: rank 1
    result = r_precision(texts, motions, batch_size=4, top_k=3)
    assert result.top_k == (0.5, 0.75, 1.0)
    assert result.matching_score == pytest.approx((0.0 + 1.1 + 0.1 + 0.6) / 4, abs=1e-12)
    assert result.num_samples == 4


def test_ties_keep_the_lower_column_first():
    # Text 1 is exactly 1 away from both motions; the stable order puts motion 0 ahead of it.
    result = r_precision(np.array([[0.0], [1.0]]), np.array([[0.0], [2.0]]), batch_size=2, top_k=2)
    assert result.top_k == (0.5, 1.0)


def test_last_incomplete_batch_is_dropped():
    rng = np.random.default_rng(3)
    motions = rng.normal(size=(70, 8))
    texts = motions.copy()
    texts[64:] = rng.normal(size=(6, 8)) * 100  # garbage pairs that must not be counted
    result = r_precision(texts, motions)
    assert result.num_samples == 64
    assert result.top_k == (1.0, 1.0, 1.0)
    assert result.matching_score < 1e-6


def test_distractors_come_only_from_the_same_batch():
    rng = np.random.default_rng(4)
    motions = rng.normal(size=(64, 8))
    texts = motions.copy()
    # Motion 40 (second batch) coincides with text 3; text 3's own motion is 0.01 away. Ranking
    # over all 64 motions would miss, ranking within text 3's batch must hit.
    motions[40] = texts[3]
    motions[3] = texts[3] + 0.01
    texts[40] = motions[40]
    result = r_precision(texts, motions)
    assert result.top_k[0] == 1.0
    # abs: the 63 identical pairs each add √(rounding of a² + b² − 2ab) ≈ 1e-8 (T2M's formula).
    assert result.matching_score == pytest.approx(0.01 * math.sqrt(8) / 64, abs=1e-6)


def test_r_precision_rejects_bad_input():
    rng = np.random.default_rng(5)
    with pytest.raises(InputError, match="need at least 32 test samples for R-precision in batches of 32, got 31"):
        r_precision(rng.normal(size=(31, 4)), rng.normal(size=(31, 4)))
    with pytest.raises(InputError, match="same shape"):
        r_precision(rng.normal(size=(64, 4)), rng.normal(size=(64, 5)))
    with pytest.raises(InputError, match="same shape"):
        r_precision(rng.normal(size=(64, 4)), rng.normal(size=(65, 4)))
    bad = rng.normal(size=(64, 4))
    bad[7, 2] = np.nan
    with pytest.raises(InputError, match="NaN"):
        r_precision(bad, rng.normal(size=(64, 4)))
    with pytest.raises(InputError, match="2-D"):
        r_precision(rng.normal(size=(64,)), rng.normal(size=(64,)))
    with pytest.raises(InputError, match="top_k"):
        r_precision(rng.normal(size=(8, 2)), rng.normal(size=(8, 2)), batch_size=4, top_k=5)


# --------------------------------------------------------------------------------------------
# FID
# --------------------------------------------------------------------------------------------


def test_activation_statistics_are_mean_and_unbiased_covariance():
    x = np.array([[1.0, 0.0], [3.0, 2.0], [5.0, 1.0]])
    mu, sigma = activation_statistics(_read_only(x))
    np.testing.assert_allclose(mu, [3.0, 1.0])
    # Deviations (-2,-1), (0,1), (2,0); divide by n - 1 = 2.
    np.testing.assert_allclose(sigma, [[4.0, 1.0], [1.0, 1.0]])
    with pytest.raises(InputError, match="at least 2 rows"):
        activation_statistics(np.ones((1, 3)))


def test_fid_of_a_set_with_itself_is_zero():
    x = _read_only(np.random.default_rng(6).normal(size=(64, 16)))
    assert abs(fid(x, x)) < 1e-6


def test_fid_of_sampled_gaussians_matches_closed_form():
    rng = np.random.default_rng(7)
    mu1, s1 = np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0, 0.5])
    mu2, s2 = np.array([1.0, -1.0, 2.5]), np.array([1.5, 1.0, 0.5])
    n = 50_000
    a = mu1 + s1 * rng.normal(size=(n, 3))
    b = mu2 + s2 * rng.normal(size=(n, 3))
    expected = np.sum((mu1 - mu2) ** 2) + np.sum(s1**2 + s2**2 - 2 * s1 * s2)  # 5.25 + 1.25
    # The estimate's noise is dominated by 2·Δμ·(sample-mean error): std 2·√(Σ Δμ²(s1²+s2²)/n) ≈ 0.043,
    # the covariance terms add ~0.01. 0.25 is about 5 std.
    assert fid(a, b) == pytest.approx(expected, abs=0.25)


def test_frechet_distance_one_dimensional_closed_form():
    # N(m1, s1²) vs N(m2, s2²): (m1 - m2)² + (s1 - s2)².
    assert frechet_distance(np.array([1.5]), np.array([[4.0]]), np.array([-0.5]), np.array([[0.25]])) \
        == pytest.approx(2.0**2 + (2.0 - 0.5) ** 2, abs=1e-9)
    assert frechet_distance(0.0, 9.0, 1.0, 1.0) == pytest.approx(1.0 + 4.0, abs=1e-9)


def test_frechet_distance_commuting_covariances_closed_form():
    rng = np.random.default_rng(8)
    q, _ = np.linalg.qr(rng.normal(size=(5, 5)))
    eig1, eig2 = np.array([0.5, 1.0, 2.0, 3.0, 4.0]), np.array([2.0, 0.1, 1.0, 3.0, 0.7])
    sigma1, sigma2 = q @ np.diag(eig1) @ q.T, q @ np.diag(eig2) @ q.T
    mu1, mu2 = rng.normal(size=5), rng.normal(size=5)
    # Same eigenvectors: sqrtm(Σ1Σ2) = Q diag(√(λ1λ2)) Qᵀ, so the trace term is Σ(√λ1 − √λ2)².
    expected = np.sum((mu1 - mu2) ** 2) + np.sum((np.sqrt(eig1) - np.sqrt(eig2)) ** 2)
    assert frechet_distance(mu1, sigma1, mu2, sigma2) == pytest.approx(expected, abs=1e-6)


def test_frechet_distance_general_covariances_match_symmetric_formula():
    rng = np.random.default_rng(9)
    m1, m2 = rng.normal(size=(6, 6)), rng.normal(size=(6, 6))
    sigma1, sigma2 = m1 @ m1.T + 0.1 * np.eye(6), m2 @ m2.T + 0.1 * np.eye(6)
    mu1, mu2 = rng.normal(size=6), rng.normal(size=6)

    def sym_sqrt(m):
        values, vectors = np.linalg.eigh(m)
        return vectors @ np.diag(np.sqrt(np.clip(values, 0, None))) @ vectors.T

    # Tr sqrtm(Σ1Σ2) equals Tr (Σ1^½ Σ2 Σ1^½)^½, which only needs symmetric eigendecompositions.
    root1 = sym_sqrt(sigma1)
    expected = (np.sum((mu1 - mu2) ** 2) + np.trace(sigma1) + np.trace(sigma2)
                - 2 * np.trace(sym_sqrt(root1 @ sigma2 @ root1)))
    assert frechet_distance(_read_only(mu1), _read_only(sigma1), _read_only(mu2), _read_only(sigma2)) \
        == pytest.approx(expected, abs=1e-6)


@pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")  # scipy warns about the singular product
def test_frechet_distance_retries_with_diagonal_offset_when_sqrtm_fails():
    # Not a covariance, but the simplest product without a square root (nilpotent): the first
    # sqrtm is infinite, the retry with 1e-6·I gives trace 2·√(ε(1+ε)).
    eps = 1e-6
    value = frechet_distance(np.zeros(2), np.array([[0.0, 1.0], [0.0, 0.0]]), np.zeros(2), np.eye(2))
    assert value == pytest.approx(2.0 - 4.0 * math.sqrt(eps * (1 + eps)), rel=1e-9)


def test_frechet_distance_rejects_bad_input():
    with pytest.raises(InputError, match="imaginary"):
        frechet_distance(np.zeros(2), np.diag([-1.0, 1.0]), np.zeros(2), np.eye(2))
    with pytest.raises(InputError, match="same length"):
        frechet_distance(np.zeros(2), np.eye(2), np.zeros(3), np.eye(3))
    with pytest.raises(InputError, match=r"sigma2 must have shape \(2, 2\)"):
        frechet_distance(np.zeros(2), np.eye(2), np.zeros(2), np.eye(3))
    with pytest.raises(InputError, match="NaN"):
        frechet_distance(np.zeros(2), np.full((2, 2), np.nan), np.zeros(2), np.eye(2))
    with pytest.raises(InputError, match="same dimension"):
        fid(np.random.default_rng(0).normal(size=(10, 3)), np.random.default_rng(1).normal(size=(10, 4)))


# --------------------------------------------------------------------------------------------
# Diversity and multimodality
# --------------------------------------------------------------------------------------------


def test_diversity_of_identical_embeddings_is_zero():
    assert diversity(np.ones((300, 8)), rng=np.random.default_rng(0)) == 0.0


def test_diversity_of_two_far_clusters():
    gap = 10.0
    embeddings = np.zeros((600, 4))
    embeddings[300:, 0] = gap
    embeddings = _read_only(embeddings)
    values = [diversity(embeddings, rng=np.random.default_rng(seed)) for seed in range(40)]
    for value in values:
        # Every pair is 0 or `gap` apart, so each value is a whole number of gap/300.
        assert value * 300 / gap == pytest.approx(round(value * 300 / gap), abs=1e-9)
    # The two index sets are independent, so a pair straddles the clusters with probability 1/2.
    # One value's straddling fraction has std ≤ √(1/4/300) ≈ 0.029; 40 values: ≈ 0.0046 (× gap).
    assert np.mean(values) == pytest.approx(gap / 2, abs=5 * gap * 0.0046)


def test_diversity_is_reproducible_and_scales_with_the_embeddings():
    x = np.random.default_rng(10).normal(size=(400, 6))
    first = diversity(x, rng=np.random.default_rng(3))
    assert diversity(x, rng=np.random.default_rng(3)) == first
    assert diversity(2.5 * x + 7.0, rng=np.random.default_rng(3)) == pytest.approx(2.5 * first, rel=1e-12)


def test_diversity_needs_enough_embeddings():
    x = np.random.default_rng(11).normal(size=(300, 2))
    assert diversity(x, rng=np.random.default_rng(0)) > 0  # exactly `times` embeddings is enough
    with pytest.raises(InputError, match="at least 300 embeddings, got 299"):
        diversity(x[:299])


def test_multimodality_of_identical_repeats_is_zero():
    per_text = np.random.default_rng(12).normal(size=(5, 1, 8))
    embeddings = np.repeat(per_text, 30, axis=1)  # different texts, identical generations
    assert multimodality(embeddings, rng=np.random.default_rng(0)) == 0.0


def test_multimodality_measures_spread_within_each_text_only():
    rng = np.random.default_rng(13)
    embeddings = rng.normal(size=(6, 30, 8))
    shifted = _read_only(embeddings + 100.0 * rng.normal(size=(6, 1, 8)))  # move each text's cloud
    assert multimodality(shifted, rng=np.random.default_rng(5)) == pytest.approx(
        multimodality(embeddings, rng=np.random.default_rng(5)), rel=1e-9)


def test_multimodality_of_two_point_repeats():
    gap = 4.0
    embeddings = np.zeros((3, 20, 2))
    embeddings[:, 10:, 1] = gap
    values = [multimodality(embeddings, rng=np.random.default_rng(seed)) for seed in range(200)]
    # Straddling probability 1/2 per pair; 10 pairs per draw, std ≤ √(1/4/10) ≈ 0.16, mean of 200 ≈ 0.011.
    assert np.mean(values) == pytest.approx(gap / 2, abs=5 * gap * 0.011)


def test_multimodality_rejects_bad_input():
    with pytest.raises(InputError, match="at least 10 generations per text, got 9"):
        multimodality(np.zeros((4, 9, 3)))
    with pytest.raises(InputError, match=r"\(texts, repeats, dims\)"):
        multimodality(np.zeros((4, 30)))


# --------------------------------------------------------------------------------------------
# Confidence interval
# --------------------------------------------------------------------------------------------


def test_confidence_interval_by_hand():
    estimate = confidence_interval([1.0, 2.0, 3.0, 4.0])
    # Population std of 1..4 is √1.25; half width 1.96·√1.25/√4.
    assert estimate.mean == 2.5
    assert estimate.half_width == pytest.approx(1.96 * math.sqrt(1.25) / 2, rel=1e-12)
    assert estimate.num_replications == 4
    assert str(estimate) == "2.500 ± 1.096"
    assert estimate.format(1) == "2.5 ± 1.1"
    assert estimate.format(0) == "2 ± 1"


def test_confidence_interval_edge_cases():
    single = confidence_interval([0.25])
    assert single == Estimate(mean=0.25, half_width=0.0, num_replications=1)
    assert str(single) == "0.250 ± 0.000"
    with_nan = confidence_interval([1.0, float("nan")])
    assert math.isnan(with_nan.mean) and math.isnan(with_nan.half_width)
    with pytest.raises(InputError, match="at least one value"):
        confidence_interval([])
    with pytest.raises(InputError, match="flat sequence"):
        confidence_interval([[1.0, 2.0]])


# --------------------------------------------------------------------------------------------
# Jerk
# --------------------------------------------------------------------------------------------


def _still(num_frames: int) -> np.ndarray:
    return np.zeros((num_frames, sk.NUM_JOINTS, 3))


def test_cubic_trajectory_has_constant_known_jerk():
    fps = 20.0
    time = np.arange(12) / fps
    scale = np.arange(1, sk.NUM_JOINTS + 1, dtype=float)  # joint j moves as (j+1)·t³ on every axis
    joints = scale[None, :, None] * (time**3)[:, None, None] * np.ones(3)
    jerk = jerk_magnitude(_read_only(joints))
    assert jerk.shape == (9,)
    # Δ³ (t³) with t = f·dt is 6·dt³ per axis; three axes, the fastest joint (scale 22) wins.
    np.testing.assert_allclose(jerk, 3 * 6 * 22 * (1 / fps) ** 3, rtol=1e-9)


def test_constant_velocity_has_no_jerk():
    rng = np.random.default_rng(14)
    start, velocity = rng.normal(size=(22, 3)), rng.normal(size=(22, 3))
    joints = start + np.arange(15)[:, None, None] * velocity
    np.testing.assert_allclose(jerk_magnitude(joints), 0.0, atol=1e-12)


def test_jerk_rejects_bad_input():
    with pytest.raises(InputError, match="at least 4 frames"):
        jerk_magnitude(_still(3))
    with pytest.raises(InputError, match=r"\(T, 22, 3\)"):
        jerk_magnitude(np.zeros((10, 21, 3)))


def _step_at(num_frames: int, frame: int, height: float) -> np.ndarray:
    """A still body whose left wrist jumps by ``height`` along x between frames frame-1 and frame."""
    joints = _still(num_frames)
    joints[frame:, sk.JOINT_INDEX["left_wrist"], 0] = height
    return joints


def test_transition_curve_centres_a_position_jump_on_the_transition_frame():
    window = 10
    curve = transition_jerk_curve([_read_only(_step_at(40, 20, 1.0))], [[20]], window=window)
    # Third differences of a unit step are +1, -2, +1, placed at frames b-1, b, b+1; b is index window//2.
    expected = np.zeros(window)
    expected[4:7] = [1.0, 2.0, 1.0]
    np.testing.assert_allclose(curve, expected, atol=1e-12)
    assert peak_jerk(curve) == 2.0


def test_transition_curve_averages_windows_and_skips_ones_that_do_not_fit():
    window = 10
    first = _step_at(40, 20, 1.0)
    second = _step_at(40, 15, 3.0)
    # A huge jump at frame 30 that only the window of transition 35 (frames 30..39) would see. That
    # window needs jerk entries up to 35 + 2 = 37 but the last is 36, so it must be skipped.
    second[30:, sk.JOINT_INDEX["right_wrist"], 2] = 50.0
    curve = transition_jerk_curve([first, second], [[20], (15, 35)], window=window)
    expected = np.zeros(window)
    expected[4:7] = (np.array([1.0, 2.0, 1.0]) + 3 * np.array([1.0, 2.0, 1.0])) / 2
    np.testing.assert_allclose(curve, expected, atol=1e-12)


def test_transition_window_limits_are_exact():
    window, num_frames = 10, 40
    # The window's first jerk entry is b - window//2 - 2 (needs >= 0); its last is b + 2 (needs <= T - 4).
    for frame in (7, 34):
        curve = transition_jerk_curve([_step_at(num_frames, frame, 1.0)], [[frame]], window=window)
        assert curve[5] == pytest.approx(2.0)
    for frame in (6, 35):
        with pytest.raises(InputError, match="no transition has a full 10-frame jerk window"):
            transition_jerk_curve([_step_at(num_frames, frame, 1.0)], [[frame]], window=window)


def test_transition_curve_rejects_bad_input():
    with pytest.raises(InputError, match="one list per motion"):
        transition_jerk_curve([_still(40), _still(40)], [[20]])
    with pytest.raises(InputError, match=r"outside 1\.\.39"):
        transition_jerk_curve([_still(40)], [[40]], window=10)
    with pytest.raises(InputError, match="integer frame indices"):
        transition_jerk_curve([_still(40)], [[20.5]], window=10)
    with pytest.raises(InputError, match="joints_list is empty"):
        transition_jerk_curve([], [], window=10)
    with pytest.raises(InputError, match=r"joints_list\[1\] needs at least 4 frames"):
        transition_jerk_curve([_still(40), _still(2)], [[20], []], window=10)


def test_peak_and_area_under_jerk_by_hand():
    curve = np.array([0.0, 1.0, 3.0, 1.0])
    assert peak_jerk(curve) == 3.0
    assert area_under_jerk(curve, reference_jerk=0.5) == pytest.approx(0.5 + 0.5 + 2.5 + 0.5)
    with pytest.raises(InputError, match="non-empty 1-D"):
        peak_jerk(np.zeros(0))
    with pytest.raises(InputError, match="reference_jerk must be finite"):
        area_under_jerk(curve, reference_jerk=float("inf"))


def test_mean_jerk_weights_every_frame_equally():
    fps = 20.0
    cubic = (np.arange(10) / fps)[:, None, None] ** 3 * np.ones((1, 22, 3))  # 7 jerk frames of 18·dt³
    linear = np.arange(14)[:, None, None] * np.ones((1, 22, 3))  # 11 jerk frames of 0
    assert mean_jerk([cubic, linear]) == pytest.approx(7 * 18 / fps**3 / 18, rel=1e-9)


# --------------------------------------------------------------------------------------------
# Foot skating
# --------------------------------------------------------------------------------------------

LEFT_FOOT, RIGHT_FOOT = sk.JOINT_INDEX["left_foot"], sk.JOINT_INDEX["right_foot"]


def _standing(num_frames: int = 21) -> np.ndarray:
    """All joints one metre up; the tests place the feet."""
    joints = np.zeros((num_frames, sk.NUM_JOINTS, 3))
    joints[..., 1] = 1.0
    return joints


def _slide(joints: np.ndarray, foot: int, speed: float, height: float, fps: float = 20.0) -> np.ndarray:
    out = joints.copy()
    out[:, foot, 0] = np.arange(joints.shape[0]) * speed / fps
    out[:, foot, 1] = height
    return out


def test_feet_sliding_on_the_floor_always_skate():
    joints = _slide(_slide(_standing(), LEFT_FOOT, 1.0, 0.01), RIGHT_FOOT, 1.0, 0.01)
    assert foot_skating_ratio(_read_only(joints)) == 1.0


def test_planted_feet_never_skate():
    joints = _standing()
    joints[:, [LEFT_FOOT, RIGHT_FOOT], 1] = 0.0
    assert foot_skating_ratio(joints) == 0.0


def test_lifted_moving_feet_have_no_contacts():
    joints = _slide(_slide(_standing(), LEFT_FOOT, 1.0, 0.3), RIGHT_FOOT, 1.0, 0.3)
    assert foot_skating_ratio(joints) == 0.0


def test_skating_ratio_counts_contact_pairs_of_each_foot():
    joints = _standing()  # 21 frames, 20 frame pairs per foot
    joints[:, LEFT_FOOT, 1] = 0.0  # planted: 20 contact pairs, no skating
    joints = _slide(joints, RIGHT_FOOT, 1.0, 0.02)
    joints[:10, RIGHT_FOOT, 1] = 0.2  # lands at frame 10: pairs (10,11)..(19,20) are contacts
    assert foot_skating_ratio(joints) == pytest.approx(10 / 30)
    # 0.4 m/s is under the 0.5 m/s threshold, 0.6 m/s over it; the threshold scales with fps.
    slow = _slide(_standing(), LEFT_FOOT, 0.4, 0.0)
    assert foot_skating_ratio(slow) == 0.0
    assert foot_skating_ratio(_slide(_standing(), LEFT_FOOT, 0.6, 0.0)) == 1.0
    assert foot_skating_ratio(slow, fps=40.0) == 1.0  # same step per frame, twice as fast


def test_foot_skating_rejects_bad_input():
    with pytest.raises(InputError, match="at least 2 frames"):
        foot_skating_ratio(_standing(1))
    with pytest.raises(InputError, match="fps must be positive"):
        foot_skating_ratio(_standing(), fps=0.0)
    with pytest.raises(InputError, match="height_threshold must be finite"):
        foot_skating_ratio(_standing(), height_threshold=float("nan"))
