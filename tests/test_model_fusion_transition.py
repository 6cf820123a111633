"""L2G fusion attention (Eq. 2) and the transition reasoning transformer (Eq. 3)."""

from __future__ import annotations

import math

import pytest
import torch

from seqmotion.errors import InputError
from seqmotion.model.fusion import SemanticFusion
from seqmotion.model.transition import TransitionReasoner


@pytest.fixture()
def fusion() -> SemanticFusion:
    torch.manual_seed(0)
    return SemanticFusion(query_dim=12, word_dim=10, att_dim=8)


def _reference_attention(fusion: SemanticFusion, query, words, lengths):
    """Eq. 2 written out per sample, over the real tokens only."""
    rows = []
    for b, n in enumerate(lengths.tolist()):
        q = fusion.query_proj(query[b])
        k = fusion.key_proj(words[b, :n])
        v = fusion.value_proj(words[b, :n])
        rows.append(torch.softmax(k @ q / math.sqrt(8), dim=0) @ v)
    return torch.stack(rows)


def test_fusion_matches_equation_2_and_masks_padding(fusion: SemanticFusion) -> None:
    query, words, lengths = torch.randn(3, 12), torch.randn(3, 6, 10), torch.tensor([6, 2, 1])
    memory = fusion.precompute(words, lengths)
    fused, weights = fusion.attend(query, memory)
    assert fused.shape == (3, 8) and weights.shape == (3, 6)
    assert torch.allclose(fused, _reference_attention(fusion, query, words, lengths), atol=1e-6)
    assert torch.equal(weights[1, 2:], torch.zeros(4)) and torch.allclose(weights.sum(-1), torch.ones(3))
    padded_changed = words.clone()
    padded_changed[1, 2:] = 50.0
    padded_changed[2, 1:] = -7.0
    assert torch.allclose(fusion(query, fusion.precompute(padded_changed, lengths)), fused, atol=1e-6)
    real_changed = words.clone()
    real_changed[1, 1] += 1.0
    assert not torch.allclose(fusion(query, fusion.precompute(real_changed, lengths))[1], fused[1])


def test_precomputed_keys_values_equal_recomputing_every_step(fusion: SemanticFusion) -> None:
    words, lengths = torch.randn(2, 5, 10), torch.tensor([5, 3])
    memory = fusion.precompute(words, lengths)
    for _ in range(4):  # successive queries, as the generator's hidden state changes
        query = torch.randn(2, 12)
        recomputed = fusion(query, fusion.precompute(words, lengths))
        assert torch.equal(fusion(query, memory), recomputed)
        assert torch.allclose(recomputed, _reference_attention(fusion, query, words, lengths), atol=1e-6)


@pytest.mark.parametrize("num_trans_tokens", [1, 2, 3, 5])
def test_transition_gives_k_start_codes(num_trans_tokens: int) -> None:
    torch.manual_seed(0)
    reasoner = TransitionReasoner(code_dim=16, num_trans_tokens=num_trans_tokens, num_layers=2, num_heads=2,
                                  ff_dim=32, dropout=0.1, max_codes=49).eval()
    prev, lengths = torch.randn(3, 7, 16), torch.tensor([7, 4, 1])
    starts = reasoner(prev, lengths)
    assert starts.shape == (3, num_trans_tokens, 16)
    # The K tokens are distinct learned parameters, so the start codes differ from each other.
    if num_trans_tokens > 1:
        assert not torch.allclose(starts[:, 0], starts[:, 1])


def test_transition_key_padding_mask() -> None:
    torch.manual_seed(0)
    reasoner = TransitionReasoner(16, 2, 2, 2, 32, dropout=0.1, max_codes=49).eval()
    prev, lengths = torch.randn(3, 7, 16), torch.tensor([7, 4, 1])
    starts = reasoner(prev, lengths)
    changed = prev.clone()
    changed[1, 4:] = 9.0
    changed[2, 1:] = -9.0
    assert torch.allclose(reasoner(changed, lengths), starts, atol=1e-5)
    # Same as the shorter history alone, without padding (what the official 49-padding also gives).
    alone = reasoner(prev[1:2, :4], lengths[1:2])
    assert torch.allclose(alone[0], starts[1], atol=1e-5)
    real_changed = prev.clone()
    real_changed[1, 3] += 1.0
    assert not torch.allclose(reasoner(real_changed, lengths)[1], starts[1])
    with pytest.raises(InputError, match="at most 49"):
        reasoner(torch.randn(1, 50, 16), torch.tensor([50]))
