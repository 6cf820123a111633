"""Motion autoencoder: 4 frames of HumanML3D features <-> one "motion snippet code" (paper §3.1).

The paper takes this part from T2M [11]: a 1-D convolutional encoder reads the 259
non-contact dims and halves time twice, so one code covers 4 frames (196 frames -> 49 codes); a
mirrored transposed-convolution decoder gives back all 263 dims, foot contacts included. It is
trained first, on its own, on fixed windows: L1 reconstruction plus a sparsity term
(mean |code|) and a smoothness term (L1 between consecutive codes), both weighted 0.001.

Quirks of the official code that we keep: dropout sits *before* the LeakyReLU in the encoder,
the decoder has a LeakyReLU right before its final Linear, and the encoder's ``out_net`` is a
Linear applied after the last activation.

What we add: ``encode`` / ``decode`` take optional lengths and zero the padded frames (and the
hidden frames they would reach) between layers. The result for each sample is then exactly the
result of running that sample alone, unpadded, so padding a batch changes nothing; the official
code lets padding leak into the last code / last frames of shorter samples.

Also ours (not in the paper): :func:`decoder_refinement_loss`, the loss of an optional stage
after the generator that retrains the decoder alone, encoder frozen, on windows that cross text
boundaries. An L1 reconstruction scores every frame on its own, so the decoder is free to let
a pose that should hold still flicker by a few hundredths of a unit from frame to frame; at a
text boundary, where the corpus's motions come to rest, that flicker is most of the transition
fluency the paper measures (docs/training.md has the figures). A velocity term, L1 between the
frame-to-frame changes, removes it.
"""

from __future__ import annotations

import dataclasses

import torch
from torch import nn

from seqmotion.errors import InputError
from seqmotion.model.config import ModelConfig
from seqmotion.model.layers import length_mask, xavier_init_
from seqmotion.model.losses import root_path_loss

_NEGATIVE_SLOPE = 0.2


class MotionEncoder(nn.Module):
    """Conv1d(k4, s2) -> Dropout -> LeakyReLU, twice, then a Linear: (B, T, D_in) -> (B, T/4, C)."""

    def __init__(self, input_dim: int, hidden_dim: int, code_dim: int, dropout: float) -> None:
        super().__init__()
        self.conv1 = nn.Conv1d(input_dim, hidden_dim, kernel_size=4, stride=2, padding=1)
        self.conv2 = nn.Conv1d(hidden_dim, code_dim, kernel_size=4, stride=2, padding=1)
        self.out = nn.Linear(code_dim, code_dim)
        self.dropout = dropout
        xavier_init_(self)

    def forward(
        self, motion: torch.Tensor, lengths: torch.Tensor | None = None, apply_dropout: bool | None = None
    ) -> torch.Tensor:
        """Encode ``motion`` (B, T, D_in), T a multiple of 4; ``lengths`` in frames masks padding.

        ``apply_dropout`` defaults to ``self.training``; the generator passes False because it
        uses the encoder frozen (as the official code, which keeps it in eval mode).
        """
        drop = self.training if apply_dropout is None else apply_dropout
        x = motion.transpose(1, 2)
        if lengths is not None:
            x = x * length_mask(lengths, x.shape[-1]).unsqueeze(1).to(x.dtype)
        h = nn.functional.leaky_relu(nn.functional.dropout(self.conv1(x), self.dropout, drop), _NEGATIVE_SLOPE)
        if lengths is not None:
            h = h * length_mask(lengths // 2, h.shape[-1]).unsqueeze(1).to(h.dtype)
        h = nn.functional.leaky_relu(nn.functional.dropout(self.conv2(h), self.dropout, drop), _NEGATIVE_SLOPE)
        return self.out(h.transpose(1, 2))


class MotionDecoder(nn.Module):
    """ConvTranspose1d(k4, s2) -> LeakyReLU, twice, then a Linear: (B, N, C) -> (B, 4N, D_out)."""

    def __init__(self, code_dim: int, hidden_dim: int, output_dim: int) -> None:
        super().__init__()
        self.deconv1 = nn.ConvTranspose1d(code_dim, hidden_dim, kernel_size=4, stride=2, padding=1)
        self.deconv2 = nn.ConvTranspose1d(hidden_dim, output_dim, kernel_size=4, stride=2, padding=1)
        self.out = nn.Linear(output_dim, output_dim)
        xavier_init_(self)

    def forward(self, codes: torch.Tensor, num_snippets: torch.Tensor | None = None) -> torch.Tensor:
        """Decode ``codes`` (B, N, C); ``num_snippets`` (B,) masks codes past each sample's end."""
        x = codes.transpose(1, 2)
        if num_snippets is not None:
            x = x * length_mask(num_snippets, x.shape[-1]).unsqueeze(1).to(x.dtype)
        h = nn.functional.leaky_relu(self.deconv1(x), _NEGATIVE_SLOPE)
        if num_snippets is not None:
            h = h * length_mask(num_snippets * 2, h.shape[-1]).unsqueeze(1).to(h.dtype)
        h = nn.functional.leaky_relu(self.deconv2(h), _NEGATIVE_SLOPE)
        return self.out(h.transpose(1, 2))


class MotionAutoencoder(nn.Module):
    """Snippet-code autoencoder over normalised 263-d HumanML3D features."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        self.encoder = MotionEncoder(config.encoder_input_dim, config.ae_hidden_dim, config.code_dim, config.ae_dropout)
        self.decoder = MotionDecoder(config.code_dim, config.ae_hidden_dim, config.feature_dim)

    def encode(
        self, features: torch.Tensor, lengths: torch.Tensor | None = None, apply_dropout: bool | None = None
    ) -> torch.Tensor:
        """(B, T, 263) normalised features -> (B, T/4, C) codes; the foot contacts are not read."""
        _check_motion(features, self.config)
        return self.encoder(features[..., : self.config.encoder_input_dim], lengths, apply_dropout)

    def decode(self, codes: torch.Tensor, num_snippets: torch.Tensor | None = None) -> torch.Tensor:
        """(B, N, C) codes -> (B, 4N, 263) normalised features."""
        if codes.ndim != 3 or codes.shape[-1] != self.config.code_dim:
            raise InputError(f"codes must have shape (B, N, {self.config.code_dim}), got {tuple(codes.shape)}")
        return self.decoder(codes, num_snippets)

    def forward(self, features: torch.Tensor, lengths: torch.Tensor | None = None) -> AutoencoderOutput:
        """Encode and decode; the training step of the autoencoder stage."""
        codes = self.encode(features, lengths)
        num_snippets = None if lengths is None else lengths // self.config.unit_length
        return AutoencoderOutput(codes=codes, reconstruction=self.decode(codes, num_snippets))

    def mean_pose_code(self) -> torch.Tensor:
        """The code of 4 frames of zeros in normalised space, i.e. of the dataset's mean pose: (C,).

        The official code starts the first segment from this code (its "history" motion).
        """
        weight = self.encoder.conv1.weight
        zeros = weight.new_zeros(1, self.config.unit_length, self.config.encoder_input_dim)
        return self.encoder(zeros, apply_dropout=False)[0, 0]


@dataclasses.dataclass(frozen=True)
class AutoencoderOutput:
    codes: torch.Tensor  # (B, T/4, C)
    reconstruction: torch.Tensor  # (B, T, 263)


@dataclasses.dataclass(frozen=True)
class AutoencoderLosses:
    total: torch.Tensor
    reconstruction: torch.Tensor
    sparsity: torch.Tensor
    smoothness: torch.Tensor
    root_path: torch.Tensor

    def as_floats(self) -> dict[str, float]:
        """Plain numbers for logging."""
        return {f"ae_{f.name}": float(getattr(self, f.name).detach()) for f in dataclasses.fields(self)}


def autoencoder_loss(
    target: torch.Tensor, output: AutoencoderOutput, lambda_sparsity: float, lambda_smooth: float,
    lambda_root_path: float,
) -> AutoencoderLosses:
    """Window reconstruction loss of the autoencoder stage (T2M's ``DecompTrainerV3``).

    L1(reconstruction, target) + λ_sparsity · mean|codes| + λ_smooth · L1(codes[t+1], codes[t]),
    plus (ours; 0 in T2M) λ_root_path · :func:`~seqmotion.model.losses.root_path_loss`. Windows
    are full (no padding), as in the official training.
    """
    reconstruction = nn.functional.l1_loss(output.reconstruction, target)
    sparsity = output.codes.abs().mean()
    if output.codes.shape[1] > 1:
        smoothness = nn.functional.l1_loss(output.codes[:, 1:], output.codes[:, :-1])
    else:
        smoothness = output.codes.new_zeros(())
    root_path = root_path_loss(output.reconstruction, target)
    total = reconstruction + lambda_sparsity * sparsity + lambda_smooth * smoothness
    if lambda_root_path > 0:
        total = total + lambda_root_path * root_path
    return AutoencoderLosses(total=total, reconstruction=reconstruction, sparsity=sparsity, smoothness=smoothness,
                             root_path=root_path)


@dataclasses.dataclass(frozen=True)
class DecoderRefinementLosses:
    """The terms of :func:`decoder_refinement_loss` (scalars); ``total`` is what is minimised."""

    total: torch.Tensor
    reconstruction: torch.Tensor
    velocity: torch.Tensor
    root_path: torch.Tensor

    def as_floats(self) -> dict[str, float]:
        """Plain numbers for logging."""
        return {f"decoder_{f.name}": float(getattr(self, f.name).detach()) for f in dataclasses.fields(self)}


def decoder_refinement_loss(target: torch.Tensor, reconstruction: torch.Tensor, lambda_velocity: float,
                            lengths: torch.Tensor | None = None,
                            lambda_root_path: float = 0.0) -> DecoderRefinementLosses:
    """L1(reconstruction, target) + λ_velocity · L1(Δreconstruction, Δtarget), Δ = frame-to-frame change,
    + λ_root_path · :func:`~seqmotion.model.losses.root_path_loss` (the model config's weight).

    Both are (B, T, D) normalised motion, T >= 2. With ``lengths`` (B,) only each sample's first
    ``lengths`` frames count (and the changes between them); ``target`` may be longer than T.
    """
    target = target[:, : reconstruction.shape[1]]
    if target.shape != reconstruction.shape or target.ndim != 3 or target.shape[1] < 2:
        raise InputError(f"target and reconstruction must be equal (B, T >= 2, D) windows, got "
                         f"{tuple(target.shape)} and {tuple(reconstruction.shape)}")
    if lengths is None:
        rec_loss = nn.functional.l1_loss(reconstruction, target)
        velocity = nn.functional.l1_loss(reconstruction.diff(dim=1), target.diff(dim=1))
    else:
        frames = length_mask(lengths.to(target.device), target.shape[1]).unsqueeze(-1).to(target.dtype)
        steps = frames[:, 1:] * frames[:, :-1]
        width = target.shape[-1]
        rec_loss = ((reconstruction - target).abs() * frames).sum() / (frames.sum() * width).clamp(min=1)
        change = (reconstruction.diff(dim=1) - target.diff(dim=1)).abs()
        velocity = (change * steps).sum() / (steps.sum() * width).clamp(min=1)
    valid = None if lengths is None else length_mask(lengths.to(target.device), target.shape[1])
    root_path = root_path_loss(reconstruction, target, valid)
    total = rec_loss + lambda_velocity * velocity
    if lambda_root_path > 0:
        total = total + lambda_root_path * root_path
    return DecoderRefinementLosses(total=total, reconstruction=rec_loss, velocity=velocity, root_path=root_path)


def _check_motion(features: torch.Tensor, config: ModelConfig) -> None:
    if features.ndim != 3 or features.shape[-1] != config.feature_dim:
        raise InputError(f"motion must have shape (B, T, {config.feature_dim}), got {tuple(features.shape)}")
    if features.shape[1] == 0 or features.shape[1] % config.unit_length:
        raise InputError(f"motion length must be a positive multiple of {config.unit_length}, got {features.shape[1]}")
