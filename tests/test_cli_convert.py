"""``seqmotion convert`` end to end: golden recovery, BVH round trip, one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import GOLDEN_DIR
from seqmotion.cli import main


def test_convert_golden_features_to_joints(tmp_path, golden_joints):
    out = tmp_path / "x.npy"
    assert main(["convert", str(GOLDEN_DIR / "012314_new_joint_vecs.npy"), "-o", str(out)]) == 0
    assert np.abs(np.load(out) - golden_joints).max() < 1e-4


def test_convert_joints_to_features_and_back(tmp_path, golden_joints):
    joints = tmp_path / "j.npy"
    np.save(joints, golden_joints)
    feats = tmp_path / "f.npy"
    assert main(["convert", str(joints), "-o", str(feats)]) == 0
    assert np.load(feats).shape == (169, 263)
    back = tmp_path / "back.npy"
    assert main(["convert", str(feats), "-o", str(back), "--method", "rot"]) == 0
    assert np.abs(np.load(back) - golden_joints[:169]).max() < 1e-4


def _bad_inputs(tmp_path):
    wrong_shape = tmp_path / "wrong.npy"
    np.save(wrong_shape, np.zeros((10, 21, 3)))
    with_nan = tmp_path / "nan.npy"
    arr = np.zeros((10, 263))
    arr[3, 7] = np.nan
    np.save(with_nan, arr)
    garbage = tmp_path / "garbage.npy"
    garbage.write_bytes(b"not an array")
    return {"wrong shape": wrong_shape, "NaN": with_nan, "garbage": garbage, "missing": tmp_path / "missing.npy"}


@pytest.mark.parametrize("case", ["wrong shape", "NaN", "garbage", "missing"])
@pytest.mark.parametrize("suffix", [".npy", ".bvh", ".json"])
def test_bad_input_gives_one_line_error_and_no_output(tmp_path, capsys, case, suffix):
    source = _bad_inputs(tmp_path)[case]
    out = tmp_path / f"out{suffix}"
    assert main(["convert", str(source), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("seqmotion convert: error:") and "\n" not in err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]  # no temp files left


def test_unknown_output_extension(tmp_path, capsys):
    out = tmp_path / "out.fbx"
    assert main(["convert", str(GOLDEN_DIR / "012314_new_joint_vecs.npy"), "-o", str(out)]) == 2
    assert "unknown output extension" in capsys.readouterr().err
    assert not out.exists()


def test_convert_chain_features_joints_bvh_read_back_independently(tmp_path, golden_joints):
    """The conversion's promise: features -> joints (1e-4), joints -> BVH, read back by pybvh (1 mm)."""
    from test_bvh import pybvh_joints, read_bvh

    joints = tmp_path / "x.npy"
    assert main(["convert", str(GOLDEN_DIR / "012314_new_joint_vecs.npy"), "-o", str(joints)]) == 0
    bvh = tmp_path / "x.bvh"
    assert main(["convert", str(joints), "-o", str(bvh)]) == 0
    recovered = pybvh_joints(read_bvh(bvh))
    assert recovered.shape == (170, 22, 3)
    assert np.linalg.norm(recovered - golden_joints, axis=-1).max() < 1e-3
    web = tmp_path / "x.json"
    assert main(["convert", str(GOLDEN_DIR / "012314_new_joint_vecs.npy"), "-o", str(web)]) == 0
    import json

    doc = json.loads(web.read_text())
    assert len(doc["frames"]) == 170 and doc["fps"] == 20
