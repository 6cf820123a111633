"""BVH import: real Bandai capture against its reference conversion, our own files, other rigs, bad files."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from seqmotion import skeleton as sk
from seqmotion.data.bvh_import import (
    BANDAI_PATTERN,
    JOINT_MAPS,
    JointMap,
    detect_joint_map,
    labels_from_filename,
    load_bvh_joints,
    parse_bvh,
)
from seqmotion.errors import DataFormatError, InputError
from seqmotion.export.bvh import save_bvh

_DEFAULT_BANDAI = Path(__file__).resolve().parents[2] / "shared" / "reference" / "bandai"
BANDAI = Path(os.environ.get("SEQMOTION_BANDAI", _DEFAULT_BANDAI))
needs_bandai = pytest.mark.skipif(not (BANDAI / "bvh").is_dir(), reason="the Bandai reference clips are not here")


@needs_bandai
@pytest.mark.parametrize("name", ["dataset-2_walk_normal_001", "dataset-1_kick_normal_001"])
def test_real_capture_matches_the_reference_conversion(name):
    clip = load_bvh_joints(BANDAI / "bvh" / f"{name}.bvh")
    reference = np.load(BANDAI / "joints" / f"{name}.npy")
    assert (clip.joint_map, clip.units, clip.up, clip.source_fps) == ("bandai", "cm", "y", pytest.approx(30.0, 1e-4))
    assert clip.joints.shape == reference.shape
    assert np.linalg.norm(clip.joints - reference, axis=-1).max() < 1e-3  # metres


@needs_bandai
def test_every_real_file_gives_a_plausible_body():
    for path in sorted((BANDAI / "bvh").glob("*.bvh")):
        joints = load_bvh_joints(path).joints
        head_over_pelvis = joints[:, sk.JOINT_INDEX["head"], 1] - joints[:, 0, 1]
        assert 0.3 < np.median(head_over_pelvis) < 0.8, path.name
        assert np.isfinite(joints).all()


def test_our_own_bvh_round_trips(tmp_path, golden_joints):
    path = tmp_path / "ours.bvh"
    save_bvh(golden_joints, path)
    clip = load_bvh_joints(path)
    assert clip.joint_map == "smpl" and clip.units == "m" and clip.up == "y"
    assert np.abs(clip.joints - golden_joints).max() < 2e-5


def test_centimetres_and_z_up_are_detected(tmp_path, golden_joints):
    path = tmp_path / "cm.bvh"
    save_bvh(golden_joints, path, units="cm")
    assert load_bvh_joints(path).units == "cm"
    np.testing.assert_allclose(load_bvh_joints(path).joints, golden_joints, atol=2e-5)
    # The same motion with Z up: rotate the root's channels' frame by +90 degrees about X.
    z_up = golden_joints[..., [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
    path = tmp_path / "zup.bvh"
    save_bvh(z_up, path)
    clip = load_bvh_joints(path)
    assert clip.up == "z"
    np.testing.assert_allclose(clip.joints, golden_joints, atol=1e-4)


def _renamed(tmp_path: Path, golden_joints: np.ndarray, names: dict[str, str], stem: str) -> Path:
    path = tmp_path / f"{stem}.bvh"
    save_bvh(golden_joints, path)
    text = path.read_text()
    for smpl, other in names.items():
        text = text.replace(f"ROOT {smpl}\n", f"ROOT {other}\n").replace(f"JOINT {smpl}\n", f"JOINT {other}\n")
    path.write_text(text)
    return path


def test_mixamo_and_cmu_rigs_are_recognised(tmp_path, golden_joints):
    mixamo = {smpl: f"mixamorig:{source}" for smpl, source in JOINT_MAPS["mixamo"].joints.items()}
    clip = load_bvh_joints(_renamed(tmp_path, golden_joints, mixamo, "mixamo"))
    assert clip.joint_map == "mixamo"
    np.testing.assert_allclose(clip.joints, golden_joints, atol=2e-5)
    cmu = {smpl: source for smpl, source in JOINT_MAPS["cmu"].joints.items() if isinstance(source, str)}
    cmu["spine1"] = "LowerBack"
    clip = load_bvh_joints(_renamed(tmp_path, golden_joints, cmu, "cmu"))
    assert clip.joint_map == "cmu"
    mapped = [k for k, name in enumerate(sk.JOINT_NAMES) if name != "spine1"]
    np.testing.assert_allclose(clip.joints[:, mapped], golden_joints[:, mapped], atol=2e-5)


def test_unknown_rig_names_what_is_missing_and_a_joint_map_file_fixes_it(tmp_path, golden_joints):
    odd = {name: f"bone_{k:02d}" for k, name in enumerate(sk.JOINT_NAMES)}
    path = _renamed(tmp_path, golden_joints, odd, "odd")
    with pytest.raises(InputError, match=r"cannot place .*pelvis.*--joint-map"):
        load_bvh_joints(path)
    map_file = tmp_path / "map.json"
    map_file.write_text(json.dumps({name: f"bone_{k:02d}" for k, name in enumerate(sk.JOINT_NAMES)}))
    clip = load_bvh_joints(path, JointMap.from_file(map_file))
    np.testing.assert_allclose(clip.joints, golden_joints, atol=2e-5)
    map_file.write_text(json.dumps({"pelvis": "bone_00"}))
    with pytest.raises(InputError, match="no entry for"):
        JointMap.from_file(map_file)
    map_file.write_text(json.dumps({**{name: "x" for name in sk.JOINT_NAMES}, "spine1": {"between": ["a"]}}))
    with pytest.raises(InputError, match="between"):
        JointMap.from_file(map_file)


def test_detect_joint_map_prefers_exact_fits():
    assert detect_joint_map(sk.JOINT_NAMES).name == "smpl"


@pytest.mark.parametrize(("text", "message"), [
    ("hello", "not a BVH file"),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 x\n}\n", "OFFSET"),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Wrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0\n", "unknown"),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0\n", "need 2"),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: -1\n0\n", "positive"),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\nnan\n", "NaN"),
])
def test_malformed_files_are_refused(text, message):
    with pytest.raises(DataFormatError, match=message):
        parse_bvh(text)


def test_labels_from_bandai_file_names():
    labels = labels_from_filename("dataset-2_walk-turn-left_active_003", BANDAI_PATTERN)
    assert labels == {"dataset": "2", "content": "walk-turn-left", "style": "active", "take": "003"}
    with pytest.raises(InputError, match="does not match"):
        labels_from_filename("walk01", BANDAI_PATTERN)


@needs_bandai
def test_import_folder_writes_a_humanml3d_training_set(tmp_path):
    from seqmotion.cli import main
    from seqmotion.data import load_humanml3d

    out = tmp_path / "real"
    assert main(["data", "import-bvh", str(BANDAI / "bvh"), "--out", str(out), "--labels-from-filename", "bandai"]) == 0
    texts = sorted(p.read_text() for p in (out / "texts").glob("*.txt"))
    assert "a person waves the right hand in an elderly way##0.0#0.0\n" in texts
    assert all((out / name).is_file() for name in ("Mean.npy", "Std.npy", "train.txt", "val.txt", "test.txt"))
    clips = load_humanml3d(out, "train")
    assert clips and clips[0].features.shape[1] == 263
    # A second import into the same folder is refused; a bad pattern writes nothing.
    assert main(["data", "import-bvh", str(BANDAI / "bvh"), "--out", str(out)]) == 2
    bad = tmp_path / "bad"
    assert main(["data", "import-bvh", str(BANDAI / "bvh"), "--out", str(bad), "--labels-from-filename",
                 r"(?P<content>\d+)"]) == 2
    assert not bad.exists() and not list(tmp_path.glob(".bad*"))


@needs_bandai
def test_convert_command_reads_bvh(tmp_path):
    from seqmotion.cli import main

    source = BANDAI / "bvh" / "dataset-2_walk_normal_001.bvh"
    assert main(["convert", str(source), "-o", str(tmp_path / "j.npy")]) == 0
    assert np.load(tmp_path / "j.npy").shape == (182, 22, 3)
    assert main(["convert", str(source), "-o", str(tmp_path / "f.npy"), "--to", "features"]) == 0
    assert np.load(tmp_path / "f.npy").shape == (181, 263)
    assert main(["convert", str(tmp_path / "j.npy"), "-o", str(tmp_path / "x.npy"), "--to", "features"]) == 2


@needs_bandai
def test_realism_report_against_the_real_clips(tmp_path, corpus):
    """The report runs on an imported folder (index.json + new_joints) and says how far the corpus is."""
    from seqmotion.cli import main
    from seqmotion.evaluation.realism import gait_statistics

    real = tmp_path / "real"
    assert main(["data", "import-bvh", str(BANDAI / "bvh"), "--out", str(real), "--labels-from-filename",
                 "bandai"]) == 0
    assert {r["content"] for r in json.loads((real / "index.json").read_text())} >= {"walk", "wave-right-hand"}
    out = tmp_path / "report"
    assert main(["data", "realism", str(corpus), "--reference", str(real), "--out", str(out)]) == 0
    report = (out / "realism.md").read_text()
    assert "| statistic |" in report and "nearest-frame distance" in report and "headline statistics" in report
    # --model takes a folder with only its autoencoder trained, too (measured before the generator).
    ae_only = tmp_path / "ae-only"
    assert main(["train", "autoencoder", "--data", str(corpus), "--preset", "tiny", "-o", str(ae_only),
                 "--max-steps", "2"]) == 0
    assert main(["data", "realism", str(corpus), "--reference", str(real), "--out", str(out), "--model",
                 str(ae_only)]) == 0
    assert "autoencoder joint error" in (out / "realism.md").read_text()
    # A real walk varies its speed within each stride and sways; a constant-speed glide does neither.
    from seqmotion.render.realism_plots import plot_joint_speeds, plot_walk_speed, side_by_side_sheet

    walk = load_bvh_joints(BANDAI / "bvh" / "dataset-2_walk_normal_001.bvh").joints.astype(np.float64)
    glide = np.repeat(walk[:1], 60, axis=0)
    glide[:, :, 2] += np.linspace(0, 3.0, 60)[:, None]
    real_gait, glide_gait = gait_statistics(walk), gait_statistics(glide)
    assert real_gait["speed_cv"] > 0.1 > glide_gait["speed_cv"]
    assert real_gait["sway_cm"] > 1.0 > glide_gait["sway_cm"]
    for picture in (plot_walk_speed(walk, glide, tmp_path / "speed.png"),
                    plot_joint_speeds([walk], [glide], tmp_path / "speeds.png"),
                    side_by_side_sheet(walk, glide, tmp_path / "sheet.png")):
        assert picture.stat().st_size > 1000


@needs_bandai
def test_training_mixes_an_imported_folder_with_the_corpus(tmp_path, corpus):
    from seqmotion.cli import main

    real = tmp_path / "real"
    assert main(["data", "import-bvh", str(BANDAI / "bvh"), "--out", str(real), "--labels-from-filename",
                 "bandai"]) == 0
    windows = {}
    for name, extra in (("alone", []), ("mixed", ["--extra-data", str(real)])):
        run = tmp_path / name
        assert main(["train", "autoencoder", "--data", str(corpus), "--preset", "tiny", "--out", str(run),
                     "--max-steps", "2", *extra]) == 0
        record = json.loads((run / "train_autoencoder.json").read_text())
        windows[name] = record["data"]["train_windows"]
        assert record["data"]["extra_data"] == ([str(real.resolve())] if extra else [])
        assert ("--extra-data" in record["command"]) == bool(extra)
    assert windows["mixed"] > windows["alone"]
    # A folder that is not a dataset is refused before anything is trained.
    assert main(["train", "autoencoder", "--data", str(corpus), "--preset", "tiny", "--out",
                 str(tmp_path / "bad"), "--extra-data", str(tmp_path / "missing")]) == 2
    assert main(["train", "evaluator", "--data", str(corpus), "--preset", "tiny", "--out",
                 str(tmp_path / "ev"), "--extra-data", str(real)]) == 2


@needs_bandai
def test_import_joins_consecutive_clips_into_a_sequential_training_set(tmp_path):
    from seqmotion.cli import main
    from seqmotion.data import load_sequential
    from seqmotion.representation import features_to_joints

    out = tmp_path / "sequences"
    assert main(["data", "import-bvh", str(BANDAI / "bvh"), "--out", str(out), "--labels-from-filename", "bandai",
                 "--sequences", "2", "--group-by", "style"]) == 0
    (sample,) = load_sequential(out, "train")
    # The two "normal" clips (a kick, a walk), in name order, each with its own caption.
    assert [s.caption.text for s in sample.segments] == ["a person kicks in a normal way",
                                                         "a person walks in a normal way"]
    joints = features_to_joints(np.concatenate([s.features for s in sample.segments]))
    seam = len(sample.segments[0].features)
    steps = np.linalg.norm(np.diff(joints, axis=0), axis=-1).max(axis=-1)
    # No jump where the clips meet: the seam moves no joint more than the clips' own motion does.
    assert steps[seam - 1] <= np.percentile(steps, 99) + 1e-6
    # Fields that the names do not carry, and groups too small to join, are refused before writing.
    base = ["data", "import-bvh", str(BANDAI / "bvh"), "--out", str(tmp_path / "bad"), "--labels-from-filename",
            "bandai"]
    assert main([*base, "--sequences", "2", "--group-by", "actor"]) == 2
    assert main([*base, "--sequences", "3", "--group-by", "style"]) == 2
    assert not (tmp_path / "bad").exists() and not list(tmp_path.glob(".bad*"))
