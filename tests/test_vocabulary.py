"""The unknown-text check: vocabulary files, the matcher, its calibration, and the warnings users see."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from seqmotion.errors import DataFormatError, InputError
from seqmotion.pipeline.vocabulary import (
    VOCABULARY_FILE,
    ActionVocabulary,
    VocabularyChecker,
    build_vocabulary,
    duration_warnings,
)

CALIBRATION = Path(__file__).resolve().parents[1] / "benchmarks" / "vocabulary_texts.tsv"


def bag_of_words(texts):
    """A toy sentence embedder: word counts hashed into 64 dims (deterministic)."""
    out = np.zeros((len(texts), 64))
    for i, text in enumerate(texts):
        for word in text.lower().split():
            out[i, sum(map(ord, word)) % 64] += 1.0
    return out


def test_build_deduplicates_caps_and_round_trips(tmp_path):
    captions = [("wave", f"a person waves {i} times.") for i in range(10)] + [("wave", "a person waves 1 times")]
    captions += [("kick", "he kicks"), ("kick", "he kicks.")]
    vocabulary = build_vocabulary(captions, examples_per_action=4, seed=0)
    assert vocabulary.actions == ("kick", "wave")
    assert vocabulary.examples["kick"] == ("he kicks",)
    assert len(vocabulary.examples["wave"]) == 4 and len(set(vocabulary.examples["wave"])) == 4
    vocabulary.save(tmp_path)
    assert ActionVocabulary.load(tmp_path) == vocabulary
    assert ActionVocabulary.load(tmp_path / "missing") is None
    embedded = vocabulary.with_embeddings(bag_of_words, "bag-of-words")
    embedded.save(tmp_path)
    loaded = ActionVocabulary.load(tmp_path)
    assert loaded.encoder == "bag-of-words"
    np.testing.assert_allclose(loaded.embeddings, embedded.embeddings, atol=1e-3)  # stored as float16


def test_stored_embeddings_are_used_only_for_their_encoder():
    calls = []

    def counting(texts):
        calls.append(len(texts))
        return bag_of_words(texts)

    vocabulary = build_vocabulary([("wave", "a person waves"), ("kick", "he kicks")]).with_embeddings(
        bag_of_words, "bag-of-words")
    VocabularyChecker(vocabulary, counting, encoder="bag-of-words").match(["he waves"])
    assert calls == [1]  # only the query was embedded
    calls.clear()
    VocabularyChecker(vocabulary, counting, encoder="another").match(["he waves"])
    assert calls == [2, 1]  # examples embedded again by the encoder in use


@pytest.mark.parametrize("content", ["not json", json.dumps({"version": 99, "examples": {}}),
                                     json.dumps({"version": 1, "examples": {"wave": "a text"}}),
                                     json.dumps({"version": 1, "examples": {"wave": []}}),
                                     json.dumps({"version": 1, "threshold": 3, "examples": {"wave": ["x"]}})])
def test_bad_vocabulary_files_are_refused(tmp_path, content):
    (tmp_path / VOCABULARY_FILE).write_text(content)
    with pytest.raises(DataFormatError):
        ActionVocabulary.load(tmp_path)


def test_matcher_names_the_nearest_action_and_flags_unknown_texts():
    vocabulary = ActionVocabulary({"wave": ("a person waves", "someone waves hello"),
                                   "kick": ("a man kicks the ball",)}, threshold=0.5)
    checker = VocabularyChecker(vocabulary, bag_of_words)
    known, unknown = checker.match(["a person waves hello", "quantum chromodynamics lecture"])
    assert known.known and known.nearest_action == "wave" and known.warning() is None
    assert not unknown.known
    assert "nearest supported action" in unknown.warning() and "seqmotion actions" in unknown.warning()
    assert checker.match([]) == []


def test_frame_counts_in_durations_are_flagged():
    warnings = duration_warnings(["walk", "jump", "sit"], [52, 4.0, None])
    assert len(warnings) == 1 and "seconds" in warnings[0] and "#2.6" in warnings[0]
    assert duration_warnings(["walk"], [20.5]) == []


def _calibration_rows():
    rows = [line.rstrip("\n").split("\t") for line in CALIBRATION.read_text(encoding="utf-8").splitlines()
            if line.strip() and not line.startswith("#")]
    assert {label for label, _ in rows} == {"known", "unknown"}
    return rows


def test_shipped_vocabulary_separates_known_from_unknown_texts():
    """The calibration list: precision and recall of the 'unknown' warning (docs/generation.md)."""
    from seqmotion.model.text_encoders import MiniLMEncoder
    from seqmotion.modelio import pretrained

    vocabulary = ActionVocabulary.load(pretrained.resolve_model_dir("default"))
    assert vocabulary is not None and len(vocabulary.actions) >= 50
    encoder = MiniLMEncoder()
    checker = VocabularyChecker(vocabulary, lambda texts: encoder.encode_sentences(list(texts)).numpy(),
                                encoder=MiniLMEncoder.identifier)
    rows = _calibration_rows()
    matches = checker.match([text for _, text in rows])
    flagged = np.array([not m.known for m in matches])
    unknown = np.array([label == "unknown" for label, _ in rows])
    precision = (flagged & unknown).sum() / flagged.sum()
    recall = (flagged & unknown).sum() / unknown.sum()
    assert precision >= 0.9 and recall >= 0.8, (precision, recall)


def test_corpus_test_captions_are_rarely_flagged():
    """Paraphrases of known actions, including the test-only templates, should not get warnings."""
    from seqmotion.model.text_encoders import MiniLMEncoder
    from seqmotion.modelio import pretrained
    from seqmotion.synth.corpus import generate_sequence, sequence_seeds

    vocabulary = ActionVocabulary.load(pretrained.resolve_model_dir("default"))
    encoder = MiniLMEncoder()
    checker = VocabularyChecker(vocabulary, lambda texts: encoder.encode_sentences(list(texts)).numpy(),
                                encoder=MiniLMEncoder.identifier)
    seeds, _ = sequence_seeds(7, 120)  # another seed than the shipped corpus's: captions it never saw
    captions = sorted({d.text for i, seed in enumerate(seeds) for d in generate_sequence(i, seed, "test").descriptions})
    flagged = sum(not m.known for m in checker.match(captions))
    assert len(captions) > 50 and flagged / len(captions) <= 0.05


def test_pipeline_puts_warnings_on_the_result(caplog):
    from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline

    pipe = SequentialMotionPipeline.from_pretrained("default", device="cpu")
    with caplog.at_level("WARNING"):
        output = pipe(["a man does a cartwheel", "he waves with his right hand"], [3, 52], GenerationOptions(seed=0))
    motion = output.motions[0]
    assert output.warnings == motion.warnings  # the script's warnings, on the output and on every sample
    assert len(motion.warnings) == 2
    assert any("cartwheel" in w and "nearest supported action" in w for w in motion.warnings)
    assert any("durations are in seconds" in w for w in motion.warnings)
    assert sum("cartwheel" in r.message for r in caplog.records) == 1
    assert pipe(["he waves with his right hand"], [3], GenerationOptions(seed=0)).warnings == ()
    session = pipe.session(GenerationOptions(seed=0))
    assert session.say("blorp fizzle wub", 2).warnings and session.motion.warnings


def test_actions_command_lists_actions_with_examples(capsys):
    from seqmotion.cli import main

    assert main(["actions", "--examples", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert any(line.startswith("wave: ") for line in out) and len(out) >= 50
    assert main(["actions", "--examples", "-1"]) == 2


def test_vocabulary_command_writes_a_model_folder_file(corpus, tmp_path):
    from seqmotion.cli import main

    assert main(["data", "vocabulary", str(corpus), "--model", str(tmp_path), "--per-action", "5"]) == 0
    vocabulary = ActionVocabulary.load(tmp_path)
    assert vocabulary is not None and all(1 <= len(v) <= 5 for v in vocabulary.examples.values())
    with pytest.raises(InputError):
        build_vocabulary([])
