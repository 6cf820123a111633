"""SequentialMotionPipeline, MotionSequence, streaming sessions, scripts, slerp and ``seqmotion generate``.

A tiny-preset model with random weights is saved in the model-folder format; most tests use
the fake text encoders of ``model_fakes``, one loads the real bundled MiniLM.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from model_fakes import fake_cache
from seqmotion.cli import main
from seqmotion.errors import CheckpointError, DataFormatError, InputError
from seqmotion.model import LengthEstimator, ModelConfig, SequentialMotionGenerator
from seqmotion.modelio.checkpoint import load_weights, save_weights
from seqmotion.modelio.pretrained import GENERATOR_FILE, LENGTH_FILE, MODEL_CONFIG_FILE, save_normalizer
from seqmotion.pipeline import (
    GenerationOptions,
    GenerationOutput,
    GenerationSession,
    MotionSequence,
    ScriptItem,
    SequentialMotionPipeline,
    load_script,
    parse_script,
)
from seqmotion.pipeline import pipeline as pipeline_module
from seqmotion.pipeline.options import DEFAULT_TEMPERATURE, MAX_NUM_SAMPLES, MAX_SEED
from seqmotion.pipeline.script import MAX_SEGMENTS, parse_item, plan_segments, seconds_to_snippets, split_snippets
from seqmotion.pipeline.slerp import fill_gap, fill_gaps
from seqmotion.pipeline.stream import GenerationStream
from seqmotion.representation import Normalizer, features_to_joints, layout
from seqmotion.rotations import cont6d_to_quat, qinv, qrot, quat_to_cont6d

TEXTS = ("a person walks forward", "he sits down on a chair", "then waves with the left hand")


def write_model_folder(folder: Path, preset: str = "tiny", with_length: bool = True, seed: int = 0,
                       fusion_previous_words: bool = False) -> Path:
    """A model folder with randomly initialised weights and a unit normaliser."""
    config = dataclasses.replace(ModelConfig.preset(preset), fusion_previous_words=fusion_previous_words)
    folder.mkdir(parents=True, exist_ok=True)
    config.save(folder / MODEL_CONFIG_FILE)
    torch.manual_seed(seed)
    save_weights(folder / GENERATOR_FILE, SequentialMotionGenerator(config).state_dict())
    if with_length:
        save_weights(folder / LENGTH_FILE, LengthEstimator(config).state_dict())
    save_normalizer(folder, Normalizer(np.zeros(263), np.ones(263)))
    return folder


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory) -> Path:
    return write_model_folder(tmp_path_factory.mktemp("tiny_model"))


@pytest.fixture(scope="module")
def pipe(model_dir) -> SequentialMotionPipeline:
    config = ModelConfig.load(model_dir / MODEL_CONFIG_FILE)
    return SequentialMotionPipeline.from_pretrained(model_dir, device="cpu", text_features=fake_cache(config))


class CallRecorder:
    """Wraps ``generate_segment`` to record what each model segment was conditioned on."""

    def __init__(self, model: SequentialMotionGenerator) -> None:
        self.calls: list[dict] = []
        self._generate = model.generate_segment

    def __call__(self, texts, num_snippets, prev_texts=None, prev_codes=None, prev_lengths=None, **kwargs):
        result = self._generate(texts, num_snippets, prev_texts=prev_texts, prev_codes=prev_codes,
                                prev_lengths=prev_lengths, **kwargs)
        self.calls.append({"texts": list(texts), "num_snippets": torch.as_tensor(num_snippets).tolist(),
                           "prev_texts": prev_texts, "prev_codes": prev_codes, "codes": result.codes})
        return result


@pytest.fixture()
def recorder(pipe, monkeypatch) -> CallRecorder:
    spy = CallRecorder(pipe.model)
    monkeypatch.setattr(pipe.model, "generate_segment", spy)
    return spy


# Scripts and durations ---------------------------------------------------------------------


def test_parse_items_and_scripts(tmp_path) -> None:
    assert parse_item("a person walks forward#4") == ScriptItem("a person walks forward", 4.0)
    assert parse_item("  sit  down ") == ScriptItem("sit down", None)
    # The duration is after the last '#', so a text may contain one.
    assert parse_item("press button #2 twice#2.5") == ScriptItem("press button #2 twice", 2.5)
    script = "// warm up\nwalk forward#4\n\n   \n// now sit\nsit down#3\nwave\n"
    assert parse_script(script) == (ScriptItem("walk forward", 4.0), ScriptItem("sit down", 3.0),
                                    ScriptItem("wave", None))
    path = tmp_path / "script.txt"
    path.write_text(script, encoding="utf-8")
    assert load_script(path) == parse_script(script)


@pytest.mark.parametrize("entry, message", [
    ("#4", "empty"),
    ("   ", "empty"),
    ("walk#", "no duration"),
    ("walk#fast", "not a number"),
    ("walk#0", "positive"),
    ("walk#-3", "positive"),
    ("walk#nan", "finite"),
    ("walk#inf", "finite"),
    ("walk#0.4", "shortest"),
    ("walk#61", "at most 60"),
    ("walk#1e9", "at most 60"),
])
def test_bad_script_entries_are_rejected(entry, message) -> None:
    with pytest.raises(InputError, match=message):
        parse_item(entry)


def test_bad_script_files(tmp_path) -> None:
    with pytest.raises(DataFormatError, match="not found"):
        load_script(tmp_path / "missing.txt")
    (tmp_path / "comments.txt").write_text("// nothing\n\n", encoding="utf-8")
    with pytest.raises(InputError, match="no text lines"):
        load_script(tmp_path / "comments.txt")
    (tmp_path / "binary.txt").write_bytes(b"\xff\xfe\x00walk")
    with pytest.raises(DataFormatError, match="UTF-8"):
        load_script(tmp_path / "binary.txt")
    (tmp_path / "bad_line.txt").write_text("walk#4\nsit#zero\n", encoding="utf-8")
    with pytest.raises(InputError, match="line 2"):
        load_script(tmp_path / "bad_line.txt")


def test_durations_become_snippets_and_long_texts_split_evenly() -> None:
    assert seconds_to_snippets(4.0) == 20  # 80 frames
    assert seconds_to_snippets(9.8) == 49  # one full segment, 196 frames
    assert seconds_to_snippets(2.5) == 13  # 12.5 snippets round half up
    assert seconds_to_snippets(1.0) == 5
    assert split_snippets(49, 49) == (49,)
    assert split_snippets(50, 49) == (25, 25)
    assert split_snippets(300, 49) == (43, 43, 43, 43, 43, 43, 42)
    plan = plan_segments([ScriptItem("walk", 4.0), ScriptItem("run", 60.0), ScriptItem("sit")], 49)
    assert plan == ((20,), (43, 43, 43, 43, 43, 43, 42), None)


def test_too_many_segments_are_rejected_up_front(pipe, recorder) -> None:
    many = [ScriptItem(f"step {i}", 9.8) for i in range(MAX_SEGMENTS + 1)]
    with pytest.raises(InputError, match=f"at most {MAX_SEGMENTS}"):
        plan_segments(many, 49)
    with pytest.raises(InputError, match="model segments"):
        pipe(["walk"] * 2000, [9.8] * 2000)
    assert recorder.calls == []  # nothing was generated before the error


@pytest.mark.parametrize("texts, durations, message", [
    ([], None, "at least one text"),
    (["walk", ""], [2, 2], "empty"),
    (["walk", "sit"], [2], "2 texts but 1 durations"),
    (["walk"], [0], "positive"),
    (["walk"], [float("nan")], "finite"),
    (["walk"], [600], "at most 60"),
    (["walk"], ["4"], "number of seconds"),
    ("walk forward", None, "not one string"),
])
def test_bad_pipeline_input(pipe, recorder, texts, durations, message) -> None:
    with pytest.raises(InputError, match=message):
        pipe(texts, durations)
    assert recorder.calls == []


# Generation options ------------------------------------------------------------------------


@pytest.mark.parametrize("field, value, message", [
    ("seed", -1, rf"seed must be in \[0, {MAX_SEED}\], got -1"),
    ("seed", 2**64, rf"seed must be in \[0, {MAX_SEED}\], got {2**64}"),
    ("seed", "0", "seed must be an integer or None, got '0'"),
    ("seed", 1.0, "seed must be an integer or None, got 1.0"),
    ("seed", True, "seed must be an integer or None, got True"),
    ("num_samples", 0, rf"num_samples must be an integer in \[1, {MAX_NUM_SAMPLES}\], got 0"),
    ("num_samples", -1, rf"num_samples must be an integer in \[1, {MAX_NUM_SAMPLES}\], got -1"),
    ("num_samples", MAX_NUM_SAMPLES + 1, rf"in \[1, {MAX_NUM_SAMPLES}\], got {MAX_NUM_SAMPLES + 1}"),
    ("num_samples", 10_000, "num_samples must be an integer"),
    ("num_samples", 1.5, "num_samples must be an integer .*, got 1.5"),
    ("num_samples", True, "num_samples must be an integer .*, got True"),
    ("num_samples", "2", "num_samples must be an integer .*, got '2'"),
    ("temperature", -0.1, r"temperature must be in \[0, "),
    ("temperature", 2.5, r"temperature must be in \[0, "),
    ("temperature", float("nan"), r"temperature must be in \[0, "),
    ("temperature", "hot", "temperature must be a number, got 'hot'"),
    ("temperature", True, "temperature must be a number, got True"),
    ("decoding", "both", "decoding must be one of joint, segment, got 'both'"),
    ("decoding", "Joint", "decoding must be one of joint, segment, got 'Joint'"),
    ("decoding", None, "decoding must be one of joint, segment, got None"),
    ("slerp", 1, "slerp must be True or False, got 1"),
    ("slerp", "yes", "slerp must be True or False, got 'yes'"),
    ("linear_slerp", 0, "linear_slerp must be True or False, got 0"),
    ("resolve_references", None, "resolve_references must be True or False, got None"),
    ("foot_lock", 1, "foot_lock must be True or False, got 1"),
])
def test_bad_generation_options_say_which_field_and_why(field, value, message) -> None:
    with pytest.raises(InputError, match=message):
        GenerationOptions(**{field: value})
    with pytest.raises(InputError, match=message):  # replace checks its changes the same way
        GenerationOptions().replace(**{field: value})


def test_generation_options_defaults_and_normalised_values() -> None:
    options = GenerationOptions()
    assert (options.seed, options.num_samples, options.temperature, options.decoding) == (0, 1, DEFAULT_TEMPERATURE,
                                                                                           "joint")
    assert (options.slerp, options.linear_slerp, options.resolve_references, options.foot_lock) == (
        False, False, True, True)
    # numpy scalars are accepted and stored as Python numbers; the extremes are in range.
    exact = GenerationOptions(seed=np.int64(7), num_samples=np.int32(MAX_NUM_SAMPLES), temperature=np.float32(0.5))
    assert type(exact.seed) is int and type(exact.num_samples) is int and type(exact.temperature) is float
    assert (exact.seed, exact.num_samples, exact.temperature) == (7, MAX_NUM_SAMPLES, 0.5)
    assert GenerationOptions(seed=MAX_SEED, temperature=0).seed == MAX_SEED
    assert GenerationOptions(seed=None).seed is None  # drawn when generation starts


def test_generation_options_are_frozen() -> None:
    options = GenerationOptions(seed=3)
    for field, value in (("seed", 4), ("num_samples", 2), ("decoding", "segment"), ("slerp", True)):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(options, field, value)
    assert options == GenerationOptions(seed=3) and hash(options) == hash(GenerationOptions(seed=3))


def test_linear_slerp_needs_slerp() -> None:
    with pytest.raises(InputError, match=r"linear_slerp .* needs slerp=True"):
        GenerationOptions(linear_slerp=True)
    with pytest.raises(InputError, match="needs slerp=True"):
        GenerationOptions(slerp=True, linear_slerp=True).replace(slerp=False)
    assert GenerationOptions(slerp=True, linear_slerp=True).linear_slerp


def test_generation_options_replace_with_seed_and_decodes_jointly() -> None:
    options = GenerationOptions(seed=1, temperature=0.5)
    changed = options.replace(seed=2, num_samples=3)
    assert (changed.seed, changed.num_samples, changed.temperature) == (2, 3, 0.5)
    assert (options.seed, options.num_samples) == (1, 1)  # a copy: the original is unchanged
    for unknown in ("sead", "joint_decoding", "durations"):
        with pytest.raises(TypeError):
            options.replace(**{unknown: 1})
    assert options.with_seed() is options  # a concrete seed is kept
    drawn = GenerationOptions(seed=None, temperature=0.5).with_seed()
    assert isinstance(drawn.seed, int) and 0 <= drawn.seed <= MAX_SEED and drawn.temperature == 0.5
    assert GenerationOptions().decodes_jointly
    assert not GenerationOptions(decoding="segment").decodes_jointly
    assert not GenerationOptions(slerp=True).decodes_jointly  # slerp implies segment decoding


# Generation output -------------------------------------------------------------------------


def test_generation_output_holds_every_sample(pipe) -> None:
    options = GenerationOptions(seed=6, num_samples=3)
    output = pipe(list(TEXTS[:2]), [1, 2], options)
    assert isinstance(output, GenerationOutput) and len(output) == 3 and output.seed == 6
    assert all(isinstance(m, MotionSequence) for m in output)
    assert list(output) == list(output.motions) and isinstance(output.motions, tuple)
    assert output[0] is output.motions[0] and output[-1] is output.motions[2]
    assert [m.sample for m in output] == [0, 1, 2] and {m.seed for m in output} == {6}
    with pytest.raises(IndexError):
        output[3]
    assert "3 motion(s)" in repr(output) and "seed=6" in repr(output)
    # The same options again: the same motions.
    again = pipe(list(TEXTS[:2]), [1, 2], options)
    assert again.seed == output.seed and len(again) == len(output)
    for m, n in zip(output, again, strict=True):
        np.testing.assert_array_equal(m.features, n.features)
        assert m.spans == n.spans
    with pytest.raises(InputError, match="at least one motion"):
        GenerationOutput(motions=(), options=GenerationOptions())


def test_generation_output_records_a_drawn_seed(pipe) -> None:
    options = GenerationOptions(seed=None, num_samples=2)
    output = pipe(list(TEXTS[:2]), [1, 1], options)
    assert isinstance(output.seed, int) and 0 <= output.seed <= MAX_SEED
    assert all(m.seed == output.seed for m in output)
    again = pipe(list(TEXTS[:2]), [1, 1], options.replace(seed=output.seed))
    for m, n in zip(output, again, strict=True):
        np.testing.assert_array_equal(m.features, n.features)
    # The output's own options are the concrete ones: they reproduce it as they are.
    assert output.options == options.replace(seed=output.seed)
    replay = pipe(list(TEXTS[:2]), [1, 1], output.options)
    np.testing.assert_array_equal(replay[1].features, output[1].features)


def test_a_motion_sequence_is_never_returned_bare(pipe) -> None:
    for options in (None, GenerationOptions(seed=2), GenerationOptions(seed=2, num_samples=2)):
        output = pipe(["walk"], [1], options)
        assert isinstance(output, GenerationOutput) and not isinstance(output, MotionSequence)
        assert len(output) == (1 if options is None else options.num_samples)
    assert not hasattr(pipe, "generate")  # pipe(...).motions replaces pipe.generate(...)
    # The old keyword arguments are gone: options carry every choice.
    with pytest.raises(TypeError):
        pipe(["walk"], [1], seed=0)
    with pytest.raises(TypeError):
        pipe(["walk"], [1], num_samples=2)
    # An old positional seed is a clear error at the boundary, not an AttributeError inside.
    with pytest.raises(InputError, match="options must be a GenerationOptions"):
        pipe(["walk"], [1], 3)
    with pytest.raises(InputError, match="options must be a GenerationOptions"):
        pipe.session(3)
    with pytest.raises(InputError, match="options must be a GenerationOptions"):
        pipe.stream({"seed": 1})


def test_stream_and_session_take_the_options(pipe) -> None:
    options = GenerationOptions(seed=None, temperature=0.5)
    stream = pipe.stream(options, batch=2)
    assert isinstance(stream, GenerationStream) and stream.batch == 2
    assert isinstance(stream.seed, int) and stream.options == options.replace(seed=stream.seed)
    assert pipe.stream(GenerationOptions(seed=4, num_samples=3)).batch == 3  # batch defaults to num_samples
    with pytest.raises(InputError, match="concrete seed"):
        GenerationStream(pipe, GenerationOptions(seed=None), 1)
    with pytest.raises(InputError, match="batch"):
        pipe.stream(GenerationOptions(), batch=0)
    session = pipe.session(options)
    assert isinstance(session.seed, int) and session.options.seed == session.seed
    assert session.options.temperature == 0.5
    drawn = session.seed
    session.say(TEXTS[0], 1)
    session.reset()  # a drawn seed is kept across reset
    assert session.seed == drawn and session.say(TEXTS[0], 1).seed == drawn
    with pytest.raises(InputError, match="one motion"):
        pipe.session(GenerationOptions(num_samples=2))


# One-shot generation -----------------------------------------------------------------------


def test_frames_and_spans_follow_the_durations(pipe) -> None:
    output = pipe(list(TEXTS), [4, 3, 1.1], GenerationOptions(seed=0))
    assert isinstance(output, GenerationOutput) and len(output) == 1 and output.seed == 0
    motion = output.motions[0]
    assert isinstance(motion, MotionSequence)
    assert motion.features.shape == (80 + 60 + 24, 263) and motion.features.dtype == np.float32
    assert motion.joints.shape == (164, 22, 3) and motion.joints.dtype == np.float32
    assert [(s.text, s.start, s.end) for s in motion.spans] == [
        (TEXTS[0], 0, 80), (TEXTS[1], 80, 140), (TEXTS[2], 140, 164)]
    assert motion.chunks == motion.spans and motion.transitions == (80, 140)
    assert motion.seed == 0 and motion.fps == 20 and motion.seconds == pytest.approx(8.2)
    # Joints are recovered from the concatenated features (the root trajectory runs through),
    # projected onto the model's one skeleton, and their planted feet held still.
    recovered = features_to_joints(motion.features)
    np.testing.assert_allclose(motion.joints[:, 0], recovered[:, 0], atol=1e-5)
    from seqmotion.pipeline.foot_lock import lock_feet

    expected = lock_feet(pipe.onto_skeleton(recovered), motion.features)[0]
    np.testing.assert_allclose(motion.joints, expected, atol=1e-5)
    # foot_lock=False leaves the feet as projected; the features are the same either way.
    unlocked = pipe(list(TEXTS), [4, 3, 1.1], GenerationOptions(seed=0, foot_lock=False)).motions[0]
    np.testing.assert_array_equal(unlocked.features, motion.features)
    np.testing.assert_allclose(unlocked.joints, pipe.onto_skeleton(recovered), atol=1e-5)


def test_segments_are_autoregressive_over_the_texts(pipe, recorder) -> None:
    pipe(list(TEXTS[:2]), [2, 3], GenerationOptions(seed=0))
    first, second = recorder.calls
    assert first["prev_texts"] is None and first["prev_codes"] is None  # "start" and the mean pose
    assert second["prev_texts"] == [TEXTS[0]]
    assert torch.equal(second["prev_codes"], first["codes"])
    assert (first["num_snippets"], second["num_snippets"]) == ([10], [15])


def test_long_duration_continues_the_same_text_over_several_segments(pipe, recorder) -> None:
    motion = pipe(["a person jogs in a circle", "stops"], [25, 2], GenerationOptions(seed=0)).motions[0]  # 42+42+41
    assert [(s.start, s.end) for s in motion.spans] == [(0, 500), (500, 540)]
    assert [(s.text, s.start, s.end) for s in motion.chunks] == [
        ("a person jogs in a circle", 0, 168), ("a person jogs in a circle", 168, 336),
        ("a person jogs in a circle", 336, 500), ("stops", 500, 540)]
    calls = recorder.calls
    assert [c["num_snippets"] for c in calls] == [[42], [42], [41], [10]]
    # Each continuation sees the same text as its previous text and the codes just generated.
    assert [c["prev_texts"] for c in calls] == [None] + [["a person jogs in a circle"]] * 3
    for previous, current in itertools.pairwise(calls):
        assert torch.equal(current["prev_codes"], previous["codes"])


def test_seeds_are_deterministic_and_distinct(pipe) -> None:
    a = pipe(list(TEXTS), [2, 2, None], GenerationOptions(seed=7)).motions[0]
    b = pipe(list(TEXTS), [2, 2, None], GenerationOptions(seed=7)).motions[0]
    c = pipe(list(TEXTS), [2, 2, None], GenerationOptions(seed=8)).motions[0]
    np.testing.assert_array_equal(a.features, b.features)
    assert a.spans == b.spans
    assert a.features.shape != c.features.shape or np.abs(a.features - c.features).mean() > 1e-3
    # A None seed draws one and records it, so the result can be reproduced.
    fresh = pipe(list(TEXTS[:2]), [2, 2], GenerationOptions(seed=None))
    assert fresh.motions[0].seed == fresh.seed
    again = pipe(list(TEXTS[:2]), [2, 2], GenerationOptions(seed=fresh.seed)).motions[0]
    np.testing.assert_array_equal(fresh.motions[0].features, again.features)


def test_estimated_durations_use_the_length_estimator_and_its_minimum(pipe) -> None:
    motion = pipe(["wave", "jump"], None, GenerationOptions(seed=3)).motions[0]
    lengths = [s.length for s in motion.spans]
    assert all(length % 4 == 0 and 20 <= length <= 196 for length in lengths)
    assert motion.num_frames == sum(lengths)


def test_without_a_length_estimator_texts_default_to_four_seconds(tmp_path) -> None:
    folder = write_model_folder(tmp_path / "model", with_length=False)
    config = ModelConfig.load(folder / MODEL_CONFIG_FILE)
    pipe = SequentialMotionPipeline.from_pretrained(folder, device="cpu", text_features=fake_cache(config))
    assert pipe.length_estimator is None
    assert [s.length for s in pipe(["wave", "jump"], [None, 2]).motions[0].spans] == [80, 40]


def test_samples_are_one_batch_and_differ(pipe, recorder) -> None:
    output = pipe(list(TEXTS[:2]), [2, None], GenerationOptions(seed=0, num_samples=3))
    assert isinstance(output, GenerationOutput) and len(output) == 3
    motions = output.motions
    assert [m.sample for m in motions] == [0, 1, 2]
    assert [c["texts"] for c in recorder.calls] == [[TEXTS[0]] * 3, [TEXTS[1]] * 3]  # one call per segment
    assert all(m.spans[0] == motions[0].spans[0] for m in motions)
    first = [m.features[:40] for m in motions]
    assert np.abs(first[0] - first[1]).mean() > 1e-3 and np.abs(first[1] - first[2]).mean() > 1e-3
    # The same seed and sample count reproduce every sample.
    again = pipe(list(TEXTS[:2]), [2, None], GenerationOptions(seed=0, num_samples=3)).motions
    for m, n in zip(motions, again, strict=True):
        np.testing.assert_array_equal(m.features, n.features)


def test_temperature_scales_the_sampling_noise(pipe) -> None:
    texts, seconds = list(TEXTS[:2]), [2, 2]
    # Temperature 0 is the prior's mean: the seed and the sample no longer matter.
    mean = pipe(texts, seconds, GenerationOptions(seed=1, num_samples=2, temperature=0.0)).motions
    np.testing.assert_array_equal(mean[0].features, mean[1].features)
    # batch 1 rounds differently from batch 2
    alone = pipe(texts, seconds, GenerationOptions(seed=9, temperature=0)).motions[0].features
    np.testing.assert_allclose(alone, mean[0].features, atol=1e-5)
    # In between, the same ε is scaled: the motion lies between the mean's and the full sample's.
    full, half = (pipe(texts, seconds, GenerationOptions(seed=1, temperature=t)).motions[0] for t in (1.0, 0.5))
    assert half.temperature == 0.5 and full.temperature == 1.0 and "temperature=0.5" in repr(half)
    assert 0 < np.abs(half.features - mean[0].features).mean() < np.abs(full.features - mean[0].features).mean()
    default = pipe(texts, seconds, GenerationOptions(seed=1, temperature=DEFAULT_TEMPERATURE)).motions[0]
    np.testing.assert_array_equal(pipe(texts, seconds, GenerationOptions(seed=1)).motions[0].features,
                                  default.features)
    session = pipe.session(GenerationOptions(seed=1, temperature=0.5))
    said = [session.say(text, sec).features for text, sec in zip(texts, seconds, strict=True)]
    np.testing.assert_array_equal(np.concatenate([*said, session.pending().features]), half.features)
    assert session.motion.temperature == 0.5
    single = pipe(texts, seconds, GenerationOptions(seed=1, temperature=np.float32(0.5))).motions[0]
    assert single.temperature == 0.5
    for bad in (-0.1, 2.5, float("nan"), "hot", True):
        with pytest.raises(InputError, match="temperature"):
            GenerationOptions(temperature=bad)


def test_a_side_reference_is_generated_from_the_previous_text_with_sides_swapped(pipe, recorder) -> None:
    texts = ["a person waves with the left hand", "now with the other hand", "and the other hand again", "sit down"]
    motion = pipe(texts, [2, 2, 2, 2], GenerationOptions(seed=0)).motions[0]
    resolved = ["a person waves with the left hand", "a person waves with the right hand",
                "a person waves with the left hand", "sit down"]
    assert [c["texts"] for c in recorder.calls] == [[t] for t in resolved]
    assert [c["prev_texts"] for c in recorder.calls] == [None, *[[t] for t in resolved[:-1]]]
    assert motion.texts == tuple(texts)  # the result keeps what was asked for
    # The same in a session, which says what the model read; and off when asked.
    session = pipe.session(GenerationOptions(seed=0))
    for text in texts:
        session.say(text, 2)
    assert session.model_texts == tuple(resolved) and session.texts == tuple(texts)
    np.testing.assert_array_equal(session.motion.features, motion.features)
    recorder.calls.clear()
    pipe(texts, [2, 2, 2, 2], GenerationOptions(seed=0, resolve_references=False))
    assert [c["texts"] for c in recorder.calls] == [[t] for t in texts]


# Streaming ---------------------------------------------------------------------------------


@pytest.mark.parametrize("slerp", [False, True])
def test_session_reproduces_the_one_shot_call(pipe, slerp) -> None:
    durations = [4, 12, None]
    options = GenerationOptions(seed=5, slerp=slerp)
    whole = pipe(list(TEXTS), durations, options).motions[0]
    session = pipe.session(options)
    pieces = [session.say(text, seconds) for text, seconds in zip(TEXTS, durations, strict=True)]
    # Joint decoding holds the last snippet (4 frames) back until the next text; slerp decodes
    # every segment on its own and returns each text's frames whole.
    held = 0 if slerp else 4
    assert [p.start_frame for p in pieces] == [max(s.start - held, 0) for s in whole.spans]
    pending = session.pending()
    assert (pending is None) == slerp
    parts = [*pieces, *([] if pending is None else [pending])]
    np.testing.assert_array_equal(np.concatenate([p.features for p in parts]), whole.features)
    np.testing.assert_allclose(np.concatenate([p.joints for p in parts]), whole.joints, atol=1e-5)
    if not slerp:  # a returned piece starts with the previous text's held-back frames
        assert [s.text for s in pieces[1].spans] == [TEXTS[0], TEXTS[1]] and pieces[1].spans[0].length == 4
    streamed = session.motion
    assert streamed.spans == whole.spans and streamed.chunks == whole.chunks
    np.testing.assert_array_equal(streamed.features, whole.features)
    assert session.texts == TEXTS and session.num_frames == whole.num_frames - held


def test_joint_decoding_decodes_all_codes_as_one_sequence(pipe, monkeypatch) -> None:
    codes = []
    generate = pipe.model.generate_segment

    def recording(*args, **kwargs):
        segment = generate(*args, **kwargs)
        codes.append(segment.codes[:, : int(segment.num_snippets[0])])
        return segment

    monkeypatch.setattr(pipe.model, "generate_segment", recording)
    joint = pipe(list(TEXTS), [3, 4, 2], GenerationOptions(seed=4)).motions[0]
    with torch.inference_mode():
        whole = pipe.model.autoencoder.decode(torch.cat(codes, dim=1))
    expected = pipe.normalizer.denormalize(whole[0].numpy())
    np.testing.assert_allclose(joint.features, expected, atol=1e-5)
    # Segment by segment (the official decoding) differs only in the 4 frames either side of a boundary.
    codes.clear()
    separate = pipe(list(TEXTS), [3, 4, 2], GenerationOptions(seed=4, decoding="segment")).motions[0]
    differs = np.abs(separate.features - joint.features).max(axis=1) > 1e-6
    near_boundary = np.zeros(len(differs), dtype=bool)
    for span in joint.spans[1:]:
        near_boundary[span.start - 4 : span.start + 4] = True
    assert differs.any() and not differs[~near_boundary].any()


def test_each_said_segment_starts_where_the_previous_ended(pipe) -> None:
    session = pipe.session(GenerationOptions(seed=1))
    first = session.say(TEXTS[0], 3)
    second = session.say(TEXTS[1], 2)
    # The root moves from the last old frame by that frame's ground velocity, turned by the heading
    # accumulated over everything before (half-angle convention: heading = [cos a, 0, sin a, 0]).
    half_yaw = first.features[:, 0].astype(np.float64).sum()
    velocity = np.array([first.features[-1, 1], 0.0, first.features[-1, 2]])
    step = qrot(qinv(np.array([np.cos(half_yaw), 0.0, np.sin(half_yaw), 0.0])), velocity)
    expected_root = first.joints[-1, 0] + step
    expected_root[1] = second.features[0, 3]  # root height is stored per frame
    np.testing.assert_allclose(second.joints[0, 0], expected_root, atol=1e-4)
    # So the new piece is not re-centred: recovered on its own it would start at the origin.
    alone = features_to_joints(second.features)
    assert np.linalg.norm(alone[0, 0, [0, 2]]) == 0
    assert np.linalg.norm(second.joints[0, 0, [0, 2]]) > 1e-2


def test_session_reset_bad_input_and_empty_motion(pipe) -> None:
    session = pipe.session(GenerationOptions(seed=2))
    assert isinstance(session, GenerationSession)
    with pytest.raises(InputError, match="no motion yet"):
        _ = session.motion
    first = session.say(TEXTS[0], 2)
    with pytest.raises(InputError, match="empty"):
        session.say("  ", 2)
    with pytest.raises(InputError, match="at most 60"):
        session.say(TEXTS[1], 100)
    second = session.say(TEXTS[1], 2)  # the failed calls changed nothing
    reference = pipe(list(TEXTS[:2]), [2, 2], GenerationOptions(seed=2)).motions[0]
    said = [first.features, second.features, session.pending().features]
    np.testing.assert_array_equal(np.concatenate(said), reference.features)
    session.reset()
    assert session.num_frames == 0
    np.testing.assert_array_equal(session.say(TEXTS[0], 2).features, first.features)


# MotionSequence ----------------------------------------------------------------------------


def test_motion_sequence_views_and_repr(pipe) -> None:
    motion = pipe(list(TEXTS), [2, 3, 1], GenerationOptions(seed=0)).motions[0]
    middle = motion.segment(1)
    assert middle.num_frames == 60 and middle.start_frame == 40 and middle.spans[0].text == TEXTS[1]
    np.testing.assert_array_equal(middle.joints, motion.joints[40:100])  # cut, not re-rooted
    assert motion.segment(-1).start_frame == 100
    with pytest.raises(InputError, match="out of range"):
        motion.segment(3)
    assert not motion.features.flags.writeable and not motion.joints.flags.writeable
    text = repr(motion)
    assert "120 frames" in text and "[   40,   100)  'he sits down on a chair'" in text
    with pytest.raises(InputError, match="same, non-zero number of frames"):
        MotionSequence(motion.features[:10], motion.joints[:9], spans=())


def test_saving_writes_every_format(pipe, tmp_path) -> None:
    motion = pipe(list(TEXTS[:2]), [1, 1], GenerationOptions(seed=0)).motions[0]
    features_path, joints_path = motion.save_npy(tmp_path / "demo.npy")
    assert joints_path == tmp_path / "demo_joints.npy"
    np.testing.assert_array_equal(np.load(features_path), motion.features)
    np.testing.assert_array_equal(np.load(joints_path), motion.joints)
    folder = tmp_path / "folder"
    assert motion.save_npy(folder) == (folder / "motion.npy", folder / "motion_joints.npy")
    bvh = motion.save_bvh(tmp_path / "demo.bvh").read_text()
    assert bvh.startswith("HIERARCHY") and "Frames: 40" in bvh and "Frame Time: 0.05" in bvh
    document = json.loads(motion.save_json(tmp_path / "demo.json").read_text())
    assert len(document["frames"]) == 40 and [s["text"] for s in document["segments"]] == list(TEXTS[:2])
    written = motion.render(tmp_path / "demo.gif", tmp_path / "demo.png")
    assert all(p.stat().st_size > 1000 for p in written)


# Slerp -------------------------------------------------------------------------------------


def _random_rotation_features(rng: np.random.Generator, frames: int) -> np.ndarray:
    features = rng.normal(size=(frames, 263))
    quats = rng.normal(size=(frames, 21, 4))
    quats /= np.linalg.norm(quats, axis=-1, keepdims=True)
    features[:, layout.ROT6D] = quat_to_cont6d(quats).reshape(frames, -1)
    return features


def test_fill_gaps_changes_only_the_gap_frames() -> None:
    features = _random_rotation_features(np.random.default_rng(0), 30)
    filled = fill_gaps(features, [8, 20])
    changed = np.flatnonzero(np.abs(filled - features).max(axis=1) > 0)
    assert changed.tolist() == [8, 9, 10, 11, 20, 21, 22, 23]
    # Linear dims lie on the line from the frame before to the frame after the gap.
    weights = np.array([1, 2, 3, 4]) / 5
    expected = (1 - weights)[:, None] * features[7] + weights[:, None] * features[12]
    for dims in (layout.ROOT, layout.RIC, layout.LOCAL_VEL, layout.CONTACTS):
        np.testing.assert_allclose(filled[8:12, dims], expected[:, dims], atol=1e-12)
    # Rotations are slerped: equal angular steps along the shortest path.
    q = cont6d_to_quat(filled[7:13, layout.ROT6D].reshape(6, 21, 6))
    steps = 2 * np.arccos(np.clip(np.abs((q[1:] * q[:-1]).sum(-1)), 0, 1))  # (5, 21)
    np.testing.assert_allclose(steps, steps[:1].repeat(5, axis=0), atol=1e-6)
    with pytest.raises(InputError, match="needs frames"):
        fill_gaps(features, [27])
    assert fill_gap(features[0], features[1]).shape == (4, 263)


def test_pipeline_slerp_fills_only_boundary_frames(pipe) -> None:
    # slerp decodes segment by segment
    plain = pipe(list(TEXTS), [3, 2, 2], GenerationOptions(seed=4, decoding="segment")).motions[0]
    smooth = pipe(list(TEXTS), [3, 2, 2], GenerationOptions(seed=4, slerp=True)).motions[0]
    assert smooth.spans == plain.spans
    np.testing.assert_array_equal(smooth.features[:60], plain.features[:60])  # the first segment is untouched
    weights = np.array([1, 2, 3, 4]) / 5
    for start in smooth.transitions:
        before, after = smooth.features[start - 1].astype(np.float64), smooth.features[start + 4].astype(np.float64)
        expected = (1 - weights)[:, None] * before + weights[:, None] * after
        np.testing.assert_allclose(smooth.features[start:start + 4, layout.RIC], expected[:, layout.RIC], atol=1e-5)
        # Our slerp turns the rotations as rotations, not as a linear blend of 6-D vectors.
        assert not np.allclose(smooth.features[start:start + 4, layout.ROT6D], expected[:, layout.ROT6D], atol=1e-4)


def test_official_linear_slerp_blends_every_dim(pipe) -> None:
    stream = pipe.stream(GenerationOptions(seed=4, slerp=True, linear_slerp=True), batch=1)
    stream.add_segment(["walk forward"], torch.tensor([10]))
    stream.add_segment(["sit down"], torch.tensor([8]))
    first, second = stream.segments[0]
    before, after = first[-1].astype(np.float64), second[4].astype(np.float64)
    weights = np.array([1, 2, 3, 4]) / 5
    expected = (1 - weights)[:, None] * before + weights[:, None] * after
    np.testing.assert_allclose(second[:4], expected, atol=1e-5)


# Loading and quantisation ------------------------------------------------------------------


def test_from_pretrained_reports_what_is_wrong(model_dir, tmp_path) -> None:
    config = ModelConfig.preset("tiny")
    with pytest.raises(CheckpointError, match="model folder not found"):
        SequentialMotionPipeline.from_pretrained(tmp_path / "nowhere", text_features=fake_cache(config))
    old = write_model_folder(tmp_path / "old")
    data = json.loads((old / MODEL_CONFIG_FILE).read_text())
    data["version"] = 0
    (old / MODEL_CONFIG_FILE).write_text(json.dumps(data))
    with pytest.raises(CheckpointError, match="version 0 is not supported"):
        SequentialMotionPipeline.from_pretrained(old, text_features=fake_cache(config))
    mismatched = write_model_folder(tmp_path / "mismatched")
    torch.manual_seed(0)
    save_weights(mismatched / GENERATOR_FILE, SequentialMotionGenerator(ModelConfig.preset("small")).state_dict())
    with pytest.raises(CheckpointError, match=r"does not match its model_config\.json: 12 unexpected"):
        SequentialMotionPipeline.from_pretrained(mismatched, text_features=fake_cache(config))
    weights = SequentialMotionGenerator(config).state_dict()
    weights["fusion.query_proj.weight"] = torch.zeros(3, 3)
    save_weights(mismatched / GENERATOR_FILE, weights)
    with pytest.raises(CheckpointError, match=r"fusion.query_proj.weight has shape \(3, 3\)"):
        SequentialMotionPipeline.from_pretrained(mismatched, text_features=fake_cache(config))
    (mismatched / GENERATOR_FILE).write_bytes(b"not safetensors")
    with pytest.raises(CheckpointError, match="safetensors"):
        SequentialMotionPipeline.from_pretrained(mismatched, text_features=fake_cache(config))
    with pytest.raises(InputError, match="quantize"):
        SequentialMotionPipeline.from_pretrained(model_dir, quantize="int4", text_features=fake_cache(config))
    with pytest.raises(InputError, match="device"):
        SequentialMotionPipeline.from_pretrained(model_dir, device="tpu", text_features=fake_cache(config))


def test_int8_quantisation_runs_and_stays_close(model_dir, pipe) -> None:
    config = ModelConfig.load(model_dir / MODEL_CONFIG_FILE)
    quantized = SequentialMotionPipeline.from_pretrained(model_dir, device="cpu", quantize="int8",
                                                         text_features=fake_cache(config))
    assert type(quantized.model.vae.prior.cells[0]).__module__.startswith("torch.ao.nn.quantized")
    reference = pipe(list(TEXTS), [4, 3, 2], GenerationOptions(seed=0)).motions[0]
    result = quantized(list(TEXTS), [4, 3, 2], GenerationOptions(seed=0)).motions[0]
    assert result.spans == reference.spans
    error = np.abs(result.features - reference.features).mean() / np.abs(reference.features).mean()
    assert 0 < error < 0.05


def test_bf16_rollout_keeps_the_decoder_in_float32(model_dir, pipe) -> None:
    config = ModelConfig.load(model_dir / MODEL_CONFIG_FILE)
    fast = SequentialMotionPipeline.from_pretrained(model_dir, device="cpu", quantize="bf16",
                                                    text_features=fake_cache(config))
    assert fast.model.vae.prior.cells[0].weight_ih.dtype == torch.bfloat16
    assert fast.model.autoencoder.decoder.out.weight.dtype == torch.float32
    reference = pipe(list(TEXTS), [4, 3, 2], GenerationOptions(seed=0)).motions[0]
    result = fast(list(TEXTS), [4, 3, 2], GenerationOptions(seed=0)).motions[0]
    assert result.features.dtype == np.float32 and result.spans == reference.spans
    error = np.abs(result.features - reference.features).mean() / np.abs(reference.features).mean()
    assert 0 < error < 0.05
    session = fast.session(GenerationOptions(seed=0))  # joint decoding of bf16 codes, streamed
    said = [session.say(text, seconds).features for text, seconds in zip(TEXTS, [4, 3, 2], strict=True)]
    np.testing.assert_array_equal(np.concatenate([*said, session.pending().features]), result.features)


@pytest.mark.parametrize("quantize", [None, "int8", "bf16"])
def test_a_model_reading_the_previous_words_streams_at_every_precision(tmp_path, quantize) -> None:
    folder = write_model_folder(tmp_path / "extended", fusion_previous_words=True)
    config = ModelConfig.load(folder / MODEL_CONFIG_FILE)
    # A trained marker is not zero (it starts at zero): check a non-zero one at every precision.
    weights = load_weights(folder / GENERATOR_FILE)
    weights["previous_word_marker"] = torch.randn_like(weights["previous_word_marker"])
    save_weights(folder / GENERATOR_FILE, weights)
    pipe = SequentialMotionPipeline.from_pretrained(folder, device="cpu", quantize=quantize,
                                                    text_features=fake_cache(config))
    result = pipe(list(TEXTS), [4, 3, 2], GenerationOptions(seed=0)).motions[0]
    assert result.features.shape == (180, 263) and np.isfinite(result.features).all()
    session = pipe.session(GenerationOptions(seed=0))
    said = [session.say(text, seconds).features for text, seconds in zip(TEXTS, [4, 3, 2], strict=True)]
    np.testing.assert_array_equal(np.concatenate([*said, session.pending().features]), result.features)


def test_real_minilm_text_encoder(model_dir) -> None:
    pipe = SequentialMotionPipeline.from_pretrained(model_dir, device="cpu")
    assert pipe.model.text_features.token_encoder.identifier.startswith("minilm")
    motion = pipe(["a person walks forward", "the person sits down"], [2, None], GenerationOptions(seed=0)).motions[0]
    assert motion.spans[0].length == 40 and motion.num_frames == 40 + motion.spans[1].length
    again = pipe(["a person walks forward", "the person sits down"], [2, None], GenerationOptions(seed=0)).motions[0]
    np.testing.assert_array_equal(motion.features, again.features)


# CLI ---------------------------------------------------------------------------------------


@pytest.fixture()
def fake_encoders(monkeypatch) -> None:
    # The CLI builds its own pipeline; give it the fake encoders instead of loading MiniLM each time.
    monkeypatch.setattr(pipeline_module, "build_text_feature_cache", lambda config, **_: fake_cache(config))


def test_cli_generates_from_arguments(model_dir, tmp_path, fake_encoders, capsys) -> None:
    out = tmp_path / "out"
    code = main(["generate", "a person walks forward#2", "he sits down on a chair#1.5", "-o", str(out),
                 "--model", str(model_dir), "--seed", "3"])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["motion.bvh", "motion.mp4", "motion.npy", "motion_joints.npy"]
    features, joints = np.load(out / "motion.npy"), np.load(out / "motion_joints.npy")
    assert features.shape == (72, 263) and joints.shape == (72, 22, 3)
    assert "Frames: 72" in (out / "motion.bvh").read_text()
    assert (out / "motion.mp4").stat().st_size > 1000
    assert "72 frames" in capsys.readouterr().out
    # --decoding segment is the official per-segment decoding: only the frames at the boundary differ.
    separate = tmp_path / "separate"
    assert main(["generate", "a person walks forward#2", "he sits down on a chair#1.5", "-o", str(separate),
                 "--model", str(model_dir), "--seed", "3", "--decoding", "segment", "--no-video"]) == 0
    differs = np.abs(np.load(separate / "motion.npy") - features).max(axis=1) > 1e-6
    assert differs[36:44].any() and not differs[:36].any() and not differs[44:].any()


def test_cli_generates_samples_from_a_script(model_dir, tmp_path, fake_encoders) -> None:
    script = tmp_path / "script.txt"
    script.write_text("// the demo\nwalk forward#2\n\nsit down\n", encoding="utf-8")
    out = tmp_path / "out"
    code = main(["generate", "--file", str(script), "-o", str(out), "--model", str(model_dir), "--name", "demo",
                 "--num-samples", "2", "--no-video", "--slerp"])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "demo_s0.bvh", "demo_s0.npy", "demo_s0_joints.npy", "demo_s1.bvh", "demo_s1.npy", "demo_s1_joints.npy"]
    s0, s1 = np.load(out / "demo_s0.npy"), np.load(out / "demo_s1.npy")
    assert s0[:40].shape == s1[:40].shape and np.abs(s0[:40] - s1[:40]).mean() > 1e-3


def _bad_cli_cases(model_dir: Path, tmp_path: Path) -> list[list[str]]:
    binary = tmp_path / "binary.txt"
    binary.write_bytes(b"\xff\xfe\x00")
    comments = tmp_path / "comments.txt"
    comments.write_text("// only a comment\n", encoding="utf-8")
    model = ["--model", str(model_dir)]
    return [
        ["", *model],
        ["walk#0", *model],
        ["walk#-2", *model],
        ["walk#abc", *model],
        ["walk#100000", *model],
        ["walk#nan", *model],
        *[[*(["walk#9.8"] * (MAX_SEGMENTS + 1)), *model]],
        ["walk#2", "--model", str(tmp_path / "no_such_model")],
        ["--file", str(tmp_path / "missing.txt"), *model],
        ["--file", str(binary), *model],
        ["--file", str(comments), *model],
        ["walk#2", "--file", str(comments), *model],
        [*model],
        ["walk#2", "--name", "../escape", *model],
        ["walk#2", "--num-samples", "0", *model],
        ["walk#2", "--seed", "-5", *model],
        ["walk#2", "--device", "quantum", *model],
        ["walk#2", "--temperature", "-1", *model],
        ["walk#2", "--temperature", "5", *model],
        ["walk#2", "--temperature", "nan", *model],
    ]


def test_cli_bad_input_is_one_line_and_writes_nothing(model_dir, tmp_path, fake_encoders, capsys) -> None:
    out = tmp_path / "out"
    for case in _bad_cli_cases(model_dir, tmp_path):
        code = main(["generate", *case, "-o", str(out), "--no-video"])
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert code == 2, case
        assert len(lines) == 1 and lines[0].startswith("seqmotion generate: error: "), (case, captured.err)
        assert not out.exists(), case


def test_cli_bad_num_samples_is_the_options_message(model_dir, tmp_path, fake_encoders, capsys) -> None:
    out = tmp_path / "out"
    assert main(["generate", "walk#2", "--num-samples", "0", "--model", str(model_dir), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"seqmotion generate: error: num_samples must be an integer in [1, {MAX_NUM_SAMPLES}], got 0"
    assert not out.exists()


@pytest.mark.parametrize("command, required, default", [
    ("generate", ["walk#2", "-o", "out"], "joint"),
    ("evaluate", ["--data", "corpus"], "segment"),  # the paper's protocol decodes segment by segment
    ("quality", ["--data", "corpus"], "joint"),  # what users of the pipeline get
])
def test_cli_one_spelling_of_the_generation_options(command, required, default) -> None:
    from seqmotion.cli import build_parser

    parser = build_parser()
    args = parser.parse_args([command, *required])
    assert args.decoding == default and args.model == "default" and args.seed == 0
    assert not args.slerp and not args.no_resolve_references
    for decoding in ("joint", "segment"):
        args = parser.parse_args([command, *required, "--decoding", decoding, "--model", "m", "--seed", "4",
                                  "--temperature", "0.5", "--slerp", "--no-resolve-references"])
        assert (args.decoding, args.model, args.seed, args.temperature) == (decoding, "m", 4, 0.5)
        assert args.slerp and args.no_resolve_references


@pytest.mark.parametrize("command, required, old", [
    ("generate", ["walk#2", "-o", "out"], ["--segment-decoding"]),
    ("generate", ["walk#2", "-o", "out"], ["--joint-decoding"]),
    ("generate", ["walk#2", "-o", "out"], ["--checkpoint", "m"]),
    ("generate", ["walk#2", "-o", "out"], ["--decoding", "both"]),
    ("evaluate", ["--data", "corpus"], ["--joint-decoding"]),
    ("evaluate", ["--data", "corpus"], ["--segment-decoding"]),
    ("evaluate", ["--data", "corpus"], ["--checkpoint", "m"]),
    ("evaluate", ["--data", "corpus"], ["--decoding", "both"]),
    ("quality", ["--data", "corpus"], ["--segment-decoding"]),
    ("quality", ["--data", "corpus"], ["--joint-decoding"]),
    ("quality", ["--data", "corpus"], ["--checkpoint", "m"]),
    ("quality", ["--data", "corpus"], ["--decoding", "both"]),
])
def test_cli_rejects_the_old_generation_flags(command, required, old, capsys) -> None:
    with pytest.raises(SystemExit) as exited:
        main([command, *required, *old])
    assert exited.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    # Unknown options are the top-level parser's error ("seqmotion: error: unrecognized arguments").
    assert len(lines) == 1 and lines[0].startswith("seqmotion") and "error: " in lines[0] and old[0] in lines[0]


def test_cli_output_folder_that_is_a_file(model_dir, tmp_path, fake_encoders, capsys) -> None:
    target = tmp_path / "taken"
    target.write_text("x")
    assert main(["generate", "walk#2", "-o", str(target), "--model", str(model_dir)]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert target.read_text() == "x"
