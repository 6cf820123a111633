"""From generated features to output joints: batched recovery and the model's one rigid skeleton."""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
import torch

from seqmotion.errors import InputError
from seqmotion.export.ik import fit_rest_offsets, tpose_offsets
from seqmotion.representation import Normalizer, features_to_joints, features_to_joints_torch

log = logging.getLogger(__name__)

def rest_offsets_of(normalizer: Normalizer) -> np.ndarray:
    """Rest offsets (22, 3) of the skeleton fitted to the dataset's mean pose (the normaliser's mean)."""
    mean_pose = features_to_joints(np.asarray(normalizer.mean, dtype=np.float64)[None], method="ric")
    try:
        return fit_rest_offsets(mean_pose)
    except InputError:
        # A mean pose with coincident joints (a normaliser that is not a dataset's statistics)
        # has no branch geometry to fit: use the T-pose's.
        log.debug("the normaliser's mean pose is degenerate; projecting onto the T-pose skeleton")
        return tpose_offsets()


def recover_joints(features: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Joints (T_b, 22, 3) float32 of each whole motion (T_b, 263), recovered with ``ric`` in batches.

    ``features_to_joints_torch`` in float64 is the numpy recovery's maths, batched (one numpy call
    per sample costs more than the generation itself for small models at large batch). Motions
    are zero-padded to the longest, which changes nothing before each one's end because the root
    integration only looks back; groups keep the padded block near ``_RECOVERY_BLOCK`` values.
    """
    longest = max(len(f) for f in features)
    group = max(1, _RECOVERY_BLOCK // (longest * features[0].shape[-1]))
    joints: list[np.ndarray] = []
    for first in range(0, len(features), group):
        members = features[first:first + group]
        padded = np.zeros((len(members), longest, members[0].shape[-1]))
        for b, f in enumerate(members):
            padded[b, : len(f)] = f
        recovered = features_to_joints_torch(torch.from_numpy(padded), method="ric").numpy().astype(np.float32)
        joints += [recovered[b, : len(f)] for b, f in enumerate(members)]
    return joints

_RECOVERY_BLOCK = 2**25  # float64 values (256 MB) per batched joint recovery
