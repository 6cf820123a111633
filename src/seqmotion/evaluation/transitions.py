"""Transition fluency: how far apart the frames on either side of a text boundary are."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from seqmotion.representation import Normalizer


def transition_fluency(features: np.ndarray, boundaries: Sequence[int], normalizer: Normalizer) -> list[float]:
    """Per-boundary fluency of one motion (the paper's Eq. 7, the official code's definition).

    For each boundary b (first frame of a segment after the first), the mean over the 263
    normalised dimensions of |x[b-1] - x[b]|. Lower is smoother; compare with real motions
    normalised the same way.
    """
    z = normalizer.normalize(features)
    return [float(np.abs(z[b - 1] - z[b]).mean()) for b in boundaries[1:]]
