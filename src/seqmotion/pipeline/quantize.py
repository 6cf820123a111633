"""Faster inference weights: int8 dynamic quantisation (CPU) and a bfloat16 rollout."""

from __future__ import annotations

import warnings
from typing import Literal

import torch
from torch import nn

from seqmotion.model import SequentialMotionGenerator

Quantization = Literal["int8", "bf16"]
QUANTIZATIONS: tuple[str, ...] = ("int8", "bf16")


def quantize_int8(model: SequentialMotionGenerator) -> None:
    """Int8 dynamic quantisation (CPU) of the temporal VAE, the per-step networks, in place.

    Its Linear and GRUCell layers then read int8 weights and quantise activations on the fly;
    the 4-frame step loop is where generation spends its time. The rest stays float32: the
    text encoders and the motion decoder run once per segment; the generator reads its device
    and dtype from the fusion attention's query weight, which a quantised Linear no longer has
    as a tensor; and ``nn.TransformerEncoderLayer``'s fast-path check reads ``linear1.weight``
    as a tensor too, so the transition module fails outright with quantised feed-forward layers.
    """
    with warnings.catch_warnings():
        # torch 2.x marks the eager quantisation API as deprecated in favour of torchao, which is
        # not a dependency; the API still works, so keep its warnings out of the user's console.
        warnings.filterwarnings("ignore", message=r".*torch\.ao\.quantization is deprecated.*")
        warnings.filterwarnings("ignore", message=r".*quantize_per_tensor.*deprecated.*")
        torch.ao.quantization.quantize_dynamic(model.vae, {nn.Linear, nn.GRUCell}, dtype=torch.qint8, inplace=True)


def cast_rollout_bf16(model: SequentialMotionGenerator) -> None:
    """bfloat16 weights for everything but the motion autoencoder, in place.

    On CPUs with AMX or AVX-512 BF16 (and on GPUs) the per-step networks then run their matrix
    products in bfloat16 (docs/benchmarks.md measures the speed-up); the autoencoder stays
    float32, so the codes are decoded (and the motion written) at full precision.
    """
    for name, child in model.named_children():
        if name != "autoencoder":
            child.to(torch.bfloat16)
