"""Text-to-length estimator: shapes, padding, training, sampling."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from model_fakes import fake_cache
from seqmotion.errors import InputError
from seqmotion.model import LengthEstimator, ModelConfig, length_loss, sample_num_snippets


def test_logits_cover_every_snippet_count_and_ignore_padding() -> None:
    torch.manual_seed(0)
    cfg = ModelConfig.preset("tiny")
    estimator = LengthEstimator(cfg).eval()
    tokens, lengths = fake_cache(cfg).token_features(["walk", "a person sits down on a chair"])
    logits = estimator(tokens, lengths)
    assert logits.shape == (2, 50)
    alone = estimator(tokens[:1, : lengths[0]], lengths[:1])
    assert torch.allclose(alone[0], logits[0], atol=1e-5)


def test_glove_inputs_with_pos_one_hot() -> None:
    cfg = dataclasses.replace(ModelConfig.preset("tiny"), local_text_encoder="glove")
    estimator = LengthEstimator(cfg)
    assert estimator(torch.randn(2, 5, 315), torch.tensor([5, 3])).shape == (2, 50)


def test_training_learns_lengths_of_a_batch() -> None:
    torch.manual_seed(0)
    cfg = ModelConfig.preset("tiny")
    estimator = LengthEstimator(cfg)
    texts = ["walk", "run fast", "sit down slowly", "wave both hands above the head"]
    target = torch.tensor([10, 20, 30, 45])
    tokens, lengths = fake_cache(cfg).token_features(texts)
    optimiser = torch.optim.Adam(estimator.parameters(), lr=1e-2)
    for _ in range(60):
        loss = length_loss(estimator(tokens, lengths), target)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    logits = estimator(tokens, lengths)
    assert torch.equal(sample_num_snippets(logits, sample=False), target)


def test_sampling_respects_the_minimum_and_the_seed() -> None:
    logits = torch.zeros(3, 50)
    logits[:, 2] = 10.0  # almost all mass below the minimum
    counts = sample_num_snippets(logits, min_snippets=10, generator=torch.Generator().manual_seed(0))
    assert counts.shape == (3,) and bool((counts >= 10).all())
    again = sample_num_snippets(logits, min_snippets=10, generator=torch.Generator().manual_seed(0))
    assert torch.equal(counts, again)
    assert sample_num_snippets(logits, min_snippets=1, sample=False).tolist() == [2, 2, 2]
    with pytest.raises(InputError, match="min_snippets"):
        sample_num_snippets(logits, min_snippets=50)
