"""The README's main job: the demo script with the shipped default model, offline."""

from __future__ import annotations

import numpy as np
import pytest

from seqmotion.cli import main
from seqmotion.cli.demo import DEMO_SCRIPT
from seqmotion.modelio.pretrained import default_model_dir, resolve_model_dir


def test_shipped_default_model_is_complete():
    folder = resolve_model_dir("default")
    assert folder == default_model_dir()
    # No refined decoder: with the shipped generator the stage cost FID and label following
    # (docs/training.md), so the generator stage's own decoder ships.
    for name in ("model_config.json", "normalizer.safetensors", "generator.safetensors", "length.safetensors",
                 "vocabulary.json"):
        assert (folder / name).is_file(), name
    assert sum(p.stat().st_size for p in folder.iterdir()) < 25 * 2**20


def test_demo_writes_the_continuous_motion(tmp_path, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")  # proves nothing is fetched
    out = tmp_path / "out"
    assert main(["demo", "--out", str(out)]) == 0
    features = np.load(out / "demo.npy")
    joints = np.load(out / "demo_joints.npy")
    expected_frames = sum(round(float(item.split("#")[1]) * 20 / 4) * 4 for item in DEMO_SCRIPT)
    assert features.shape == (expected_frames, 263)
    assert joints.shape == (expected_frames, 22, 3)
    assert np.isfinite(features).all()
    # One continuous motion: the body never jumps, not even where one text hands over to the
    # next (15 cm per frame is 3 m/s, faster than any motion in the demo script).
    assert np.linalg.norm(np.diff(joints[:, 0], axis=0), axis=-1).max() < 0.15
    assert (out / "demo.bvh").read_text().startswith("HIERARCHY")
    assert (out / "demo.mp4").stat().st_size > 10_000


@pytest.mark.xfail(strict=True, reason="at the demo's seed the shipped model walks, sits, waves right then left "
                   "while seated and stands up, but then walks 0.42 m, not 1.5 (docs/training.md, thirteenth "
                   "try); strict, so a model that passes turns this into a failure to remove the mark")
def test_demo_does_what_its_texts_say():
    """At the demo's seed the shipped model walks, sits, waves right then left while seated, stands and walks."""
    from seqmotion.data.labels import BodyState, Side
    from seqmotion.evaluation.context import acting_side, classify_state
    from seqmotion.evaluation.label_following import measure_segment
    from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline

    pipe = SequentialMotionPipeline.from_pretrained("default", device="cpu")
    texts = [item.split("#")[0] for item in DEMO_SCRIPT]
    seconds = [float(item.split("#")[1]) for item in DEMO_SCRIPT]
    motion = pipe(texts, seconds, GenerationOptions(seed=0)).motions[0]  # the demo's seed
    walk, sit, wave_right, wave_left, stand_and_walk = (motion.joints[s.start:s.end] for s in motion.spans)
    assert measure_segment(walk).forward_m >= 2.0
    assert classify_state(sit[-8:]) is BodyState.SITTING
    for segment, side in ((wave_right, Side.RIGHT), (wave_left, Side.LEFT)):
        assert acting_side(segment, "wave") is side
        assert measure_segment(segment).wrist_above_shoulder_m[0 if side is Side.LEFT else 1] > 0.1
        assert classify_state(segment[-8:]) is BodyState.SITTING
    assert classify_state(stand_and_walk[-8:]) is BodyState.STANDING
    assert measure_segment(stand_and_walk).forward_m >= 1.5
