"""Left/right mirror image of HumanML3D features, as a signed permutation of the 263 dims.

Mirroring the body across its sagittal plane (x -> -x in the heading frame, left and right
joints swapped) maps every feature dim to one dim of the mirrored motion, up to a sign:

* yaw velocity changes sign (a left turn becomes a right turn), the root's sideways velocity
  too; forward velocity and height are kept;
* joint positions (RIC) and velocities negate their x and swap left with right;
* a bone rotation R becomes M R M with M = diag(-1, 1, 1); of the 6-D rotation's two matrix
  columns the first becomes (x, -y, -z) and the second (-x, y, z);
* the foot contacts swap feet.

HumanML3D's heading quirks (hip order, identity frame 0) are mirror-symmetric, so the joints
recovered from mirrored features are the mirrored joints, exactly for the RIC recovery and up to
the target skeleton's own small left/right bone-length differences for the rotation one.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
import torch

from seqmotion import skeleton as sk
from seqmotion.representation import layout
from seqmotion.representation.normalization import Normalizer

ArrayT = TypeVar("ArrayT", np.ndarray, torch.Tensor)

_X_FLIP = np.array([-1.0, 1.0, 1.0])
# Sign of each 6-D component under R -> M R M: column 0 then column 1 of the matrix.
_ROT6D_FLIP = np.array([1.0, -1.0, -1.0, -1.0, 1.0, 1.0])


def _per_joint(section: slice, joints: tuple[int, ...], signs: np.ndarray) -> tuple[list[int], list[float]]:
    """Source indices and signs of a section laid out joint by joint (``joints`` in order)."""
    width = len(signs)
    position = {joint: k for k, joint in enumerate(joints)}
    index: list[int] = []
    sign: list[float] = []
    for joint in joints:
        source = position[sk.MIRROR_PERMUTATION[joint]]
        index += [section.start + source * width + c for c in range(width)]
        sign += list(signs)
    return index, sign


def _build_mirror() -> tuple[np.ndarray, np.ndarray]:
    body = tuple(range(1, sk.NUM_JOINTS))
    everyone = tuple(range(sk.NUM_JOINTS))
    index = [0, 1, 2, 3]
    sign = [-1.0, -1.0, 1.0, 1.0]  # yaw velocity, sideways velocity, forward velocity, height
    for section, joints, signs in ((layout.RIC, body, _X_FLIP), (layout.ROT6D, body, _ROT6D_FLIP),
                                   (layout.LOCAL_VEL, everyone, _X_FLIP)):
        i, s = _per_joint(section, joints, signs)
        index += i
        sign += s
    # Contacts are [L ankle, L toe, R ankle, R toe]: the mirror swaps the feet.
    index += [layout.CONTACTS.start + k for k in (2, 3, 0, 1)]
    sign += [1.0] * 4
    if sorted(index) != list(range(layout.NUM_FEATURES)):
        raise AssertionError("the mirror map must be a permutation of the feature dims")
    index_array = np.array(index)
    sign_array = np.array(sign)
    index_array.setflags(write=False)
    sign_array.setflags(write=False)
    return index_array, sign_array


MIRROR_FEATURE_INDEX, MIRROR_FEATURE_SIGN = _build_mirror()
_INDEX_TENSOR = torch.from_numpy(MIRROR_FEATURE_INDEX.copy())
_SIGN_TENSOR = torch.from_numpy(MIRROR_FEATURE_SIGN.copy())


def mirror_features(features: ArrayT) -> ArrayT:
    """The mirror image of raw (not normalised) features ``(..., 263)``; returns a new array."""
    if features.shape[-1] != layout.NUM_FEATURES:
        raise ValueError(f"features must end in {layout.NUM_FEATURES} dims, got shape {tuple(features.shape)}")
    if isinstance(features, torch.Tensor):
        index = _INDEX_TENSOR.to(features.device)
        return features[..., index] * _SIGN_TENSOR.to(features.device, features.dtype)
    return features[..., MIRROR_FEATURE_INDEX] * MIRROR_FEATURE_SIGN


def normalized_mirror(normalizer: Normalizer) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mirror in normalised feature space: ``x' = x[..., index] * scale + offset``.

    Denormalise, mirror, normalise again, folded into one gather and one affine map so a
    training step can mirror a normalised batch without a round trip.
    """
    index = MIRROR_FEATURE_INDEX
    scale = MIRROR_FEATURE_SIGN * normalizer.std[index] / normalizer.std
    offset = (MIRROR_FEATURE_SIGN * normalizer.mean[index] - normalizer.mean) / normalizer.std
    return index.copy(), scale, offset
