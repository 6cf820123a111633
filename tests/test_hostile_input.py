"""Hostile and clumsy input, table-driven: every case exits 2 with one line on stderr, no
traceback, nothing new written where the output would go, and no payload ever runs."""

from __future__ import annotations

import io
import json
import pickle
import shutil
from collections.abc import Callable
from contextlib import redirect_stderr
from pathlib import Path

import numpy as np
import pytest

from seqmotion.cli import main
from seqmotion.errors import SeqmotionError
from seqmotion.fileio import check_output_location, load_npy, read_npy_header

MARKER = "payload_ran"


class _Payload:
    """Unpickling this writes a marker file: proof that a loader executed a file's code."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "pwned"))


@pytest.fixture()
def place(tmp_path: Path) -> dict[str, Path]:
    return make_hostile_place(tmp_path)


def make_hostile_place(tmp_path: Path) -> dict[str, Path]:
    """A folder of bad inputs, and an empty output area (``benchmarks/hostile_memory.py`` too)."""
    bad = tmp_path / "inputs"
    bad.mkdir()
    joints = np.zeros((30, 22, 3), dtype=np.float32)
    np.save(bad / "good.npy", joints)
    np.savez(bad / "zip.npz", joints=joints)
    (bad / "zip.npz").rename(bad / "zip.npy")
    (bad / "text.npy").write_text("0 1 2\n3 4 5\n")
    with (bad / "pickle.npy").open("wb") as handle:
        pickle.dump(_Payload(tmp_path / MARKER), handle)
    np.save(bad / "objects.npy", np.array([_Payload(tmp_path / MARKER)], dtype=object), allow_pickle=True)
    np.save(bad / "complex.npy", joints.astype(np.complex64))
    np.save(bad / "shape.npy", np.zeros((30, 10), dtype=np.float32))
    header = (bad / "good.npy").read_bytes()
    (bad / "truncated.npy").write_bytes(header[: len(header) // 2])
    # A header that claims 10^10 frames, in a file of a few hundred bytes.
    lying = header[:128].decode("latin-1").replace("(30, 22, 3), ", "(9999999999, 22, 3), ")
    (bad / "lying.npy").write_bytes(lying.encode("latin-1")[:128] + header[128:256])
    (bad / "file").write_text("not a folder")
    (bad / "walk.bvh").write_text("HIERARCHY\nthis is not a skeleton\n")
    (bad / "dir.npy").mkdir()
    out = tmp_path / "out"
    out.mkdir()
    return {"bad": bad, "out": out, "root": tmp_path}


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


# (id, argv builder). {bad} and {out} are the fixture's folders.
CLI_CASES: list[tuple[str, list[str]]] = [
    # convert
    ("convert-missing-input", ["convert", "{bad}/nothing.npy", "-o", "{out}/a.npy"]),
    ("convert-input-is-a-folder", ["convert", "{bad}/dir.npy", "-o", "{out}/a.npy"]),
    ("convert-npz-named-npy", ["convert", "{bad}/zip.npy", "-o", "{out}/a.bvh"]),
    ("convert-text-named-npy", ["convert", "{bad}/text.npy", "-o", "{out}/a.bvh"]),
    ("convert-pickle-named-npy", ["convert", "{bad}/pickle.npy", "-o", "{out}/a.bvh"]),
    ("convert-object-array", ["convert", "{bad}/objects.npy", "-o", "{out}/a.bvh"]),
    ("convert-complex-array", ["convert", "{bad}/complex.npy", "-o", "{out}/a.bvh"]),
    ("convert-wrong-shape", ["convert", "{bad}/shape.npy", "-o", "{out}/a.bvh"]),
    ("convert-truncated", ["convert", "{bad}/truncated.npy", "-o", "{out}/a.bvh"]),
    ("convert-lying-header", ["convert", "{bad}/lying.npy", "-o", "{out}/a.bvh"]),
    ("convert-out-below-a-file", ["convert", "{bad}/good.npy", "-o", "{bad}/file/a.bvh"]),
    ("convert-out-in-proc", ["convert", "{bad}/good.npy", "-o", "/proc/seqmotion-test.bvh"]),
    ("convert-out-is-a-folder", ["convert", "{bad}/good.npy", "-o", "{out}"]),
    ("convert-unknown-suffix", ["convert", "{bad}/good.npy", "-o", "{out}/a.xyz"]),
    ("convert-bad-bvh", ["convert", "{bad}/walk.bvh", "-o", "{out}/a.npy"]),
    ("convert-unknown-option", ["convert", "{bad}/good.npy", "-o", "{out}/a.npy", "--frobnicate"]),
    # render
    ("render-npz-named-npy", ["render", "{bad}/zip.npy", "-o", "{out}/a.mp4"]),
    ("render-pickle", ["render", "{bad}/pickle.npy", "-o", "{out}/a.mp4"]),
    ("render-lying-header", ["render", "{bad}/lying.npy", "-o", "{out}/a.mp4"]),
    ("render-out-below-a-file", ["render", "{bad}/good.npy", "-o", "{bad}/file/a.mp4"]),
    ("render-out-in-proc", ["render", "{bad}/good.npy", "-o", "/proc/seqmotion-test.mp4"]),
    ("render-huge-size", ["render", "{bad}/good.npy", "-o", "{out}/a.mp4", "--size", "100000x100000"]),
    ("render-bad-size", ["render", "{bad}/good.npy", "-o", "{out}/a.mp4", "--size", "big"]),
    ("render-negative-fps", ["render", "{bad}/good.npy", "-o", "{out}/a.mp4", "--fps", "-3"]),
    # generate
    ("generate-out-is-a-file", ["generate", "a person walks", "-o", "{bad}/file"]),
    ("generate-out-below-a-file", ["generate", "a person walks", "-o", "{bad}/file/sub"]),
    ("generate-out-in-proc", ["generate", "a person walks", "-o", "/proc/seqmotion-test"]),
    ("generate-no-text", ["generate", "-o", "{out}/g"]),
    ("generate-bad-seed", ["generate", "a person walks", "-o", "{out}/g", "--seed", "abc"]),
    ("generate-unknown-option", ["generate", "a person walks", "-o", "{out}/g", "--temprature", "1"]),
    ("generate-missing-model", ["generate", "a person walks", "-o", "{out}/g", "--model", "{bad}/no-model"]),
    ("generate-model-is-a-file", ["generate", "a person walks", "-o", "{out}/g", "--model", "{bad}/file"]),
    ("generate-zero-samples", ["generate", "a person walks", "-o", "{out}/g", "--num-samples", "0"]),
    ("generate-old-segment-decoding", ["generate", "a person walks", "-o", "{out}/g", "--segment-decoding"]),
    # train
    ("train-out-is-a-file", ["train", "autoencoder", "--data", "{bad}", "-o", "{bad}/file"]),
    ("train-out-in-proc", ["train", "autoencoder", "--data", "{bad}", "-o", "/proc/seqmotion-test"]),
    ("train-missing-data", ["train", "autoencoder", "--data", "{bad}/nothing", "-o", "{out}/run"]),
    ("train-data-not-a-dataset", ["train", "autoencoder", "--data", "{bad}", "-o", "{out}/run"]),
    ("train-bad-stage", ["train", "everything", "--data", "{bad}", "-o", "{out}/run"]),
    ("train-bad-preset", ["train", "autoencoder", "--data", "{bad}", "-o", "{out}/run", "--preset", "huge"]),
    ("train-prior-ratio-above-one", ["train", "generator", "--data", "{bad}", "-o", "{out}/run",
                                     "--prior-ratio", "2"]),
    ("train-missing-extra-data", ["train", "autoencoder", "--data", "{bad}", "-o", "{out}/run",
                                  "--extra-data", "{bad}/nothing"]),
    ("train-evaluator-with-model-options", ["train", "evaluator", "--data", "{bad}", "-o", "{out}/ev",
                                            "--prior-ratio", "0.5"]),
    ("train-bad-device", ["train", "autoencoder", "--data", "{bad}", "-o", "{out}/run", "--device", "tpu"]),
    # data
    ("synth-out-in-proc", ["data", "synth", "--out", "/proc/seqmotion-test"]),
    ("synth-out-is-a-file", ["data", "synth", "--out", "{bad}/file"]),
    ("synth-out-below-a-file", ["data", "synth", "--out", "{bad}/file/corpus"]),
    ("synth-bad-preset", ["data", "synth", "--out", "{out}/c", "--preset", "enormous"]),
    ("synth-zero-workers", ["data", "synth", "--out", "{out}/c", "--workers", "0"]),
    ("import-missing-input", ["data", "import-bvh", "{bad}/nothing", "--out", "{out}/real"]),
    ("import-bad-bvh", ["data", "import-bvh", "{bad}/walk.bvh", "--out", "{out}/real"]),
    ("import-out-below-a-file", ["data", "import-bvh", "{bad}/walk.bvh", "--out", "{bad}/file/real"]),
    ("realism-missing-reference", ["data", "realism", "{bad}", "--reference", "{bad}/nothing", "--out",
                                   "{out}/r"]),
    ("preview-not-a-corpus", ["data", "preview", "{bad}/nothing", "--out", "{out}/p"]),
    # evaluate and experiments
    ("evaluate-missing-data", ["evaluate", "--data", "{bad}/nothing"]),
    ("evaluate-json-below-a-file", ["evaluate", "--data", "{bad}", "--json", "{bad}/file/rows.json"]),
    ("evaluate-out-in-proc", ["evaluate", "--data", "{bad}", "--out", "/proc/seqmotion-test.md"]),
    ("evaluate-missing-model", ["evaluate", "--data", "{bad}", "--model", "{bad}/no-model"]),
    ("evaluate-old-checkpoint-flag", ["evaluate", "--data", "{bad}", "--checkpoint", "{bad}/no-model"]),
    ("evaluate-bad-decoding", ["evaluate", "--data", "{bad}", "--decoding", "diagonal"]),
    ("evaluate-negative-label-seeds", ["evaluate", "--data", "{bad}", "--label-seeds", "-1"]),
    ("evaluate-bad-temperature", ["evaluate", "--data", "{bad}", "--temperature", "-1"]),
    ("quality-bad-temperature", ["quality", "--data", "{bad}", "--temperature", "-1"]),
    ("quality-json-below-a-file", ["quality", "--data", "{bad}", "--json", "{bad}/file/quality.json"]),
    ("quality-old-segment-decoding", ["quality", "--data", "{bad}", "--segment-decoding"]),
    ("experiments-work-below-a-file", ["experiments", "paper-tables", "--data", "{bad}", "--work",
                                       "{bad}/file/work"]),
    ("demo-out-in-proc", ["demo", "--out", "/proc/seqmotion-test"]),
    ("no-command", []),
    ("unknown-command", ["frobnicate"]),
]


@pytest.mark.parametrize(("argv",), [pytest.param(argv, id=name) for name, argv in CLI_CASES])
def test_hostile_command_line(argv: list[str], place: dict[str, Path], capsys) -> None:
    args = [a.format(bad=place["bad"], out=place["out"]) for a in argv]
    before = _files(place["root"])
    stderr = io.StringIO()
    with redirect_stderr(stderr):
        try:
            code = main(args)
        except SystemExit as exited:  # usage errors end in argparse's exit
            code = exited.code
    err = stderr.getvalue() + capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    assert len([line for line in err.splitlines() if line.strip()]) == 1, err
    assert "error" in err
    assert _files(place["root"]) == before, "a refused command left files behind"
    assert not (place["root"] / MARKER).exists(), "a file's payload was executed"


# The Python API ------------------------------------------------------------------------------------


def _api_cases(place: dict[str, Path]) -> list[tuple[str, Callable[[], object]]]:
    from seqmotion.data.mocap_import import import_bvh_folder
    from seqmotion.export.bvh import save_bvh
    from seqmotion.export.web_json import save_web_json
    from seqmotion.model import ModelConfig
    from seqmotion.modelio.pretrained import default_model_dir
    from seqmotion.pipeline import SequentialMotionPipeline
    from seqmotion.render import render_motion
    from seqmotion.synth.corpus import synthesize
    from seqmotion.training.autoencoder_trainer import train_autoencoder
    from seqmotion.training.config import train_preset

    def tampered(change: dict | bytes) -> Path:
        folder = place["root"] / "model"
        if folder.exists():
            shutil.rmtree(folder)
        shutil.copytree(default_model_dir(), folder)
        if isinstance(change, bytes):
            (folder / "model_config.json").write_bytes(change)
        else:
            config = json.loads((folder / "model_config.json").read_text())
            config.update(change)
            (folder / "model_config.json").write_text(json.dumps(config))
        return folder

    bad = place["bad"]
    return [
        ("load-npz-named-npy", lambda: load_npy(bad / "zip.npy")),
        ("load-text-named-npy", lambda: load_npy(bad / "text.npy")),
        ("load-pickle", lambda: load_npy(bad / "pickle.npy")),
        ("load-object-array", lambda: load_npy(bad / "objects.npy")),
        ("load-lying-header", lambda: read_npy_header(bad / "lying.npy")),
        ("load-complex", lambda: load_npy(bad / "complex.npy")),
        ("output-below-a-file", lambda: check_output_location(bad / "file" / "x", "folder")),
        ("output-in-proc", lambda: check_output_location("/proc/seqmotion-test", "file")),
        ("model-missing", lambda: SequentialMotionPipeline.from_pretrained(bad / "no-model", device="cpu")),
        ("model-config-not-utf8", lambda: SequentialMotionPipeline.from_pretrained(
            tampered(b"\xff\xfe{"), device="cpu")),
        ("model-config-huge-layer", lambda: SequentialMotionPipeline.from_pretrained(
            tampered({"hidden_dim": 10**9}), device="cpu")),
        ("model-config-wider-than-weights", lambda: SequentialMotionPipeline.from_pretrained(
            tampered({"hidden_dim": 8192}), device="cpu")),
        ("model-config-nan", lambda: SequentialMotionPipeline.from_pretrained(
            tampered({"lambda_kl": float("nan")}), device="cpu")),
        ("glove-pickle-declaring-a-terabyte", lambda: _glove_folder_with_a_huge_string(place["root"])),
        ("synthesize-into-proc", lambda: synthesize("/proc/seqmotion-corpus", "tiny", progress=False)),
        ("train-below-a-file", lambda: train_autoencoder(bad, bad / "file" / "run", ModelConfig.preset("tiny"),
                                                         train_preset("autoencoder", "tiny"))),
        ("render-into-proc", lambda: render_motion(np.zeros((4, 22, 3)), ["/proc/seqmotion.mp4"])),
        ("bvh-below-a-file", lambda: save_bvh(np.zeros((4, 22, 3)), bad / "file" / "a.bvh")),
        ("web-json-into-proc", lambda: save_web_json(np.zeros((4, 22, 3)), "/proc/seqmotion.json")),
        ("import-below-a-file", lambda: import_bvh_folder([bad / "walk.bvh"], bad / "file" / "real")),
    ]


def _glove_folder_with_a_huge_string(root: Path) -> object:
    """GloVe files whose 30-byte vocabulary pickle declares a 2^40-byte string."""
    import struct

    from seqmotion.model.text_encoders import GloveTokenEncoder

    folder = root / "glove"
    folder.mkdir(exist_ok=True)
    np.save(folder / "our_vab_data.npy", np.zeros((3, 300), dtype=np.float32))
    evil = b"\x80\x04\x8d" + struct.pack("<Q", 2**40) + b"abc."
    (folder / "our_vab_words.pkl").write_bytes(evil)
    (folder / "our_vab_idx.pkl").write_bytes(evil)
    return GloveTokenEncoder(folder)


API_NAMES = ["load-npz-named-npy", "load-text-named-npy", "load-pickle", "load-object-array", "load-lying-header",
             "load-complex", "output-below-a-file", "output-in-proc", "model-missing", "model-config-not-utf8",
             "model-config-huge-layer", "model-config-wider-than-weights", "model-config-nan",
             "glove-pickle-declaring-a-terabyte", "synthesize-into-proc", "train-below-a-file", "render-into-proc",
             "bvh-below-a-file", "web-json-into-proc", "import-below-a-file"]


@pytest.mark.parametrize("name", API_NAMES)
def test_hostile_api_input(name: str, place: dict[str, Path]) -> None:
    cases = dict(_api_cases(place))
    assert set(cases) == set(API_NAMES)
    with pytest.raises(SeqmotionError) as refused:
        cases[name]()
    assert "\n" not in str(refused.value)
    assert not (place["root"] / MARKER).exists()


def test_the_table_is_big_enough() -> None:
    assert len(CLI_CASES) + len(API_NAMES) >= 60


@pytest.mark.parametrize("stage", ["generator", "decoder"])
def test_a_refused_stage_leaves_no_model_folder(stage: str, corpus: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "new-run"
    assert main(["train", stage, "--data", str(corpus), "--preset", "tiny", "-o", str(out)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_second_writer_is_refused_with_the_first_ones_pid(corpus: Path, tmp_path: Path, capsys) -> None:
    import os
    import subprocess
    import sys

    from seqmotion.fileio import LOCK_FILE, folder_lock

    out = tmp_path / "run"
    # The first writer is another process holding the folder's lock.
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from seqmotion.fileio import folder_lock\n"
        f"with folder_lock({str(out)!r}, 'train autoencoder'):\n"
        "    print('locked', flush=True); time.sleep(60)")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        for argv in (["train", "autoencoder", "--data", str(corpus), "--preset", "tiny", "-o", str(out)],
                     ["data", "synth", "--preset", "tiny", "--out", str(out)]):
            assert main(argv) == 2
            err = capsys.readouterr().err.strip()
            assert len(err.splitlines()) == 1 and f"pid {holder.pid}" in err
        assert sorted(p.name for p in out.iterdir()) == [LOCK_FILE]
    finally:
        holder.kill()
        holder.wait()
    # A killed writer leaves no lock behind: the next one just takes it.
    with folder_lock(out, "test") as locked:
        assert locked == out and (out / LOCK_FILE).read_text().startswith(str(os.getpid()))
    assert not (out / LOCK_FILE).exists()


def test_generate_removes_a_killed_runs_staging_folder(tmp_path: Path) -> None:
    out = tmp_path / "out"
    stale = out / ".seqmotion-generate-killed"
    stale.mkdir(parents=True)
    (stale / "half.npy").write_bytes(b"partial")
    assert main(["generate", "a person waves#1", "-o", str(out), "--no-video", "--seed", "0"]) == 0
    assert not stale.exists()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_resuming_with_another_seed_is_refused(corpus: Path, tmp_path: Path, capsys) -> None:
    run = tmp_path / "run"
    base = ["train", "autoencoder", "--data", str(corpus), "--preset", "tiny", "-o", str(run)]
    assert main([*base, "--max-steps", "2"]) == 0
    assert main([*base, "--max-steps", "4", "--seed", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len([line for line in err if "error" in line]) == 1 and "--seed 0" in err[-1]
    assert main([*base, "--max-steps", "4", "--seed", "1", "--force-new"]) == 0


def test_motion_sequence_writers_refuse_unwritable_places(tmp_path: Path) -> None:
    from seqmotion.pipeline import MotionSequence

    blocker = tmp_path / "file"
    blocker.write_text("x")
    motion = MotionSequence(np.zeros((8, 263)), np.zeros((8, 22, 3)) + np.linspace(0, 1, 22)[None, :, None],
                            spans=())
    for write in (lambda: motion.save_bvh(blocker / "a.bvh"), lambda: motion.save_json("/proc/seqmotion.json"),
                  lambda: motion.save_npy(blocker / "a.npy"), lambda: motion.render(blocker / "a.mp4")):
        with pytest.raises(SeqmotionError, match=r"cannot write|below"):
            write()


def test_numpy_scalars_are_durations_and_complex_joints_are_refused() -> None:
    from seqmotion.errors import InputError
    from seqmotion.fileio import check_joints
    from seqmotion.pipeline.script import check_seconds

    assert check_seconds(np.float32(2.5)) == 2.5 and check_seconds(np.int64(3)) == 3.0
    with pytest.raises(InputError):
        check_seconds(np.bool_(True))
    with pytest.raises(InputError, match="real numbers"):
        check_joints(np.zeros((4, 22, 3), dtype=np.complex128))


def test_train_removes_a_killed_runs_half_written_files(corpus: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    base = ["train", "autoencoder", "--data", str(corpus), "--preset", "tiny", "-o", str(run)]
    assert main([*base, "--max-steps", "2"]) == 0
    half = run / "state" / ".autoencoder_latest.k1ll3d.tmp.pt"
    half.write_bytes(b"half a checkpoint")
    assert main([*base, "--max-steps", "3"]) == 0
    assert not half.exists()


def test_a_failing_write_is_a_seqmotion_error_and_leaves_nothing(tmp_path: Path) -> None:
    import errno

    from seqmotion.errors import OutputError
    from seqmotion.fileio import atomic_write

    with pytest.raises(OutputError, match="No space left"), atomic_write(tmp_path / "table.md") as handle:
        handle.write("half")
        raise OSError(errno.ENOSPC, "No space left on device")
    assert not list(tmp_path.iterdir())
