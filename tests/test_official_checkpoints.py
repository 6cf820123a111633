"""Converted official ST2M / T2M generators reproduce the official code's recorded outputs.

The fixtures (official-format checkpoints with random weights, and recorded inference calls:
inputs, the random draws and the official outputs) are documented in their folder's README. The
folder is ``$SEQMOTION_ST2M_FIXTURES`` when set, so the same tests can check another folder in
the same format.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
import torch

from conftest import GOLDEN_DIR, REFERENCE_DIR
from seqmotion.errors import CheckpointError, InputError
from seqmotion.model import SequentialMotionGenerator
from seqmotion.model.config import ModelConfig
from seqmotion.modelio.checkpoint import load_weights
from seqmotion.modelio.pretrained import GENERATOR_FILE
from seqmotion.official import convert_checkpoint, read_opt_file

FIXTURES = Path(os.environ.get("SEQMOTION_ST2M_FIXTURES", REFERENCE_DIR / "st2m"))
TOLERANCE = 1e-4  # the fixtures' README: float32 re-orderings land near 1e-6


def _official_run(tmp_path: Path, source: str) -> Path:
    """The official run-folder layout (opt.txt, model/latest.tar, meta/) around a fixture."""
    run = tmp_path / f"{source}_run"
    (run / "model").mkdir(parents=True)
    (run / "meta").mkdir()
    shutil.copy(FIXTURES / f"{source}_opt_small.txt", run / "opt.txt")
    shutil.copy(FIXTURES / f"{source}_generator_small.tar", run / "model" / "latest.tar")
    np.save(run / "meta" / "mean.npy", np.load(GOLDEN_DIR / "Mean.npy"))
    np.save(run / "meta" / "std.npy", np.load(GOLDEN_DIR / "Std.npy"))
    return run


class _RecordedText:
    """Frozen text features that return a case's recorded inputs, keyed by made-up texts."""

    def __init__(self, sentence_dim: int) -> None:
        self.sentence_dim = sentence_dim
        self.token_dim = 315
        self.tokens: dict[str, torch.Tensor] = {}
        self.sentences: dict[str, torch.Tensor] = {}

    def add_case(self, name: str, inputs: dict) -> tuple[list[str], list[str]]:
        texts, previous = [], []
        for i, length in enumerate(inputs["cap_lens"].tolist()):
            key = f"{name}:{i}"
            # The official BiGRU is packed by cap_lens: the 'unk' padding up to 22 is never read.
            self.tokens[key] = torch.cat([inputs["word_emb"][i], inputs["pos_ohot"][i]], dim=-1)[:length]
            texts.append(key)
            if "prev_text_feature" in inputs:
                self.sentences[f"previous {key}"] = inputs["prev_text_feature"][i]
                previous.append(f"previous {key}")
        return texts, previous

    def token_features(self, texts: Sequence[str]) -> tuple[torch.Tensor, torch.Tensor]:
        rows = [self.tokens[t] for t in texts]
        lengths = torch.tensor([len(r) for r in rows])
        return torch.nn.utils.rnn.pad_sequence(rows, batch_first=True), lengths

    def sentence_features(self, texts: Sequence[str]) -> torch.Tensor:
        return torch.stack([self.sentences[t] for t in texts])


def _converted_model(tmp_path: Path, source: str) -> tuple[SequentialMotionGenerator, _RecordedText]:
    folder = convert_checkpoint(source, _official_run(tmp_path, source), tmp_path / f"{source}_model").model_dir
    config = ModelConfig.load(folder / "model_config.json")
    text = _RecordedText(config.sentence_feature_dim)
    model = SequentialMotionGenerator(config, text)  # type: ignore[arg-type]  # duck-typed feature cache
    model.load_state_dict(load_weights(folder / GENERATOR_FILE))
    return model.eval(), text


def _load_case(source: str) -> dict:
    return torch.load(FIXTURES / f"{source}_case.pt", weights_only=True)


@pytest.mark.parametrize("record", ["first", "second", "second_short_history"])
def test_converted_st2m_generator_matches_the_official_outputs(tmp_path: Path, record: str) -> None:
    model, text = _converted_model(tmp_path, "st2m")
    case = _load_case("st2m")[record]
    inputs = case["inputs"]
    texts, previous = text.add_case(record, inputs)
    history = inputs["his_movements"]
    # History code j is visible iff j < min(Tp, his_real_mov_lens): the official scripts pass
    # frame counts, which then uncover every code.
    visible = inputs["his_real_mov_lens"].clamp(max=history.shape[1])
    out = model.generate_segment(texts, inputs["mov_len"], prev_texts=previous, prev_codes=history,
                                 prev_lengths=visible, noise=case["eps"])
    expected = case["expected"]
    torch.testing.assert_close(out.codes, expected["fake_movements"], atol=TOLERANCE, rtol=0)
    torch.testing.assert_close(out.motion, expected["fake_motions"], atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("record", ["equal_lengths", "unequal_m_lens"])
def test_converted_t2m_generator_matches_the_official_outputs(tmp_path: Path, record: str) -> None:
    model, text = _converted_model(tmp_path, "t2m")
    case = _load_case("t2m")[record]
    inputs = case["inputs"]
    texts, _ = text.add_case(record, inputs)
    counts = inputs["m_lens"] // 4  # T2M's time-to-arrival: the remaining snippets of each sample
    out = model.generate_segment(texts, counts, noise=case["eps"])
    expected = case["expected"]
    for i, count in enumerate(counts.tolist()):
        # The official call runs mov_len steps for every sample; ours stops a sample at its own
        # length and zeroes the rest, so compare each sample's own codes, and its frames up to
        # the last code (the transposed convolutions let code k reach frames 4k-2 .. 4k+5).
        torch.testing.assert_close(out.codes[i, :count], expected["fake_movements"][i, :count], atol=TOLERANCE,
                                   rtol=0)
        frames = 4 * count if count == inputs["mov_len"] else 4 * count - 4
        torch.testing.assert_close(out.motion[i, :frames], expected["fake_motions"][i, :frames], atol=TOLERANCE,
                                   rtol=0)


def test_the_official_conventions_matter(tmp_path: Path) -> None:
    """Each switch turned back to seqmotion's default moves the outputs far outside the tolerance."""
    model, text = _converted_model(tmp_path, "st2m")
    case = _load_case("st2m")["second"]
    inputs = case["inputs"]
    texts, previous = text.add_case("second", inputs)
    expected = case["expected"]["fake_movements"]
    for field, ours in (("time_to_arrival", "remaining"), ("flip_backward_words", False),
                        ("first_query", "global"), ("attention_padding_mask", True)):
        config = ModelConfig(**{**model.config.to_dict(), field: ours})
        variant = SequentialMotionGenerator(config, text)  # type: ignore[arg-type]
        variant.load_state_dict(model.state_dict())
        out = variant.eval().generate_segment(texts, inputs["mov_len"], prev_texts=previous,
                                              prev_codes=inputs["his_movements"],
                                              prev_lengths=inputs["his_real_mov_lens"].clamp(max=12),
                                              noise=case["eps"])
        assert (out.codes - expected).abs().max() > 100 * TOLERANCE, field


def test_conversion_infers_the_sizes_and_sets_the_official_switches(tmp_path: Path) -> None:
    result = convert_checkpoint("st2m", _official_run(tmp_path, "st2m"), tmp_path / "model")
    config = result.config
    assert (config.code_dim, config.hidden_dim, config.latent_dim, config.att_dim, config.text_hidden_dim) == (
        64, 128, 16, 64, 64)
    assert (config.trans_layers, config.trans_ff_dim, config.num_trans_tokens) == (4, 128, 2)
    assert (config.time_to_arrival, config.flip_backward_words, config.first_query,
            config.attention_padding_mask) == ("official", True, "generator_state", False)
    assert (config.global_text_encoder, config.local_text_encoder) == ("clip", "glove")
    assert config.curriculum_start_snippets == 10  # the STDM dataset
    # Every official parameter is used (the sinusoid tables are recomputed, not counted).
    assert result.num_values == 1_062_783
    t2m = convert_checkpoint("t2m", _official_run(tmp_path, "t2m"), tmp_path / "t2m").config
    assert (t2m.mode, t2m.time_to_arrival) == ("t2m", "remaining")


def test_opt_file_values_are_typed(tmp_path: Path) -> None:
    options = read_opt_file(FIXTURES / "st2m_opt_small.txt")
    assert options["dim_z"] == 16 and options["lr"] == 0.0002 and options["is_train"] is True
    assert options["name"] == "trainV13_LV1LT1LK001LA01_STDM"
    bad = tmp_path / "opt.txt"
    bad.write_text("------------ Options -------------\nthis line has no colon\n")
    with pytest.raises(CheckpointError, match="expected 'key: value'"):
        read_opt_file(bad)


def test_conversion_errors_are_one_clear_line(tmp_path: Path) -> None:
    run = _official_run(tmp_path, "st2m")
    with pytest.raises(CheckpointError, match="use --from st2m"):
        convert_checkpoint("t2m", run, tmp_path / "out")
    with pytest.raises(CheckpointError, match=r"missing tran_infer, his_text_enc.*use --from t2m"):
        convert_checkpoint("st2m", _official_run(tmp_path / "t", "t2m"), tmp_path / "out")
    with pytest.raises(InputError, match="not found"):
        convert_checkpoint("st2m", run, tmp_path / "out", checkpoint_file="finest.tar")
    with pytest.raises(InputError, match="--normalizer"):
        shutil.rmtree(run / "meta")
        convert_checkpoint("st2m", run, tmp_path / "out")

    checkpoint = torch.load(run / "model" / "latest.tar", weights_only=True)
    checkpoint["seq_dec"]["output.3.weight"] = torch.zeros(65, 128)
    torch.save(checkpoint, run / "model" / "latest.tar")
    with pytest.raises(CheckpointError, match=r"output\.3\.weight has shape \(65, 128\)"):
        convert_checkpoint("st2m", run, tmp_path / "out", normalizer_dir=GOLDEN_DIR)
    checkpoint["seq_dec"]["output.3.weight"] = torch.zeros(64, 128)
    checkpoint["seq_dec"]["extra.weight"] = torch.zeros(3)
    torch.save(checkpoint, run / "model" / "latest.tar")
    with pytest.raises(CheckpointError, match=r"no seqmotion parameter for seq_dec\.extra\.weight"):
        convert_checkpoint("st2m", run, tmp_path / "out", normalizer_dir=GOLDEN_DIR)

    checkpoint["seq_dec"].pop("extra.weight")
    checkpoint["note"] = Path("a pickled object, refused")
    torch.save(checkpoint, run / "model" / "latest.tar")
    with pytest.raises(CheckpointError, match="weights_only=True"):
        convert_checkpoint("st2m", run, tmp_path / "out", normalizer_dir=GOLDEN_DIR)


class _HashedText:
    """Stand-in frozen text features for any text (fixed random vectors per word and sentence)."""

    sentence_dim = 512
    token_dim = 315

    @staticmethod
    def _vector(text: str, dim: int) -> torch.Tensor:
        seed = int.from_bytes(text.encode()[:8].ljust(8, b"\0"), "little") % (2**31)
        return torch.randn(dim, generator=torch.Generator().manual_seed(seed))

    def token_features(self, texts: Sequence[str]) -> tuple[torch.Tensor, torch.Tensor]:
        rows = [torch.stack([self._vector(w, 315) for w in ["sos", *t.split(), "eos"]]) for t in texts]
        return torch.nn.utils.rnn.pad_sequence(rows, batch_first=True), torch.tensor([len(r) for r in rows])

    def sentence_features(self, texts: Sequence[str]) -> torch.Tensor:
        features = torch.stack([self._vector(t, 512) for t in texts])
        return features / features.norm(dim=-1, keepdim=True)


def test_the_command_writes_a_model_folder_that_loads_and_generates(tmp_path: Path) -> None:
    from seqmotion.cli import main
    from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline

    out = tmp_path / "converted"
    assert main(["convert-checkpoint", "--from", "st2m", str(_official_run(tmp_path, "st2m")), "-o", str(out)]) == 0
    pipe = SequentialMotionPipeline.from_pretrained(out, device="cpu", text_features=_HashedText())  # type: ignore[arg-type]
    motion = pipe(["a person walks forward", "then sits down"], durations=[2.0, 2.0],
                  options=GenerationOptions(seed=0)).motions[0]
    assert motion.joints.shape == (80, 22, 3) and np.isfinite(motion.joints).all()
    motion.save_bvh(tmp_path / "converted.bvh")
    assert (tmp_path / "converted.bvh").stat().st_size > 0
    # Without CLIP the model folder says what is missing, in one line.
    with pytest.raises(CheckpointError, match="CLIP ViT-B/32 text encoder not found"):
        SequentialMotionPipeline.from_pretrained(out, device="cpu", clip_source=tmp_path / "no-clip")
    assert main(["convert-checkpoint", "--from", "t2m", str(tmp_path / "missing"), "-o", str(tmp_path / "x")]) != 0


def test_official_protocol_refuses_our_generation_choices(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from seqmotion.cli import main

    assert main(["evaluate", "--protocol", "official", "--decoding", "joint", "--data", str(tmp_path)]) == 2
    assert "--protocol official decodes every segment on its own" in capsys.readouterr().err


def test_masked_batch_gives_each_sample_its_batch_of_one_output(tmp_path: Path) -> None:
    """The official evaluation generates one pair at a time; a masked batch reproduces that."""
    model, text = _converted_model(tmp_path, "st2m")
    case = _load_case("st2m")["second"]
    inputs = case["inputs"]
    texts, previous = text.add_case("second", inputs)
    history, eps = inputs["his_movements"], case["eps"]
    batch = model.generate_segment(texts, inputs["mov_len"], prev_texts=previous, prev_codes=history,
                                   prev_lengths=torch.tensor([12, 12]), noise=eps, mask_padding=True)
    for i in range(2):
        alone = model.generate_segment(texts[i:i + 1], inputs["mov_len"], prev_texts=previous[i:i + 1],
                                       prev_codes=history[i:i + 1], prev_lengths=torch.tensor([12]),
                                       noise=eps[:, i:i + 1])  # unmasked, as converted: no padding alone
        torch.testing.assert_close(batch.codes[i:i + 1], alone.codes, atol=1e-5, rtol=0)
    # The shorter text does meet padding in the unmasked batch (the recorded official call).
    unmasked = model.generate_segment(texts, inputs["mov_len"], prev_texts=previous, prev_codes=history,
                                      prev_lengths=torch.tensor([12, 12]), noise=eps)
    assert (unmasked.codes[1] - batch.codes[1]).abs().max() > 100 * TOLERANCE


def test_decomp_run_cross_checks_the_encoder_and_is_recorded(tmp_path: Path) -> None:
    import json

    run = _official_run(tmp_path, "st2m")
    decomp = tmp_path / "Decomp_SP001_SM001_H512"
    (decomp / "model").mkdir(parents=True)
    shutil.copy(FIXTURES / "st2m_decomp_small.tar", decomp / "model" / "latest.tar")
    result = convert_checkpoint("st2m", run, tmp_path / "model", decomp_dir=decomp)
    record = json.loads((result.model_dir / "conversion.json").read_text())
    assert record["decomp_file"].endswith("latest.tar") and len(record["decomp_sha256"]) == 64
    assert len(record["opt_sha256"]) == 64
    with pytest.raises(CheckpointError, match=r"autoencoder checkpoint \(--decomp\) not found"):
        convert_checkpoint("st2m", run, tmp_path / "other", decomp_dir=tmp_path)
    with pytest.raises(InputError, match="not an empty folder"):
        convert_checkpoint("st2m", run, tmp_path / "model")
    # An existing empty folder is fine, and nothing is left beside the result.
    (tmp_path / "empty").mkdir()
    convert_checkpoint("st2m", run, tmp_path / "empty")
    assert sorted(p.name for p in (tmp_path / "empty").iterdir()) == sorted(p.name for p in result.model_dir.iterdir())
    assert not list(tmp_path.glob(".*converting-*"))


@pytest.mark.parametrize(("module", "key", "value", "message"), [
    ("tran_infer", "seqTransEncoder.layers.0.self_attn.in_proj_weight", None, "no tensor"),
    ("seq_pri", "mu_net.weight", None, "no tensor"),
    ("tran_infer", "trans_token_1", torch.zeros(3), "not a well-formed"),
    ("seq_dec", "positional_encoder.pe", torch.zeros(()), "not a well-formed|sinusoid"),
])
def test_malformed_official_files_are_one_line_errors(tmp_path: Path, module: str, key: str,
                                                      value: torch.Tensor | None, message: str) -> None:
    run = _official_run(tmp_path, "st2m")
    checkpoint = torch.load(run / "model" / "latest.tar", weights_only=True)
    if value is None:
        checkpoint[module].pop(key)
    else:
        checkpoint[module][key] = value
    torch.save(checkpoint, run / "model" / "latest.tar")
    with pytest.raises(CheckpointError, match=message):
        convert_checkpoint("st2m", run, tmp_path / "out")


def test_opt_file_options_are_checked(tmp_path: Path) -> None:
    run = _official_run(tmp_path, "t2m")
    text = (run / "opt.txt").read_text()
    (run / "opt.txt").write_text(text.replace("lambda_kld: 0.005", "lambda_kld: lots"))
    with pytest.raises(CheckpointError, match="lambda_kld must be a non-negative number"):
        convert_checkpoint("t2m", run, tmp_path / "out")
    (run / "opt.txt").write_text(text.replace("unit_length: 4", "unit_length: 4\ndim_pose: 251"))
    with pytest.raises(CheckpointError, match="dim_pose = 251"):
        convert_checkpoint("t2m", run, tmp_path / "out")
    (run / "opt.txt").write_text(text.replace("early_stop_count: 3", "early_stop_count: 5"))
    assert convert_checkpoint("t2m", run, tmp_path / "out").config.curriculum_patience == 6
