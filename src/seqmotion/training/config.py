"""How each training stage runs: optimiser settings, budget, logging; presets beside the model's.

One small frozen dataclass per stage, saved as JSON in ``train_<stage>.json`` beside the
weights. The ``paper`` presets are the official recipes; ``small`` fits the
stages of the shipped default into about 100 minutes on two CPU cores on the built-in corpus
(measured, see the preset's comment); ``tiny`` runs in seconds for tests. The ``decoder``
stage is ours (:mod:`seqmotion.training.decoder_trainer`), so no preset of it is official.

The length curriculum's rule (start length, sub-epoch limit, patience, rise tolerance, on/off)
belongs to the model config (:class:`~seqmotion.model.ModelConfig`), which records which
variant a checkpoint is. Two knobs here only bound wall time, and are off (None / 1) in the
``paper`` preset: how many snippets the limit grows by per stage, and a cap on sub-epochs per
stage or batches per sub-epoch.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, Literal, get_args

from seqmotion.errors import CheckpointError, InputError
from seqmotion.model.config import PRESET_NAMES, ModelConfig

Stage = Literal["autoencoder", "generator", "decoder", "length", "evaluator"]
STAGES: tuple[Stage, ...] = get_args(Stage)
TRAIN_CONFIG_VERSION = 1


@dataclasses.dataclass(frozen=True)
class StageTrainConfig:
    """Settings every stage shares.

    ``epochs`` is the number of passes over the data (for the generator: a cap on the total
    number of sub-epochs, None = until the curriculum ends); ``max_steps`` stops earlier when
    set. ``eval_every`` adds a validation every that many optimiser steps (0: only at epoch
    ends); ``val_max_batches`` bounds each validation. ``workers`` are data-loading processes
    (0: load in the training process). ``device`` is ``auto``, ``cpu`` or ``cuda[:i]``.
    """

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

    def __post_init__(self) -> None:
        _check_fields(self)
        for f in dataclasses.fields(self):  # the subclasses' floats too (decoder_lr_scale, margin, ...)
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise InputError(f"{f.name} must be a finite number, got {value}")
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

    def to_dict(self) -> dict[str, Any]:
        """All fields plus ``stage`` and ``version``, as plain JSON values."""
        return {"version": TRAIN_CONFIG_VERSION, "stage": self.stage, **dataclasses.asdict(self)}

    @classmethod
    def from_dict(cls, data: Any) -> StageTrainConfig:
        """Rebuild the config of the stage ``data["stage"]`` names; bad content raises CheckpointError."""
        if not isinstance(data, dict):
            raise CheckpointError("a training config must be a JSON object")
        if data.get("version") != TRAIN_CONFIG_VERSION:
            raise CheckpointError(f"training config version {data.get('version')!r} is not supported")
        stage = data.get("stage")
        if stage not in STAGES:
            raise CheckpointError(f"training config has an unknown stage {stage!r}")
        target = _CLASS_OF_STAGE[stage]
        fields = {k: v for k, v in data.items() if k not in ("version", "stage")}
        # Fields added after the version was released take the value older runs trained with.
        fields = {**_ADDED_FIELD_DEFAULTS.get(stage, {}), **fields}
        names = {f.name for f in dataclasses.fields(target)}
        if set(fields) != names:
            raise CheckpointError(
                f"training config fields do not match stage {stage!r}: "
                f"unknown {sorted(set(fields) - names)}, missing {sorted(names - set(fields))}"
            )
        try:
            return target(**fields)
        except InputError as exc:
            raise CheckpointError(f"invalid training config: {exc}") from exc


@dataclasses.dataclass(frozen=True)
class AutoencoderTrainConfig(StageTrainConfig):
    """Stage 1, T2M's ``Decomp_SP001_SM001_H512``: windows of ``window`` frames, Adam, no clipping."""

    window: int = 24

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.window < 4 or self.window % 4:
            raise InputError(f"window must be a positive multiple of 4 frames, got {self.window}")


@dataclasses.dataclass(frozen=True)
class GeneratorTrainConfig(StageTrainConfig):
    """Stage 2, ST2M's generator: pairs, decoder at ``lr × decoder_lr_scale``, segmented training.

    ``curriculum_step``: snippets the length limit grows by per stage (ST2M: 1; the last stage
    is always the full 49). ``max_sub_epochs``: cap on sub-epochs per stage, None = the model
    config's ``curriculum_max_sub_epochs``. ``final_stage_sub_epochs``: the same cap for the last,
    full-length stage (the lengths generation uses), None = ``max_sub_epochs``; the early-stop
    rule still applies. ``sub_epoch_steps``: cap on batches per sub-epoch, None = a full pass over
    the stage's subset. ``other_side_repeats``: how many times each training pair whose second
    text means "the other side" of the first is listed (built-in corpus labels; 1 = as is).
    """

    lr: float = 2e-4
    decoder_lr_scale: float = 0.1
    grad_clip: float | None = 0.5
    epochs: int | None = None
    curriculum_step: int = 1
    max_sub_epochs: int | None = None
    final_stage_sub_epochs: int | None = None
    sub_epoch_steps: int | None = None
    other_side_repeats: int = 1

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.decoder_lr_scale < 0:
            raise InputError(f"decoder_lr_scale must be >= 0, got {self.decoder_lr_scale}")
        if self.curriculum_step < 1:
            raise InputError(f"curriculum_step must be >= 1, got {self.curriculum_step}")
        if self.other_side_repeats < 1:
            raise InputError(f"other_side_repeats must be >= 1, got {self.other_side_repeats}")
        for name in ("max_sub_epochs", "final_stage_sub_epochs", "sub_epoch_steps"):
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
    ``lambda_velocity``.
    """

    lr: float = 1e-4
    batch_size: int = 64
    epochs: int | None = None
    window: int = 48
    lambda_velocity: float = 1.0
    generated_weight: float = 0.0
    pair_batch_size: int = 32

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.window < 4 or self.window % 4:
            raise InputError(f"window must be a positive multiple of 4 frames, got {self.window}")
        for name in ("lambda_velocity", "generated_weight"):
            if not getattr(self, name) >= 0:
                raise InputError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 1 <= self.pair_batch_size <= self.batch_size:
            raise InputError(f"pair_batch_size must be in [1, batch_size={self.batch_size}], got "
                             f"{self.pair_batch_size}")


@dataclasses.dataclass(frozen=True)
class LengthTrainConfig(StageTrainConfig):
    """Stage 3, T2M's ``length_est_bigru``: cross-entropy on the snippet count, clip 0.5."""

    batch_size: int = 64
    grad_clip: float | None = 0.5


@dataclasses.dataclass(frozen=True)
class EvaluatorTrainConfig(StageTrainConfig):
    """The text-motion matching evaluator (T2M's ``text_mot_match``): contrastive, margin 10, batch 32.

    ``reproduce_zero_shift`` restores T2M's negative sampling, whose shift can be 0 (see
    :mod:`seqmotion.training.evaluator_trainer`).
    """

    batch_size: int = 32
    margin: float = 10.0
    reproduce_zero_shift: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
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
_ADDED_FIELD_DEFAULTS: dict[str, dict[str, Any]] = {
    "generator": {"final_stage_sub_epochs": None, "other_side_repeats": 1},
    "decoder": {"generated_weight": 0.0, "pair_batch_size": 32},
}


def train_preset(stage: str, name: str) -> StageTrainConfig:
    """The ``paper``, ``small`` or ``tiny`` training settings of ``stage``."""
    if stage not in STAGES:
        raise InputError(f"unknown training stage {stage!r}; choose one of {', '.join(STAGES)}")
    if name not in PRESET_NAMES:
        raise InputError(f"unknown preset {name!r}; choose one of {', '.join(PRESET_NAMES)}")
    return _CLASS_OF_STAGE[stage](**_TRAIN_PRESETS[name][stage])


def curriculum_stages(model_config: ModelConfig, step: int = 1) -> tuple[int, ...]:
    """The snippet limits of segmented training: start, start + step, ..., always ending at the maximum.

    With the curriculum off there is one stage at the full length (every pair from the start).
    """
    end = model_config.max_snippets
    if not model_config.curriculum:
        return (end,)
    stages = list(range(model_config.curriculum_start_snippets, end, step))
    return (*stages, end)


_TRAIN_PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    # The official recipes.
    "paper": {
        "autoencoder": {"lr": 1e-4, "batch_size": 128, "epochs": 270, "window": 24, "checkpoint_every": 2000},
        "generator": {"lr": 2e-4, "batch_size": 32, "epochs": None, "grad_clip": 0.5, "checkpoint_every": 1000},
        # Not in the paper (the official code stops after the generator): twice "small"'s budget.
        "decoder": {"lr": 1e-4, "batch_size": 128, "epochs": None, "max_steps": 3000, "window": 48,
                    "generated_weight": 1.0, "pair_batch_size": 32, "val_max_batches": 20, "log_every": 100,
                    "checkpoint_every": 500},
        "length": {"lr": 1e-4, "batch_size": 64, "epochs": 300, "grad_clip": 0.5, "checkpoint_every": 2000},
        "evaluator": {"lr": 1e-4, "batch_size": 32, "epochs": 300, "checkpoint_every": 2000},
    },
    # About 100 minutes for all four stages on 2 CPU cores and the built-in corpus, measured on
    # its 17,000 segments (docs/training.md): autoencoder 15,000 steps at ~0.05-0.09 s (21 min;
    # 1,000 steps left the feet jittering, 5,000 still doubled the reconstruction error);
    # generator 11 curriculum stages (10, 14, ..., 46, 49 snippets) of at most 4 sub-epochs of at
    # most 130 steps at 0.5-1 s (67 min; a longer last stage, final_stage_sub_epochs=10, measured
    # no better: docs/training.md); decoder 1,500 steps at ~0.44 s (11 min; the generated-code term
    # is most of it, and wins back FID: 0.53 against 0.66 without it); length 20 epochs of ~210
    # steps at ~0.03 s (2 min).
    # lr is raised over the paper's where the budget is steps, not epochs.
    "small": {
        "autoencoder": {"lr": 3e-4, "batch_size": 128, "epochs": None, "max_steps": 15000, "window": 24,
                        "val_max_batches": 20, "log_every": 100, "checkpoint_every": 1000},
        "generator": {"lr": 2e-4, "batch_size": 32, "epochs": None, "grad_clip": 0.5, "curriculum_step": 4,
                      "max_sub_epochs": 4, "sub_epoch_steps": 130, "val_max_batches": 6, "log_every": 50,
                      "checkpoint_every": 200},
        "decoder": {"lr": 1e-4, "batch_size": 64, "epochs": None, "max_steps": 1500, "window": 48,
                    "generated_weight": 1.0, "pair_batch_size": 32, "val_max_batches": 10, "log_every": 100,
                    "checkpoint_every": 250},
        "length": {"lr": 1e-3, "batch_size": 64, "epochs": 20, "grad_clip": 0.5, "val_max_batches": 20,
                   "log_every": 100, "checkpoint_every": 1000},
        "evaluator": {"lr": 3e-4, "batch_size": 32, "epochs": 8, "val_max_batches": 20, "log_every": 50,
                      "checkpoint_every": 500},
    },
    # Seconds, for tests.
    "tiny": {
        "autoencoder": {"lr": 1e-3, "batch_size": 8, "epochs": 1, "max_steps": 20, "window": 8, "log_every": 5,
                        "checkpoint_every": 10, "progress": False},
        "generator": {"lr": 1e-3, "batch_size": 4, "epochs": 6, "grad_clip": 0.5, "curriculum_step": 8,
                      "max_sub_epochs": 2, "sub_epoch_steps": 3, "val_max_batches": 2, "log_every": 2,
                      "checkpoint_every": 4, "progress": False},
        "decoder": {"lr": 1e-3, "batch_size": 4, "epochs": None, "max_steps": 6, "window": 8,
                    "generated_weight": 1.0, "pair_batch_size": 2, "log_every": 2, "checkpoint_every": 3,
                    "progress": False},
        "length": {"lr": 1e-3, "batch_size": 8, "epochs": 2, "grad_clip": 0.5, "log_every": 2,
                   "checkpoint_every": 4, "progress": False},
        "evaluator": {"lr": 1e-3, "batch_size": 4, "epochs": 2, "log_every": 2, "checkpoint_every": 4,
                      "progress": False},
    },
}


_FIELD_TYPES: dict[type, dict[str, Any]] = {}


def _check_fields(config: StageTrainConfig) -> None:
    # JSON from disk (or a careless caller) can carry "32" or 1.5 where an int belongs.
    hints = _FIELD_TYPES.setdefault(type(config), typing.get_type_hints(type(config)))
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        expected = hints[f.name]
        allowed = get_args(expected) if typing.get_origin(expected) in (typing.Union, _UNION_TYPE) else (expected,)
        if value is None and type(None) in allowed:
            continue
        if bool in allowed:
            ok = isinstance(value, bool)
        elif int in allowed:
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif float in allowed:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if ok:
                object.__setattr__(config, f.name, float(value))
        else:
            ok = isinstance(value, str)
        if not ok:
            raise InputError(f"training config field {f.name} must be {expected}, got {value!r}")


_UNION_TYPE = type(int | None)
