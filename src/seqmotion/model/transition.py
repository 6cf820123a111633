"""Transition reasoning module, paper §3.3, Eq. 3-4.

    c_start^0 .. c_start^{K-1} = Transformer(ĉ_{i-1}, c_token^0 .. c_token^{K-1})          (3)

K (num_trans_tokens) learnable tokens are put in front of the previous motion's snippet codes
ĉ_{i-1}; a transformer encoder reads them together, and the outputs at the token positions become
the current segment's first K gate codes g^1..g^K (its inferred start codes). From step K+1 on,
the gate code is the previously generated code (Eq. 4; the rollout lives in
:mod:`seqmotion.model.generator`). K = 2 is the paper's choice (Tab. 5 compares 1, 2, 3 and 5).
For the first text the previous motion is the single mean-pose code, as in the official code.

Kept from the official ``TRANSITION_TRANSFORMER_2code``: post-norm encoder layers with GELU,
dropout 0.1, a sinusoidal position table added to [tokens, codes] (followed by dropout; the
official comment says "not used", but it is), tokens drawn from randn, and a key-padding mask
over the previous codes. Dropped: zero-padding the previous codes to 49 positions — padded keys
are masked anyway, so the outputs are the same without the extra work.
"""

from __future__ import annotations

import torch
from torch import nn

from seqmotion.errors import InputError
from seqmotion.model.layers import length_mask, sinusoidal_table


class TransitionReasoner(nn.Module):
    """Transformer over [K tokens, previous codes] -> K start codes (B, K, C); K = ``num_trans_tokens``."""

    def __init__(self, code_dim: int, num_trans_tokens: int, num_layers: int, num_heads: int, ff_dim: int,
                 dropout: float, max_codes: int) -> None:
        super().__init__()
        self.num_trans_tokens = num_trans_tokens
        self.max_codes = max_codes
        # Parameter name "tokens" is the checkpoint key; kept so saved and converted weights load.
        self.tokens = nn.Parameter(torch.randn(num_trans_tokens, code_dim))
        self.register_buffer("positions", sinusoidal_table(num_trans_tokens + max_codes, code_dim),
                             persistent=False)
        self.position_dropout = nn.Dropout(dropout)
        layer = nn.TransformerEncoderLayer(code_dim, num_heads, ff_dim, dropout, activation="gelu", batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, num_layers, enable_nested_tensor=False)

    def forward(self, prev_codes: torch.Tensor, prev_lengths: torch.Tensor) -> torch.Tensor:
        """``prev_codes`` (B, N, C), of which the first ``prev_lengths[b]`` (>= 1) are real."""
        batch, num_codes, _ = prev_codes.shape
        if num_codes > self.max_codes:
            raise InputError(f"the previous motion has {num_codes} snippet codes; at most {self.max_codes} are read")
        tokens = self.tokens.unsqueeze(0).expand(batch, -1, -1).to(prev_codes.dtype)
        x = torch.cat([tokens, prev_codes], dim=1)
        x = self.position_dropout(x + self.positions[: x.shape[1]].to(x.dtype))
        valid = length_mask(prev_lengths.to(prev_codes.device), num_codes)
        token_valid = valid.new_ones(batch, self.num_trans_tokens)
        padding = ~torch.cat([token_valid, valid], dim=1)
        return self.encoder(x, src_key_padding_mask=padding)[:, : self.num_trans_tokens]
