"""Compact JSON of joint positions for the web viewer.

Layout (``format`` "seqmotion-joints", ``version`` 1)::

    {"format": "seqmotion-joints", "version": 1, "fps": 20,
     "joint_names": [...22 smplx names...], "parents": [-1, 0, ...],
     "frames": [[x, y, z, x, y, z, ...] per frame],   # 22 joints flattened, metres
     "segments": [{"text": ..., "start": ..., "end": ...}]}  # frames, end exclusive

Coordinates are rounded to 0.1 mm, which keeps the file small and is far below what a viewer
can show.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from seqmotion import skeleton
from seqmotion.export.bvh import check_fps
from seqmotion.fileio import atomic_write, check_joints, check_output_location
from seqmotion.timeline import SegmentSpan, check_spans

FORMAT_NAME = "seqmotion-joints"
FORMAT_VERSION = 1
COORDINATE_DECIMALS = 4  # metres -> 0.1 mm


def web_json_document(
    joints: np.ndarray, fps: float = skeleton.FPS, spans: Sequence[SegmentSpan] | None = None
) -> dict[str, Any]:
    """The viewer document for joints (T, 22, 3) in metres, as plain Python objects."""
    joints = check_joints(joints, min_frames=1)
    spans = check_spans(spans or (), len(joints))
    # Adding 0.0 turns -0.0 into 0.0 so it prints as "0.0".
    rounded = np.round(joints.reshape(len(joints), -1), COORDINATE_DECIMALS) + 0.0
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "fps": check_fps(fps),
        "joint_names": list(skeleton.JOINT_NAMES),
        "parents": list(skeleton.PARENTS),
        "frames": rounded.tolist(),
        "segments": [{"text": span.text, "start": span.start, "end": span.end} for span in spans],
    }


def save_web_json(
    joints: np.ndarray,
    path: str | os.PathLike[str],
    fps: float = skeleton.FPS,
    spans: Sequence[SegmentSpan] | None = None,
) -> None:
    """Write the viewer JSON for joints (T, 22, 3) in metres to ``path`` atomically.

    ``spans`` name the text playing over each frame range; they must be ordered and lie inside
    the motion. Invalid input raises :class:`~seqmotion.errors.InputError` and writes nothing.
    """
    check_output_location(path, "file")
    content = json.dumps(web_json_document(joints, fps=fps, spans=spans), separators=(",", ":"), ensure_ascii=False)
    with atomic_write(path) as handle:
        handle.write(content)
