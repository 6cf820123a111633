"""The trainable text networks of the local-to-global semantic fusion (paper §3.2).

* **Global** feature of the *previous* text, Eq. 1: G_pre = f(Enc(S_{i-1})), ``f`` a trainable
  Linear (:class:`GlobalTextProjection`) over a frozen sentence feature (:mod:`.text_encoders`).
* **Local** features of the *current* text, L_{1:m}: per-token frozen features run through a
  trainable BiGRU (:class:`LocalTextEncoder`, T2M's ``TextEncoderBiGRU``).

Quirk of the official BiGRU that we drop: it time-reverses the backward half of the word features
a second time, which misaligns the two halves; ours are aligned (position t holds both directions'
states at token t). ``ModelConfig.flip_backward_words`` restores it for released checkpoints. The
learnable initial hidden state (randn init) is kept.
"""

from __future__ import annotations

import logging

import torch
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

from seqmotion.errors import InputError
from seqmotion.model.layers import xavier_init_

log = logging.getLogger(__name__)


class GlobalTextProjection(nn.Module):
    """f in Eq. 1: a Linear on the frozen, normalised sentence feature (official ``input_emb``)."""

    def __init__(self, input_dim: int, output_dim: int) -> None:
        super().__init__()
        self.proj = nn.Linear(input_dim, output_dim)
        xavier_init_(self)

    def forward(self, sentence_features: torch.Tensor) -> torch.Tensor:
        return self.proj(sentence_features)


class LocalTextEncoder(nn.Module):
    """BiGRU over frozen token features -> local features L_{1:m} and a sentence summary.

    With ``pos_dim > 0`` the last ``pos_dim`` input columns are a POS one-hot, embedded and added
    to the word vector first (T2M's ``word_emb + pos_emb(onehot)``).
    """

    def __init__(self, token_dim: int, pos_dim: int, hidden_dim: int, flip_backward: bool = False) -> None:
        super().__init__()
        self.token_dim = token_dim
        self.pos_dim = pos_dim
        self.hidden_dim = hidden_dim
        self.flip_backward = flip_backward
        self.pos_embed = nn.Linear(pos_dim, token_dim) if pos_dim else None
        self.input_proj = nn.Linear(token_dim, hidden_dim)
        self.gru = nn.GRU(hidden_dim, hidden_dim, batch_first=True, bidirectional=True)
        self.initial_hidden = nn.Parameter(torch.randn(2, 1, hidden_dim))
        self.input_proj.apply(xavier_init_)
        if self.pos_embed is not None:
            self.pos_embed.apply(xavier_init_)

    def forward(self, tokens: torch.Tensor, lengths: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``tokens`` (B, L, token_dim + pos_dim), ``lengths`` (B,) -> words (B, L, 2H), sentence (B, 2H).

        Word features past a text's length are zero; the sentence summary is [h_fwd_last | h_bwd_last].
        """
        if tokens.ndim != 3 or tokens.shape[-1] != self.token_dim + self.pos_dim:
            raise InputError(
                f"token features must have shape (B, L, {self.token_dim + self.pos_dim}), got {tuple(tokens.shape)}"
            )
        x = tokens[..., : self.token_dim]
        if self.pos_embed is not None:
            x = x + self.pos_embed(tokens[..., self.token_dim:])
        x = self.input_proj(x)
        packed = pack_padded_sequence(x, lengths.to("cpu", torch.int64), batch_first=True, enforce_sorted=False)
        h0 = self.initial_hidden.expand(-1, tokens.shape[0], -1).contiguous()
        out, last = self.gru(packed, h0)
        words, _ = pad_packed_sequence(out, batch_first=True, total_length=tokens.shape[1])
        if self.flip_backward:
            words = _reverse_backward_half(words, lengths, self.hidden_dim)
        return words, torch.cat([last[0], last[1]], dim=-1)


def _reverse_backward_half(words: torch.Tensor, lengths: torch.Tensor, hidden_dim: int) -> torch.Tensor:
    """The official BiGRU's extra flip: within each text's n tokens, position k of the backward
    half takes the backward state of position n-1-k; padding stays zero."""
    n = lengths.to(words.device, torch.int64).unsqueeze(1)
    position = torch.arange(words.shape[1], device=words.device).unsqueeze(0)
    source = torch.where(position < n, n - 1 - position, position)
    backward = torch.gather(words[..., hidden_dim:], 1, source.unsqueeze(-1).expand(-1, -1, hidden_dim))
    return torch.cat([words[..., :hidden_dim], backward], dim=-1)
