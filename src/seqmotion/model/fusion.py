"""Local-to-global semantic fusion, paper §3.2, Eq. 2.

    Q(G) = G_pre W^Q,  Q(L) = h^{t-1} W^Q,  K(L) = L_{1:m} W^K,  V(L) = L_{1:m} W^V,
    F_sem^t = softmax(Q K^T / sqrt(d_sem)) V.

The first query comes from the previous text's global feature G_pre, later ones from the
generator's hidden state; G_pre and h share W^Q, so G_pre is projected to the hidden width (Eq. 1).
Shapes follow the official ``AttLayer``: W^Q and W^V have biases, W^K has none.

Three deliberate changes from the official code:

* The first query is Q(G) = G_pre W^Q as Eq. 2 writes it; the official code queries with the
  generator's initial hidden state h^0 = z2init(G_pre) instead (``ModelConfig.first_query``).
* Padded token positions are masked out of the softmax. The official layer has no mask, so a
  short text's padding (value = W^V's bias) takes part of the attention and the result depends on
  the longest text in the batch (``ModelConfig.attention_padding_mask = False`` restores it; the
  memory then spans the batch's longest text, as the official padding does).
* Keys and values depend only on the text, so :meth:`SemanticFusion.precompute` computes them
  once per segment (already scaled by 1/sqrt(d_sem)) and every step only projects its query;
  the official code recomputes K and V at every 4-frame step.

With ``ModelConfig.fusion_previous_words`` (not in the paper) the memory also holds the previous
text's words, after the current ones; the generator marks them with a learned embedding.
"""

from __future__ import annotations

import dataclasses
import math

import torch
from torch import nn

from seqmotion.model.layers import length_mask, xavier_init_


@dataclasses.dataclass(frozen=True)
class FusionMemory:
    """Per-segment keys (pre-scaled), values and padding mask of the current text."""

    keys: torch.Tensor  # (B, L, d_sem), already divided by sqrt(d_sem)
    values: torch.Tensor  # (B, L, d_sem)
    valid: torch.Tensor  # (B, L) bool, True at real tokens

    def followed_by(self, other: FusionMemory) -> FusionMemory:
        """One memory over this one's tokens and then ``other``'s (same batch), masks kept."""
        return FusionMemory(
            keys=torch.cat([self.keys, other.keys], dim=1),
            values=torch.cat([self.values, other.values], dim=1),
            valid=torch.cat([self.valid, other.valid], dim=1),
        )


class SemanticFusion(nn.Module):
    """Attention of one query per sample over the current text's local features."""

    def __init__(self, query_dim: int, word_dim: int, att_dim: int, mask_padding: bool = True) -> None:
        super().__init__()
        self.mask_padding = mask_padding
        self.query_proj = nn.Linear(query_dim, att_dim)
        self.key_proj = nn.Linear(word_dim, att_dim, bias=False)
        self.value_proj = nn.Linear(word_dim, att_dim)
        self.scale = 1.0 / math.sqrt(att_dim)
        xavier_init_(self)

    def precompute(self, words: torch.Tensor, lengths: torch.Tensor, mask_padding: bool | None = None) -> FusionMemory:
        """Keys and values of ``words`` (B, L, word_dim) with ``lengths`` (B,) real tokens, once per segment.

        ``mask_padding`` None follows the layer's setting; True gives every sample what it would
        get alone in a batch of one, which is the same with or without the mask.
        """
        if self.mask_padding if mask_padding is None else mask_padding:
            valid = length_mask(lengths.to(words.device), words.shape[1])
        else:
            # Unmasked, every position counts: keep exactly the batch's longest text, and mark
            # its padding as valid so the softmax spans it.
            words = words[:, : int(lengths.max())]
            valid = torch.ones(words.shape[:2], dtype=torch.bool, device=words.device)
        return FusionMemory(keys=self.key_proj(words) * self.scale, values=self.value_proj(words), valid=valid)

    def forward(self, query: torch.Tensor, memory: FusionMemory) -> torch.Tensor:
        """F_sem for ``query`` (B, query_dim) -> (B, d_sem)."""
        return self.attend(query, memory)[0]

    def attend(self, query: torch.Tensor, memory: FusionMemory) -> tuple[torch.Tensor, torch.Tensor]:
        """F_sem (B, d_sem) and the attention weights (B, L) (zero at padding)."""
        q = self.query_proj(query).unsqueeze(-1)  # (B, d_sem, 1)
        logits = torch.bmm(memory.keys, q.to(memory.keys.dtype)).squeeze(-1)
        weights = torch.softmax(logits.masked_fill(~memory.valid, float("-inf")), dim=-1)
        fused = torch.bmm(weights.unsqueeze(1).to(memory.values.dtype), memory.values).squeeze(1)
        return fused, weights
