"""How each training stage runs (optimiser settings, budget, logging), and segmented training's schedule.

One small frozen dataclass per stage, saved as JSON in ``train_<stage>.json`` beside the weights
(:class:`~seqmotion.configs.VersionedConfig`; the record also names its ``stage``). The presets'
values live in :mod:`seqmotion.presets`: ``paper`` holds the official recipes, ``small`` fits the
stages of the shipped default into a CPU budget on the built-in corpus, ``tiny`` runs in seconds
for tests. The ``decoder`` stage is ours (:mod:`seqmotion.training.decoder_trainer`), so no preset
of it is official.

Segmented training (paper §3.4) has one schedule, :class:`CurriculumConfig`, built only by
:func:`curriculum_config`. Its rule (start length, sub-epoch limit, patience, rise tolerance,
on/off, smallest stage) belongs to the model config (:class:`~seqmotion.model.ModelConfig`),
which records which variant a checkpoint is. The generator's training config only bounds wall
time, and is off (1 / None) in the ``paper`` preset: how many snippets the limit grows by per
stage, a cap on sub-epochs per stage (and on the last stage's), and a cap on batches per sub-epoch.
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType
from typing import Any, Literal, get_args

from seqmotion.configs import VersionedConfig
from seqmotion.errors import CheckpointError, InputError
from seqmotion.model.config import ModelConfig
from seqmotion.presets import PRESET_NAMES, PRESETS

Stage = Literal["autoencoder", "generator", "decoder", "length", "evaluator"]
STAGES: tuple[Stage, ...] = get_args(Stage)
TRAIN_CONFIG_VERSION = 1


@dataclasses.dataclass(frozen=True)
class StageTrainConfig(VersionedConfig):
    """Settings every stage shares.

    ``epochs`` is the number of passes over the data (for the generator: a cap on the total
    number of sub-epochs, None = until the curriculum ends); ``max_steps`` stops earlier when
    set. ``eval_every`` adds a validation every that many optimiser steps (0: only at epoch
    ends); ``val_max_batches`` bounds each validation. ``workers`` are data-loading processes
    (0: load in the training process). ``device`` is ``auto``, ``cpu`` or ``cuda[:i]``.
    """

    config_label = "training config"
    config_version = TRAIN_CONFIG_VERSION

    lr: float = 1e-4
    batch_size: int = 32
    epochs: int | None = 1
    max_steps: int | None = None
    grad_clip: float | None = None
    seed: int = 0
    device: str = "auto"
    workers: int = 0
    log_every: int = 50
    eval_every: int = 0
    checkpoint_every: int = 500
    val_max_batches: int | None = None
    progress: bool = True

    def validate(self) -> None:
        if self.batch_size < 1:
            raise InputError(f"batch_size must be >= 1, got {self.batch_size}")
        if self.lr <= 0:
            raise InputError(f"lr must be > 0, got {self.lr}")
        for name in ("epochs", "max_steps", "val_max_batches"):
            value = getattr(self, name)
            if value is not None and value < 1:
                raise InputError(f"{name} must be >= 1 or None, got {value}")
        if self.grad_clip is not None and self.grad_clip <= 0:
            raise InputError(f"grad_clip must be > 0 or None, got {self.grad_clip}")
        for name in ("log_every", "checkpoint_every"):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("eval_every", "workers", "seed"):
            if getattr(self, name) < 0:
                raise InputError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not (self.device in ("auto", "cpu", "cuda") or self.device.startswith("cuda:")):
            raise InputError(f"device must be auto, cpu or cuda[:index], got {self.device!r}")

    @property
    def stage(self) -> Stage:
        return _STAGE_OF_CLASS[type(self)]

    def _record_tags(self) -> dict[str, Any]:
        return {"stage": self.stage}

    @classmethod
    def from_dict(cls, data: Any) -> StageTrainConfig:  # type: ignore[override]
        """Rebuild the config of the stage ``data["stage"]`` names; bad content raises CheckpointError."""
        record = cls._checked_record(data)
        stage = record.get("stage")
        if stage not in STAGES:
            raise CheckpointError(f"training config has an unknown stage {stage!r}")
        return _CLASS_OF_STAGE[stage]._from_fields({k: v for k, v in record.items() if k != "stage"})


@dataclasses.dataclass(frozen=True)
class AutoencoderTrainConfig(StageTrainConfig):
    """Stage 1, T2M's ``Decomp_SP001_SM001_H512``: windows of ``window`` frames, Adam, no clipping."""

    config_label = "autoencoder training config"
    # Added after version 1 was released; these values reproduce the runs written before.
    added_field_defaults = MappingProxyType({"lambda_root_path": None, "root_path_from_step": 0,
                                             "root_path_lr": None, "init_from": None})

    window: int = 24
    # The root path term's weight in this stage (None: the model config's ``lambda_root_path``),
    # and the step from which it counts (0: from the start). Trained with the term from the
    # start, the autoencoder turns right but loses body accuracy (15 mm against 8 mm); added for
    # the last 1,000 of 16,000 steps (at a learning rate of 1e-4) it turns right at 8.5 mm
    # (docs/training.md, "Fifth try"). ``root_path_lr`` is the learning rate from that step on
    # (None: ``lr``); at the small preset's 3e-4 the late term cost reconstruction (0.094 against
    # 0.086 normalised L1), which the lower rate keeps.
    lambda_root_path: float | None = None
    root_path_from_step: int = 0
    root_path_lr: float | None = None
    # A trained model folder whose autoencoder and normaliser this stage starts from (None: from
    # scratch). Fine-tuned on a new corpus, the codes keep their meaning, so that model's
    # generator can then be fine-tuned on top of it (``GeneratorTrainConfig.init_from``).
    init_from: str | None = None

    def validate(self) -> None:
        super().validate()
        if self.window < 4 or self.window % 4:
            raise InputError(f"window must be a positive multiple of 4 frames, got {self.window}")
        if self.lambda_root_path is not None and not self.lambda_root_path >= 0:
            raise InputError(f"lambda_root_path must be >= 0, got {self.lambda_root_path}")
        if self.root_path_lr is not None and not self.root_path_lr > 0:
            raise InputError(f"root_path_lr must be > 0, got {self.root_path_lr}")
        if self.root_path_from_step < 0:
            raise InputError(f"root_path_from_step must be >= 0, got {self.root_path_from_step}")
        if self.max_steps is not None and self.root_path_from_step >= self.max_steps:
            raise InputError(f"root_path_from_step ({self.root_path_from_step}) must be below max_steps "
                             f"({self.max_steps}), or the root path term never counts")

    def root_path_weight(self, model_weight: float, step: int) -> float:
        """The root path term's weight at optimiser step ``step`` (0-based) of this stage."""
        weight = model_weight if self.lambda_root_path is None else self.lambda_root_path
        return weight if step >= self.root_path_from_step else 0.0

    def lr_at(self, step: int) -> float:
        """The learning rate at optimiser step ``step`` (0-based): ``root_path_lr`` once the term counts."""
        if self.root_path_lr is not None and step >= self.root_path_from_step:
            return self.root_path_lr
        return self.lr


@dataclasses.dataclass(frozen=True)
class GeneratorTrainConfig(StageTrainConfig):
    """Stage 2, ST2M's generator: pairs, decoder at ``lr × decoder_lr_scale``, segmented training.

    The segmented-training caps, merged with the model config's rule by :func:`curriculum_config`:
    ``curriculum_step``: snippets the length limit grows by per stage (ST2M: 1; the last stage
    is always the full 49). ``max_sub_epochs``: cap on sub-epochs per stage, None = the model
    config's ``curriculum_max_sub_epochs``. ``final_stage_sub_epochs``: the same cap for the last,
    full-length stage (the lengths generation uses), None = ``max_sub_epochs``; the early-stop
    rule still applies. ``sub_epoch_steps``: cap on batches per sub-epoch, None = a full pass over
    the stage's subset. ``other_side_repeats``: how many times each training pair whose second
    text means "the other side" of the first is listed (built-in corpus labels; 1 = as is).
    ``final_stage_average_from``: from the last stage's sub-epoch N on, keep the mean of the
    weights at the end of each of its sub-epochs, and save that mean as the trained generator
    (None: the last weights, as ST2M does). ``init_from``: a trained model folder to fine-tune:
    training starts from its generator, with its autoencoder and normaliser, at the last
    (full-length) curriculum stage (None: from scratch).
    """

    config_label = "generator training config"
    # Added after version 1 was released; these values reproduce the runs written before.
    added_field_defaults = MappingProxyType({"final_stage_sub_epochs": None, "other_side_repeats": 1,
                                             "final_stage_average_from": None, "init_from": None})

    lr: float = 2e-4
    decoder_lr_scale: float = 0.1
    grad_clip: float | None = 0.5
    epochs: int | None = None
    curriculum_step: int = 1
    max_sub_epochs: int | None = None
    final_stage_sub_epochs: int | None = None
    sub_epoch_steps: int | None = None
    other_side_repeats: int = 1
    final_stage_average_from: int | None = None
    init_from: str | None = None

    def validate(self) -> None:
        super().validate()
        if self.decoder_lr_scale < 0:
            raise InputError(f"decoder_lr_scale must be >= 0, got {self.decoder_lr_scale}")
        if self.curriculum_step < 1:
            raise InputError(f"curriculum_step must be >= 1, got {self.curriculum_step}")
        if self.other_side_repeats < 1:
            raise InputError(f"other_side_repeats must be >= 1, got {self.other_side_repeats}")
        for name in ("max_sub_epochs", "final_stage_sub_epochs", "sub_epoch_steps", "final_stage_average_from"):
            value = getattr(self, name)
            if value is not None and value < 1:
                raise InputError(f"{name} must be >= 1 or None, got {value}")


@dataclasses.dataclass(frozen=True)
class DecoderTrainConfig(StageTrainConfig):
    """Optional stage after the generator (ours, not the paper's): the decoder alone, encoder frozen.

    Each step: ``batch_size`` windows of ``window`` frames of whole real sequences (many cross a
    text boundary), and, when ``generated_weight`` > 0, ``pair_batch_size`` training pairs
    decoded from the frozen generator's own teacher-side codes, their loss weighted by
    ``generated_weight``. Both use :func:`~seqmotion.model.decoder_refinement_loss` with
    ``lambda_velocity`` and ``lambda_root_path`` (None: the model config's).
    """

    config_label = "decoder training config"
    # Added after version 1 was released; these values reproduce the runs written before.
    added_field_defaults = MappingProxyType({"generated_weight": 0.0, "pair_batch_size": 32, "lambda_root_path": None})

    lr: float = 1e-4
    batch_size: int = 64
    epochs: int | None = None
    window: int = 48
    lambda_velocity: float = 1.0
    generated_weight: float = 0.0
    pair_batch_size: int = 32
    # The root path term's weight in this stage. None: the model config's (the stages before
    # trained with it); a number refines a decoder trained without it, e.g. the shipped one.
    lambda_root_path: float | None = None

    def validate(self) -> None:
        super().validate()
        if self.window < 4 or self.window % 4:
            raise InputError(f"window must be a positive multiple of 4 frames, got {self.window}")
        if self.lambda_root_path is not None and not self.lambda_root_path >= 0:
            raise InputError(f"lambda_root_path must be >= 0, got {self.lambda_root_path}")
        for name in ("lambda_velocity", "generated_weight"):
            if not getattr(self, name) >= 0:
                raise InputError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 1 <= self.pair_batch_size <= self.batch_size:
            raise InputError(f"pair_batch_size must be in [1, batch_size={self.batch_size}], got "
                             f"{self.pair_batch_size}")


@dataclasses.dataclass(frozen=True)
class LengthTrainConfig(StageTrainConfig):
    """Stage 3, T2M's ``length_est_bigru``: cross-entropy on the snippet count, clip 0.5."""

    config_label = "length training config"

    batch_size: int = 64
    grad_clip: float | None = 0.5


@dataclasses.dataclass(frozen=True)
class EvaluatorTrainConfig(StageTrainConfig):
    """The text-motion matching evaluator (T2M's ``text_mot_match``): contrastive, margin 10, batch 32.

    ``reproduce_zero_shift`` restores T2M's negative sampling, whose shift can be 0 (see
    :mod:`seqmotion.evaluation.evaluator_trainer`).
    """

    config_label = "evaluator training config"

    batch_size: int = 32
    margin: float = 10.0
    reproduce_zero_shift: bool = False

    def validate(self) -> None:
        super().validate()
        if self.batch_size < 2:
            raise InputError(f"contrastive training needs batch_size >= 2, got {self.batch_size}")
        if not self.margin > 0:
            raise InputError(f"margin must be > 0, got {self.margin}")


_CLASS_OF_STAGE: dict[str, type[StageTrainConfig]] = {
    "autoencoder": AutoencoderTrainConfig,
    "generator": GeneratorTrainConfig,
    "decoder": DecoderTrainConfig,
    "length": LengthTrainConfig,
    "evaluator": EvaluatorTrainConfig,
}
_STAGE_OF_CLASS = {cls: stage for stage, cls in _CLASS_OF_STAGE.items()}


def train_preset(stage: str, name: str) -> StageTrainConfig:
    """The ``paper``, ``small`` or ``tiny`` training settings of ``stage`` (:mod:`seqmotion.presets`)."""
    if stage not in STAGES:
        raise InputError(f"unknown training stage {stage!r}; choose one of {', '.join(STAGES)}")
    if name not in PRESET_NAMES:
        raise InputError(f"unknown preset {name!r}; choose one of {', '.join(PRESET_NAMES)}")
    return _CLASS_OF_STAGE[stage](**PRESETS[name].training[stage])


# Segmented training ------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class CurriculumConfig:
    """Segmented training (paper §3.4) as the generator stage runs it; build it with :func:`curriculum_config`.

    ``stages``: the snippet limit of each stage, ascending, the last one the full length. A stage
    runs sub-epochs until one of ST2M's rules ends it: ``max_sub_epochs`` sub-epochs (the last
    stage: ``final_stage_sub_epochs``, None = the same), ``patience`` sub-epochs in a row without a
    new minimum of the validation loss, or a validation loss ``rise_tolerance`` or more above the
    stage's minimum. A stage with fewer than ``min_stage_items`` training or validation pairs is
    skipped. ``sub_epoch_steps`` caps the batches of one sub-epoch (None: a full pass over the
    stage's pairs).
    """

    stages: tuple[int, ...]
    max_sub_epochs: int
    patience: int
    rise_tolerance: float
    final_stage_sub_epochs: int | None = None
    min_stage_items: int = 1
    sub_epoch_steps: int | None = None

    def __post_init__(self) -> None:
        if not self.stages or any(b <= a for a, b in zip(self.stages, self.stages[1:], strict=False)):
            raise InputError(f"curriculum stages must be a non-empty ascending sequence, got {self.stages}")
        for name in ("max_sub_epochs", "patience", "final_stage_sub_epochs", "min_stage_items", "sub_epoch_steps"):
            value = getattr(self, name)
            if value is not None and value < 1:
                raise InputError(f"curriculum {name} must be >= 1, got {value}")
        if not self.rise_tolerance >= 0:
            raise InputError(f"curriculum rise_tolerance must be >= 0, got {self.rise_tolerance}")

    def sub_epoch_cap(self, stage_index: int) -> int:
        """Most sub-epochs stage ``stage_index`` may run."""
        if stage_index == len(self.stages) - 1 and self.final_stage_sub_epochs is not None:
            return self.final_stage_sub_epochs
        return self.max_sub_epochs


def curriculum_config(model_config: ModelConfig, train_config: GeneratorTrainConfig) -> CurriculumConfig:
    """The one place the model config's curriculum rule meets the training preset's wall-time caps.

    The model config decides the variant (stages on or off, start length, patience, rise
    tolerance, smallest stage); the training config may only make stages shorter: its
    ``max_sub_epochs`` and ``final_stage_sub_epochs`` never exceed the model's
    ``curriculum_max_sub_epochs``.
    """
    limit = model_config.curriculum_max_sub_epochs
    per_stage = limit if train_config.max_sub_epochs is None else min(limit, train_config.max_sub_epochs)
    final = train_config.final_stage_sub_epochs
    return CurriculumConfig(
        stages=curriculum_stages(model_config, train_config.curriculum_step),
        max_sub_epochs=per_stage,
        patience=model_config.curriculum_patience,
        rise_tolerance=model_config.curriculum_rise_tolerance,
        final_stage_sub_epochs=None if final is None else min(final, limit),
        min_stage_items=model_config.curriculum_min_stage_items,
        sub_epoch_steps=train_config.sub_epoch_steps,
    )


def curriculum_stages(model_config: ModelConfig, step: int = 1) -> tuple[int, ...]:
    """The snippet limits of segmented training: start, start + step, ..., always ending at the maximum.

    With the curriculum off there is one stage at the full length (every pair from the start).
    """
    end = model_config.max_snippets
    if not model_config.curriculum:
        return (end,)
    stages = list(range(model_config.curriculum_start_snippets, end, step))
    return (*stages, end)
