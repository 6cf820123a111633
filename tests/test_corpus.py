"""The built-in corpus: plausibility measurements, and the tiny preset end to end."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from seqmotion import skeleton as sk
from seqmotion.cli import main
from seqmotion.data import detect_layout, load_humanml3d, load_mean_std, load_sequential, load_sequential_sample
from seqmotion.data.labels import FAMILY_BY_NAME, BodyState, Category, Reference, SegmentLabel, Side
from seqmotion.errors import DataFormatError, InputError
from seqmotion.representation import compute_mean_std, features_to_joints
from seqmotion.synth.animation import animate_sequence, sample_style
from seqmotion.synth.corpus import (
    GENERATION_LOG_FILE,
    GENERATOR_VERSION,
    IN_PROGRESS_FILE,
    MANIFEST_FILE,
    PRESETS,
    SPLITS,
    generate_sequence,
    sequence_seeds,
    synthesize,
)
from seqmotion.synth.grammar import Description, describe, vocabulary_size
from seqmotion.synth.plausibility import (
    PlausibilityTotals,
    bone_length_error,
    elbow_flexion,
    foot_slides,
    knee_flexion,
    measure_sequence,
)
from seqmotion.synth.script import resolve_reference


def _standing(frames: int = 30) -> np.ndarray:
    """The rest skeleton standing on the floor (lowest joints at y = 0), held still."""
    pose = sk.rest_pose_joints() + np.array([0.0, sk.rest_pelvis_height(), 0.0])
    return np.repeat(pose[None], frames, axis=0)


def _rotate_about(joints: np.ndarray, pivot: int, moved: list[int], angle_deg: float) -> np.ndarray:
    """Rotate joints ``moved`` about joint ``pivot`` by ``angle_deg`` around +X (a new array)."""
    angle = np.radians(angle_deg)
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(angle), -np.sin(angle)], [0.0, np.sin(angle), np.cos(angle)]])
    out = joints.copy()
    centre = joints[:, pivot : pivot + 1]
    out[:, moved] = (joints[:, moved] - centre) @ rotation.T + centre
    return out


_STANDING_LABEL = SegmentLabel("idle", 40, BodyState.STANDING, BodyState.STANDING)


def test_plausibility_of_a_still_standing_skeleton_is_perfect():
    joints = _standing(40)
    result = measure_sequence(joints, [_STANDING_LABEL], [0])
    assert result.bone_error_max < 1e-12
    assert result.min_foot_height == pytest.approx(0.0, abs=1e-12)
    assert result.frames_foot_below == 0
    assert result.planted_steps == 39 * 4 and result.planted_slide_sum == pytest.approx(0.0, abs=1e-12)
    assert abs(result.knee_flexion_min) < 1e-6 and result.elbow_flexion_max < 1e-6
    assert result.knee_violation_frames == 0 and result.elbow_violation_frames == 0
    assert result.pelvis_heights == ((BodyState.STANDING, pytest.approx(sk.rest_pelvis_height())),)


def test_knee_flexion_is_signed_and_hyperextension_is_a_violation():
    knee, ankle, foot = sk.JOINT_INDEX["left_knee"], sk.JOINT_INDEX["left_ankle"], sk.JOINT_INDEX["left_foot"]
    standing = _standing(10)
    bent = _rotate_about(standing, knee, [ankle, foot], 90.0)  # shin swings backwards
    hyper = _rotate_about(standing, knee, [ankle, foot], -20.0)  # shin swings forwards
    assert knee_flexion(bent)[:, 0] == pytest.approx(90.0)
    assert knee_flexion(hyper)[:, 0] == pytest.approx(-20.0)
    assert knee_flexion(hyper)[:, 1] == pytest.approx(0.0, abs=1e-6)
    assert measure_sequence(bent, [_STANDING_LABEL], [0]).knee_violation_frames == 0
    assert measure_sequence(hyper, [_STANDING_LABEL], [0]).knee_violation_frames == 10
    # Rotations keep bone lengths: the check measures lengths, not positions.
    assert bone_length_error(bent) < 1e-12


def test_elbow_beyond_160_degrees_is_a_violation():
    elbow, wrist = sk.JOINT_INDEX["right_elbow"], sk.JOINT_INDEX["right_wrist"]
    folded = _rotate_about(_standing(5), elbow, [wrist], -170.0)
    assert elbow_flexion(folded)[:, 1] == pytest.approx(170.0)
    assert measure_sequence(folded, [_STANDING_LABEL], [0]).elbow_violation_frames == 5


def test_skating_and_floor_penetration_are_measured():
    frames = 21
    sliding = _standing(frames) + np.arange(frames)[:, None, None] * np.array([0.02, 0.0, 0.0])
    result = measure_sequence(sliding, [_STANDING_LABEL], [0])
    assert result.planted_slide_sum / result.planted_steps == pytest.approx(0.02)
    sunk = _standing(frames) - np.array([0.0, 0.03, 0.0])
    assert measure_sequence(sunk, [_STANDING_LABEL], [0]).frames_foot_below == frames
    lifted = _standing(frames) + np.array([0.0, 0.10, 0.0])  # feet in the air are not planted
    assert foot_slides(lifted).size == 0
    stretched = _standing(frames)
    stretched[:, sk.JOINT_INDEX["head"], 2] += 0.01  # the head bone points forward (+Z) at rest
    assert bone_length_error(stretched) == pytest.approx(0.01)


def test_totals_sum_sequences_and_report_targets():
    totals = PlausibilityTotals()
    still = measure_sequence(_standing(40), [_STANDING_LABEL], [0])
    sliding = measure_sequence(_standing(21) + np.arange(21)[:, None, None] * np.array([0.05, 0.0, 0.0]),
                               [_STANDING_LABEL], [0])
    totals.add(still)
    totals.add(sliding)
    summary = totals.summary()
    assert summary["frames"] == 61
    assert totals.mean_planted_slide == pytest.approx(0.05 * 80 / (156 + 80))
    assert summary["meets_targets"] == {"bone_lengths": True, "feet_above_floor": True, "skating": False,
                                        "hinge_limits": True}
    assert summary["pelvis_height_by_state"]["standing"]["segments"] == 2


# ---------------------------------------------------------------------------------------------
# The tiny preset end to end


def _file_digests(root: Path) -> dict[str, str]:
    """sha256 of every file under ``root`` but the run's own log (workers, wall time)."""
    return {str(path.relative_to(root)): hashlib.sha256(path.read_bytes()).hexdigest()
            for path in sorted(p for p in root.rglob("*") if p.is_file()) if path.name != GENERATION_LOG_FILE}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("corpus") / "tiny"
    return out, synthesize(out, "tiny", seed=0, workers=1, progress=False)


def test_tiny_manifest_meets_the_plausibility_targets(tiny):
    _, manifest = tiny
    plausibility = manifest["plausibility"]
    assert plausibility["bone_length_max_abs_error_m"] < 1e-5
    assert plausibility["min_foot_height_m"] >= -0.01
    assert plausibility["frames_foot_below_floor_fraction"] == 0.0
    assert plausibility["skating_mean_slide_m_per_frame"] < 0.01
    assert plausibility["skating_planted_samples"] > 1000  # planted feet were actually measured
    assert plausibility["hinge_violation_frames"] == {"knee": 0, "elbow": 0, "fraction": 0.0}
    assert plausibility["knee_flexion_deg"]["min"] >= -5.0 and plausibility["knee_flexion_deg"]["max"] <= 160.0
    assert plausibility["elbow_flexion_deg"]["max"] <= 160.0
    assert all(plausibility["meets_targets"].values())
    pelvis = plausibility["pelvis_height_by_state"]
    assert pelvis["standing"]["mean_m"] - pelvis["sitting"]["mean_m"] > 0.3
    assert pelvis["lying"]["max_m"] < 0.3


def test_tiny_manifest_counts_match_the_files(tiny):
    out, manifest = tiny
    samples = {split: load_sequential(out, split) for split in SPLITS}
    labels = [SegmentLabel.from_json(segment.label)
              for split in SPLITS for s in samples[split] for segment in s.segments]
    counts = manifest["counts"]
    assert counts["sequences"] == PRESETS["tiny"].num_sequences == sum(len(v) for v in samples.values())
    assert counts["sequences_per_split"] == {"train": 32, "val": 2, "test": 6}  # 0.8 / 0.05 / 0.15
    assert counts["segments"] == len(labels) == sum(manifest["families"].values())
    assert set(counts["segments_per_sequence"]) <= {"2", "3", "4", "5"}
    assert manifest["referential"]["segments"] == sum(label.reference is not None for label in labels)
    frames = sum(label.duration for label in labels)
    assert manifest["duration"]["frames"] == frames
    assert manifest["duration"]["hours"] == pytest.approx(frames / 20 / 3600, abs=1e-3)
    assert (manifest["seed"], manifest["preset"]) == (0, "tiny")
    # The vocabulary counts the words of the captions actually written.
    captions = [c for split in SPLITS for s in samples[split] for c in s.captions]
    rebuilt = [Description(c.text, c.tokens, "") for c in captions]
    assert manifest["text"]["vocabulary_size"] == vocabulary_size(rebuilt) > 150
    # Templates reserved for the test split appear in test captions only.
    uses = manifest["text"]["test_only_template_uses"]
    assert uses["train"] == uses["val"] == 0 and uses["test"] > 0


def test_loaders_read_both_layouts_and_statistics_have_no_zeros(tiny):
    out, manifest = tiny
    train = load_sequential(out, "train")
    for sample in train:
        for segment in sample.segments:
            assert segment.length == SegmentLabel.from_json(segment.label).duration
    clips = {split: load_humanml3d(out / "humanml3d", split, min_len=40, max_len=200) for split in SPLITS}
    assert {s: len(c) for s, c in clips.items()} == manifest["counts"]["segments_per_split"]
    first = clips["train"][0]
    sequence, segment = first.name.rsplit("_C", 1)
    assert np.array_equal(first.features, next(s for s in train if s.name == sequence).segments[int(segment)].features)
    assert first.captions[0].is_whole_clip
    line = (out / "humanml3d" / "texts" / f"{first.name}.txt").read_text().splitlines()[0]
    assert line.endswith("#0.0#0.0") and line.count("#") == 3
    joints = np.load(out / "humanml3d" / "new_joints" / f"{first.name}.npy")
    assert joints.shape == (first.length, 22, 3)
    assert np.allclose(joints, features_to_joints(first.features.astype(np.float64)), atol=1e-5)

    mean, std = load_mean_std(out)
    assert np.all(std > 0) and np.all(np.isfinite(mean))
    expected_mean, expected_std = compute_mean_std(segment.features for s in train for segment in s.segments)
    assert np.allclose(mean, expected_mean, atol=1e-5) and np.allclose(std, expected_std, rtol=1e-5)
    h_mean, h_std = load_mean_std(out / "humanml3d")
    assert np.array_equal(h_mean, mean) and np.array_equal(h_std, std)


def test_concatenated_segments_recover_the_continuous_motion(tiny):
    out, _ = tiny
    seeds, _ = sequence_seeds(0, PRESETS["tiny"].num_sequences)
    sample = load_sequential(out, "train")[0]
    index = int(sample.name)
    generated = generate_sequence(index, seeds[index], "train")
    recovered = features_to_joints(sample.concatenated_features().astype(np.float64), method="ric")
    animated = generated.joints
    assert recovered.shape == animated.shape
    # Same motion up to the floor shift and the rigid turn + shift that canonicalisation applies.
    floor = animated[..., 1].min()
    assert np.abs(recovered[..., 1] - (animated[..., 1] - floor)).max() < 1e-4
    a = animated[..., [0, 2]].reshape(-1, 2)
    b = recovered[..., [0, 2]].reshape(-1, 2)
    a_centred, b_centred = a - a.mean(0), b - b.mean(0)
    u, _, vt = np.linalg.svd(a_centred.T @ b_centred)
    rotation = u @ vt
    assert np.abs(a_centred @ rotation - b_centred).max() < 1e-3


def test_same_seed_gives_byte_identical_files_whatever_the_workers(tiny, tmp_path):
    out, _ = tiny
    synthesize(tmp_path / "two", "tiny", seed=0, workers=2, progress=False)
    assert json.loads((tmp_path / "two" / GENERATION_LOG_FILE).read_text())["workers"] == 2
    reference = _file_digests(out)
    assert len(reference) > 500  # every sample, clip, split and statistic file
    assert _file_digests(tmp_path / "two") == reference


def test_cli_synth_preview_and_errors(tmp_path, capsys):
    corpus = tmp_path / "seed1"
    assert main(["data", "synth", "--out", str(corpus), "--preset", "tiny", "--seed", "1"]) == 0
    assert "40 sequences" in capsys.readouterr().out
    manifest = json.loads((corpus / MANIFEST_FILE).read_text())
    assert manifest["seed"] == 1 and manifest["counts"]["sequences"] == 40
    assert manifest["text"]["distinct_captions"] > 100
    assert main(["data", "preview", str(corpus), "--num", "1", "--out", str(tmp_path / "look")]) == 0
    drawn = sorted(p.suffix for p in (tmp_path / "look").iterdir())
    assert drawn == [".mp4", ".png"]
    assert all(p.stat().st_size > 1000 for p in (tmp_path / "look").iterdir())

    assert main(["data", "synth", "--out", str(tmp_path / "x"), "--preset", "huge"]) == 2
    error = capsys.readouterr().err.strip()
    assert "unknown preset 'huge'" in error and "\n" not in error
    assert not (tmp_path / "x").exists()
    # A finished corpus with another seed is refused, one with the same seed is left alone.
    assert main(["data", "synth", "--out", str(corpus), "--preset", "tiny", "--seed", "2"]) == 2
    assert "already holds a corpus" in capsys.readouterr().err
    before = (corpus / MANIFEST_FILE).stat().st_mtime_ns
    assert main(["data", "synth", "--out", str(corpus), "--preset", "tiny", "--seed", "1"]) == 0
    assert (corpus / MANIFEST_FILE).stat().st_mtime_ns == before


def test_interrupted_run_is_never_loadable_and_a_rerun_finishes_it(tiny, tmp_path):
    out, _ = tiny
    partial = tmp_path / "partial"
    shutil.copytree(out, partial)
    # What an interruption leaves: no manifest, splits or statistics yet, one sample half written.
    for name in (MANIFEST_FILE, "train.txt", "val.txt", "test.txt", "Mean.npy", "Std.npy"):
        (partial / name).unlink()
    (partial / "texts" / "000003.txt").unlink()
    (partial / IN_PROGRESS_FILE).write_text(json.dumps({"generator_version": GENERATOR_VERSION,
                                                         "preset": "tiny", "seed": 0}))
    (partial / "texts" / ".000004.abc.tmp.txt").write_text("half a write, killed")
    with pytest.raises(DataFormatError, match="generation was interrupted"):
        load_sequential(partial, "train")
    layout = detect_layout(partial)
    with pytest.raises(DataFormatError, match="not completely written"):
        load_sequential_sample(layout, "000003")
    # Another seed is refused; the same seed regenerates in place, identically.
    with pytest.raises(InputError, match="interrupted run"):
        synthesize(partial, "tiny", seed=5, progress=False)
    synthesize(partial, "tiny", seed=0, progress=False)
    assert not (partial / IN_PROGRESS_FILE).exists()
    assert not (partial / "texts" / ".000004.abc.tmp.txt").exists()  # the killed write's leftovers
    assert _file_digests(partial) == _file_digests(out)
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not an empty folder or a corpus"):
        synthesize(stranger, "tiny", progress=False)


# ---------------------------------------------------------------------------------------------
# Context dependence, measured on the joints


def _wrist_travel(joints: np.ndarray) -> np.ndarray:
    """Path length (m) of [left, right] wrist relative to the pelvis."""
    wrists = joints[:, [sk.JOINT_INDEX["left_wrist"], sk.JOINT_INDEX["right_wrist"]]] - joints[:, :1]
    return np.linalg.norm(np.diff(wrists, axis=0), axis=-1).sum(0)


def _words(text: str) -> set[str]:
    return set(re.findall(r"[a-z]+", text.lower()))


def _animate(labels: list[SegmentLabel], seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return animate_sequence(labels, rng, sample_style(rng)).joints


def test_the_same_text_is_performed_seated_or_standing_by_context():
    wave = dict(family="wave", duration=90, side=Side.RIGHT, repetitions=3)
    seated = [SegmentLabel("sit_down", 60, BodyState.STANDING, BodyState.SITTING),
              SegmentLabel(state_before=BodyState.SITTING, state_after=BodyState.SITTING, **wave)]
    standing = [SegmentLabel("kick", 60, BodyState.STANDING, BodyState.STANDING, side=Side.LEFT, repetitions=1),
                SegmentLabel(state_before=BodyState.STANDING, state_after=BodyState.STANDING, **wave)]
    rng = np.random.default_rng(0)
    # "do that again" resolves to the previous wave, in whichever state the body is.
    seated.append(resolve_reference(Reference.AGAIN, seated[-1], rng))
    standing.append(resolve_reference(Reference.AGAIN, standing[-1], rng))
    seated_text = describe(seated[2], seated[1], np.random.default_rng(4), "train").text
    standing_text = describe(standing[2], standing[1], np.random.default_rng(4), "train").text
    assert seated_text == standing_text
    seated_joints, standing_joints = _animate(seated), _animate(standing)
    for start, end in ((60, 150), (150, 240)):  # the wave, then "do that again"
        seated_pelvis = np.median(seated_joints[start:end, 0, 1])
        standing_pelvis = np.median(standing_joints[start:end, 0, 1])
        assert standing_pelvis - seated_pelvis > 0.3
        # Both are waves of the right hand.
        for joints in (seated_joints, standing_joints):
            left, right = _wrist_travel(joints[start:end])
            assert right > 2 * left


def test_other_hand_moves_the_opposite_wrist():
    rng = np.random.default_rng(1)
    for family in ("wave", "touch_face", "punch", "raise_arms"):
        first = _sample_like(family, rng)
        other = resolve_reference(Reference.OTHER_HAND, first, rng)
        previous_text = describe(first, None, np.random.default_rng(2), "train").text
        text = describe(other, first, np.random.default_rng(2), "train").text
        assert first.side.value in _words(previous_text)
        assert not {"left", "right"} & _words(text)  # only the previous text resolves it
        joints = _animate([first, other], seed=3)
        named = 0 if first.side is Side.LEFT else 1
        before = _wrist_travel(joints[: first.duration])
        after = _wrist_travel(joints[first.duration :])
        assert before[named] > 1.5 * before[1 - named], family
        assert after[1 - named] > 1.5 * after[named], family


def _sample_like(family: str, rng: np.random.Generator) -> SegmentLabel:
    repetitions = 2 if "repetitions" in FAMILY_BY_NAME[family].params else None
    return SegmentLabel(family, 80, BodyState.STANDING, BodyState.STANDING, side=Side.LEFT, repetitions=repetitions)


def test_other_hand_segments_of_the_corpus_switch_wrists(tiny):
    out, _ = tiny
    checked = 0
    for split in SPLITS:
        for sample in load_sequential(out, split):
            labels = [SegmentLabel.from_json(segment.label) for segment in sample.segments]
            joints = features_to_joints(sample.concatenated_features().astype(np.float64))
            starts = np.cumsum([0, *sample.segment_lengths])
            for k, label in enumerate(labels):
                if label.reference is not Reference.OTHER_HAND or label.spec.category is not Category.UPPER_BODY:
                    continue
                named = 0 if labels[k - 1].side is Side.LEFT else 1
                if labels[k - 1].reference is None:  # else it is itself "the other hand" of another
                    assert labels[k - 1].side.value in _words(sample.captions[k - 1].text)
                assert not {"left", "right"} & _words(sample.captions[k].text)
                travel = _wrist_travel(joints[starts[k] : starts[k + 1]])
                assert travel[1 - named] > travel[named]
                checked += 1
    assert checked >= 2
