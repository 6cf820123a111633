"""Feature mean/std: computing them as HumanML3D does, loading them, and T2M's weighting."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import torch

from seqmotion.errors import DataFormatError, InputError
from seqmotion.fileio import load_npy
from seqmotion.representation import layout

log = logging.getLogger(__name__)

# Std values below this are floored: a constant feature would otherwise divide by zero.
MIN_STD = 1e-6


def compute_mean_std(feature_arrays: Iterable[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and group-averaged std over every frame of every array (HumanML3D's recipe).

    The std of each feature group (root yaw velocity, root linear velocity, root height,
    RIC, rotations, local velocities, contacts) is replaced by the group's mean std, so the
    dimensions of one group keep their relative scale. Std is floored at ``MIN_STD``.
    """
    total = np.zeros(layout.NUM_FEATURES)
    total_sq = np.zeros(layout.NUM_FEATURES)
    count = 0
    for array in feature_arrays:
        a = np.asarray(array, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != layout.NUM_FEATURES:
            raise InputError(f"feature arrays must be (T, 263), got {a.shape}")
        total += a.sum(0)
        total_sq += (a * a).sum(0)
        count += len(a)
    if count < 2:
        raise InputError("need at least two frames to compute a std")
    mean = total / count
    var = np.maximum(total_sq / count - mean * mean, 0.0)
    std = np.sqrt(var)
    grouped = std.copy()
    for group in layout.STD_GROUPS:
        grouped[group] = std[group].mean()
    if np.any(grouped < MIN_STD):
        log.warning("some feature groups are constant; flooring their std at %g", MIN_STD)
        grouped = np.maximum(grouped, MIN_STD)
    return mean, grouped


def feature_weighted_std(
    std: np.ndarray, feat_bias: float = 5.0, reproduce_double_division: bool = False
) -> np.ndarray:
    """T2M's feature weighting: root and contact std divided by ``feat_bias`` (a new array).

    Dividing the std up-weights those groups in a loss on normalised features. T2M divides
    the shared std array in place once per dataset it builds, so its training (and its
    evaluator's ``meta/std.npy``) ended up divided twice (÷25).
    ``reproduce_double_division=True`` gives that ÷feat_bias² array, e.g. to match
    ``t2m_std.npy`` for the official evaluator.
    """
    factor = feat_bias**2 if reproduce_double_division else feat_bias
    out = np.array(std, dtype=np.float64, copy=True)
    out[layout.ROOT] /= factor
    out[layout.CONTACTS] /= factor
    return out


@dataclasses.dataclass(frozen=True)
class Normalizer:
    """Z-normalisation of features with a fixed mean and std (263,)."""

    mean: np.ndarray
    std: np.ndarray

    def __post_init__(self) -> None:
        for name in ("mean", "std"):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.shape != (layout.NUM_FEATURES,):
                raise InputError(f"{name} must have shape (263,), got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise InputError(f"{name} contains NaN or infinite values")
            value = value.copy()
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if np.any(self.std <= 0):
            raise InputError("std must be strictly positive in every dimension")

    @classmethod
    def from_files(cls, mean_path: str | Path, std_path: str | Path) -> Normalizer:
        try:
            return cls(load_npy(mean_path), load_npy(std_path))
        except InputError as exc:
            raise DataFormatError(f"bad mean/std files {mean_path}, {std_path}: {exc}") from exc

    def normalize(self, features: np.ndarray) -> np.ndarray:
        return (np.asarray(features) - self.mean) / self.std

    def denormalize(self, features: np.ndarray) -> np.ndarray:
        return np.asarray(features) * self.std + self.mean

    def normalize_torch(self, features: torch.Tensor) -> torch.Tensor:
        mean, std = self._tensors(features)
        return (features - mean) / std

    def denormalize_torch(self, features: torch.Tensor) -> torch.Tensor:
        mean, std = self._tensors(features)
        return features * std + mean

    def _tensors(self, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        # np.array(...) copies: torch refuses to wrap the read-only arrays without warning.
        return (torch.tensor(np.array(self.mean), dtype=like.dtype, device=like.device),
                torch.tensor(np.array(self.std), dtype=like.dtype, device=like.device))
