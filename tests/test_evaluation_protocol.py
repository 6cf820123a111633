"""Evaluator training, the evaluation protocol, ``seqmotion evaluate`` and ``experiments paper-tables``.

Everything runs on the tiny built-in corpus with tiny sizes; R-precision uses batches of 4
where the tiny test split has fewer than 32 pairs.
"""

from __future__ import annotations

import json
import logging
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from seqmotion.cli import main
from seqmotion.data.folders import training_normalizer
from seqmotion.errors import InputError
from seqmotion.evaluation.evaluator import load_evaluator
from seqmotion.evaluation.evaluator_trainer import contrastive_loss, mismatch_shift
from seqmotion.evaluation.protocol import (
    PAPER_OPTIONS,
    EvaluatorEmbedder,
    ModelPairSource,
    Protocol,
    ProtocolConfig,
    format_table,
    load_test_pairs,
    real_pair_motions,
)
from seqmotion.evaluation.word_features import build_word_features
from seqmotion.experiments.paper_tables import (
    BUDGETS,
    ROWS,
    VARIANTS,
    PaperTables,
    curriculum_steps,
    generator_train_config,
)
from seqmotion.model.config import ModelConfig
from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline
from seqmotion.pipeline.options import DEFAULT_TEMPERATURE

TINY_PROTOCOL = ProtocolConfig(replications=2, batch_size=4, diversity_times=8, mm_texts=4, mm_repeats=3,
                               mm_times=2, jerk_window=8)


@pytest.fixture(scope="module")
def words():
    return build_word_features("minilm")


@pytest.fixture(scope="module")
def evaluator_dir(corpus: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("evaluator") / "ev"
    assert main(["train", "evaluator", "--data", str(corpus), "--preset", "tiny", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def tiny_model(corpus: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = tmp_path_factory.mktemp("model") / "run"
    for stage in ("autoencoder", "generator"):
        assert main(["train", stage, "--data", str(corpus), "--preset", "tiny", "--out", str(run)]) == 0
    return run


# Evaluator training ---------------------------------------------------------------------


def test_mismatch_shift_never_pairs_a_text_with_its_own_motion_unless_asked() -> None:
    generator = torch.Generator().manual_seed(0)
    ours = {mismatch_shift(4, generator, reproduce_zero_shift=False) for _ in range(400)}
    official = {mismatch_shift(4, generator, reproduce_zero_shift=True) for _ in range(400)}
    assert ours == {1, 2, 3}  # every other pair of the batch, never the matching one
    assert official == {0, 1, 2}  # T2M's draw: shift 0 labels the matching pairs as mismatches
    with pytest.raises(InputError):
        mismatch_shift(1, generator, False)


def test_contrastive_loss_values() -> None:
    distance = torch.tensor([1.0, 3.0, 12.0])
    assert float(contrastive_loss(distance, False, 10.0)) == pytest.approx((1 + 9 + 144) / 3)
    assert float(contrastive_loss(distance, True, 10.0)) == pytest.approx((81 + 49 + 0) / 3)


def test_trained_evaluator_folder_and_its_record(evaluator_dir: Path, words) -> None:
    evaluator, normalizer, meta = load_evaluator(evaluator_dir)
    assert evaluator.config.embedding_dim == 16  # the tiny preset
    assert meta["word_features"] == words.identifier
    record = json.loads((evaluator_dir / "train_evaluator.json").read_text())
    assert record["stop_reason"] == "epochs" and record["steps"] > 0
    assert record["data"]["train_pairs"] > 0 and normalizer.mean.shape == (263,)


def test_evaluator_stage_refuses_model_options(corpus: Path, tmp_path: Path, capsys) -> None:
    code = main(["train", "evaluator", "--data", str(corpus), "--preset", "tiny", "--out", str(tmp_path / "e"),
                 "--no-l2g"])
    assert code == 2 and "--no-l2g only apply to the model stages" in capsys.readouterr().err


# Protocol ---------------------------------------------------------------------------------


def test_test_pairs_are_cropped_adjacent_segments(corpus: Path) -> None:
    pairs = load_test_pairs(str(corpus), min_pairs=4)
    assert len(pairs) >= 4
    for pair in pairs:
        assert len(pair.features_a) % 4 == 0 and len(pair.features_b) % 4 == 0
        assert pair.labels is not None and pair.text_a and pair.text_b
    with pytest.raises(InputError, match="at least 32"):
        load_test_pairs(str(corpus), min_pairs=32)
    rng = np.random.default_rng(0)
    cropped = real_pair_motions(pairs, rng)
    exact = real_pair_motions(pairs)
    assert all(len(c) <= len(e) for (c, _), (e, _) in zip(cropped, exact, strict=True))
    assert any(len(c) < len(e) for (c, _), (e, _) in zip(cropped, exact, strict=True))


def test_protocol_real_row_and_model_row(corpus: Path, evaluator_dir: Path, tiny_model: Path, words) -> None:
    evaluator, normalizer, _ = load_evaluator(evaluator_dir)
    pairs = load_test_pairs(str(corpus), min_pairs=4)
    protocol = Protocol(pairs, EvaluatorEmbedder(evaluator, normalizer, words), training_normalizer(corpus),
                        TINY_PROTOCOL)
    real = protocol.evaluate_real()
    # The real motions against themselves: tiny FID (only the random crop differs), the checker's own
    # accuracy on the labels, and the real transition (continuous data) far below a generated one.
    assert real["fid"].mean < 0.5 and real["fid"].num_replications == 2
    assert real["context"].mean > 0.8
    assert "multimodality" not in real
    pipe = SequentialMotionPipeline.from_pretrained(tiny_model, device="cpu")
    source = ModelPairSource(pipe)
    assert source.options == PAPER_OPTIONS == GenerationOptions(decoding="segment")  # the paper's protocol
    model = protocol.evaluate(source.generate)
    assert set(model) == {"top1", "top2", "top3", "fid", "mm_dist", "diversity", "transition", "peak_jerk",
                          "auj", "skating", "context", "multimodality"}
    assert model["fid"].mean > real["fid"].mean
    assert model["transition"].mean > real["transition"].mean
    assert all(math.isfinite(e.mean) and e.half_width >= 0 for e in model.values())
    assert 0 <= model["top1"].mean <= model["top2"].mean <= model["top3"].mean <= 1
    # Replications regenerate with new seeds, so the model's estimates have a spread.
    assert model["fid"].half_width > 0
    table = format_table({"Real motions": real, "Ours": model})
    assert table.splitlines()[0].startswith("| Method | R-prec. top-1")
    assert "| Real motions |" in table and "—" in table  # the real row has no MultiModality


def test_protocol_refuses_too_few_pairs(corpus: Path, evaluator_dir: Path, words) -> None:
    evaluator, normalizer, _ = load_evaluator(evaluator_dir)
    pairs = load_test_pairs(str(corpus), min_pairs=4)
    with pytest.raises(InputError, match="fewer than one R-precision batch"):
        Protocol(pairs, EvaluatorEmbedder(evaluator, normalizer, words), training_normalizer(corpus),
                 ProtocolConfig(replications=1))


def test_joint_baseline_generates_each_pair_as_one_motion(corpus: Path, tmp_path: Path, tiny_model: Path) -> None:
    run = tmp_path / "joint"
    shutil.copytree(tiny_model, run, ignore=shutil.ignore_patterns("generator.safetensors", "state", "logs",
                                                                   "train_generator.json", "model_config.json"))
    ModelConfig.preset("tiny", "t2m_joint").save(run / "model_config.json")
    assert main(["train", "generator", "--data", str(corpus), "--preset", "tiny", "--out", str(run),
                 "--mode", "t2m_joint"]) == 0
    pairs = load_test_pairs(str(corpus), min_pairs=4)[:3]
    motions = ModelPairSource(SequentialMotionPipeline.from_pretrained(run, device="cpu")).generate(pairs, seed=0)
    for pair, (features, boundary) in zip(pairs, motions, strict=True):
        assert len(features) == len(pair.features_a) + len(pair.features_b)
        assert boundary == len(pair.features_a)


# Commands ---------------------------------------------------------------------------------


def test_evaluate_command_writes_table_and_json(corpus: Path, evaluator_dir: Path, tiny_model: Path,
                                                tmp_path: Path, capsys) -> None:
    out, js = tmp_path / "table.md", tmp_path / "rows.json"
    code = main(["evaluate", "--model", str(tiny_model), "--data", str(corpus), "--split", "train",
                 "--evaluator", str(evaluator_dir), "--baseline", f"Again={tiny_model}", "--replications", "2",
                 "--mm-repeats", "2", "--label-seeds", "2", "--out", str(out), "--json", str(js)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "| Real motions |" in printed and "| Ours |" in printed and "| Again |" in printed
    assert out.read_text().strip() == printed.strip()
    rows = json.loads(js.read_text())
    assert set(rows) == {"Real motions", "Ours", "Again", "label_following"}
    assert rows["Ours"]["fid"]["replications"] == 2
    # Same model, same seeds: identical rows.
    assert rows["Ours"] == rows["Again"]
    # The corpus is labelled: every model row gets a label-following table over the seeds.
    assert "Label following of Ours" in printed and "| overall |" in printed
    following = rows["label_following"]["Ours"]
    assert following["seeds"] == 2 and following["real"]["overall"] >= 0.98
    assert following == rows["label_following"]["Again"]
    # ... and, per action family, a table whose rows are the JSON's families.
    assert "Every check right, per action family:" in printed and "| family | segments |" in printed
    assert following["families"] and all(f"| {family} |" in printed for family in following["families"])


def test_evaluate_uses_the_shipped_evaluator_for_a_built_in_corpus(corpus: Path, evaluator_dir: Path,
                                                                  tiny_model: Path, tmp_path: Path, monkeypatch,
                                                                  caplog) -> None:
    from seqmotion.evaluation.evaluator import load_evaluator
    from seqmotion.modelio import pretrained

    # The evaluator records which corpus it learned from.
    trained_on = load_evaluator(evaluator_dir)[2]["extra"]["data"]["corpus"]
    assert trained_on == {key: json.loads((corpus / "manifest.json").read_text())[key]
                          for key in ("generator_version", "preset", "seed")}
    monkeypatch.setattr(pretrained, "default_evaluator_dir", lambda: evaluator_dir)
    args = ["evaluate", "--model", str(tiny_model), "--data", str(corpus), "--split", "train",
            "--replications", "1", "--mm-repeats", "2", "--label-seeds", "0", "--json", str(tmp_path / "a.json")]
    with caplog.at_level(logging.INFO):
        assert main(args) == 0
    assert "using the shipped evaluator" in caplog.text and "generator version" in caplog.text
    assert "comparable only" not in caplog.text

    # A corpus of another generator version still evaluates, with a warning that says why numbers differ.
    other = tmp_path / "other_version"
    shutil.copytree(corpus, other, ignore=shutil.ignore_patterns("humanml3d"))
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["generator_version"] = "0"
    (other / "manifest.json").write_text(json.dumps(manifest))
    caplog.clear()
    with caplog.at_level(logging.INFO):
        assert main([*args[:4], str(other), *args[5:]]) == 0
    assert "comparable only" in caplog.text

    # Data that is not a built-in corpus still needs an evaluator of its own.
    plain = tmp_path / "plain"
    shutil.copytree(corpus, plain, ignore=shutil.ignore_patterns("humanml3d"))
    (plain / "manifest.json").unlink()
    assert main([*args[:4], str(plain), *args[5:]]) == 2


@pytest.mark.parametrize(("extra", "message"), [
    (["--split", "test"], "at least 32"),
    (["--evaluator", "/nonexistent/ev"], "no evaluator at"),
    (["--baseline", "broken"], "NAME=RUN"),
])
def test_evaluate_command_bad_input(corpus: Path, evaluator_dir: Path, tiny_model: Path, extra, message,
                                    capsys) -> None:
    args = ["evaluate", "--model", str(tiny_model), "--data", str(corpus), "--evaluator", str(evaluator_dir),
            "--replications", "1", "--split", "train", *extra]
    assert main(args) == 2
    assert message in capsys.readouterr().err


def test_evaluate_refuses_a_missing_split(tmp_path: Path, corpus: Path, evaluator_dir: Path, tiny_model: Path,
                                          capsys) -> None:
    data = tmp_path / "data"
    shutil.copytree(corpus, data, ignore=shutil.ignore_patterns("humanml3d"))
    (data / "test.txt").unlink()
    assert main(["evaluate", "--model", str(tiny_model), "--data", str(data), "--evaluator",
                 str(evaluator_dir)]) == 2
    assert "test" in capsys.readouterr().err


def test_evaluate_reads_the_paper_layout_without_labels(tmp_path: Path, corpus: Path, evaluator_dir: Path,
                                                        tiny_model: Path) -> None:
    # STDM's folder and split-file names, and no structured labels: every metric but Context.
    data = tmp_path / "STDM"
    data.mkdir()
    shutil.copytree(corpus / "joint_vecs", data / "STDM_joint_vecs_2")
    shutil.copytree(corpus / "texts", data / "STDM_texts_5289")
    for split, official in (("train", "train_4231"), ("val", "val_265"), ("test", "test_793")):
        shutil.copy(corpus / f"{split}.txt", data / f"{official}.txt")
    for name in ("Mean.npy", "Std.npy"):
        shutil.copy(corpus / name, data / name)
    js = tmp_path / "rows.json"
    assert main(["evaluate", "--model", str(tiny_model), "--data", str(data), "--evaluator", str(evaluator_dir),
                 "--split", "train", "--replications", "1", "--mm-repeats", "2", "--json", str(js)]) == 0
    rows = json.loads(js.read_text())
    assert "context" not in rows["Ours"] and "transition" in rows["Ours"] and "top3" in rows["Real motions"]


def test_evaluate_refuses_a_model_of_another_representation(tmp_path: Path, corpus: Path, evaluator_dir: Path,
                                                            tiny_model: Path, capsys) -> None:
    run = tmp_path / "kit"
    shutil.copytree(tiny_model, run)
    config = json.loads((run / "model_config.json").read_text())
    config["feature_dim"] = 251  # KIT-ML's representation
    (run / "model_config.json").write_text(json.dumps(config))
    assert main(["evaluate", "--model", str(run), "--data", str(corpus), "--evaluator", str(evaluator_dir),
                 "--split", "train"]) == 2
    assert "251-d features" in capsys.readouterr().err


def test_quality_command_reports_fluency_and_context(corpus: Path, tiny_model: Path, tmp_path: Path) -> None:
    js = tmp_path / "quality.json"
    assert main(["quality", "--model", str(tiny_model), "--data", str(corpus), "--max-sequences", "4",
                 "--json", str(js)]) == 0
    joint = json.loads(js.read_text())
    assert joint["sequences"] == 4 and joint["transitions"] >= 4
    fluency = joint["transition_fluency"]
    assert fluency["ratio"] == pytest.approx(fluency["generated"] / fluency["real"])
    assert joint["context"]["real"]["context_accuracy"] == 1.0  # the checker is exact on real sequences
    assert main(["quality", "--model", str(tiny_model), "--data", str(corpus), "--max-sequences", "4",
                 "--json", str(js), "--decoding", "segment"]) == 0
    separate = json.loads(js.read_text())
    assert separate["transition_fluency"]["real"] == fluency["real"]
    assert separate["transition_fluency"]["generated"] != fluency["generated"]
    # Two samples of a script differ at the default temperature and coincide at 0 (the prior's mean).
    assert joint["temperature"] == DEFAULT_TEMPERATURE and joint["resolve_references"] is True  # defaults
    assert joint["sample_spread"]["sequences"] == 4 and joint["sample_spread"]["generated"] > 0
    assert main(["quality", "--model", str(tiny_model), "--data", str(corpus), "--max-sequences", "2",
                 "--json", str(js), "--temperature", "0", "--no-resolve-references"]) == 0
    mean = json.loads(js.read_text())
    assert mean["temperature"] == 0.0 and mean["resolve_references"] is False
    assert mean["sample_spread"]["generated"] < 1e-4
    assert main(["quality", "--model", str(tiny_model), "--data", str(tmp_path / "missing")]) == 2
    assert main(["quality", "--model", str(tiny_model), "--data", str(corpus), "--temperature", "3"]) == 2


def test_generator_budget_gives_every_variant_the_same_steps() -> None:
    budget = BUDGETS["cpu"]
    # 20 pairs within 10 snippets (one partial batch), 3,120 within 23 (97 full batches), then > 100 batches.
    pair_snippets = [8] * 20 + [20] * 3100 + [30] * 5800 + [49] * 300
    assert curriculum_steps((10, 23, 36, 49), pair_snippets, 32, 100) == 1 + 97 + 100 + 100
    for key in ("ours", "no_segmented", "t2m", "k5"):
        config = generator_train_config(budget, VARIANTS[key].model_config("small"), pair_snippets)
        assert config.max_steps == 298
    with_curriculum = generator_train_config(budget, VARIANTS["ours"].model_config("small"), pair_snippets)
    without = generator_train_config(budget, VARIANTS["no_segmented"].model_config("small"), pair_snippets)
    assert (with_curriculum.curriculum_step, with_curriculum.max_sub_epochs) == (13, 1)  # 10, 23, 36, 49 snippets
    assert without.max_sub_epochs * without.sub_epoch_steps >= 298  # then max_steps stops it at 298
    assert generator_train_config(budget, VARIANTS["ours"].model_config("small")).max_steps == 400  # no data given


@pytest.mark.slow
def test_paper_tables_end_to_end_and_resume(corpus: Path, tmp_path: Path) -> None:
    work, out = tmp_path / "work", tmp_path / "results.md"
    experiment = PaperTables(corpus, work, BUDGETS["tiny"])
    report = experiment.run(out)
    assert "Compute recorded in the work folder: training" in report
    assert out.read_text() == report
    for table in ("## Table 2", "## Table 4", "## Table 5"):
        assert table in report
    for row in ROWS.values():
        assert f"| {row.title} |" in report
    assert (work / "runs" / "k5" / "generator.safetensors").is_file()
    assert (work / "autoencoder" / "cache").is_dir()  # the first variant's text features, shared by the rest
    steps = {k: json.loads((work / "runs" / k / "train_generator.json").read_text())["steps"] for k in VARIANTS}
    assert steps["no_segmented"] == steps["ours"] == steps["k3"]  # the same budget with or without the curriculum
    assert ModelConfig.load(work / "runs" / "k5" / "model_config.json").num_trans_tokens == 5
    # A rerun trains and evaluates nothing again: the same report from the saved rows.
    before = {p: p.stat().st_mtime_ns for p in (work / "results").iterdir()}
    again = experiment.run(out)
    assert again.split("\n", 4)[4] == report.split("\n", 4)[4]  # everything after the timing line
    assert before == {p: p.stat().st_mtime_ns for p in (work / "results").iterdir()}
    # --also adds an already trained model as an extra Table 2 row; only that row is evaluated.
    extended = PaperTables(corpus, work, BUDGETS["tiny"], also=[("Ours, longer", str(work / "runs" / "ours"))])
    report = extended.run(out)
    assert "| Ours, longer |" in report.split("## Table 4")[0]
    assert before == {p: p.stat().st_mtime_ns for p in before}
    with pytest.raises(InputError, match="distinct"):
        PaperTables(corpus, work, BUDGETS["tiny"], also=[("A", str(work / "runs" / "ours"))] * 2)


def test_evaluate_and_quality_say_when_a_refined_decoder_decodes(corpus: Path, evaluator_dir: Path, tiny_model: Path,
                                                                 tmp_path: Path) -> None:
    run = tmp_path / "refined"
    shutil.copytree(tiny_model, run)
    assert main(["train", "decoder", "--data", str(corpus), "--preset", "tiny", "--out", str(run)]) == 0
    js = tmp_path / "rows.json"
    base = ["evaluate", "--data", str(corpus), "--split", "train", "--evaluator", str(evaluator_dir),
            "--replications", "1", "--mm-repeats", "2", "--label-seeds", "0", "--json", str(js)]
    assert main([*base, "--model", str(run), "--baseline", f"Before={tiny_model}"]) == 0
    rows = json.loads(js.read_text())
    assert set(rows) == {"Real motions", "Ours (refined decoder)", "Before"}
    assert rows["Ours (refined decoder)"]["fid"] != rows["Before"]["fid"]
    # --no-refined-decoder evaluates the generator stage's decoder: the row of the folder before refinement.
    assert main([*base, "--model", str(run), "--no-refined-decoder"]) == 0
    assert json.loads(js.read_text())["Ours"] == rows["Before"]

    report = tmp_path / "quality.json"
    for flags, refined in (([], True), (["--no-refined-decoder"], False)):
        assert main(["quality", "--model", str(run), "--data", str(corpus), "--max-sequences", "2",
                     "--spread-sequences", "0", "--json", str(report), *flags]) == 0
        assert json.loads(report.read_text())["refined_decoder"] is refined


def test_official_protocol_pieces(corpus: Path, tiny_model: Path) -> None:
    """--protocol official: joined 40-token evaluator texts, linear Slerp, each pair as if alone."""
    ours = load_test_pairs(str(corpus), min_pairs=4)
    official = load_test_pairs(str(corpus), min_pairs=4, official_text_crop=True)
    assert [p.name for p in ours] == [p.name for p in official]
    assert all(p.tagged_a and p.tagged_b for p in official)
    assert all(len(p.tagged.split()) <= 40 for p in official)
    pipe = SequentialMotionPipeline.from_pretrained(tiny_model, device="cpu")
    pairs = ours[:3]
    source = ModelPairSource(pipe, PAPER_OPTIONS.replace(slerp=True, linear_slerp=True), batch_of_one=True)
    weights = np.array([1, 2, 3, 4]) / 5
    batched = source.generate(pairs, seed=0)
    for features, boundary in batched:
        before, after = features[boundary - 1].astype(np.float64), features[boundary + 4].astype(np.float64)
        np.testing.assert_allclose(features[boundary:boundary + 4], (1 - weights)[:, None] * before
                                   + weights[:, None] * after, atol=1e-5)
    # The options' seed is ignored: every replication passes its own.
    reseeded = ModelPairSource(pipe, PAPER_OPTIONS.replace(seed=99, slerp=True, linear_slerp=True),
                               batch_of_one=True).generate(pairs, seed=0)
    for (features, boundary), (again, again_boundary) in zip(batched, reseeded, strict=True):
        np.testing.assert_array_equal(features, again)
        assert boundary == again_boundary


def test_whole_sequences_are_generated_with_the_given_options(corpus: Path, tiny_model: Path) -> None:
    """``pipeline_generator`` and ``evaluate_quality`` take one GenerationOptions; the caller's seed wins."""
    from seqmotion.data import load_sequential
    from seqmotion.evaluation.label_following import pipeline_generator
    from seqmotion.evaluation.quality import evaluate_quality

    pipe = SequentialMotionPipeline.from_pretrained(tiny_model, device="cpu")
    sample = load_sequential(corpus, "test")[0]
    texts = [segment.caption.text for segment in sample.segments]
    seconds = [segment.length / pipe.fps for segment in sample.segments]
    options = GenerationOptions(seed=99, decoding="segment", temperature=0.5)
    joints, starts = pipeline_generator(pipe, options)(sample, 3)
    expected = pipe(texts, seconds, options.replace(seed=3)).motions[0]
    np.testing.assert_array_equal(joints, expected.joints)
    assert starts == [span.start for span in expected.spans]
    with pytest.raises(InputError, match="one sample per sequence"):
        evaluate_quality(pipe, [sample], training_normalizer(corpus), GenerationOptions(num_samples=2))
