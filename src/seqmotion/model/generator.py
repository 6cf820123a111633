"""The sequential text-to-motion generator: every part of paper §3 tied together (Fig. 3).

For a segment i with current text S_i, previous text S_{i-1} and previous motion codes ĉ_{i-1}:

1. text: local features L_{1:m} of S_i (BiGRU) and the global feature G_pre of S_{i-1} (Eq. 1);
2. gate codes g^1..g^K from the transition reasoning module over ĉ_{i-1} (Eq. 3-4);
3. a rollout over the segment's snippets: F_sem^t from the fusion attention (Eq. 2, first query
   G_pre, then the generator's hidden state), the temporal VAE step, the next gate code;
4. the motion decoder turns the codes into 263-d frames.

For the first text, S_0 = "start" and ĉ_0 = [mean-pose code], as in the official code.

Training (:meth:`SequentialMotionGenerator.forward_pair`) follows the official
``st2m_TrainerV13`` on adjacent pairs (A, B): A is generated from "start" / the mean pose, B from
A's text and A's *generated* codes (not detached, so B's losses also train A's rollout), and the
transition loss ties A's last frame to B's first. Teacher forcing is one Bernoulli draw per
segment of the batch (the official code draws inside its loop over the pair's segments): the
whole segment is either teacher-forced or free-running. The motion encoder is frozen (targets are
its codes, without dropout); the decoder is fine-tuned (see :meth:`parameter_groups`).

Modes and ablations (see :mod:`seqmotion.model.config`): without L2G, G comes from the current
text's BiGRU summary (T2M's hidden init) instead of the previous text; without the transition
module, or in the T2M modes, the first gate code is the mean-pose code; ``compulsion_code`` uses
the previous motion's last code; ``t2m_joint`` joins the two texts with a comma and generates both
segments as one motion.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Sequence

import torch
from torch import nn

from seqmotion.errors import InputError
from seqmotion.model.autoencoder import MotionAutoencoder
from seqmotion.model.config import ModelConfig
from seqmotion.model.fusion import FusionMemory, SemanticFusion
from seqmotion.model.layers import length_mask, no_gradient_to
from seqmotion.model.losses import (
    GeneratorLosses,
    generator_losses,
    loss_weights,
    motion_amplitude_loss,
    transition_loss,
)
from seqmotion.model.text import GlobalTextProjection, LocalTextEncoder
from seqmotion.model.text_cache import FrozenTextFeatureCache
from seqmotion.model.transition import TransitionReasoner
from seqmotion.model.vae import TemporalVAE
from seqmotion.representation import Normalizer, layout
from seqmotion.representation.mirror import normalized_mirror

START_TEXT = "start"
# Sampling temperatures above this are far outside what the prior was trained for (noise over
# twice its learned scale) and only make broken motion; a larger value is a typo.
MAX_TEMPERATURE = 2.0


def check_temperature(temperature: float) -> float:
    """``temperature`` as a float in [0, MAX_TEMPERATURE]; InputError otherwise.

    The temporal VAE samples z = μ + T·ε·σ from its prior each step. T = 1 is the distribution
    the model was trained to match; T < 1 narrows it toward the mean (T = 0 is the mean itself):
    smoother transitions and more typical motion, less variety between samples.
    """
    if isinstance(temperature, bool) or not isinstance(temperature, numbers.Real):
        raise InputError(f"temperature must be a number, got {temperature!r}")
    value = float(temperature)
    if not 0.0 <= value <= MAX_TEMPERATURE:  # also rejects NaN
        raise InputError(f"temperature must be in [0, {MAX_TEMPERATURE:g}] (1 samples as trained, 0 takes the "
                         f"prior's mean), got {temperature!r}")
    return value


def next_gate_code(start: torch.Tensor, step: int, otherwise: torch.Tensor) -> torch.Tensor:
    """The gate code the step after ``step`` reads (Eq. 4): the transition module's g^{t+1} while
    t + 1 < K (``start`` is (B, K, C)), then ``otherwise`` (the code just generated, or in teacher
    forcing the target's). Training and sampling rollouts share this one rule."""
    return start[:, step + 1] if step + 1 < start.shape[1] else otherwise


def join_texts(previous: str, current: str, tagged: bool = False) -> str:
    """T2M-Joint's input: two adjacent texts joined with a comma (paper §4.3)."""
    return f"{previous} ,/PUNCT {current}" if tagged else f"{previous}, {current}"


@dataclasses.dataclass(frozen=True)
class SegmentBatch:
    """One segment of a batch of pairs: texts, normalised motion and lengths.

    ``motion`` is (B, T, 263) in normalised space, T a multiple of 4; ``lengths`` (B,) are frames,
    multiples of 4 in [4, T]; frames past a length are ignored. ``tagged_texts`` ("word/POS ...")
    feed the ``glove`` local encoder when given; the ``minilm`` encoder reads ``texts``.
    """

    texts: Sequence[str]
    motion: torch.Tensor
    lengths: torch.Tensor
    tagged_texts: Sequence[str] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "texts", tuple(self.texts))
        if self.tagged_texts is not None:
            object.__setattr__(self, "tagged_texts", tuple(self.tagged_texts))
        batch = len(self.texts)
        if self.motion.ndim != 3:
            raise InputError(f"segment motion must have shape (B, T, D), got {tuple(self.motion.shape)}")
        if self.motion.shape[0] != batch or self.lengths.shape != (batch,):
            raise InputError(
                f"segment batch sizes disagree: {batch} texts, motion {tuple(self.motion.shape)}, "
                f"lengths {tuple(self.lengths.shape)}"
            )
        if self.tagged_texts is not None and len(self.tagged_texts) != batch:
            raise InputError(f"expected {batch} tagged texts, got {len(self.tagged_texts)}")
        if self.lengths.dtype.is_floating_point or self.lengths.dtype == torch.bool:
            raise InputError("segment lengths must be an integer tensor")
        frames = self.motion.shape[1]
        if bool((self.lengths < 4).any()) or bool((self.lengths > frames).any()) or bool((self.lengths % 4).any()):
            raise InputError(f"segment lengths must be multiples of 4 in [4, {frames}], got {self.lengths.tolist()}")


@dataclasses.dataclass(frozen=True)
class TextConditioning:
    """What a segment's rollout reads from the texts: G (B, H) and the fusion keys / values."""

    global_feature: torch.Tensor
    memory: FusionMemory


@dataclasses.dataclass(frozen=True)
class SegmentPrediction:
    """A teacher-side rollout of one segment (codes / motion past ``num_snippets`` are not meaningful)."""

    codes: torch.Tensor  # (B, N, C) generated
    target_codes: torch.Tensor  # (B, N, C) the frozen encoder's codes of the real motion
    motion: torch.Tensor  # (B, 4N, 263) decoded from ``codes``
    num_snippets: torch.Tensor  # (B,)
    mu_posterior: torch.Tensor  # (B, N, z)
    logvar_posterior: torch.Tensor
    mu_prior: torch.Tensor
    logvar_prior: torch.Tensor


@dataclasses.dataclass(frozen=True)
class PairOutput:
    """Losses (Eq. 6) and predictions of a training pair; ``second`` is None in ``t2m_joint`` mode."""

    losses: GeneratorLosses
    first: SegmentPrediction
    second: SegmentPrediction | None

    @property
    def loss(self) -> torch.Tensor:
        return self.losses.total


@dataclasses.dataclass(frozen=True)
class GeneratedSegment:
    """Inference output: codes (B, N, C) and normalised motion (B, 4N, 263), zero past each length.

    Pass ``codes`` and ``num_snippets`` as ``prev_codes`` / ``prev_lengths`` to continue.
    """

    codes: torch.Tensor
    motion: torch.Tensor | None  # None when generated with decode=False
    num_snippets: torch.Tensor


class SequentialMotionGenerator(nn.Module):
    """The paper's model (or one of its baselines / ablations, as the config says).

    ``text_features`` supplies the frozen text features; it is not a sub-module (its weights are
    not in the state dict) and can be attached later with :meth:`attach_text_features`.
    """

    def __init__(self, config: ModelConfig, text_features: FrozenTextFeatureCache | None = None) -> None:
        super().__init__()
        self.config = config
        self.autoencoder = MotionAutoencoder(config)
        self.autoencoder.encoder.requires_grad_(False)
        self.local_text = LocalTextEncoder(config.token_feature_dim, config.pos_dim, config.text_hidden_dim,
                                           flip_backward=config.flip_backward_words)
        # G must have the hidden width: it initialises the GRUs and shares W^Q with h (Eq. 2).
        if config.uses_previous_text:
            self.previous_text_projection = GlobalTextProjection(config.sentence_feature_dim, config.hidden_dim)
        else:
            self.current_text_projection = GlobalTextProjection(config.word_feature_dim, config.hidden_dim)
        self.fusion = SemanticFusion(config.hidden_dim, config.word_feature_dim, config.att_dim,
                                     mask_padding=config.attention_padding_mask)
        if config.fusion_previous_words:
            # Added to the previous text's word features so the attention can tell them from the
            # current text's (same BiGRU for both).
            self.previous_word_marker = nn.Parameter(torch.zeros(config.word_feature_dim))
        self.vae = TemporalVAE(config)
        self.transition: TransitionReasoner | None = None
        if config.start_code_source == "transition":
            self.transition = TransitionReasoner(
                config.code_dim, config.num_trans_tokens, config.trans_layers, config.trans_heads,
                config.trans_ff_dim, config.trans_dropout, max_codes=config.max_snippets,
            )
        # The feature channels whose spread the amplitude term compares (config.amplitude_root_velocity)
        # and their weights (config.amplitude_root_weight; None: all equal).
        channels = [c for c in range(config.feature_dim)
                    if config.amplitude_root_velocity or c not in layout.ROOT_VELOCITY_CHANNELS]
        self._amplitude_channels: slice | list[int] = slice(None) if len(channels) == config.feature_dim else channels
        amplitude_weights = None
        if config.amplitude_root_weight != 1.0:
            root = range(layout.ROOT.start, layout.ROOT.stop)
            amplitude_weights = torch.tensor([config.amplitude_root_weight if c in root else 1.0 for c in channels])
        self.register_buffer("_amplitude_weights", amplitude_weights, persistent=False)
        self.text_features: FrozenTextFeatureCache | None = None
        if text_features is not None:
            self.attach_text_features(text_features)
        # The mirror in normalised feature space (config.posterior_mirror_ratio): set by the
        # trainer from the run's normaliser, not saved with the weights.
        self.register_buffer("_mirror_index", None, persistent=False)
        self.register_buffer("_mirror_scale", None, persistent=False)
        self.register_buffer("_mirror_offset", None, persistent=False)
        self.register_buffer("_feature_mean", None, persistent=False)
        self.register_buffer("_feature_std", None, persistent=False)

    # Setup ---------------------------------------------------------------------------------

    def attach_text_features(self, text_features: FrozenTextFeatureCache) -> None:
        """Use ``text_features`` for the frozen text features (its widths must match the config)."""
        cfg = self.config
        if cfg.uses_previous_text and text_features.sentence_dim != cfg.sentence_feature_dim:
            raise InputError(
                f"the text feature cache gives {text_features.sentence_dim}-d sentence features; "
                f"{cfg.global_text_encoder} needs {cfg.sentence_feature_dim}"
            )
        if text_features.token_dim != cfg.token_feature_dim + cfg.pos_dim:
            raise InputError(
                f"the text feature cache gives {text_features.token_dim}-d token features; "
                f"{cfg.local_text_encoder} needs {cfg.token_feature_dim + cfg.pos_dim}"
            )
        self.text_features = text_features

    def set_feature_normalizer(self, normalizer: Normalizer) -> None:
        """Give the model the normaliser of its training data (needed by ``posterior_mirror_ratio``)."""
        index, scale, offset = normalized_mirror(normalizer)
        device, dtype = self._device_dtype()
        self._mirror_index = torch.from_numpy(index).to(device)
        self._mirror_scale = torch.from_numpy(scale).to(device, dtype)
        self._mirror_offset = torch.from_numpy(offset).to(device, dtype)
        self._feature_mean = torch.tensor(normalizer.mean, device=device, dtype=dtype)
        self._feature_std = torch.tensor(normalizer.std, device=device, dtype=dtype)

    def parameter_groups(self, lr: float, decoder_lr_scale: float = 0.1) -> list[dict]:
        """Optimiser groups as the official code: the motion decoder at ``lr × 0.1``, the rest at ``lr``.

        The motion encoder is frozen and left out.
        """
        decoder = [p for p in self.autoencoder.decoder.parameters() if p.requires_grad]
        decoder_ids = {id(p) for p in decoder}
        rest = [p for p in self.parameters() if p.requires_grad and id(p) not in decoder_ids]
        return [{"params": rest, "lr": lr}, {"params": decoder, "lr": lr * decoder_lr_scale}]

    def mean_pose_code(self) -> torch.Tensor:
        """The autoencoder's code of the mean pose (C,), the first segment's history."""
        return self.autoencoder.mean_pose_code()

    # Conditioning --------------------------------------------------------------------------

    def condition(self, texts: Sequence[str], prev_texts: Sequence[str] | None = None,
                  tagged_texts: Sequence[str] | None = None, mask_padding: bool | None = None) -> TextConditioning:
        """Global feature G and fusion memory for current ``texts`` after ``prev_texts`` (None: "start").

        In ``t2m_joint`` mode the local encoder reads the joined "previous, current" text instead.
        ``mask_padding`` overrides ``config.attention_padding_mask`` for this call (True: each
        sample as if alone, whatever the other texts of the batch).
        """
        cfg = self.config
        cache = self._text_cache()
        texts = list(texts)
        use_tagged = tagged_texts is not None and cfg.local_text_encoder == "glove"
        local = list(tagged_texts) if use_tagged else texts
        if len(local) != len(texts):
            raise InputError(f"expected {len(texts)} tagged texts, got {len(local)}")
        if prev_texts is not None and len(prev_texts) != len(texts):
            raise InputError(f"expected {len(texts)} previous texts, got {len(prev_texts)}")
        if cfg.mode == "t2m_joint" and prev_texts is not None:
            # Tagged previous texts aren't passed in; the joined text is then partly untagged, which
            # the glove reader accepts (untagged words get the POS OTHER).
            local = [join_texts(p, c, use_tagged) for p, c in zip(prev_texts, local, strict=True)]
        device, dtype = self._device_dtype()
        tokens, token_lengths = cache.token_features(local)
        words, summary = self.local_text(tokens.to(device, dtype), token_lengths)
        memory = self.fusion.precompute(words, token_lengths, mask_padding)
        if cfg.uses_previous_text:
            previous = list(prev_texts) if prev_texts is not None else [START_TEXT] * len(texts)
            global_feature = self.previous_text_projection(cache.sentence_features(previous).to(device, dtype))
            if cfg.fusion_previous_words:
                # Previous texts are read untagged (the glove reader gives untagged words POS OTHER).
                prev_tokens, prev_lengths = cache.token_features(previous)
                prev_words, _ = self.local_text(prev_tokens.to(device, dtype), prev_lengths)
                memory = memory.followed_by(
                    self.fusion.precompute(prev_words + self.previous_word_marker.to(prev_words.dtype), prev_lengths))
        else:
            global_feature = self.current_text_projection(summary)
        return TextConditioning(global_feature, memory)

    def start_codes(self, batch_size: int, prev_codes: torch.Tensor | None = None,
                    prev_lengths: torch.Tensor | None = None) -> torch.Tensor:
        """The first gate codes (B, K, C) of a segment after ``prev_codes`` (None: the first segment)."""
        source = self.config.start_code_source
        mean = self.mean_pose_code()
        if prev_codes is None or source == "mean_pose":
            if source != "transition":
                return mean.expand(batch_size, 1, -1)
            prev_codes = mean.expand(batch_size, 1, -1)
            prev_lengths = torch.ones(batch_size, dtype=torch.int64, device=mean.device)
        prev_codes, prev_lengths = self._check_history(prev_codes, prev_lengths, batch_size)
        if source == "previous_code":
            last = prev_codes[torch.arange(batch_size, device=prev_codes.device), prev_lengths - 1]
            return last.unsqueeze(1)
        return self.transition(prev_codes, prev_lengths)

    # Training ------------------------------------------------------------------------------

    def forward(self, first: SegmentBatch, second: SegmentBatch, teacher_forcing: bool | None = None,
                use_prior: bool | None = None) -> PairOutput:
        """Same as :meth:`forward_pair`, so DistributedDataParallel can wrap the model."""
        return self.forward_pair(first, second, teacher_forcing, use_prior)

    def forward_pair(self, first: SegmentBatch, second: SegmentBatch, teacher_forcing: bool | None = None,
                     use_prior: bool | None = None) -> PairOutput:
        """Training forward for adjacent segments (A = ``first``, B = ``second``) and the losses of Eq. 6.

        ``teacher_forcing`` None draws it per segment with ``config.teacher_forcing_ratio`` (from
        torch's global RNG); validation passes False, and ``use_prior=True`` decodes from the
        prior's z as generation does (the official validation decodes the posterior's, without
        teacher forcing: ``use_prior=False``). ``use_prior`` None draws it per segment with
        ``config.prior_ratio`` (0 in the paper: training always decodes the posterior's z).
        Decoding the prior's z trains the path generation takes: text and history to z to motion.
        """
        for batch in (first, second):
            self._check_batch(batch)
        if len(first.texts) != len(second.texts):
            raise InputError(f"pair halves have different batch sizes: {len(first.texts)} and {len(second.texts)}")
        if self.config.mode == "t2m_joint":
            return self._forward_joint(first, second, teacher_forcing, use_prior)
        pred_a = self._train_segment(first, None, None, self._draw_teacher_forcing(teacher_forcing),
                                     self._draw_prior(use_prior))
        pred_b = self._train_segment(second, first, pred_a, self._draw_teacher_forcing(teacher_forcing),
                                     self._draw_prior(use_prior))
        batch_index = torch.arange(len(first.texts), device=pred_a.motion.device)
        last_a = pred_a.motion[batch_index, first.lengths.to(batch_index.device) - 1]
        trans = transition_loss(last_a, pred_b.motion[:, 0])
        return PairOutput(self._losses([pred_a, pred_b], [first, second], trans), pred_a, pred_b)

    def _forward_joint(self, first: SegmentBatch, second: SegmentBatch, teacher_forcing: bool | None,
                       use_prior: bool | None) -> PairOutput:
        joint = _join_segments(first, second)
        pred = self._train_segment(joint, None, None, self._draw_teacher_forcing(teacher_forcing),
                                   self._draw_prior(use_prior))
        return PairOutput(self._losses([pred], [joint], pred.motion.new_zeros(())), pred, None)

    def _train_segment(self, batch: SegmentBatch, previous: SegmentBatch | None,
                       previous_prediction: SegmentPrediction | None, teacher_forcing: bool,
                       use_prior: bool) -> SegmentPrediction:
        device, dtype = self._device_dtype()
        lengths = batch.lengths.to(device)
        num_snippets = lengths // self.config.unit_length
        # Steps past the longest sample would only be masked out of the loss: skip them.
        frames = int(lengths.max())
        motion = batch.motion[:, :frames].to(device, dtype)
        with torch.no_grad():
            target = self.autoencoder.encode(motion, lengths, apply_dropout=False)
            posterior_target = self._posterior_view(motion, lengths, target)
        cond = self.condition(batch.texts, None if previous is None else previous.texts, batch.tagged_texts)
        if previous_prediction is None:
            start = self.start_codes(len(batch.texts))
        else:
            start = self.start_codes(len(batch.texts), previous_prediction.codes, previous_prediction.num_snippets)
        return self._rollout_train(cond, start, target, posterior_target, num_snippets, teacher_forcing, use_prior)

    def _posterior_view(self, motion: torch.Tensor, lengths: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """The codes the posterior reads: the target's, or in training a view of it that hides what
        the text fixes: its mirror image for a share ``config.posterior_mirror_ratio`` of the
        samples, and its travel and turn rate scaled (``config.posterior_travel_scale``). Draws
        come per sample from torch's RNG."""
        ratio = self.config.posterior_mirror_ratio
        max_scale = self.config.posterior_travel_scale
        if not self.training or (ratio == 0 and max_scale == 1):
            return target
        if self._mirror_index is None:
            raise InputError("posterior views need the training normaliser: call set_feature_normalizer")
        valid = length_mask(lengths, motion.shape[1]).unsqueeze(-1)
        view = motion
        if ratio > 0:
            chosen = torch.rand(motion.shape[0], device=motion.device) < ratio
            mirrored = motion[..., self._mirror_index] * self._mirror_scale + self._mirror_offset
            view = torch.where(chosen[:, None, None], mirrored, motion)
        if max_scale > 1:
            log_range = math.log(max_scale)
            scale = torch.exp((torch.rand(motion.shape[0], device=motion.device) * 2 - 1) * log_range)
            view = self._scale_travel(view, scale)
        # Padding stays zero, as in the target, so the encoder sees the same frames.
        return self.autoencoder.encode(view * valid, lengths, apply_dropout=False)

    def _scale_travel(self, motion: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
        """Normalised features of the motion whose root turns and travels ``scale`` times as fast.

        The yaw and root velocities are scaled; every joint's velocity (heading frame, which
        includes the root's travel) gets the root's added horizontal velocity, so the limbs move
        as before relative to the root. Positions and rotations are heading-relative: unchanged.
        """
        raw = motion * self._feature_std + self._feature_mean
        s = scale[:, None, None]
        root = raw[..., layout.ROOT_YAW_VEL.start:layout.ROOT_LIN_VEL.stop] * s
        added = raw[..., layout.ROOT_LIN_VEL] * (s - 1)
        joint_vel = raw[..., layout.LOCAL_VEL].unflatten(-1, (-1, 3))
        joint_vel = torch.stack((joint_vel[..., 0] + added[..., :1], joint_vel[..., 1],
                                 joint_vel[..., 2] + added[..., 1:]), dim=-1).flatten(-2)
        scaled = torch.cat((root, raw[..., layout.ROOT_LIN_VEL.stop:layout.LOCAL_VEL.start], joint_vel,
                            raw[..., layout.LOCAL_VEL.stop:]), dim=-1)
        return (scaled - self._feature_mean) / self._feature_std

    def _rollout_train(self, cond: TextConditioning, start: torch.Tensor, target: torch.Tensor,
                       posterior_target: torch.Tensor, num_snippets: torch.Tensor, teacher_forcing: bool,
                       use_prior: bool) -> SegmentPrediction:
        prior_mean_only = use_prior and self.config.prior_path_scope == "prior_mean"
        if prior_mean_only:
            # The decoders learn only from the posterior's z, so they keep reading z for the
            # action's shape instead of learning to ignore the prior's noise.
            with no_gradient_to(self.vae.generator, self.autoencoder.decoder):
                return self._rollout(cond, start, target, posterior_target, num_snippets, teacher_forcing,
                                     use_prior, True)
        return self._rollout(cond, start, target, posterior_target, num_snippets, teacher_forcing, use_prior, False)

    def _rollout(self, cond: TextConditioning, start: torch.Tensor, target: torch.Tensor,
                 posterior_target: torch.Tensor, num_snippets: torch.Tensor, teacher_forcing: bool,
                 use_prior: bool, prior_mean_only: bool) -> SegmentPrediction:
        batch, steps, _ = target.shape
        positions = self.vae.positional_terms(num_snippets, steps).to(target.dtype)
        noise = torch.randn(steps, batch, self.config.latent_dim, device=target.device, dtype=target.dtype)
        state = self.vae.initial_state(cond.global_feature, with_posterior=True)
        query = self._first_query(cond.global_feature, state.generator)
        gate = start[:, 0]
        outputs = []
        for t in range(steps):
            fused = self.fusion(query, cond.memory)
            step = self.vae.train_step(gate, posterior_target[:, t], fused, state, positions[t], noise[t],
                                       use_prior, prior_mean_only)
            outputs.append(step)
            state = step.state
            query = state.query
            fed_back = step.code if self.config.feedback_gradient else step.code.detach()
            gate = next_gate_code(start, t, target[:, t] if teacher_forcing else fed_back)
        codes = torch.stack([o.code for o in outputs], dim=1)
        return SegmentPrediction(
            codes=codes,
            target_codes=target,
            motion=self.autoencoder.decode(codes, num_snippets),
            num_snippets=num_snippets,
            mu_posterior=torch.stack([o.mu_posterior for o in outputs], dim=1),
            logvar_posterior=torch.stack([o.logvar_posterior for o in outputs], dim=1),
            mu_prior=torch.stack([o.mu_prior for o in outputs], dim=1),
            logvar_prior=torch.stack([o.logvar_prior for o in outputs], dim=1),
        )

    def _losses(self, predictions: list[SegmentPrediction], batches: list[SegmentBatch],
                transition: torch.Tensor) -> GeneratorLosses:
        # One masked mean over both segments, as the official code averages over the pair.
        code_valid = torch.cat([length_mask(p.num_snippets, p.codes.shape[1]) for p in predictions], dim=1)
        frame_masks = [length_mask(p.num_snippets * self.config.unit_length, p.motion.shape[1]) for p in predictions]
        targets = [b.motion[:, : p.motion.shape[1]].to(p.motion) for p, b in zip(predictions, batches, strict=True)]

        def cat(name: str) -> torch.Tensor:
            return torch.cat([getattr(p, name) for p in predictions], dim=1)

        weights = loss_weights(self.config)
        amplitude = None
        if weights["amplitude"] > 0:  # per segment: a pair's two actions have spreads of their own
            channels = self._amplitude_channels
            amplitude = torch.stack([motion_amplitude_loss(p.motion[..., channels], target[..., channels], mask,
                                                           channel_weights=self._amplitude_weights)
                                     for p, target, mask in zip(predictions, targets, frame_masks, strict=True)]).mean()
        return generator_losses(cat("codes"), cat("target_codes"), code_valid, cat("motion"), torch.cat(targets, dim=1),
                                torch.cat(frame_masks, dim=1), (cat("mu_posterior"), cat("logvar_posterior")),
                                (cat("mu_prior"), cat("logvar_prior")), transition, weights, amplitude)

    def _draw_teacher_forcing(self, override: bool | None) -> bool:
        if override is not None:
            return bool(override)
        return bool(torch.rand(()) < self.config.teacher_forcing_ratio)

    def _draw_prior(self, override: bool | None) -> bool:
        if override is not None:
            return bool(override)
        # No draw at ratio 0, so the paper's recipe consumes the same random numbers as before.
        return self.config.prior_ratio > 0 and bool(torch.rand(()) < self.config.prior_ratio)

    # Inference -----------------------------------------------------------------------------

    @torch.no_grad()
    def generate_segment(self, texts: Sequence[str], num_snippets: int | Sequence[int] | torch.Tensor,
                         prev_texts: Sequence[str] | None = None, prev_codes: torch.Tensor | None = None,
                         prev_lengths: torch.Tensor | None = None, tagged_texts: Sequence[str] | None = None,
                         generator: torch.Generator | None = None, temperature: float = 1.0,
                         decode: bool = True, noise: torch.Tensor | None = None,
                         mask_padding: bool | None = None) -> GeneratedSegment:
        """Generate one segment per text (batched) after ``prev_texts`` / ``prev_codes`` (None: first segment).

        ``num_snippets`` is an int or one count per text (frames = 4 × count). Latents come from the
        prior with ε drawn on the CPU from ``generator`` (a CPU ``torch.Generator``), so a seed gives
        the same motion on any device. ``temperature`` scales ε (z = μ + T·ε·σ): 1 samples the prior
        as trained, 0 takes its mean, values between trade variety for smoother, more typical
        motion (see :func:`check_temperature`); ``decode=False`` leaves
        ``motion`` None for a caller that decodes the codes itself. ``noise`` (steps, B, z) gives
        the standard-normal draws ε instead of drawing them (to replay a recorded run, such as
        the official code's). ``mask_padding`` overrides ``config.attention_padding_mask`` (see
        :meth:`condition`). Call ``eval()`` first: in training mode the transition transformer's
        dropout is active.
        """
        texts = list(texts)
        batch = len(texts)
        if batch == 0:
            raise InputError("expected at least one text")
        device, dtype = self._device_dtype()
        counts = self._check_num_snippets(num_snippets, batch).to(device)
        cond = self.condition(texts, prev_texts, tagged_texts, mask_padding)
        start = self.start_codes(batch, prev_codes, prev_lengths).to(dtype)
        steps = int(counts.max())
        positions = self.vae.positional_terms(counts, steps).to(dtype)
        temperature = check_temperature(temperature)
        if noise is not None and tuple(noise.shape) != (steps, batch, self.config.latent_dim):
            raise InputError(f"noise must have shape ({steps}, {batch}, {self.config.latent_dim}), "
                             f"got {tuple(noise.shape)}")
        if temperature == 0:
            noise = None
        else:
            if noise is None:
                # Drawn at full scale and then scaled, so every temperature uses the same ε.
                noise = torch.randn(steps, batch, self.config.latent_dim, generator=generator)
            noise = (noise * temperature).to(device, dtype)
        codes = self._rollout_sample(cond, start, positions, noise, steps)
        codes = codes * length_mask(counts, steps).unsqueeze(-1).to(dtype)
        if not decode:
            return GeneratedSegment(codes=codes, motion=None, num_snippets=counts)
        motion = self.decode(codes, counts)
        motion = motion * length_mask(counts * self.config.unit_length, motion.shape[1]).unsqueeze(-1).to(motion.dtype)
        return GeneratedSegment(codes=codes, motion=motion, num_snippets=counts)

    def decode(self, codes: torch.Tensor, num_snippets: torch.Tensor | None = None) -> torch.Tensor:
        """Normalised motion (B, 4N, 263) of snippet codes, in the autoencoder's own precision.

        With a bfloat16 rollout (``pipe(..., precision="bf16")``) the decoder stays float32: it
        runs once per segment, and its output is the motion itself.
        """
        weight = self.autoencoder.decoder.out.weight
        return self.autoencoder.decode(codes.to(weight.dtype), num_snippets)

    def _rollout_sample(self, cond: TextConditioning, start: torch.Tensor, positions: torch.Tensor,
                        noise: torch.Tensor | None, steps: int) -> torch.Tensor:
        # Hot loop: bind everything once, no per-step allocations beyond the networks' own.
        fusion, step, memory = self.fusion, self.vae.sample_step, cond.memory
        prior_hidden = self.vae.prior.initial_hidden(cond.global_feature)
        generator_hidden = self.vae.generator.initial_hidden(cond.global_feature)
        query = self._first_query(cond.global_feature, generator_hidden)
        gate = start[:, 0]
        codes = []
        for t in range(steps):
            fused = fusion(query, memory)
            code, prior_hidden, generator_hidden = step(
                gate, fused, prior_hidden, generator_hidden, positions[t], None if noise is None else noise[t]
            )
            codes.append(code)
            query = generator_hidden[-1]
            gate = next_gate_code(start, t, code)
        return torch.stack(codes, dim=1)

    def _first_query(self, global_feature: torch.Tensor, generator_hidden: tuple[torch.Tensor, ...]) -> torch.Tensor:
        """Q(G) at the first step (Eq. 2), or the official code's z2init(G); Q(h^{t-1}) afterwards."""
        if self.config.first_query == "generator_state":
            return generator_hidden[-1]
        return global_feature

    # Checks --------------------------------------------------------------------------------

    def _text_cache(self) -> FrozenTextFeatureCache:
        if self.text_features is None:
            raise InputError(
                "no frozen text features attached: call attach_text_features(build_text_feature_cache(config))"
            )
        return self.text_features

    def _device_dtype(self) -> tuple[torch.device, torch.dtype]:
        weight = self.fusion.query_proj.weight
        return weight.device, weight.dtype

    def _check_batch(self, batch: SegmentBatch) -> None:
        if batch.motion.shape[-1] != self.config.feature_dim:
            raise InputError(
                f"segment motion must have {self.config.feature_dim} features, got {batch.motion.shape[-1]}"
            )
        limit = self._max_snippets_per_segment() * self.config.unit_length
        if self.config.mode != "t2m_joint" and int(batch.lengths.max()) > limit:
            raise InputError(f"segments are at most {limit} frames, got {int(batch.lengths.max())}")

    def _max_snippets_per_segment(self) -> int:
        # A joined pair is generated as one motion of up to two segments.
        return self.config.max_snippets * (2 if self.config.mode == "t2m_joint" else 1)

    def _check_num_snippets(self, num_snippets: int | Sequence[int] | torch.Tensor, batch: int) -> torch.Tensor:
        if isinstance(num_snippets, int) and not isinstance(num_snippets, bool):
            counts = torch.full((batch,), num_snippets, dtype=torch.int64)
        else:
            counts = torch.as_tensor(num_snippets).cpu()
            if counts.dtype.is_floating_point or counts.dtype == torch.bool or counts.shape != (batch,):
                raise InputError(f"num_snippets must be an int or {batch} integer counts, got {num_snippets!r}")
            counts = counts.to(torch.int64)
        limit = self._max_snippets_per_segment()
        if bool((counts < 1).any()) or bool((counts > limit).any()):
            raise InputError(f"num_snippets must be in [1, {limit}] (4 frames each), got {counts.tolist()}")
        return counts

    def _check_history(self, prev_codes: torch.Tensor, prev_lengths: torch.Tensor | None,
                       batch: int) -> tuple[torch.Tensor, torch.Tensor]:
        if prev_codes.ndim != 3 or prev_codes.shape[0] != batch or prev_codes.shape[2] != self.config.code_dim:
            raise InputError(
                f"prev_codes must have shape ({batch}, N, {self.config.code_dim}), got {tuple(prev_codes.shape)}"
            )
        device, dtype = self._device_dtype()
        prev_codes = prev_codes.to(device, dtype)
        if prev_lengths is None:
            prev_lengths = torch.full((batch,), prev_codes.shape[1], dtype=torch.int64)
        prev_lengths = prev_lengths.to(device, torch.int64)
        if prev_lengths.shape != (batch,) or bool((prev_lengths < 1).any()) or bool(
            (prev_lengths > prev_codes.shape[1]).any()
        ):
            raise InputError(f"prev_lengths must be {batch} counts in [1, {prev_codes.shape[1]}]")
        return prev_codes, prev_lengths


def _join_segments(first: SegmentBatch, second: SegmentBatch) -> SegmentBatch:
    """T2M-Joint's training sample: texts joined with a comma, motions concatenated per sample."""
    device = first.motion.device
    len_a, len_b = first.lengths.to(device), second.lengths.to(device)
    total = len_a + len_b
    t = torch.arange(int(total.max()), device=device).unsqueeze(0)  # (1, T)
    from_a = t < len_a.unsqueeze(1)
    index_a = t.clamp(max=first.motion.shape[1] - 1).expand(len(first.texts), -1)
    index_b = (t - len_a.unsqueeze(1)).clamp(0, second.motion.shape[1] - 1)
    motion_b = second.motion.to(first.motion)
    gathered_a = torch.gather(first.motion, 1, index_a.unsqueeze(-1).expand(-1, -1, first.motion.shape[-1]))
    gathered_b = torch.gather(motion_b, 1, index_b.unsqueeze(-1).expand(-1, -1, motion_b.shape[-1]))
    motion = torch.where(from_a.unsqueeze(-1), gathered_a, gathered_b)
    motion = motion * (t < total.unsqueeze(1)).unsqueeze(-1).to(motion.dtype)
    tagged = None
    if first.tagged_texts is not None and second.tagged_texts is not None:
        tagged = [join_texts(a, b, tagged=True) for a, b in zip(first.tagged_texts, second.tagged_texts, strict=True)]
    texts = [join_texts(a, b) for a, b in zip(first.texts, second.texts, strict=True)]
    return SegmentBatch(texts=texts, motion=motion, lengths=total, tagged_texts=tagged)
