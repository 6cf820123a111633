"""Training losses of the generator, paper §3.4, Eq. 5-6.

    L = λ_code L_rec^code + λ_mot L_rec^mot + λ_KL L_KL + λ_Trans L_Trans                  (6)
    L_Trans = || M̂_i^1 - M̂_{i-1}^{T_{i-1}} ||                                             (5)

Like the official code, the reconstruction and transition terms are SmoothL1 (β = 1) rather than
the plain L1 that Eq. 5 writes, all in normalised 263-d feature space, and the KL is
KL(posterior || prior) summed over the latent dims and averaged over steps. Defaults: λ_code =
λ_mot = 1, λ_KL = 0.01, λ_Trans = 0.1 ("LV1LT1LK001LA01").

Not in the paper: a fifth term, λ_root_path · :func:`root_path_loss` on the decoded motion
(``lambda_root_path``), and a sixth, λ_amplitude · :func:`motion_amplitude_loss` (``lambda_amplitude``);
both 0 in the paper's recipe, whose total is then Eq. 6 exactly.

Deliberate change: padded steps / frames are left out by a mask, and every term is a mean over
the real entries. The official code copies the target into the padded part (zero loss there) but
still divides by the padded size, so short samples weigh less, and its KL includes padded steps.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import torch
from torch import nn

from seqmotion.model.config import ModelConfig
from seqmotion.representation import layout


def masked_smooth_l1(prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """SmoothL1 (β = 1) averaged over the entries of the (B, T) positions where ``valid`` is True."""
    per_position = nn.functional.smooth_l1_loss(prediction, target, reduction="none").mean(dim=-1)
    return _masked_mean(per_position, valid)


def gaussian_kl(mu_q: torch.Tensor, logvar_q: torch.Tensor, mu_p: torch.Tensor, logvar_p: torch.Tensor,
                valid: torch.Tensor) -> torch.Tensor:
    """KL(N(μ_q, σ_q²) || N(μ_p, σ_p²)) summed over the last dim, averaged over valid (B, T) steps."""
    kl = 0.5 * (logvar_p - logvar_q) + (logvar_q.exp() + (mu_q - mu_p).pow(2)) / (2 * logvar_p.exp()) - 0.5
    return _masked_mean(kl.sum(dim=-1), valid)


def transition_loss(previous_last_frame: torch.Tensor, next_first_frame: torch.Tensor) -> torch.Tensor:
    """Eq. 5 as the official code: SmoothL1 between the previous segment's last frame and the next's first."""
    return nn.functional.smooth_l1_loss(next_first_frame, previous_last_frame)


# The root's yaw velocity and its x / z velocity in its own frame, next to each other.
ROOT_VELOCITY_CHANNELS = slice(layout.ROOT_YAW_VEL.start, layout.ROOT_LIN_VEL.stop)
# The span the root path loss sums velocities over: the autoencoder's training window (1.2 s).
ROOT_PATH_FRAMES = 24


def root_path_loss(prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor | None = None,
                   span: int = ROOT_PATH_FRAMES) -> torch.Tensor:
    """How far the root's heading and position drift over ``span`` frames: not in the paper.

    L1 of the error of the root velocity channels summed over the last ``span`` frames (a running
    window; shorter at the start), divided by ``span``, in normalised units, averaged over the
    valid (B, T) frames. Why: a per-frame L1 over 263 channels gives the three root velocities
    1% of the loss, and L1's median answer shrinks a rare, spiky channel: the yaw velocity of a
    turn is non-zero on few frames, so the shipped autoencoder reconstructed 180-degree corpus
    turns as 60-degree ones while per-frame errors stayed small. Errors summed over 1.2 s are
    what a turn angle or a walked distance is made of, and their median is not zero in a turn.
    """
    error = prediction[..., ROOT_VELOCITY_CHANNELS] - target[..., ROOT_VELOCITY_CHANNELS]
    if valid is not None:
        error = error * valid[..., None].to(error.dtype)
    running = error.cumsum(dim=1)
    lagged = nn.functional.pad(running, (0, 0, span, 0))[:, : running.shape[1]]
    per_position = (running - lagged).abs().mean(dim=-1) / span
    if valid is None:
        return per_position.mean()
    return _masked_mean(per_position, valid)


# The amplitude loss compares spreads of the motion averaged over this many frames (0.25 s), so
# frame-to-frame jitter adds nothing to a spread: on the raw frames (1 frame) the generator met
# the term by jittering (median joint acceleration 5.2 against 2.9 m/s², docs/training.md).
AMPLITUDE_SMOOTHING_FRAMES = 5


def motion_amplitude_loss(prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor,
                          smoothing_frames: int = AMPLITUDE_SMOOTHING_FRAMES,
                          channel_weights: torch.Tensor | None = None) -> torch.Tensor:
    """L1 between each channel's spread over a segment in the prediction and in the target: not in the paper.

    ``prediction`` / ``target`` (B, T, D) are one segment each, ``valid`` (B, T) their real
    frames; each is first averaged over a centred window of ``smoothing_frames`` valid frames;
    the spread is then the standard deviation over the valid frames, per sample and channel,
    and the loss its mean absolute difference over samples (with >= 2 frames) and channels. Why:
    a free-running rollout drifts out of the target's gait phase, and against a frame-by-frame
    target the best answer to an unknown phase is the mean pose, a figure that glides (the shipped
    generator, fed its own codes, lifted the ankles 5 cm a stride against the corpus's 10 cm,
    docs/training.md). A stride's spread does not depend on its phase, so this term asks for the
    stepping without asking for the phase. ``channel_weights`` (D,), when given, turns the mean
    over channels into a weighted mean; they must be non-negative and not all 0 (the caller's
    contract: ModelConfig validates the weight it builds them from, and checking values here
    would synchronise a GPU at every step).
    """
    if smoothing_frames < 1 or smoothing_frames % 2 == 0:
        raise ValueError(f"smoothing_frames must be odd and >= 1, got {smoothing_frames}")
    weights = valid.to(prediction.dtype).unsqueeze(-1)
    frames = weights.sum(dim=1)  # (B, 1)

    def smoothed(motion: torch.Tensor) -> torch.Tensor:
        if smoothing_frames == 1:
            return motion
        # A masked moving average: padded frames neither contribute nor count.
        pool = nn.functional.avg_pool1d
        pad = smoothing_frames // 2
        total = pool((motion * weights).transpose(1, 2), smoothing_frames, 1, pad, count_include_pad=True)
        count = pool(weights.transpose(1, 2), smoothing_frames, 1, pad, count_include_pad=True)
        return (total / count.clamp_min(1e-6)).transpose(1, 2)

    def spread(motion: torch.Tensor) -> torch.Tensor:
        motion = smoothed(motion)
        mean = (motion * weights).sum(dim=1) / frames.clamp_min(1.0)
        variance = ((motion - mean.unsqueeze(1)).pow(2) * weights).sum(dim=1) / frames.clamp_min(1.0)
        return (variance + 1e-6).sqrt()  # the epsilon keeps the gradient finite on a still channel

    difference = (spread(prediction) - spread(target)).abs()
    if channel_weights is None:
        per_sample = difference.mean(dim=-1)
    else:
        if channel_weights.shape != difference.shape[-1:]:
            raise ValueError(f"channel_weights must have {difference.shape[-1]} entries, "
                             f"got {tuple(channel_weights.shape)}")
        per_sample = (difference * channel_weights).sum(dim=-1) / channel_weights.sum()
    return _masked_mean(per_sample, frames.squeeze(-1) >= 2)


def _masked_mean(values: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    weights = valid.to(values.dtype)
    return (values * weights).sum() / weights.sum().clamp_min(1.0)


@dataclasses.dataclass(frozen=True)
class GeneratorLosses:
    """The four terms of Eq. 6, our root path and amplitude terms and their weighted sum (``total``
    is what to backpropagate)."""

    total: torch.Tensor
    code: torch.Tensor
    motion: torch.Tensor
    kl: torch.Tensor
    transition: torch.Tensor
    root_path: torch.Tensor
    amplitude: torch.Tensor

    def as_floats(self) -> dict[str, float]:
        """Plain numbers for logging: loss, loss_code, loss_motion, loss_kl, loss_transition, loss_root_path,
        loss_amplitude."""
        return {("loss" if f.name == "total" else f"loss_{f.name}"): float(getattr(self, f.name).detach())
                for f in dataclasses.fields(self)}


LossWeights = Mapping[str, float]
"""λ of each term by name: Eq. 6's ``code``, ``motion``, ``kl``, ``transition``, and ``root_path``, ``amplitude``."""
LOSS_TERMS: tuple[str, ...] = ("code", "motion", "kl", "transition", "root_path", "amplitude")


def loss_weights(config: ModelConfig) -> dict[str, float]:
    """The config's λ of every term, as the one mapping the total is weighted with."""
    return {"code": config.lambda_code, "motion": config.lambda_motion, "kl": config.lambda_kl,
            "transition": config.lambda_trans, "root_path": config.lambda_root_path,
            "amplitude": config.lambda_amplitude}


def combine_losses(terms: Mapping[str, torch.Tensor], weights: LossWeights) -> GeneratorLosses:
    """Eq. 6 (and our two terms): the weighted sum of the terms, in :data:`LOSS_TERMS` order."""
    if set(terms) != set(LOSS_TERMS) or set(weights) != set(LOSS_TERMS):
        raise ValueError(f"the generator loss has the terms {LOSS_TERMS}; got {sorted(terms)} "
                         f"weighted by {sorted(weights)}")
    total = sum(weights[name] * terms[name] for name in LOSS_TERMS)
    return GeneratorLosses(total=total, **{name: terms[name] for name in LOSS_TERMS})


def generator_losses(codes: torch.Tensor, target_codes: torch.Tensor, code_valid: torch.Tensor,
                     motion: torch.Tensor, target_motion: torch.Tensor, frame_valid: torch.Tensor,
                     posterior: tuple[torch.Tensor, torch.Tensor], prior: tuple[torch.Tensor, torch.Tensor],
                     transition: torch.Tensor, weights: LossWeights,
                     amplitude: torch.Tensor | None = None) -> GeneratorLosses:
    """Every term of Eq. 6 and our two from one rollout's outputs, and their weighted sum.

    ``codes`` / ``target_codes`` (B, N, C) and the posterior's and prior's (μ, log σ²) per step are
    masked by ``code_valid`` (B, N); ``motion`` / ``target_motion`` (B, T, D) by ``frame_valid``
    (B, T); ``transition`` is Eq. 5 (:func:`transition_loss`, zero for a lone segment), and
    ``amplitude`` the segments' :func:`motion_amplitude_loss` (per segment, so the caller's; None
    when its weight is 0).
    """
    if weights["amplitude"] > 0 and amplitude is None:
        raise ValueError("the amplitude term is weighted but was not computed")
    terms = {
        "code": masked_smooth_l1(codes, target_codes, code_valid),
        "motion": masked_smooth_l1(motion, target_motion, frame_valid),
        "kl": gaussian_kl(*posterior, *prior, code_valid),
        "transition": transition,
        # Skipped when off, so the paper's recipe computes nothing more than before.
        "root_path": (root_path_loss(motion, target_motion, frame_valid) if weights["root_path"] > 0
                      else motion.new_zeros(())),
        "amplitude": amplitude if amplitude is not None else motion.new_zeros(()),
    }
    return combine_losses(terms, weights)
