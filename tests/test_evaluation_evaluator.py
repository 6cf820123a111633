"""The text-motion matching evaluator: official checkpoint layout, embedding invariances, our folder
format, and the word features its text encoder reads."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
import torch

from seqmotion.errors import CheckpointError, InputError
from seqmotion.evaluation.evaluator import (
    EVALUATOR_CONFIG_FILE,
    EvaluatorConfig,
    TextMotionEvaluator,
    load_evaluator,
    load_official_checkpoint,
    save_evaluator,
)
from seqmotion.evaluation.word_features import (
    GloveWordFeatures,
    MiniLMWordFeatures,
    build_word_features,
    pair_tagged_text,
)
from seqmotion.model.text_encoders import POS_CATEGORIES, MiniLMEncoder
from seqmotion.representation import Normalizer

OTHER = POS_CATEGORIES.index("OTHER")


def _gru_keys(prefix_shape_in: int, hidden: int) -> dict[str, tuple[int, ...]]:
    shapes = {}
    for suffix in ("", "_reverse"):
        shapes[f"gru.weight_ih_l0{suffix}"] = (3 * hidden, prefix_shape_in)
        shapes[f"gru.weight_hh_l0{suffix}"] = (3 * hidden, hidden)
        shapes[f"gru.bias_ih_l0{suffix}"] = (3 * hidden,)
        shapes[f"gru.bias_hh_l0{suffix}"] = (3 * hidden,)
    return shapes


def _head_keys(hidden: int, out: int) -> dict[str, tuple[int, ...]]:
    return {
        "output_net.0.weight": (hidden, 2 * hidden), "output_net.0.bias": (hidden,),
        "output_net.1.weight": (hidden,), "output_net.1.bias": (hidden,),
        "output_net.3.weight": (out, hidden), "output_net.3.bias": (out,),
        "hidden": (2, 1, hidden),
    }


def official_layout(cfg: EvaluatorConfig) -> dict[str, dict[str, tuple[int, ...]]]:
    """The checkpoint's key -> shape table, written from T2M's released evaluator (not from our modules)."""
    text = {
        "pos_emb.weight": (cfg.word_dim, cfg.pos_dim), "pos_emb.bias": (cfg.word_dim,),
        "input_emb.weight": (cfg.text_hidden, cfg.word_dim), "input_emb.bias": (cfg.text_hidden,),
        **_gru_keys(cfg.text_hidden, cfg.text_hidden), **_head_keys(cfg.text_hidden, cfg.embedding_dim),
    }
    motion = {
        "input_emb.weight": (cfg.motion_hidden, cfg.movement_latent), "input_emb.bias": (cfg.motion_hidden,),
        **_gru_keys(cfg.motion_hidden, cfg.motion_hidden), **_head_keys(cfg.motion_hidden, cfg.embedding_dim),
    }
    movement = {
        "main.0.weight": (cfg.movement_hidden, 259, 4), "main.0.bias": (cfg.movement_hidden,),
        "main.3.weight": (cfg.movement_latent, cfg.movement_hidden, 4), "main.3.bias": (cfg.movement_latent,),
        "out_net.weight": (cfg.movement_latent, cfg.movement_latent), "out_net.bias": (cfg.movement_latent,),
    }
    return {"text_encoder": text, "motion_encoder": motion, "movement_encoder": movement}


def random_official_checkpoint(cfg: EvaluatorConfig, seed: int = 0) -> dict:
    gen = torch.Generator().manual_seed(seed)
    checkpoint: dict = {
        module: {key: 0.1 * torch.randn(shape, generator=gen) for key, shape in keys.items()}
        for module, keys in official_layout(cfg).items()
    }
    # Optimiser state and counters sit beside the weights in finest.tar; the loader must skip them.
    checkpoint["opt_text_encoder"] = {"state": {0: {"step": torch.tensor(3.0)}}, "param_groups": [{"lr": 1e-4}]}
    checkpoint["opt_motion_encoder"] = {"state": {}, "param_groups": [{"lr": 1e-4, "params": [0, 1]}]}
    checkpoint["epoch"] = 299
    checkpoint["iter"] = 12345
    return checkpoint


class NotATensor:
    """A custom class: torch.load(weights_only=True) must refuse to unpickle it."""


def tiny_batch(cfg: EvaluatorConfig, lengths: list[int], frames: int, seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    motions = torch.randn(len(lengths), frames, cfg.motion_features, generator=gen)
    return motions, torch.tensor(lengths)


def text_batch(cfg: EvaluatorConfig, lengths: list[int], seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    longest = max(lengths)
    words = torch.randn(len(lengths), longest, cfg.word_dim, generator=gen)
    pos = torch.nn.functional.one_hot(torch.randint(0, cfg.pos_dim, (len(lengths), longest), generator=gen),
                                      cfg.pos_dim).float()
    return words, pos, torch.tensor(lengths)


# Official checkpoint layout ----------------------------------------------------------------


def test_official_checkpoint_loads_every_tensor_exactly(tmp_path):
    cfg = EvaluatorConfig.official()
    checkpoint = random_official_checkpoint(cfg)
    path = tmp_path / "finest.tar"
    torch.save(checkpoint, path)

    evaluator = load_official_checkpoint(path)

    assert not evaluator.training
    for module, expected in official_layout(cfg).items():
        loaded = getattr(evaluator, module).state_dict()
        assert set(loaded) == set(expected)
        for key in expected:
            assert torch.equal(loaded[key], checkpoint[module][key]), f"{module}.{key}"
    assert evaluator.state_dict_official().keys() == {"text_encoder", "motion_encoder", "movement_encoder"}

    with torch.no_grad():
        text = evaluator.embed_texts(*text_batch(cfg, [7, 5]))
        motion = evaluator.embed_motions(*tiny_batch(cfg, [16, 8], frames=20))
    assert text.shape == (2, 512) and motion.shape == (2, 512)
    assert torch.isfinite(text).all() and torch.isfinite(motion).all()


def test_official_checkpoint_from_a_loaded_dict_matches_the_file(tmp_path):
    cfg = EvaluatorConfig.tiny()
    checkpoint = random_official_checkpoint(cfg, seed=3)
    path = tmp_path / "finest.tar"
    torch.save(checkpoint, path)
    from_file = load_official_checkpoint(path, cfg)
    from_dict = load_official_checkpoint(checkpoint, cfg)
    for key, value in from_file.state_dict().items():
        assert torch.equal(value, from_dict.state_dict()[key])


def test_official_checkpoint_problems_raise_checkpoint_errors(tmp_path):
    cfg = EvaluatorConfig.tiny()

    with pytest.raises(CheckpointError, match="not found"):
        load_official_checkpoint(tmp_path / "absent.tar", cfg)

    no_movement = random_official_checkpoint(cfg)
    del no_movement["movement_encoder"]
    with pytest.raises(CheckpointError, match="missing movement_encoder"):
        load_official_checkpoint(no_movement, cfg)

    missing_key = random_official_checkpoint(cfg)
    del missing_key["text_encoder"]["output_net.3.weight"]
    with pytest.raises(CheckpointError, match=r"text_encoder.*missing output_net\.3\.weight"):
        load_official_checkpoint(missing_key, cfg)

    wrong_shape = random_official_checkpoint(cfg)
    wrong_shape["motion_encoder"]["gru.weight_hh_l0"] = torch.zeros(5, 5)
    expected = r"motion_encoder.*gru\.weight_hh_l0 has shape \(5, 5\), expected \(48, 16\)"
    with pytest.raises(CheckpointError, match=expected):
        load_official_checkpoint(wrong_shape, cfg)

    # An official-size checkpoint read with the tiny config: every matrix is the wrong size.
    with pytest.raises(CheckpointError, match=r"EvaluatorConfig\.official"):
        load_official_checkpoint(random_official_checkpoint(EvaluatorConfig.official()), cfg)

    extra_key = random_official_checkpoint(cfg)
    extra_key["movement_encoder"]["main.6.weight"] = torch.zeros(1)
    with pytest.raises(CheckpointError, match=r"unexpected main\.6\.weight"):
        load_official_checkpoint(extra_key, cfg)

    code = random_official_checkpoint(cfg)
    code["text_encoder"] = NotATensor()
    path = tmp_path / "code.tar"
    torch.save(code, path)
    with pytest.raises(CheckpointError, match=r"refusing to load .*NotATensor"):
        load_official_checkpoint(path, cfg)

    garbage = tmp_path / "garbage.tar"
    garbage.write_bytes(b"this is not a checkpoint")
    with pytest.raises(CheckpointError, match=r"garbage\.tar"):
        load_official_checkpoint(garbage, cfg)


# Embeddings --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_evaluator() -> TextMotionEvaluator:
    torch.manual_seed(0)
    return TextMotionEvaluator(EvaluatorConfig.tiny()).eval()


def test_motion_embedding_ignores_what_lies_past_each_length(tiny_evaluator):
    cfg = tiny_evaluator.config
    motions, _ = tiny_batch(cfg, [12], frames=12)
    padded = torch.cat([motions, 1e3 * torch.randn(1, 20, cfg.motion_features)], dim=1)
    padded[0, 20] = float("nan")
    with torch.no_grad():
        exact = tiny_evaluator.embed_motions(motions, torch.tensor([12]))
        with_garbage = tiny_evaluator.embed_motions(padded, torch.tensor([12]))
    torch.testing.assert_close(with_garbage, exact, rtol=0, atol=1e-6)
    # The foot contacts (last 4 dims) are not read at all.
    changed = motions.clone()
    changed[..., -4:] = 7.0
    with torch.no_grad():
        torch.testing.assert_close(tiny_evaluator.embed_motions(changed, torch.tensor([12])), exact, rtol=0, atol=0)


def test_motion_embedding_equals_t2m_zero_padded_batch(tiny_evaluator):
    # T2M pads motions with zeros (normalised space) to a fixed length and runs the conv encoder
    # over the whole padded tensor; for motions shorter than that length we must agree exactly.
    cfg = tiny_evaluator.config
    lengths = [20, 8]
    motions, motion_lengths = tiny_batch(cfg, lengths, frames=20, seed=4)
    zero_padded = torch.zeros(2, 32, cfg.motion_features)
    for i, length in enumerate(lengths):
        zero_padded[i, :length] = motions[i, :length]
    with torch.no_grad():
        codes = tiny_evaluator.movement_encoder(zero_padded[..., :-4])
        reference = tiny_evaluator.motion_encoder(codes, motion_lengths // 4)
        ours = tiny_evaluator.embed_motions(motions, motion_lengths)
        # Without the zeroing, the frames right after a motion leak into its last code.
        leaky = tiny_evaluator.motion_encoder(tiny_evaluator.movement_encoder(motions[..., :-4]), motion_lengths // 4)
    torch.testing.assert_close(ours, reference, rtol=0, atol=1e-6)
    assert (leaky[1] - reference[1]).abs().max() > 1e-4


def test_embeddings_do_not_depend_on_batch_order(tiny_evaluator):
    cfg = tiny_evaluator.config
    lengths = [8, 24, 4, 16]  # deliberately unsorted
    motions, motion_lengths = tiny_batch(cfg, lengths, frames=24, seed=1)
    words, pos, text_lengths = text_batch(cfg, [3, 9, 6, 2], seed=2)
    with torch.no_grad():
        batch_motion = tiny_evaluator.embed_motions(motions, motion_lengths)
        batch_text = tiny_evaluator.embed_texts(words, pos, text_lengths)
        for i, length in enumerate(lengths):
            alone = tiny_evaluator.embed_motions(motions[i:i + 1, :length], torch.tensor([length]))
            torch.testing.assert_close(batch_motion[i:i + 1], alone, rtol=0, atol=1e-5)
            n = int(text_lengths[i])
            alone = tiny_evaluator.embed_texts(words[i:i + 1, :n], pos[i:i + 1, :n], text_lengths[i:i + 1])
            torch.testing.assert_close(batch_text[i:i + 1], alone, rtol=0, atol=1e-5)
        flipped = tiny_evaluator.embed_motions(motions.flip(0), motion_lengths.flip(0))
    torch.testing.assert_close(flipped.flip(0), batch_motion, rtol=0, atol=1e-5)
    # Different motions really do give different embeddings (the check above is not vacuous).
    assert (batch_motion[0] - batch_motion[1]).abs().max() > 1e-3


def test_embeddings_keep_gradients_for_the_trainer(tiny_evaluator):
    cfg = tiny_evaluator.config
    motions, lengths = tiny_batch(cfg, [8, 4], frames=8)
    motions.requires_grad_(True)
    tiny_evaluator.embed_motions(motions, lengths).sum().backward()
    assert motions.grad is not None and motions.grad[:, :, :259].abs().sum() > 0
    # Frames past a length get no gradient: they are never read.
    assert torch.count_nonzero(motions.grad[1, 4:]) == 0


def test_bad_lengths_and_shapes_raise_input_errors(tiny_evaluator):
    cfg = tiny_evaluator.config
    motions, _ = tiny_batch(cfg, [8], frames=8)
    for bad in ([6], [0], [12], [2]):
        with pytest.raises(InputError, match="lengths"):
            tiny_evaluator.embed_motions(motions, torch.tensor(bad))
    with pytest.raises(InputError, match="lengths"):
        tiny_evaluator.embed_motions(motions, torch.tensor([8.0]))
    with pytest.raises(InputError, match="263"):
        tiny_evaluator.embed_motions(motions[..., :259], torch.tensor([8]))
    words, pos, _ = text_batch(cfg, [4])
    with pytest.raises(InputError, match="lengths"):
        tiny_evaluator.embed_texts(words, pos, torch.tensor([5]))
    with pytest.raises(InputError, match="POS"):
        tiny_evaluator.embed_texts(words, pos[..., :14], torch.tensor([4]))


# Config and our folder format --------------------------------------------------------------


def test_config_presets_validation_and_json():
    assert EvaluatorConfig.official().motion_hidden == 1024
    assert EvaluatorConfig.small().embedding_dim == 256
    assert EvaluatorConfig.official().movement_input_dim == 259
    for cfg in (EvaluatorConfig.official(), EvaluatorConfig.small(), EvaluatorConfig.tiny()):
        assert EvaluatorConfig.from_json(cfg.to_json()) == cfg
    with pytest.raises(InputError, match="text_hidden"):
        EvaluatorConfig(text_hidden=0)
    with pytest.raises(InputError, match="unit_length"):
        EvaluatorConfig(unit_length=2)
    with pytest.raises(InputError, match="embedding_dim"):
        EvaluatorConfig(embedding_dim="512")  # type: ignore[arg-type]
    data = EvaluatorConfig.tiny().to_dict()
    with pytest.raises(CheckpointError, match=r"missing field.*max_words"):
        EvaluatorConfig.from_dict({k: v for k, v in data.items() if k != "max_words"})
    with pytest.raises(CheckpointError, match="motion_hidden"):
        EvaluatorConfig.from_dict({**data, "motion_hidden": 1.5})


def _normalizer(seed: int = 0) -> Normalizer:
    rng = np.random.default_rng(seed)
    return Normalizer(rng.normal(size=263), rng.uniform(0.5, 2.0, size=263))


def test_save_and_load_evaluator_round_trip(tmp_path, tiny_evaluator):
    normalizer = _normalizer()
    folder = tmp_path / "evaluator"
    save_evaluator(tiny_evaluator, folder, normalizer, "minilm-wordpiece-pca300:v1",
                   {"data": "corpus-v3", "epochs": 12})

    loaded, loaded_normalizer, metadata = load_evaluator(folder, "minilm-wordpiece-pca300:v1")
    with pytest.raises(CheckpointError, match="trained with word features"):
        load_evaluator(folder, "glove:our_vab:0123")

    assert not loaded.training and loaded.config == tiny_evaluator.config
    assert metadata == {"word_features": "minilm-wordpiece-pca300:v1", "extra": {"data": "corpus-v3", "epochs": 12}}
    np.testing.assert_array_equal(loaded_normalizer.mean, normalizer.mean)  # stored as float64, exactly
    np.testing.assert_array_equal(loaded_normalizer.std, normalizer.std)
    motions, lengths = tiny_batch(tiny_evaluator.config, [8, 12], frames=12, seed=5)
    words, pos, text_lengths = text_batch(tiny_evaluator.config, [4, 6], seed=6)
    with torch.no_grad():
        assert torch.equal(loaded.embed_motions(motions, lengths), tiny_evaluator.embed_motions(motions, lengths))
        assert torch.equal(loaded.embed_texts(words, pos, text_lengths),
                           tiny_evaluator.embed_texts(words, pos, text_lengths))


def _tamper(folder, edit) -> None:
    path = folder / EVALUATOR_CONFIG_FILE
    record = json.loads(path.read_text())
    edit(record)
    path.write_text(json.dumps(record))


def test_tampered_or_incomplete_folders_raise_checkpoint_errors(tmp_path, tiny_evaluator):
    normalizer = _normalizer()

    def fresh(name: str):
        folder = tmp_path / name
        save_evaluator(tiny_evaluator, folder, normalizer, "features:v1")
        return folder

    folder = fresh("unknown_field")
    _tamper(folder, lambda r: r["config"].update(dropout=0.5))
    with pytest.raises(CheckpointError, match=r"unknown field.*dropout"):
        load_evaluator(folder)

    folder = fresh("version")
    _tamper(folder, lambda r: r["config"].update(version=2))
    with pytest.raises(CheckpointError, match="version"):
        load_evaluator(folder)

    folder = fresh("top_level")
    _tamper(folder, lambda r: r.update(comment="hi"))
    with pytest.raises(CheckpointError, match="comment"):
        load_evaluator(folder)

    folder = fresh("sizes")
    _tamper(folder, lambda r: r["config"].update(embedding_dim=32))
    with pytest.raises(CheckpointError, match="does not fit"):
        load_evaluator(folder)

    folder = fresh("no_weights")
    (folder / "evaluator.safetensors").unlink()
    with pytest.raises(CheckpointError, match="not found"):
        load_evaluator(folder)

    with pytest.raises(CheckpointError, match="not found"):
        load_evaluator(tmp_path / "nothing_here")
    with pytest.raises(InputError, match="JSON"):
        save_evaluator(tiny_evaluator, tmp_path / "bad_extra", normalizer, "features:v1", {"x": object()})


# Word features -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def minilm() -> MiniLMEncoder:
    return MiniLMEncoder()


@pytest.fixture(scope="module")
def minilm_words(minilm) -> MiniLMWordFeatures:
    return MiniLMWordFeatures(minilm)


def test_minilm_word_features_shapes_tokens_and_pos(minilm_words):
    texts = ["a/DET man/NOUN walk/VERB to/ADP the/DET left/ADJ", "he/PRON jump/VERB"]
    words, pos, lengths = minilm_words.encode(texts, max_words=40)

    assert words.shape == (2, 8, 300) and pos.shape == (2, 8, 15)
    assert lengths.tolist() == [8, 4]  # sos + 6 + eos, sos + 2 + eos
    sos, eos = minilm_words.word_vector("sos"), minilm_words.word_vector("eos")
    assert torch.equal(words[0, 0], sos) and torch.equal(words[1, 0], sos)
    assert torch.equal(words[0, 7], eos) and torch.equal(words[1, 3], eos)
    assert torch.count_nonzero(words[1, 4:]) == 0 and torch.count_nonzero(pos[1, 4:]) == 0
    tags = [POS_CATEGORIES[i] for i in pos[0].argmax(-1).tolist()]
    # walk -> Act_VIP and left -> Loc_VIP override the tagger; sos / eos are OTHER.
    assert tags == ["OTHER", "DET", "NOUN", "Act_VIP", "ADP", "DET", "Loc_VIP", "OTHER"]
    assert pos[1].argmax(-1).tolist()[2] == POS_CATEGORIES.index("Act_VIP")
    assert pos.sum(-1)[0].tolist() == [1.0] * 8
    # The same word gives the same vector anywhere.
    assert torch.equal(words[0, 3], minilm_words.word_vector("walk"))
    assert not torch.allclose(words[0, 2], words[0, 3])
    norms = words[0, :8].norm(dim=-1)
    assert torch.all(norms > 1.0) and torch.all(norms < 20.0)


def test_minilm_word_features_crop_and_unknown_words(minilm_words):
    long_text = " ".join(f"w{i}/NOUN" for i in range(30))
    _, _, lengths = minilm_words.encode([long_text], max_words=20)
    assert lengths.tolist() == [22]

    words, pos, lengths = minilm_words.encode(["kick/VERB \U0001f642/NOUN"], max_words=40)
    unk = minilm_words.word_vector("unk")
    assert minilm_words.word_vector("\U0001f642") is None
    assert torch.equal(words[0, 2], unk)
    assert pos[0, 2].argmax().item() == OTHER  # the NOUN tag of an unknown word is dropped
    assert pos[0, 1].argmax().item() == POS_CATEGORIES.index("Act_VIP")

    with pytest.raises(InputError, match="non-empty string"):
        minilm_words.encode(["  "], max_words=40)
    with pytest.raises(InputError, match="one string"):
        minilm_words.encode("a/DET man/NOUN", max_words=40)  # type: ignore[arg-type]


def test_minilm_word_features_are_deterministic_across_instances(minilm, minilm_words):
    again = MiniLMWordFeatures(minilm)
    texts = ["a/DET person/NOUN turn/VERB around/ADV slowly/ADV"]
    first, _, _ = minilm_words.encode(texts, 40)
    second, _, _ = again.encode(texts, 40)
    assert torch.equal(first, second)
    assert again.identifier == minilm_words.identifier == "minilm-wordpiece-pca300:v1"


def test_pair_tagged_text_concatenates_cropped_halves():
    first = " ".join(f"a{i}/NOUN" for i in range(25))
    second = "the/DET man/NOUN sit/VERB down/ADP"
    paired = pair_tagged_text(first, second)
    tokens = paired.split()
    assert len(tokens) == 24 and tokens[0] == "a0/NOUN" and tokens[19] == "a19/NOUN"
    assert tokens[20:] == second.split() and "-->" not in paired
    assert pair_tagged_text("Walk forward.", "sit/VERB", max_words_each=1) == "walk/OTHER sit/VERB"
    with pytest.raises(InputError, match="second"):
        pair_tagged_text("walk/VERB", "")
    # The official evaluation crops the joined tokens to 40: a long first text crowds out the second.
    long_first = " ".join(f"a{i}/NOUN" for i in range(38))
    official = pair_tagged_text(long_first, second, crop="joined").split()
    assert len(official) == 40 and official[:38] == long_first.split() and official[38:] == ["the/DET", "man/NOUN"]
    assert pair_tagged_text(long_first, second).split()[20:] == second.split()
    with pytest.raises(InputError, match="crop"):
        pair_tagged_text("walk/VERB", "sit/VERB", crop="total")  # type: ignore[arg-type]


def test_glove_word_features_split_t2m_rows(tmp_path):
    vocab = ["sos", "eos", "unk", "a", "man", "left"]
    vectors = np.arange(len(vocab) * 300, dtype=np.float32).reshape(len(vocab), 300)
    np.save(tmp_path / "our_vab_data.npy", vectors)
    with open(tmp_path / "our_vab_words.pkl", "wb") as handle:
        pickle.dump(vocab, handle)
    with open(tmp_path / "our_vab_idx.pkl", "wb") as handle:
        pickle.dump({w: i for i, w in enumerate(vocab)}, handle)

    features = build_word_features("glove", str(tmp_path))
    assert isinstance(features, GloveWordFeatures) and features.identifier.startswith("glove:our_vab:")
    words, pos, lengths = features.encode(["a/DET man/NOUN dance/VERB left/ADV", "man/NOUN"], max_words=3)

    assert lengths.tolist() == [5, 3] and words.shape == (2, 5, 300)
    for position, word in enumerate(["sos", "a", "man", "unk", "eos"]):
        np.testing.assert_array_equal(words[0, position].numpy(), vectors[vocab.index(word)])
    assert [POS_CATEGORIES[i] for i in pos[0].argmax(-1).tolist()] == ["OTHER", "DET", "NOUN", "OTHER", "OTHER"]
    with pytest.raises(InputError, match="at most 40"):
        features.encode(["a/DET"], max_words=41)
    with pytest.raises(InputError, match="glove_dir"):
        build_word_features("glove")
    with pytest.raises(InputError, match="minilm"):
        build_word_features("fasttext")  # type: ignore[arg-type]


def test_the_shipped_evaluator_matches_the_default_corpus_and_tells_texts_apart(corpus):
    """Deliverable: `seqmotion evaluate --data CORPUS` works on a fresh corpus without training."""
    from seqmotion.data.folders import training_normalizer
    from seqmotion.evaluation.evaluator import load_evaluator
    from seqmotion.evaluation.protocol import EvaluatorEmbedder, Protocol, ProtocolConfig, load_test_pairs
    from seqmotion.evaluation.word_features import build_word_features
    from seqmotion.modelio.pretrained import default_evaluator_dir
    from seqmotion.synth.corpus import GENERATOR_VERSION

    words = build_word_features("minilm")
    evaluator, normalizer, metadata = load_evaluator(default_evaluator_dir(), words.identifier)
    assert metadata["extra"]["data"]["corpus"] == {"generator_version": GENERATOR_VERSION, "preset": "default",
                                                   "seed": 0}
    # On a freshly generated corpus (the tiny preset: other sequences than the evaluator saw in
    # training), real motions are matched to their own texts far above chance (1 in 32).
    pairs = load_test_pairs(str(corpus), "train", min_pairs=32)
    protocol = Protocol(pairs, EvaluatorEmbedder(evaluator, normalizer, words), training_normalizer(corpus),
                        ProtocolConfig(replications=1))
    real = protocol.evaluate_real()
    assert real["top1"].mean >= 0.3, real["top1"].mean
