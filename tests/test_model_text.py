"""Text encoders: the real bundled MiniLM, the GloVe reader, CLIP's error, the feature cache, the BiGRU."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch

from model_fakes import FakeSentenceEncoder, FakeTokenEncoder
from seqmotion.errors import CheckpointError, DataFormatError, InputError
from seqmotion.model import ClipTextEncoder, FrozenTextFeatureCache, GloveTokenEncoder, MiniLMEncoder
from seqmotion.model.text import LocalTextEncoder
from seqmotion.model.text_encoders import POS_CATEGORIES, parse_tagged_tokens


def test_bundled_minilm_encodes_sentences_and_tokens() -> None:
    encoder = MiniLMEncoder(max_tokens=8)
    texts = ["a person walks forward", "someone walks ahead", "a man sits down on a chair"]
    sentences = encoder.encode_sentences(texts)
    assert sentences.shape == (3, 384) and sentences.dtype == torch.float32
    assert torch.allclose(sentences.norm(dim=-1), torch.ones(3), atol=1e-5)
    similarity = sentences @ sentences.T
    assert similarity[0, 1] > similarity[0, 2]  # two walks are closer than a walk and a sit
    tokens = encoder.encode_tokens([*texts[:2], "one two three four five six seven eight nine ten"])
    # [CLS] a person walks forward [SEP] -> 6 tokens; the long text is capped at 8 with its [SEP] kept.
    assert [t.shape for t in tokens] == [(6, 384), (5, 384), (8, 384)]
    assert all(torch.isfinite(t).all() for t in tokens)


def test_clip_missing_locally_is_a_checkpoint_error(tmp_path) -> None:
    with pytest.raises(CheckpointError, match="CLIP ViT-B/32 text encoder not found"):
        ClipTextEncoder(tmp_path / "no-clip-here")


def _write_vocab(folder, words, vectors, index=None) -> None:
    folder.mkdir(exist_ok=True)
    np.save(folder / "our_vab_data.npy", vectors)
    with open(folder / "our_vab_words.pkl", "wb") as handle:
        pickle.dump(words, handle)
    with open(folder / "our_vab_idx.pkl", "wb") as handle:
        pickle.dump(index if index is not None else {w: i for i, w in enumerate(words)}, handle)


def test_glove_features_follow_t2m(tmp_path) -> None:
    words = ["sos", "eos", "unk", "a", "man", "walk", "left", "chair"]
    vectors = np.random.default_rng(0).normal(size=(len(words), 300)).astype(np.float32)
    _write_vocab(tmp_path / "glove", words, vectors)
    encoder = GloveTokenEncoder(tmp_path / "glove", max_words=5)
    [features] = encoder.encode_tokens(["a/DET man/NOUN walk/VERB left/ADJ quickly/ADV chair/NOUN"])
    assert features.shape == (7, 315)  # sos + 5 words (cropped) + eos
    expected_rows = ["sos", "a", "man", "walk", "left", "unk", "eos"]
    assert torch.allclose(features[:, :300], torch.from_numpy(vectors[[words.index(w) for w in expected_rows]]))
    expected_pos = ["OTHER", "DET", "NOUN", "Act_VIP", "Loc_VIP", "OTHER", "OTHER"]
    assert features[:, 300:].argmax(dim=1).tolist() == [POS_CATEGORIES.index(p) for p in expected_pos]
    assert torch.equal(features[:, 300:].sum(dim=1), torch.ones(7))
    assert parse_tagged_tokens("Walk, then SIT.") == [("walk", "OTHER"), ("then", "OTHER"), ("sit", "OTHER")]


def test_glove_pickles_are_read_without_classes(tmp_path) -> None:
    folder = tmp_path / "evil"
    _write_vocab(folder, ["sos", "eos", "unk"], np.zeros((3, 300), np.float32))
    with open(folder / "our_vab_words.pkl", "wb") as handle:
        pickle.dump(torch.Size([1, 2]), handle)  # any pickle that names a class
    with pytest.raises(DataFormatError, match="only plain lists"):
        GloveTokenEncoder(folder)
    _write_vocab(folder, ["sos", "eos"], np.zeros((2, 300), np.float32))
    with pytest.raises(DataFormatError, match="no 'unk' entry"):
        GloveTokenEncoder(folder)
    with pytest.raises(DataFormatError, match="not found"):
        GloveTokenEncoder(tmp_path / "nowhere")


def test_cache_encodes_each_unique_text_once_and_persists(tmp_path) -> None:
    sentence, tokens = FakeSentenceEncoder(6), FakeTokenEncoder(5)
    path = tmp_path / "features.safetensors"
    cache = FrozenTextFeatureCache(sentence, tokens, path)
    first = cache.sentence_features(["walk", "sit", "walk"])
    again = cache.sentence_features(["sit", "walk"])
    assert sentence.encoded == ["walk", "sit"]
    assert torch.equal(first[0], first[2]) and torch.equal(again[1], first[0])
    padded, lengths = cache.token_features(["walk forward", "sit", "walk forward"])
    assert tokens.encoded == ["walk forward", "sit"]
    assert padded.shape == (3, 4, 5) and lengths.tolist() == [4, 3, 4]
    assert torch.equal(padded[1, 3], torch.zeros(5))
    cache.save()

    fresh_sentence, fresh_tokens = FakeSentenceEncoder(6), FakeTokenEncoder(5)
    reloaded = FrozenTextFeatureCache(fresh_sentence, fresh_tokens, path)
    assert torch.equal(reloaded.sentence_features(["walk", "sit", "walk"]), first)
    assert torch.equal(reloaded.token_features(["walk forward", "sit", "walk forward"])[0], padded)
    assert fresh_sentence.encoded == [] and fresh_tokens.encoded == []
    reloaded.sentence_features(["jump"])
    assert fresh_sentence.encoded == ["jump"]
    reloaded.save()
    # Entries loaded from disk but not used in this session are kept when saving again.
    third = FrozenTextFeatureCache(FakeSentenceEncoder(6), FakeTokenEncoder(5), path)
    third.token_features(["sit"])
    assert third.token_encoder.encoded == []

    with pytest.raises(DataFormatError, match="delete it to rebuild"):
        FrozenTextFeatureCache(FakeSentenceEncoder(6, identifier="other"), tokens, path)


def test_cache_rejects_bad_texts() -> None:
    cache = FrozenTextFeatureCache(FakeSentenceEncoder(4), None)
    with pytest.raises(InputError, match="non-empty"):
        cache.sentence_features(["walk", "  "])
    with pytest.raises(InputError, match="one string"):
        cache.sentence_features("walk")
    with pytest.raises(InputError, match="no token encoder"):
        cache.token_features(["walk"])


@pytest.mark.parametrize("pos_dim", [0, 15])
def test_local_encoder_shapes_and_padding_mask(pos_dim: int) -> None:
    torch.manual_seed(0)
    encoder = LocalTextEncoder(token_dim=10, pos_dim=pos_dim, hidden_dim=6)
    tokens = torch.randn(3, 7, 10 + pos_dim)
    lengths = torch.tensor([7, 3, 1])
    words, sentence = encoder(tokens, lengths)
    assert words.shape == (3, 7, 12) and sentence.shape == (3, 12)
    assert torch.equal(words[1, 3:], torch.zeros(4, 12))
    changed = tokens.clone()
    changed[1, 3:] = 100.0
    changed[2, 1:] = -3.0
    words2, sentence2 = encoder(changed, lengths)
    assert torch.allclose(words, words2) and torch.allclose(sentence, sentence2)
    # Alone, unpadded, a sample gives the same features.
    alone_words, alone_sentence = encoder(tokens[1:2, :3], lengths[1:2])
    assert torch.allclose(alone_words[0], words[1, :3], atol=1e-6)
    assert torch.allclose(alone_sentence[0], sentence[1], atol=1e-6)


def test_corrupt_cache_file_is_a_data_format_error(tmp_path) -> None:
    path = tmp_path / "features.safetensors"
    path.write_bytes(b"not a safetensors file")
    with pytest.raises(DataFormatError, match="cannot read text feature cache"):
        FrozenTextFeatureCache(FakeSentenceEncoder(4), None, path)
