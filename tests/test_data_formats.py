"""Data formats: caption lines, split files, the HumanML3D layout and the sequential (ST2M) layout."""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest

import seqmotion.data.sequential as sequential
from seqmotion.data import (
    Caption,
    MotionClip,
    Segment,
    SequentialSample,
    detect_layout,
    find_split_file,
    format_caption_line,
    is_sample_complete,
    load_humanml3d,
    load_mean_std,
    load_sequential,
    parse_caption_line,
    read_caption_file,
    read_split,
    segment_file_name,
    sorted_by_length,
    subclip_name,
    write_humanml3d_clip,
    write_mean_std,
    write_sequential_sample,
    write_split,
)
from seqmotion.errors import DataFormatError, InputError

GOLDEN = Path("/work/shared/reference/humanml3d")
KICK_LINE = (
    "a man kicks something or someone with his left leg.#a/DET man/NOUN kick/VERB something/PRON "
    "or/CCONJ someone/PRON with/ADP his/DET left/ADJ leg/NOUN#0.0#0.0"
)


def random_features(rng: np.random.Generator, frames: int) -> np.ndarray:
    return rng.standard_normal((frames, 263)).astype(np.float32)


def caption(text: str, start_s: float = 0.0, end_s: float = 0.0) -> Caption:
    tokens = tuple(f"{word}/NOUN" for word in text.split())
    return Caption(text=text, tokens=tokens, start_s=start_s, end_s=end_s)


def make_sample(rng: np.random.Generator, name: str, lengths: list[int], labels: bool = False) -> SequentialSample:
    segments = tuple(
        Segment(
            features=random_features(rng, n),
            caption=caption(f"action number {k}"),
            label={"index": k, "family": "walk"} if labels else None,
        )
        for k, n in enumerate(lengths)
    )
    return SequentialSample(name=name, segments=segments)


# --------------------------------------------------------------------------- caption lines


def test_parse_humanml3d_line_and_round_trip():
    parsed = parse_caption_line(KICK_LINE)
    assert parsed.text == "a man kicks something or someone with his left leg."
    assert parsed.tokens[:3] == ("a/DET", "man/NOUN", "kick/VERB")
    assert len(parsed.tokens) == 10
    assert parsed.words[-2:] == ("left", "leg")
    assert parsed.pos_tags[-2:] == ("ADJ", "NOUN")
    assert parsed.is_whole_clip
    assert format_caption_line(parsed) == KICK_LINE
    sub = parse_caption_line("a person jumps#a/DET person/NOUN jump/VERB#1.25#3.5\n")
    assert (sub.start_s, sub.end_s, sub.is_whole_clip) == (1.25, 3.5, False)
    assert parse_caption_line(format_caption_line(sub)) == sub


def test_nan_times_count_as_zero_and_two_field_lines():
    parsed = parse_caption_line("a person waves#a/DET person/NOUN wave/VERB#nan#nan")
    assert (parsed.start_s, parsed.end_s) == (0.0, 0.0)
    short = parse_caption_line("sit down#sit/VERB down/ADP", with_times=False)
    assert short.tokens == ("sit/VERB", "down/ADP")
    assert format_caption_line(short, with_times=False) == "sit down#sit/VERB down/ADP"
    with pytest.raises(InputError, match="cannot store"):
        format_caption_line(parse_caption_line("jump#jump/VERB#1.0#2.0"), with_times=False)


@pytest.mark.parametrize(
    ("line", "with_times", "message"),
    [
        ("a man walks#a/DET man/NOUN walk/VERB#0.0", True, "expected 4"),
        ("a man walks#a/DET man/NOUN walk/VERB#0.0#0.0", False, "expected 2"),
        ("a man walks#a/DET man walk/VERB#0.0#0.0", True, "'man' has no '/'"),
        ("a man walks#a/DET man/NOUN#zero#0.0", True, "start time 'zero' is not a number"),
        ("a man walks#a/DET man/NOUN#0.0#-1.0", True, "must be finite and >= 0"),
        ("a man walks#a/DET man/NOUN#0.0#inf", True, "must be finite and >= 0"),
        ("  #a/DET man/NOUN#0.0#0.0", True, "empty caption"),
        ("a man walks#a/DET man/NOUN/X#0.0#0.0", True, "not of the form 'word/POS'"),
    ],
)
def test_malformed_caption_line_names_file_and_line(tmp_path, line, with_times, message):
    path = tmp_path / "bad.txt"
    good = "fine#fine/ADJ#0.0#0.0" if with_times else "fine#fine/ADJ"
    path.write_text(f"{good}\n{line}\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match=message) as info:
        read_caption_file(path, with_times=with_times)
    assert f"{path}, line 2" in str(info.value)


def test_caption_file_blank_lines(tmp_path):
    path = tmp_path / "c.txt"
    path.write_text("one#one/NUM\ntwo#two/NUM\n\n\n", encoding="utf-8")
    assert [c.text for c in read_caption_file(path, with_times=False)] == ["one", "two"]
    path.write_text("one#one/NUM\n\ntwo#two/NUM\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match="line 2: blank line"):
        read_caption_file(path, with_times=False)
    path.write_text("\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match="no caption lines"):
        read_caption_file(path, with_times=False)
    with pytest.raises(DataFormatError, match="not found"):
        read_caption_file(tmp_path / "missing.txt")


def test_caption_constructor_rejects_bad_values():
    with pytest.raises(InputError):
        Caption(text="a#b", tokens=())
    with pytest.raises(InputError):
        Caption(text="walk", tokens=("walk",))
    with pytest.raises(InputError):
        Caption(text="walk", tokens="walk/VERB")
    with pytest.raises(InputError):
        Caption(text="walk", tokens=("walk/VERB",), start_s=float("nan"))
    listed = Caption(text="walk", tokens=["walk/VERB"], start_s=np.float32(1.5))
    assert listed.tokens == ("walk/VERB",) and listed.start_s == 1.5 and type(listed.start_s) is float


# --------------------------------------------------------------------------- typed samples


def test_segment_features_are_private_read_only_float32():
    source = np.random.default_rng(0).standard_normal((30, 263))  # float64, writable
    segment = Segment(features=source, caption=caption("walk"))
    assert segment.features.dtype == np.float32 and segment.length == 30
    assert not segment.features.flags.writeable
    with pytest.raises(ValueError):
        segment.features[0, 0] = 1.0
    source[0, 0] = 123.0  # the caller's array stays theirs
    assert segment.features[0, 0] != np.float32(123.0)
    label = {"side": "left"}
    labelled = Segment(features=segment.features, caption=caption("wave"), label=label)
    label["side"] = "right"
    assert labelled.label == {"side": "left"}
    assert labelled.features is segment.features  # already immutable: shared, not copied
    with pytest.raises(InputError, match=r"shape \(T, 263\)"):
        Segment(features=np.zeros((10, 262)), caption=caption("walk"))
    with pytest.raises(InputError, match="NaN"):
        Segment(features=np.full((10, 263), np.nan), caption=caption("walk"))


def test_pairs_lengths_and_sorting():
    rng = np.random.default_rng(1)
    sample = make_sample(rng, "seq7", [20, 35, 12])
    assert sample.length == 67 and sample.segment_lengths == (20, 35, 12) and sample.max_segment_length == 35
    pairs = sample.pairs()
    assert [p.name for p in pairs] == ["seq7_P0", "seq7_P1"]
    assert [p.segment_lengths for p in pairs] == [(20, 35), (35, 12)]
    assert pairs[1].segments[0] is sample.segments[1]
    assert pairs[1].captions == (sample.captions[1], sample.captions[2])
    np.testing.assert_array_equal(sample.concatenated_features()[20:55], sample.segments[1].features)
    assert make_sample(rng, "single", [10]).pairs() == ()
    a, b, c = make_sample(rng, "a", [30]), make_sample(rng, "b", [10]), make_sample(rng, "c", [30, 5])
    assert [s.name for s in sorted_by_length([a, b, c])] == ["b", "a", "c"]
    by_max = sorted_by_length([c, a, b], key=lambda s: s.max_segment_length)
    assert [s.name for s in by_max] == ["b", "c", "a"]  # ties keep input order
    with pytest.raises(InputError):
        SequentialSample(name="bad/name", segments=sample.segments)
    with pytest.raises(InputError):
        SequentialSample(name="empty", segments=())


# --------------------------------------------------------------------------- split files


def test_split_files(tmp_path):
    write_split(tmp_path, "train", ["b", "a", "M000001"])
    assert read_split(tmp_path / "train.txt") == ("b", "a", "M000001")
    (tmp_path / "train_val.txt").write_text("x\n", encoding="utf-8")
    assert find_split_file(tmp_path, "train").name == "train.txt"
    (tmp_path / "train.txt").unlink()
    (tmp_path / "train_4231.txt").write_text("x\n", encoding="utf-8")
    assert find_split_file(tmp_path, "train").name == "train_4231.txt"  # train_val is never 'train'
    (tmp_path / "train_12.txt").write_text("x\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match="several split files"):
        find_split_file(tmp_path, "train")
    assert find_split_file(tmp_path, "train", "train_12.txt").name == "train_12.txt"
    with pytest.raises(DataFormatError, match="no split file for 'test'"):
        find_split_file(tmp_path, "test")
    (tmp_path / "dup.txt").write_text("a\nb\na\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"dup\.txt, line 3: 'a' already listed on line 1"):
        read_split(tmp_path / "dup.txt")
    with pytest.raises(InputError):
        write_split(tmp_path, "test", ["a", "a"])
    with pytest.raises(InputError):
        write_split(tmp_path, "test", ["has space"])


# --------------------------------------------------------------------------- HumanML3D layout


def test_humanml3d_round_trip_keeps_split_order(tmp_path):
    rng = np.random.default_rng(2)
    clips = [
        MotionClip(name=name, features=random_features(rng, n), captions=(caption("a man walks"), caption("walk")))
        for name, n in (("000002", 120), ("M000002", 60), ("000001", 45))
    ]
    for clip in clips:
        write_humanml3d_clip(tmp_path, clip)
    write_split(tmp_path, "test", [c.name for c in clips])
    loaded = load_humanml3d(tmp_path, "test")
    assert [c.name for c in loaded] == ["000002", "M000002", "000001"]  # not sorted by length
    for original, back in zip(clips, loaded, strict=True):
        np.testing.assert_array_equal(back.features, original.features)
        assert back.captions == original.captions
        assert not back.features.flags.writeable
    assert (tmp_path / "texts" / "000001.txt").read_text(encoding="utf-8").splitlines()[0] == (
        "a man walks#a/NOUN man/NOUN walks/NOUN#0.0#0.0"
    )


def write_raw_clip(root: Path, clip_id: str, features: np.ndarray, lines: list[str]) -> None:
    (root / "new_joint_vecs").mkdir(parents=True, exist_ok=True)
    (root / "texts").mkdir(parents=True, exist_ok=True)
    np.save(root / "new_joint_vecs" / f"{clip_id}.npy", features)
    (root / "texts" / f"{clip_id}.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")


def test_humanml3d_subclips_are_deterministic_items(tmp_path):
    rng = np.random.default_rng(3)
    features = random_features(rng, 150)
    lines = [
        "a person walks#a/DET person/NOUN walk/VERB#0.0#0.0",
        "a person jumps#a/DET person/NOUN jump/VERB#1.0#4.0",  # frames 20:80, kept
        "a person waves#a/DET person/NOUN wave/VERB#0.5#1.5",  # frames 10:30, 20 < 40: dropped
        "a person runs#a/DET person/NOUN run/VERB#nan#nan",  # NaN = whole clip
        "a person sits#a/DET person/NOUN sit/VERB#2.33#9.0",  # frames int(46.6)=46 : 180 -> 46:150
    ]
    write_raw_clip(tmp_path, "000010", features, lines)
    write_split(tmp_path, "train", ["000010"])
    loaded = load_humanml3d(tmp_path, "train")
    assert [c.name for c in loaded] == ["000010", "000010#1", "000010#4"]
    assert subclip_name("000010", 4) == "000010#4"
    whole, jump, sit = loaded
    assert [c.text for c in whole.captions] == ["a person walks", "a person runs"]
    np.testing.assert_array_equal(whole.features, features)
    np.testing.assert_array_equal(jump.features, features[20:80])
    np.testing.assert_array_equal(sit.features, features[46:150])
    assert jump.captions[0].text == "a person jumps" and jump.captions[0].is_whole_clip
    again = load_humanml3d(tmp_path, "train")
    assert [c.name for c in again] == [c.name for c in loaded]
    # Each sub-clip passes the window on its own length: the 60-frame 'jumps' item fails min_len=61.
    assert [c.name for c in load_humanml3d(tmp_path, "train", min_len=61)] == ["000010", "000010#4"]
    assert load_humanml3d(tmp_path, "train", max_len=150) == []  # 150 frames: the clip and its parts go


def test_humanml3d_length_window_gates_clip_and_its_subclips(tmp_path):
    rng = np.random.default_rng(4)
    sub_line = "a person jumps#a/DET person/NOUN jump/VERB#0.0#3.0"
    whole_line = "a person walks#a/DET person/NOUN walk/VERB#0.0#0.0"
    write_raw_clip(tmp_path, "short", random_features(rng, 39), [whole_line])
    write_raw_clip(tmp_path, "edge", random_features(rng, 40), [whole_line])
    write_raw_clip(tmp_path, "long", random_features(rng, 200), [whole_line, sub_line])
    write_raw_clip(tmp_path, "only_sub", random_features(rng, 100), [sub_line])
    write_split(tmp_path, "val", ["short", "edge", "long", "only_sub"])
    # 200 frames is outside [40, 200), and T2M then drops its 60-frame sub-clip too.
    assert [c.name for c in load_humanml3d(tmp_path, "val")] == ["edge", "only_sub#0"]
    assert [c.name for c in load_humanml3d(tmp_path, "val", max_len=None)] == [
        "edge",
        "long",
        "long#1",
        "only_sub#0",
    ]


def test_humanml3d_nan_file_raises_or_is_skipped(tmp_path, caplog):
    rng = np.random.default_rng(5)
    bad = random_features(rng, 60)
    bad[10, 5] = np.nan
    write_raw_clip(tmp_path, "007975", bad, [KICK_LINE])
    write_raw_clip(tmp_path, "000001", random_features(rng, 60), [KICK_LINE])
    write_split(tmp_path, "test", ["007975", "000001"])
    with pytest.raises(DataFormatError, match=r"007975\.npy: features contain NaN"):
        load_humanml3d(tmp_path, "test")
    with caplog.at_level(logging.WARNING, logger="seqmotion.data.humanml3d"):
        loaded = load_humanml3d(tmp_path, "test", skip_nan=True)
    assert [c.name for c in loaded] == ["000001"]
    assert any("007975.npy" in record.getMessage() for record in caplog.records)


def test_humanml3d_malformed_dataset_errors_name_the_file(tmp_path):
    rng = np.random.default_rng(6)
    with pytest.raises(DataFormatError, match="root not found"):
        load_humanml3d(tmp_path / "nowhere")
    (tmp_path / "texts").mkdir()
    with pytest.raises(DataFormatError, match="new_joint_vecs"):
        load_humanml3d(tmp_path)
    write_raw_clip(tmp_path, "000001", random_features(rng, 60), [KICK_LINE])
    with pytest.raises(DataFormatError, match="no split file for 'test'"):
        load_humanml3d(tmp_path)

    write_split(tmp_path, "test", ["000001", "000002"])
    with pytest.raises(DataFormatError, match=r"file not found: .*000002\.npy"):
        load_humanml3d(tmp_path)

    np.save(tmp_path / "new_joint_vecs" / "000002.npy", np.zeros((60, 22, 3), np.float32))
    with pytest.raises(DataFormatError, match=r"000002\.npy: expected features of shape \(T, 263\)"):
        load_humanml3d(tmp_path)

    np.save(tmp_path / "new_joint_vecs" / "000002.npy", random_features(rng, 60))
    with pytest.raises(DataFormatError, match=r"caption file not found: .*000002\.txt"):
        load_humanml3d(tmp_path)

    (tmp_path / "texts" / "000002.txt").write_text("a man walks#a/DET man/NOUN\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"000002\.txt, line 1: expected 4"):
        load_humanml3d(tmp_path)

    (tmp_path / "new_joint_vecs" / "000002.npy").write_bytes(b"not an npy file")
    with pytest.raises(DataFormatError, match=r"000002\.npy"):
        load_humanml3d(tmp_path)


def test_golden_humanml3d_clip_loads_through_the_layout(tmp_path):
    (tmp_path / "new_joint_vecs").mkdir()
    shutil.copy(GOLDEN / "012314_new_joint_vecs.npy", tmp_path / "new_joint_vecs" / "012314.npy")
    (tmp_path / "texts").mkdir()
    (tmp_path / "texts" / "012314.txt").write_text(
        KICK_LINE + "\nthe person kicks with the left leg#the/DET person/NOUN kick/VERB#1.0#5.0\n",
        encoding="utf-8",
    )
    shutil.copy(GOLDEN / "Mean.npy", tmp_path / "Mean.npy")
    shutil.copy(GOLDEN / "Std.npy", tmp_path / "Std.npy")
    write_split(tmp_path, "test", ["012314"])

    clips = load_humanml3d(tmp_path, "test")
    reference = np.load(GOLDEN / "012314_new_joint_vecs.npy")
    assert [c.name for c in clips] == ["012314", "012314#1"]
    assert clips[0].length == 170 and clips[1].length == 80
    np.testing.assert_array_equal(clips[0].features, reference)
    np.testing.assert_array_equal(clips[1].features, reference[20:100])
    kick = clips[0].captions[0]
    assert kick.words == ("a", "man", "kick", "something", "or", "someone", "with", "his", "left", "leg")
    assert kick.pos_tags[2] == "VERB"
    mean, std = load_mean_std(tmp_path)
    np.testing.assert_array_equal(mean, np.load(GOLDEN / "Mean.npy"))
    np.testing.assert_array_equal(std, np.load(GOLDEN / "Std.npy"))
    assert mean.shape == (263,) and not std.flags.writeable


def test_mean_std_validation(tmp_path):
    mean = np.linspace(-1, 1, 263)
    std = np.linspace(0.1, 1, 263)
    write_mean_std(tmp_path, mean, std)
    loaded_mean, loaded_std = load_mean_std(tmp_path)
    np.testing.assert_allclose(loaded_mean, mean, rtol=1e-6)
    np.testing.assert_allclose(loaded_std, std, rtol=1e-6)
    bad_std = std.copy()
    bad_std[7] = 0.0
    np.save(tmp_path / "Std.npy", bad_std)
    with pytest.raises(DataFormatError, match=r"Std\.npy: std must be > 0, but 1 dims are not \(first: 7\)"):
        load_mean_std(tmp_path)
    np.save(tmp_path / "Std.npy", std[:262])
    with pytest.raises(DataFormatError, match=r"Std\.npy: expected shape \(263,\)"):
        load_mean_std(tmp_path)
    nan_mean = mean.copy()
    nan_mean[0] = np.nan
    np.save(tmp_path / "Mean.npy", nan_mean)
    with pytest.raises(DataFormatError, match=r"Mean\.npy: contains NaN"):
        load_mean_std(tmp_path)
    (tmp_path / "Mean.npy").unlink()
    with pytest.raises(DataFormatError, match=r"file not found: .*Mean\.npy"):
        load_mean_std(tmp_path)
    with pytest.raises(InputError):
        write_mean_std(tmp_path, mean, np.zeros(263))


# --------------------------------------------------------------------------- sequential layout


def test_sequential_round_trip_three_segments_with_labels(tmp_path):
    rng = np.random.default_rng(7)
    samples = [make_sample(rng, "s1", [40, 25, 60], labels=True), make_sample(rng, "s0", [30, 31])]
    for sample in samples:
        write_sequential_sample(tmp_path, sample)
    write_split(tmp_path, "train", ["s1", "s0"])
    assert sorted(p.name for p in (tmp_path / "joint_vecs").iterdir()) == [
        "s0_C000.npy",
        "s0_C001.npy",
        "s1_C000.npy",
        "s1_C001.npy",
        "s1_C002.npy",
    ]
    assert (tmp_path / "texts" / "s1.txt").read_text(encoding="utf-8").splitlines() == [
        "action number 0#action/NOUN number/NOUN 0/NOUN",
        "action number 1#action/NOUN number/NOUN 1/NOUN",
        "action number 2#action/NOUN number/NOUN 2/NOUN",
    ]
    assert not (tmp_path / "labels" / "s0.json").exists()
    loaded = load_sequential(tmp_path, "train")
    assert [s.name for s in loaded] == ["s1", "s0"]
    for original, back in zip(samples, loaded, strict=True):
        assert back.segment_lengths == original.segment_lengths
        assert back.captions == original.captions
        for a, b in zip(original.segments, back.segments, strict=True):
            np.testing.assert_array_equal(b.features, a.features)
            assert b.label == a.label
    assert loaded[0].segments[2].label == {"index": 2, "family": "walk"}
    assert [p.name for p in loaded[0].pairs()] == ["s1_P0", "s1_P1"]
    assert loaded[0].pairs()[1].segment_lengths == (25, 60)


def test_sequential_length_window_applies_to_every_segment(tmp_path):
    rng = np.random.default_rng(8)
    for sample in (make_sample(rng, "a", [40, 100]), make_sample(rng, "b", [10, 50]), make_sample(rng, "c", [50])):
        write_sequential_sample(tmp_path, sample)
    write_split(tmp_path, "test", ["a", "b", "c"])
    assert [s.name for s in load_sequential(tmp_path, "test")] == ["a", "b", "c"]
    assert [s.name for s in load_sequential(tmp_path, "test", min_len=20)] == ["a", "c"]
    assert [s.name for s in load_sequential(tmp_path, "test", min_len=20, max_len=100)] == ["c"]
    with pytest.raises(InputError):
        load_sequential(tmp_path, "test", min_len=10, max_len=10)


@pytest.mark.parametrize(
    ("motion_dir", "text_dir", "split_file"),
    [
        ("BABEL_TEACH_joint_vecs_2", "BABEL_TEACH_texts", "test_2000.txt"),
        ("STDM_joint_vecs_2", "STDM_texts_5289", "test_793.txt"),
    ],
)
def test_paper_directory_names_are_detected(tmp_path, motion_dir, text_dir, split_file):
    rng = np.random.default_rng(9)
    sample = make_sample(rng, "0042", [36, 48])
    write_sequential_sample(tmp_path, sample, motion_dir=motion_dir, text_dir=text_dir)
    (tmp_path / split_file).write_text("0042\n", encoding="utf-8")
    layout = detect_layout(tmp_path)
    assert (layout.motion_dir.name, layout.text_dir.name) == (motion_dir, text_dir)
    loaded = load_sequential(tmp_path, "test")  # finds test_<N>.txt by itself
    assert [s.name for s in loaded] == ["0042"]
    np.testing.assert_array_equal(loaded[0].segments[1].features, sample.segments[1].features)
    explicit = load_sequential(tmp_path, "ignored", split_file=split_file, motion_dir=motion_dir, text_dir=text_dir)
    assert explicit[0].captions == sample.captions


def test_ambiguous_or_missing_folders(tmp_path):
    (tmp_path / "A_joint_vecs").mkdir()
    (tmp_path / "B_joint_vecs").mkdir()
    (tmp_path / "texts").mkdir()
    with pytest.raises(DataFormatError, match="several motion folders"):
        detect_layout(tmp_path)
    assert detect_layout(tmp_path, motion_dir="B_joint_vecs").motion_dir.name == "B_joint_vecs"
    with pytest.raises(DataFormatError, match="motion folder not found"):
        detect_layout(tmp_path, motion_dir="C_joint_vecs")
    (tmp_path / "texts").rmdir()
    with pytest.raises(DataFormatError, match="no text folder"):
        detect_layout(tmp_path, motion_dir="A_joint_vecs")


def test_half_written_sample_is_rejected_or_skipped(tmp_path, caplog):
    rng = np.random.default_rng(10)
    write_sequential_sample(tmp_path, make_sample(rng, "done", [20, 20]))
    write_sequential_sample(tmp_path, make_sample(rng, "partial", [20, 20]))
    (tmp_path / "texts" / "partial.txt").unlink()  # what an interrupted writer leaves
    write_split(tmp_path, "train", ["done", "partial"])
    layout = detect_layout(tmp_path)
    assert is_sample_complete(layout, "done") and not is_sample_complete(layout, "partial")
    with pytest.raises(DataFormatError, match=r"partial\.txt not found: sample 'partial'"):
        load_sequential(tmp_path, "train")
    with caplog.at_level(logging.WARNING, logger="seqmotion.data.sequential"):
        loaded = load_sequential(tmp_path, "train", skip_incomplete=True)
    assert [s.name for s in loaded] == ["done"]
    assert any("partial" in record.getMessage() for record in caplog.records)


def test_rewriting_a_sample_removes_stale_segments_and_labels(tmp_path):
    rng = np.random.default_rng(11)
    write_sequential_sample(tmp_path, make_sample(rng, "x", [20, 20, 20, 20], labels=True))
    shorter = make_sample(rng, "x", [15, 25])
    write_sequential_sample(tmp_path, shorter)
    assert sorted(p.name for p in (tmp_path / "joint_vecs").iterdir()) == ["x_C000.npy", "x_C001.npy"]
    assert not (tmp_path / "labels" / "x.json").exists()
    write_split(tmp_path, "test", ["x"])
    (loaded,) = load_sequential(tmp_path, "test")
    assert loaded.segment_lengths == (15, 25)
    assert [seg.label for seg in loaded.segments] == [None, None]
    assert not list(tmp_path.rglob("*.tmp*"))  # atomic writes leave no temporary files


def test_sequential_malformed_cases_name_the_file(tmp_path):
    rng = np.random.default_rng(12)
    write_sequential_sample(tmp_path, make_sample(rng, "m", [20, 20], labels=True))
    write_split(tmp_path, "test", ["m"])
    text = tmp_path / "texts" / "m.txt"
    original_text = text.read_text(encoding="utf-8")

    text.write_text(original_text + "extra line#extra/ADJ\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"m\.txt has 3 caption lines but .* 2 consecutive segment files"):
        load_sequential(tmp_path, "test")

    text.write_text("one#one/NUM#0.0#0.0\ntwo#two/NUM\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"m\.txt, line 1: expected 2"):
        load_sequential(tmp_path, "test")
    text.write_text(original_text, encoding="utf-8")

    labels = tmp_path / "labels" / "m.json"
    labels.write_text(json.dumps([{"a": 1}]), encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"m\.json: expected a JSON list of 2 labels"):
        load_sequential(tmp_path, "test")
    labels.write_text("{not json", encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"cannot read label file .*m\.json"):
        load_sequential(tmp_path, "test")
    labels.unlink()

    segment = tmp_path / "joint_vecs" / segment_file_name("m", 1)
    np.save(segment, np.zeros((20, 251), np.float32))
    with pytest.raises(DataFormatError, match=r"m_C001\.npy: expected features of shape"):
        load_sequential(tmp_path, "test")
    nan_features = random_features(rng, 20)
    nan_features[3, 3] = np.nan
    np.save(segment, nan_features)
    with pytest.raises(DataFormatError, match=r"m_C001\.npy: features contain NaN"):
        load_sequential(tmp_path, "test")
    segment.unlink()
    with pytest.raises(DataFormatError, match="1 consecutive segment files"):
        load_sequential(tmp_path, "test")


def test_writer_validates_before_touching_files(tmp_path):
    rng = np.random.default_rng(13)
    timed = Segment(features=random_features(rng, 10), caption=caption("jump", 1.0, 2.0))
    with pytest.raises(InputError, match="cannot store"):
        write_sequential_sample(tmp_path, SequentialSample(name="t", segments=(timed,)))
    unserialisable = Segment(features=random_features(rng, 10), caption=caption("jump"), label={"x": {1, 2}})
    with pytest.raises(InputError, match="not JSON-serialisable"):
        write_sequential_sample(tmp_path, SequentialSample(name="u", segments=(unserialisable,)))
    assert not list(tmp_path.rglob("*"))


def test_interrupted_rewrite_never_loads_a_mix_of_old_and_new(tmp_path, monkeypatch):
    rng = np.random.default_rng(14)
    write_sequential_sample(tmp_path, make_sample(rng, "x", [20, 20]))
    write_split(tmp_path, "test", ["x"])
    real_save = sequential.save_npy
    calls = []

    def crash_on_second_segment(path, array):
        calls.append(path)
        if len(calls) == 2:
            raise RuntimeError("simulated crash")
        real_save(path, array)

    monkeypatch.setattr(sequential, "save_npy", crash_on_second_segment)
    with pytest.raises(RuntimeError, match="simulated crash"):
        write_sequential_sample(tmp_path, make_sample(rng, "x", [30, 30]))
    # C000 is new (30 frames), C001 still old (20 frames): the missing text keeps that mix out.
    assert np.load(tmp_path / "joint_vecs" / "x_C000.npy").shape == (30, 263)
    assert np.load(tmp_path / "joint_vecs" / "x_C001.npy").shape == (20, 263)
    assert not is_sample_complete(detect_layout(tmp_path), "x")
    with pytest.raises(DataFormatError, match="not completely written"):
        load_sequential(tmp_path, "test")
    assert load_sequential(tmp_path, "test", skip_incomplete=True) == []
