"""Numbers that compare generated motions with real ones: T2M's text-motion metrics, jerk and foot skating.

* **Text-motion metrics** (T2M's ``utils/metrics.py``) work on embeddings from the
  T2M evaluator: R-precision and matching score (MM-Dist) on batches of 32, FID, Diversity,
  MultiModality, and the 95% confidence interval over replications.
* **Transition jerk** (FlowMDM's definitions): the per-frame jerk curve, its average on
  a window centred on each text boundary, Peak Jerk and Area Under Jerk.
* **Foot skating ratio**: how often a foot that touches the floor slides.

Everything here is plain numpy / scipy on arrays the caller owns; inputs are never modified.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from scipy import linalg

from seqmotion import skeleton as sk
from seqmotion.errors import InputError
from seqmotion.fileio import check_joints

# Frames a third finite difference needs.
JERK_SPAN = 4
# The jerk value computed from frames t..t+3 is reported at frame t + JERK_FRAME_OFFSET, so a
# position jump between frames b-1 and b gives a jerk curve peaked at b, symmetric about it.
JERK_FRAME_OFFSET = 2


# --------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------


def _check_matrix(values: np.ndarray, name: str, min_rows: int = 1) -> np.ndarray:
    """A finite (N, D) float64 copy of ``values``."""
    arr = np.asarray(values)
    if arr.ndim != 2:
        raise InputError(f"{name} must be a 2-D array (samples, dims), got shape {tuple(arr.shape)}")
    if arr.shape[1] == 0:
        raise InputError(f"{name} has zero embedding dimensions")
    if arr.shape[0] < min_rows:
        raise InputError(f"{name} needs at least {min_rows} rows, got {arr.shape[0]}")
    return _finite_float(arr, name)


def _finite_float(arr: np.ndarray, name: str) -> np.ndarray:
    if not np.issubdtype(arr.dtype, np.number):
        raise InputError(f"{name} must be numeric, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise InputError(f"{name} must be real, got dtype {arr.dtype}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or infinite values")
    return arr.astype(np.float64)


def _check_positive_int(value: int, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise InputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _check_finite_number(value: float, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise InputError(f"{name} must be finite, got {value!r}")
    return number


def _check_positive(value: float, name: str) -> float:
    number = _check_finite_number(value, name)
    if number <= 0:
        raise InputError(f"{name} must be positive, got {value!r}")
    return number


def _check_curve(curve: np.ndarray) -> np.ndarray:
    arr = np.asarray(curve)
    if arr.ndim != 1 or arr.shape[0] == 0:
        raise InputError(f"the jerk curve must be a non-empty 1-D array, got shape {tuple(arr.shape)}")
    return _finite_float(arr, "the jerk curve")


# --------------------------------------------------------------------------------------------
# Text-motion metrics (T2M evaluator embeddings)
# --------------------------------------------------------------------------------------------


def euclidean_distance_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise Euclidean distances between the rows of ``a`` (N, D) and ``b`` (M, D) -> (N, M).

    Uses T2M's expansion √(a² + b² − 2ab), which is what the published numbers were computed with.
    """
    a = _check_matrix(a, "a")
    b = _check_matrix(b, "b")
    if a.shape[1] != b.shape[1]:
        raise InputError(f"a and b must have the same number of columns, got {a.shape[1]} and {b.shape[1]}")
    squared = (a * a).sum(axis=1)[:, None] + (b * b).sum(axis=1)[None, :] - 2.0 * (a @ b.T)
    # T2M does not clamp: rounding can make the square of a (near) zero distance slightly
    # negative, and its sqrt NaN. Clamping changes nothing else.
    return np.sqrt(np.maximum(squared, 0.0))


@dataclasses.dataclass(frozen=True)
class MatchingResult:
    """R-precision and matching score of one set of text/motion embedding pairs.

    ``top_k[k-1]`` is the fraction of texts whose own motion is among their k nearest motions in
    the batch (cumulative, so non-decreasing); ``matching_score`` is MM-Dist, the mean distance
    from a text to its own motion; ``num_samples`` is how many pairs were counted.
    """

    top_k: tuple[float, ...]
    matching_score: float
    num_samples: int


def r_precision(text_embeddings: np.ndarray, motion_embeddings: np.ndarray, batch_size: int = 32,
                top_k: int = 3) -> MatchingResult:
    """T2M's R-precision ("1 ground truth + batch_size-1 distractors") and matching score.

    Row i of both arrays is a matching pair. The pairs are split in the given order into
    consecutive batches of ``batch_size``; the last incomplete batch is dropped, as the official
    loader does with ``drop_last=True`` (shuffle beforehand if the order is meaningful). In each
    batch the text-by-motion distance matrix is ranked per text row; a text scores a hit at k if
    its own motion is among its k nearest. Ties keep the lower column first (stable argsort).
    """
    batch_size = _check_positive_int(batch_size, "batch_size")
    top_k = _check_positive_int(top_k, "top_k")
    texts = _check_matrix(text_embeddings, "text_embeddings")
    motions = _check_matrix(motion_embeddings, "motion_embeddings")
    if texts.shape != motions.shape:
        raise InputError(f"text_embeddings and motion_embeddings must have the same shape, got "
                         f"{tuple(texts.shape)} and {tuple(motions.shape)}")
    num_pairs = texts.shape[0]
    if num_pairs < batch_size:
        raise InputError(f"need at least {batch_size} test samples for R-precision in batches of {batch_size}, "
                         f"got {num_pairs}")
    if top_k > batch_size:
        raise InputError(f"top_k ({top_k}) cannot exceed batch_size ({batch_size})")

    num_batches = num_pairs // batch_size
    num_samples = num_batches * batch_size
    dims = texts.shape[1]
    text_batches = texts[:num_samples].reshape(num_batches, batch_size, dims)
    motion_batches = motions[:num_samples].reshape(num_batches, batch_size, dims)
    squared = ((text_batches**2).sum(-1)[:, :, None] + (motion_batches**2).sum(-1)[:, None, :]
               - 2.0 * np.einsum("bid,bjd->bij", text_batches, motion_batches))
    distances = np.sqrt(np.maximum(squared, 0.0))  # same clamp as euclidean_distance_matrix

    order = np.argsort(distances, axis=-1, kind="stable")
    own_column = np.arange(batch_size)[None, :, None]
    rank_of_own_motion = np.argmax(order == own_column, axis=-1)  # (batches, batch_size)
    hits = rank_of_own_motion[..., None] < np.arange(1, top_k + 1)
    top_k_fractions = hits.reshape(num_samples, top_k).mean(axis=0)
    matching_score = np.diagonal(distances, axis1=1, axis2=2).mean()
    return MatchingResult(top_k=tuple(float(v) for v in top_k_fractions), matching_score=float(matching_score),
                          num_samples=num_samples)


def activation_statistics(embeddings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean (D,) and unbiased covariance (D, D) of (N, D) embeddings, as FID uses them."""
    values = _check_matrix(embeddings, "embeddings", min_rows=2)
    return values.mean(axis=0), np.atleast_2d(np.cov(values, rowvar=False))


def frechet_distance(mu1: np.ndarray, sigma1: np.ndarray, mu2: np.ndarray, sigma2: np.ndarray) -> float:
    """Fréchet distance between N(mu1, sigma1) and N(mu2, sigma2).

    ‖mu1 − mu2‖² + Tr(sigma1 + sigma2 − 2·sqrtm(sigma1·sigma2)), following the official recipe:
    if sqrtm is not finite (nearly singular product) retry with 1e-6·I added to both covariances,
    and drop an imaginary part left by rounding when it is within 1e-3 on the diagonal (the only
    part the trace sees); a larger one means the matrices are not covariances.
    """
    mu1 = _finite_float(np.atleast_1d(np.asarray(mu1)), "mu1")
    mu2 = _finite_float(np.atleast_1d(np.asarray(mu2)), "mu2")
    sigma1 = _finite_float(np.atleast_2d(np.asarray(sigma1)), "sigma1")
    sigma2 = _finite_float(np.atleast_2d(np.asarray(sigma2)), "sigma2")
    if mu1.ndim != 1 or mu1.shape != mu2.shape:
        raise InputError(f"mu1 and mu2 must be vectors of the same length, got {tuple(mu1.shape)} and "
                         f"{tuple(mu2.shape)}")
    dims = mu1.shape[0]
    for name, sigma in (("sigma1", sigma1), ("sigma2", sigma2)):
        if sigma.shape != (dims, dims):
            raise InputError(f"{name} must have shape ({dims}, {dims}) to match the means, got {tuple(sigma.shape)}")

    covmean = linalg.sqrtm(sigma1 @ sigma2)
    if not np.all(np.isfinite(covmean)):
        offset = np.eye(dims) * 1e-6
        covmean = linalg.sqrtm((sigma1 + offset) @ (sigma2 + offset))
        if not np.all(np.isfinite(covmean)):
            raise InputError("the covariance product has no finite square root, even with 1e-6 added to the "
                             "diagonal; check that sigma1 and sigma2 are covariance matrices")
    if np.iscomplexobj(covmean):
        largest_imaginary = float(np.max(np.abs(np.diagonal(covmean).imag)))
        if largest_imaginary > 1e-3:
            raise InputError(f"sqrtm(sigma1·sigma2) has an imaginary part of {largest_imaginary:.3g}; sigma1 and "
                             "sigma2 must be symmetric positive semi-definite covariance matrices")
        covmean = covmean.real

    diff = mu1 - mu2
    return float(diff @ diff + np.trace(sigma1) + np.trace(sigma2) - 2.0 * np.trace(covmean))


def fid(embeddings_a: np.ndarray, embeddings_b: np.ndarray) -> float:
    """Fréchet distance between Gaussians fitted to two (N, D) embedding sets (FID)."""
    mu_a, sigma_a = activation_statistics(embeddings_a)
    mu_b, sigma_b = activation_statistics(embeddings_b)
    if mu_a.shape != mu_b.shape:
        raise InputError(f"the two embedding sets must have the same dimension, got {mu_a.shape[0]} and "
                         f"{mu_b.shape[0]}")
    return frechet_distance(mu_a, sigma_a, mu_b, sigma_b)


def _default_rng(rng: np.random.Generator | None) -> np.random.Generator:
    if rng is None:
        return np.random.default_rng()
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng must be a numpy.random.Generator or None, got {type(rng).__name__}")
    return rng


def diversity(embeddings: np.ndarray, times: int = 300, rng: np.random.Generator | None = None) -> float:
    """Mean distance between ``times`` random pairs of (N, D) embeddings (T2M's Diversity).

    Two index sets of size ``times`` are drawn independently, each without replacement, and
    paired up in order. Pass ``rng`` for a reproducible value (unseeded otherwise).
    """
    times = _check_positive_int(times, "times")
    values = _check_matrix(embeddings, "embeddings")
    if values.shape[0] < times:
        raise InputError(f"diversity with {times} pairs needs at least {times} embeddings, got {values.shape[0]}")
    rng = _default_rng(rng)
    first = rng.choice(values.shape[0], size=times, replace=False)
    second = rng.choice(values.shape[0], size=times, replace=False)
    return float(np.linalg.norm(values[first] - values[second], axis=1).mean())


def multimodality(embeddings: np.ndarray, times: int = 10, rng: np.random.Generator | None = None) -> float:
    """Mean distance between generations of the same text (T2M's MultiModality).

    ``embeddings`` is (texts, repeats, D). Two index sets of size ``times`` are drawn
    independently from the repeats, each without replacement, and the same pairs are used for
    every text; the result averages over texts × pairs.
    """
    times = _check_positive_int(times, "times")
    arr = np.asarray(embeddings)
    if arr.ndim != 3 or 0 in arr.shape:
        raise InputError(f"embeddings must have shape (texts, repeats, dims) with no empty axis, got "
                         f"{tuple(arr.shape)}")
    values = _finite_float(arr, "embeddings")
    repeats = values.shape[1]
    if repeats < times:
        raise InputError(f"multimodality with {times} pairs needs at least {times} generations per text, "
                         f"got {repeats}")
    rng = _default_rng(rng)
    first = rng.choice(repeats, size=times, replace=False)
    second = rng.choice(repeats, size=times, replace=False)
    return float(np.linalg.norm(values[:, first] - values[:, second], axis=-1).mean())


@dataclasses.dataclass(frozen=True)
class Estimate:
    """A metric averaged over replications, with the half width of its 95% confidence interval."""

    mean: float
    half_width: float
    num_replications: int

    def format(self, digits: int = 3) -> str:
        """``"mean ± half_width"`` with ``digits`` decimals, e.g. ``"0.511 ± 0.003"``."""
        if isinstance(digits, bool) or not isinstance(digits, int) or digits < 0:
            raise InputError(f"digits must be a non-negative integer, got {digits!r}")
        return f"{self.mean:.{digits}f} ± {self.half_width:.{digits}f}"

    def __str__(self) -> str:
        return self.format()


def confidence_interval(values: Sequence[float]) -> Estimate:
    """Mean of per-replication values and the official 95% half width 1.96·std/√n.

    The std is numpy's default population std (ddof=0), as in T2M's ``final_evaluations.py``;
    a single value gives a half width of 0. NaN values are not dropped: they propagate into the
    estimate, so a failed replication stays visible.
    """
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"values must be a flat sequence of numbers, got {values!r}") from None
    if arr.ndim != 1:
        raise InputError(f"values must be a flat sequence of numbers, got shape {tuple(arr.shape)}")
    if arr.shape[0] == 0:
        raise InputError("confidence_interval needs at least one value")
    count = arr.shape[0]
    half_width = 1.96 * np.std(arr) / math.sqrt(count)
    return Estimate(mean=float(np.mean(arr)), half_width=float(half_width), num_replications=count)


# --------------------------------------------------------------------------------------------
# Jerk (FlowMDM's transition metrics)
# --------------------------------------------------------------------------------------------


def jerk_magnitude(joints: np.ndarray) -> np.ndarray:
    """Per-frame jerk of a (T, 22, 3) motion -> (T-3,), FlowMDM's definition.

    The third finite difference of every joint's position, in raw per-frame units (metres per
    frame³, not scaled by fps³) so the values are comparable with FlowMDM's GT_jerk constants;
    per frame, |jerk| summed over x, y, z, then the maximum over joints. Entry t uses frames
    t..t+3.
    """
    return _jerk_magnitude(joints, "joints")


def _jerk_magnitude(joints: np.ndarray, name: str) -> np.ndarray:
    positions = check_joints(joints, name=name, min_frames=JERK_SPAN)
    jerk = np.diff(positions, n=3, axis=0)
    return np.abs(jerk).sum(axis=-1).max(axis=-1)


def _check_joints_list(joints_list: Sequence[np.ndarray]) -> list[np.ndarray]:
    if isinstance(joints_list, np.ndarray) and joints_list.ndim == 3:
        raise InputError("joints_list must be a sequence of (T, 22, 3) motions; wrap a single motion in a list")
    if len(joints_list) == 0:
        raise InputError("joints_list is empty; give at least one motion")
    return list(joints_list)


def transition_jerk_curve(joints_list: Sequence[np.ndarray], transitions: Sequence[Sequence[int]],
                          window: int = 30) -> np.ndarray:
    """Jerk curve averaged over windows centred on text transitions -> (window,).

    ``transitions[i]`` lists motion i's transition frames b (the first frame of the next text,
    as :func:`seqmotion.timeline.transition_frames` gives). Position k of the curve is frame
    b − window//2 + k, so the transition frame itself is at index window//2. The jerk value of
    frames t..t+3 is placed at frame t+2: a position jump between frames b−1 and b then peaks
    exactly at b. Transitions whose window needs jerk values beyond the motion's ends are
    skipped; the rest are averaged with equal weight. FlowMDM's windows are 60 frames on
    HumanML3D and 30 on Babel.
    """
    window = _check_positive_int(window, "window")
    motions = _check_joints_list(joints_list)
    if len(transitions) != len(motions):
        raise InputError(f"transitions must have one list per motion: got {len(transitions)} lists for "
                         f"{len(motions)} motions")
    offsets = np.arange(window) - window // 2 - JERK_FRAME_OFFSET
    windows = []
    for index, (joints, frames) in enumerate(zip(motions, transitions, strict=True)):
        jerk = _jerk_magnitude(joints, f"joints_list[{index}]")
        num_frames = jerk.shape[0] + JERK_SPAN - 1
        boundaries = np.asarray(frames)
        if boundaries.size == 0:
            continue
        if boundaries.ndim != 1 or not np.issubdtype(boundaries.dtype, np.integer):
            raise InputError(f"transitions[{index}] must be a flat list of integer frame indices, got {frames!r}")
        outside = boundaries[(boundaries < 1) | (boundaries >= num_frames)]
        if outside.size:
            raise InputError(f"transitions[{index}] has frame {int(outside[0])} outside 1..{num_frames - 1} "
                             f"of its {num_frames}-frame motion")
        jerk_indices = boundaries[:, None] + offsets[None, :]
        fits = (jerk_indices[:, 0] >= 0) & (jerk_indices[:, -1] < jerk.shape[0])
        windows.append(jerk[jerk_indices[fits]])
    curves = np.concatenate(windows, axis=0) if windows else np.zeros((0, window))
    if curves.shape[0] == 0:
        raise InputError(f"no transition has a full {window}-frame jerk window inside its motion; use a smaller "
                         "window or longer segments")
    return curves.mean(axis=0)


def peak_jerk(curve: np.ndarray) -> float:
    """Peak Jerk (PJ): the maximum of a transition jerk curve (closer to the real motions' is better)."""
    return float(_check_curve(curve).max())


def area_under_jerk(curve: np.ndarray, reference_jerk: float) -> float:
    """Area Under Jerk (AUJ): Σ |curve − reference_jerk| over the window (lower is better).

    ``reference_jerk`` is the real data's typical jerk level, see :func:`mean_jerk`.
    """
    reference_jerk = _check_finite_number(reference_jerk, "reference_jerk")
    return float(np.abs(_check_curve(curve) - reference_jerk).sum())


def mean_jerk(joints_list: Sequence[np.ndarray]) -> float:
    """Mean per-frame jerk over all frames of all motions: the reference level ("GT_jerk") for AUJ.

    FlowMDM hard-codes this level per dataset (0.033031363 for HumanML3D); computing it from the
    real motions being compared keeps AUJ meaningful on other data.
    """
    motions = _check_joints_list(joints_list)
    curves = [_jerk_magnitude(joints, f"joints_list[{index}]") for index, joints in enumerate(motions)]
    return float(np.concatenate(curves).mean())


# --------------------------------------------------------------------------------------------
# Foot skating
# --------------------------------------------------------------------------------------------

FOOT_JOINTS = (sk.JOINT_INDEX["left_foot"], sk.JOINT_INDEX["right_foot"])


def foot_skating_ratio(joints: np.ndarray, fps: float = 20.0, height_threshold: float = 0.05,
                       speed_threshold: float = 0.5) -> float:
    """Fraction of floor contacts in which the foot slides, for a (T, 22, 3) motion (Y up, metres).

    For each pair of consecutive frames and each foot joint (SMPL ``left_foot`` and
    ``right_foot``, the toes), the foot is in contact when its height (Y, measured from the
    floor at y = 0 as in HumanML3D's joints) is below ``height_threshold`` in both frames, and
    skates when it is in contact and its horizontal (x, z) speed exceeds ``speed_threshold``.
    The ratio is skating pairs / contact pairs, 0.0 if the feet never touch the floor. The
    defaults are the thresholds of GMD / OmniControl's foot skating ratio: 5 cm and 0.5 m/s,
    i.e. 2.5 cm per frame at 20 fps. Some papers divide by all frames instead of contact
    frames, so compare only numbers computed with the same definition.
    """
    fps = _check_positive(fps, "fps")
    height_threshold = _check_positive(height_threshold, "height_threshold")
    speed_threshold = _check_positive(speed_threshold, "speed_threshold")
    feet = check_joints(joints, min_frames=2)[:, FOOT_JOINTS]  # (T, 2, 3)
    low = feet[:, :, 1] < height_threshold
    contact = low[:-1] & low[1:]
    horizontal_step = np.diff(feet[:, :, [0, 2]], axis=0)
    speed = np.linalg.norm(horizontal_step, axis=-1) * fps
    num_contacts = int(contact.sum())
    if num_contacts == 0:
        return 0.0
    return float((contact & (speed > speed_threshold)).sum() / num_contacts)
