"""Small pieces shared by the model's modules: weight init, sinusoidal tables, length masks,
freezing weights for part of a forward pass."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator

import torch
from torch import nn


def xavier_init_(module: nn.Module) -> None:
    """T2M's ``init_weight``: xavier-normal weights and zero biases for every Linear / Conv inside."""
    for layer in module.modules():
        if isinstance(layer, nn.Linear | nn.Conv1d | nn.ConvTranspose1d):
            nn.init.xavier_normal_(layer.weight)
            if layer.bias is not None:
                nn.init.zeros_(layer.bias)


def sinusoidal_table(num_positions: int, dim: int) -> torch.Tensor:
    """The standard sin/cos position table (base 10000), shape (num_positions, dim)."""
    position = torch.arange(num_positions, dtype=torch.float32).unsqueeze(1)
    frequency = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * (-math.log(10000.0) / dim))
    table = torch.zeros(num_positions, dim)
    table[:, 0::2] = torch.sin(position * frequency)
    table[:, 1::2] = torch.cos(position * frequency[: dim // 2])
    return table


def length_mask(lengths: torch.Tensor, max_len: int) -> torch.Tensor:
    """Boolean (B, max_len) mask, True at the first ``lengths[b]`` positions of row b."""
    return torch.arange(max_len, device=lengths.device).unsqueeze(0) < lengths.unsqueeze(1)


@contextlib.contextmanager
def no_gradient_to(*modules: nn.Module) -> Iterator[None]:
    """Inside the block, operations record no gradient for these modules' weights.

    Autograd decides at operation time, so the graph built inside reaches the inputs but not the
    weights even after the flags are restored. Weights that were already frozen stay frozen.
    """
    params = [p for m in modules for p in m.parameters() if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)
