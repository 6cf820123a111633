"""Text-to-length estimator: how many 4-frame snippets a text's motion should have.

T2M's ``MotionLenEstimatorBiGRU`` for texts given without a duration: a BiGRU
over the frozen token features, then Linear+LayerNorm+LeakyReLU layers halving the width, then one
logit per class, class n = n snippets (0..max_snippets, i.e. 50 classes for 196 frames). Trained
with cross-entropy on ``length // 4``.

Sampling differs from T2M's evaluation loop on purpose: T2M draws from the softmax and redraws (at
most twice) when the draw is below a minimum, so it can still return a too-short length; we drop
the classes below the minimum before drawing, so the minimum always holds.
"""

from __future__ import annotations

import torch
from torch import nn

from seqmotion.errors import InputError
from seqmotion.model.config import ModelConfig
from seqmotion.model.layers import xavier_init_
from seqmotion.model.text import LocalTextEncoder


class LengthEstimator(nn.Module):
    """Token features (B, L, D) + token counts (B,) -> logits over snippet counts (B, max_snippets + 1)."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        width = config.length_hidden_dim
        self.text_encoder = LocalTextEncoder(config.token_feature_dim, config.pos_dim, width)
        self.head = nn.Sequential(
            nn.Linear(2 * width, width), nn.LayerNorm(width), nn.LeakyReLU(0.2),
            nn.Linear(width, max(width // 2, 1)), nn.LayerNorm(max(width // 2, 1)), nn.LeakyReLU(0.2),
            nn.Linear(max(width // 2, 1), max(width // 4, 1)), nn.LayerNorm(max(width // 4, 1)), nn.LeakyReLU(0.2),
            nn.Linear(max(width // 4, 1), self.num_classes),
        )
        xavier_init_(self.head)

    @property
    def num_classes(self) -> int:
        return self.config.max_snippets + 1

    def forward(self, tokens: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        _, sentence = self.text_encoder(tokens, lengths)
        return self.head(sentence)


def length_loss(logits: torch.Tensor, num_snippets: torch.Tensor) -> torch.Tensor:
    """Cross-entropy against the true snippet counts (B,) (frames // 4)."""
    return nn.functional.cross_entropy(logits, num_snippets.to(logits.device, torch.int64))


def sample_num_snippets(logits: torch.Tensor, min_snippets: int = 1, sample: bool = True,
                        generator: torch.Generator | None = None) -> torch.Tensor:
    """Snippet counts (B,) int64 from the estimator's logits, never below ``min_snippets``.

    ``sample=False`` takes the most likely count; otherwise a draw from the softmax restricted to
    counts >= ``min_snippets``, with ``generator`` for reproducible draws.
    """
    num_classes = logits.shape[-1]
    if not 1 <= min_snippets < num_classes:
        raise InputError(f"min_snippets must be in [1, {num_classes - 1}], got {min_snippets}")
    allowed = torch.arange(num_classes, device=logits.device) >= min_snippets
    masked = logits.float().masked_fill(~allowed, float("-inf"))
    if not sample:
        return masked.argmax(dim=-1)
    probs = torch.softmax(masked, dim=-1)
    return torch.multinomial(probs.cpu(), 1, generator=generator).squeeze(-1).to(logits.device)
