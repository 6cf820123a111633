"""Web-viewer JSON export: layout, rounding, round trip and input checks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from seqmotion import skeleton
from seqmotion.errors import InputError
from seqmotion.export import save_web_json
from seqmotion.timeline import SegmentSpan

GOLDEN_JOINTS = Path("/work/shared/reference/humanml3d/012314_new_joints.npy")


@pytest.fixture(scope="module")
def golden_joints() -> np.ndarray:
    return np.load(GOLDEN_JOINTS)


def test_round_trip_within_rounding(tmp_path: Path, golden_joints: np.ndarray) -> None:
    spans = [SegmentSpan("a person walks forward", 0, 100), SegmentSpan("then sits down", 100, 170)]
    path = tmp_path / "motion.json"
    save_web_json(golden_joints, path, fps=20, spans=spans)
    document = json.loads(path.read_text(encoding="utf-8"))

    assert document["format"] == "seqmotion-joints"
    assert document["version"] == 1
    assert document["fps"] == 20
    assert document["joint_names"] == list(skeleton.JOINT_NAMES)
    assert document["parents"] == list(skeleton.PARENTS)
    assert document["segments"] == [
        {"text": "a person walks forward", "start": 0, "end": 100},
        {"text": "then sits down", "start": 100, "end": 170},
    ]
    frames = np.array(document["frames"])
    assert frames.shape == (170, 66)
    # Rounded to 0.1 mm: within half a step of the input, and on the 0.1 mm grid.
    np.testing.assert_allclose(frames.reshape(170, 22, 3), golden_joints, atol=0.5e-4 + 1e-7, rtol=0)
    np.testing.assert_allclose(frames * 1e4, np.round(frames * 1e4), atol=1e-6)


def test_file_is_compact(tmp_path: Path, golden_joints: np.ndarray) -> None:
    path = tmp_path / "compact.json"
    save_web_json(golden_joints, path)
    text = path.read_text(encoding="utf-8")
    assert text.startswith('{"format":"seqmotion-joints","version":1,')
    assert ", " not in text and ": " not in text
    # At most 7 characters per coordinate ("-0.1234") plus a separator.
    assert len(text) < golden_joints.size * 8 + 1000
    assert json.loads(text)["segments"] == []


def test_unicode_captions_survive(tmp_path: Path, golden_joints: np.ndarray) -> None:
    path = tmp_path / "unicode.json"
    save_web_json(golden_joints[:10], path, spans=[SegmentSpan("salue de la main — «bonjour»", 2, 9)])
    assert json.loads(path.read_text(encoding="utf-8"))["segments"][0]["text"] == "salue de la main — «bonjour»"


@pytest.mark.parametrize(
    ("joints", "options"),
    [
        (np.zeros((5, 21, 3)), {}),
        (np.zeros((0, 22, 3)), {}),
        (np.full((5, 22, 3), np.nan), {}),
        (np.zeros((5, 22, 3)), {"fps": -1}),
        (np.zeros((5, 22, 3)), {"spans": [SegmentSpan("too long", 0, 6)]}),
        (np.zeros((5, 22, 3)), {"spans": [SegmentSpan("b", 2, 4), SegmentSpan("a", 0, 3)]}),
    ],
    ids=["21-joints", "no-frames", "nan", "fps", "span-past-end", "spans-overlap"],
)
def test_bad_input_raises_input_error_and_writes_nothing(tmp_path: Path, joints: np.ndarray, options: dict) -> None:
    path = tmp_path / "out" / "bad.json"
    with pytest.raises(InputError):
        save_web_json(joints, path, **options)
    assert not path.exists()
    assert not path.parent.exists() or not any(path.parent.iterdir())
