"""Optional Slerp post-processing at segment boundaries (the official code's ``--do_slerp``).

The official ST2M script generates every segment after the first one snippet code (4 frames)
shorter, puts 4 placeholder frames in front of it, and afterwards fills them by interpolating
between the previous segment's last frame and the new segment's first generated frame
(weights ``linspace(0, 1, 4 + 2)`` without the end points; TEACH's ``slerp_ws`` idea). Total
lengths are unchanged; the codes handed to the next segment are the shortened segment's.

The official code interpolates every one of the 263 normalised dims linearly. We do the same
for everything that is a position, a height, a velocity or a contact label, but the 21 local
joint rotations (6-D) are interpolated as rotations: both end frames are turned into
quaternions and slerped, as TEACH does for its SMPL rotations. Linear blending of 6-D vectors
is not a rotation between the two poses (it only becomes one after Gram-Schmidt, along a
different path). Velocities are interpolated, not positions, so the root trajectory integrated
from them stays continuous; the joint positions (RIC) are blended linearly like translations.
``linear=True`` is the official choice, every dim linear (``evaluate --protocol official``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from seqmotion.errors import InputError
from seqmotion.fileio import check_features
from seqmotion.representation import layout
from seqmotion.rotations import cont6d_to_quat, qslerp, quat_to_cont6d

SLERP_WINDOW = 4  # frames: one snippet code, as the official code


def interpolation_weights(window: int = SLERP_WINDOW) -> np.ndarray:
    """Weights of the ``window`` filled frames: ``linspace(0, 1, window + 2)`` without the end points."""
    return np.linspace(0.0, 1.0, window + 2)[1:-1]


def fill_gap(before: np.ndarray, after: np.ndarray, window: int = SLERP_WINDOW, linear: bool = False) -> np.ndarray:
    """The ``window`` frames (window, 263) between feature frames ``before`` and ``after`` (263,).

    Rotations are slerped (shortest path), everything else is interpolated linearly; with
    ``linear`` every dim is, as the official code does.
    """
    before = np.asarray(before, dtype=np.float64)
    after = np.asarray(after, dtype=np.float64)
    if before.shape != (layout.NUM_FEATURES,) or after.shape != (layout.NUM_FEATURES,):
        raise InputError(f"gap end frames must have shape (263,), got {before.shape} and {after.shape}")
    if window < 1:
        raise InputError(f"the slerp window must be at least one frame, got {window}")
    weights = interpolation_weights(window)
    frames = (1.0 - weights)[:, None] * before + weights[:, None] * after
    if linear:
        return frames
    rotations_before = cont6d_to_quat(before[layout.ROT6D].reshape(-1, 6))  # (21, 4)
    rotations_after = cont6d_to_quat(after[layout.ROT6D].reshape(-1, 6))
    slerped = qslerp(rotations_before[None], rotations_after[None], np.broadcast_to(weights[:, None], (window, 21)))
    frames[:, layout.ROT6D] = quat_to_cont6d(slerped).reshape(window, -1)
    return frames


def fill_gaps(features: np.ndarray, gap_starts: Sequence[int], window: int = SLERP_WINDOW,
              linear: bool = False) -> np.ndarray:
    """A copy of ``features`` (T, 263) with frames ``[g, g + window)`` filled for every ``g`` in ``gap_starts``.

    Each gap is filled from frame ``g - 1`` (the previous segment's last frame) and frame
    ``g + window`` (the next segment's first generated frame); no other frame changes.
    Features must be de-normalised, so that the 6-D rotations are real rotations.
    """
    out = check_features(features, min_frames=1)
    previous_end = 0
    for start in gap_starts:
        if start < 1 or start + window >= len(out):
            raise InputError(
                f"a slerp gap at frame {start} needs frames {start - 1} and {start + window}; "
                f"the motion has {len(out)} frames"
            )
        if start < previous_end:
            raise InputError("slerp gaps must be in increasing order and must not overlap")
        out[start:start + window] = fill_gap(out[start - 1], out[start + window], window, linear)
        previous_end = start + window
    return out
