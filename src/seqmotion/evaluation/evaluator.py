"""T2M's text-motion matching evaluator: the networks behind R-precision, MM-Dist, FID and Diversity.

Three networks map a text and a motion into one co-embedding space:

* :class:`TextEncoderBiGRUCo`: word vectors + POS one-hots -> BiGRU -> one embedding per text;
* :class:`MovementConvEncoder`: normalised 263-d frames (foot contacts dropped) -> one snippet code
  per 4 frames;
* :class:`MotionEncoderBiGRUCo`: snippet codes -> BiGRU -> one embedding per motion.

Module attribute names and ``nn.Sequential`` indices are the official ones, so T2M's
``text_mot_match/model/finest.tar`` (and the paper's ``text_mot_match_M10_<dataset>`` evaluators,
same layout) load unchanged through :func:`load_official_checkpoint`. Evaluators we train ourselves
live in a folder written by :func:`save_evaluator`.

Where we depart from the official code (both keep metric values unchanged):

* T2M's ``get_co_embeddings`` sorts a batch by motion length before packing and returns both the
  text and the motion embeddings in that sorted order. We pack with ``enforce_sorted=False`` and
  return rows in input order; since every metric pairs row i of the texts with row i of the
  motions, reordering both sides the same way changes nothing.
* The official text encoder also needs its batch sorted by text length; ours does not.

``embed_texts`` / ``embed_motions`` keep autograd on because the evaluator's trainer back-propagates
through them; metric code should call them under ``torch.no_grad()`` on an evaluator in eval mode
(both loaders return it in eval mode; dropout would otherwise make embeddings random).
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence

from seqmotion.configs import VersionedConfig
from seqmotion.errors import CheckpointError, InputError
from seqmotion.model.layers import xavier_init_
from seqmotion.model.text_encoders import POS_CATEGORIES
from seqmotion.modelio.checkpoint import load_json, load_weights, read_torch_checkpoint, save_json, save_weights
from seqmotion.modelio.pretrained import load_normalizer, save_normalizer
from seqmotion.presets import PRESET_NAMES, PRESETS
from seqmotion.representation import Normalizer

EVALUATOR_CONFIG_VERSION = 1
CONTACT_DIMS = 4  # the 4 foot-contact flags at the end of a 263-d frame; the evaluator ignores them
OFFICIAL_MODULES = ("text_encoder", "motion_encoder", "movement_encoder")

EVALUATOR_CONFIG_FILE = "evaluator_config.json"
EVALUATOR_WEIGHTS_FILE = "evaluator.safetensors"
EVALUATOR_NORMALIZER_FILE = "evaluator_normalizer.safetensors"
_FOLDER_FORMAT = "seqmotion-text-motion-evaluator"


@dataclasses.dataclass(frozen=True)
class EvaluatorConfig(VersionedConfig):
    """Sizes of the text-motion matching evaluator. Defaults are the official T2M / ST2M sizes.

    Saved inside ``evaluator_config.json`` (:class:`~seqmotion.configs.VersionedConfig`: a bad
    record raises ``CheckpointError``); the named sizes live in :mod:`seqmotion.presets`.
    """

    config_label = "evaluator config"
    config_version = EVALUATOR_CONFIG_VERSION

    version: int = EVALUATOR_CONFIG_VERSION
    word_dim: int = 300
    pos_dim: int = 15
    text_hidden: int = 512
    movement_hidden: int = 512
    movement_latent: int = 512
    motion_hidden: int = 1024
    embedding_dim: int = 512
    # The paper's evaluator reads two adjacent captions joined: 2 x 20 tokens (sos/eos not counted).
    max_words: int = 40
    unit_length: int = 4
    motion_features: int = 263

    def validate(self) -> None:
        for name in self.fields_of_type(int):
            if name != "version" and getattr(self, name) <= 0:
                raise InputError(f"evaluator config field {name} must be positive, got {getattr(self, name)}")
        if self.pos_dim != len(POS_CATEGORIES):
            raise InputError(f"pos_dim must be {len(POS_CATEGORIES)} (T2M's POS one-hot), got {self.pos_dim}")
        if self.unit_length != 4:
            # The movement encoder's two stride-2 convolutions fix one code per 4 frames.
            raise InputError(f"unit_length must be 4 (two stride-2 convolutions), got {self.unit_length}")
        if self.motion_features <= CONTACT_DIMS:
            raise InputError(
                f"motion_features must exceed the {CONTACT_DIMS} foot contacts, got {self.motion_features}"
            )

    @property
    def movement_input_dim(self) -> int:
        """Feature dims the movement encoder reads: everything but the foot contacts (259)."""
        return self.motion_features - CONTACT_DIMS

    @classmethod
    def preset(cls, name: str) -> EvaluatorConfig:
        """The evaluator sizes of the ``paper``, ``small`` or ``tiny`` preset."""
        if name not in PRESET_NAMES:
            raise InputError(f"unknown evaluator preset {name!r}; choose one of {', '.join(PRESET_NAMES)}")
        return cls(**PRESETS[name].evaluator)

    @classmethod
    def official(cls) -> EvaluatorConfig:
        """T2M's / ST2M's sizes (the ``paper`` preset); the only sizes that load the official checkpoints."""
        return cls.preset("paper")

    @classmethod
    def small(cls) -> EvaluatorConfig:
        """An evaluator sized to train on two CPU cores (the ``small`` preset)."""
        return cls.preset("small")

    @classmethod
    def tiny(cls) -> EvaluatorConfig:
        """For tests: builds and runs in milliseconds (the ``tiny`` preset)."""
        return cls.preset("tiny")


# Networks ----------------------------------------------------------------------------------


class MovementConvEncoder(nn.Module):
    """Frames (B, T, input_size) -> snippet codes (B, T // 4, output_size); two stride-2 convolutions."""

    def __init__(self, input_size: int, hidden_size: int, output_size: int) -> None:
        super().__init__()
        # Indices 0 and 3 hold the convolutions: the official checkpoint's keys main.0.* / main.3.*.
        self.main = nn.Sequential(
            nn.Conv1d(input_size, hidden_size, 4, 2, 1),
            nn.Dropout(0.2),
            nn.LeakyReLU(0.2),
            nn.Conv1d(hidden_size, output_size, 4, 2, 1),
            nn.Dropout(0.2),
            nn.LeakyReLU(0.2),
        )
        self.out_net = nn.Linear(output_size, output_size)
        xavier_init_(self)

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        codes = self.main(frames.permute(0, 2, 1)).permute(0, 2, 1)
        return self.out_net(codes)


class _BiGRUSummaryEncoder(nn.Module):
    """Shared body of T2M's two ``*BiGRUCo`` encoders: Linear -> BiGRU -> [h_fwd | h_bwd] -> MLP."""

    def __init__(self, input_size: int, hidden_size: int, output_size: int) -> None:
        super().__init__()
        self.input_emb = nn.Linear(input_size, hidden_size)
        self.gru = nn.GRU(hidden_size, hidden_size, batch_first=True, bidirectional=True)
        self.output_net = nn.Sequential(
            nn.Linear(2 * hidden_size, hidden_size),
            nn.LayerNorm(hidden_size),
            nn.LeakyReLU(0.2),
            nn.Linear(hidden_size, output_size),
        )
        # Learnable initial state of both directions (official name ``hidden``, randn init).
        self.hidden = nn.Parameter(torch.randn(2, 1, hidden_size))

    def _summarise(self, inputs: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        embedded = self.input_emb(inputs)
        packed = pack_padded_sequence(embedded, lengths.to("cpu", torch.int64), batch_first=True,
                                      enforce_sorted=False)
        initial = self.hidden.expand(-1, inputs.shape[0], -1).contiguous()
        _, last = self.gru(packed, initial)  # (2, B, H), rows back in input order
        return self.output_net(torch.cat([last[0], last[1]], dim=-1))


class TextEncoderBiGRUCo(_BiGRUSummaryEncoder):
    """Word vectors (B, L, word_size) + POS one-hots (B, L, pos_size) -> text embeddings (B, output_size)."""

    def __init__(self, word_size: int, pos_size: int, hidden_size: int, output_size: int) -> None:
        super().__init__(word_size, hidden_size, output_size)
        self.pos_emb = nn.Linear(pos_size, word_size)
        xavier_init_(self)

    def forward(self, word_embs: torch.Tensor, pos_onehot: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        return self._summarise(word_embs + self.pos_emb(pos_onehot), lengths)


class MotionEncoderBiGRUCo(_BiGRUSummaryEncoder):
    """Snippet codes (B, N, input_size) and code counts (B,) -> motion embeddings (B, output_size)."""

    def __init__(self, input_size: int, hidden_size: int, output_size: int) -> None:
        super().__init__(input_size, hidden_size, output_size)
        xavier_init_(self)

    def forward(self, codes: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        return self._summarise(codes, lengths)


class TextMotionEvaluator(nn.Module):
    """The three evaluator networks under their official names, plus the config that sized them."""

    def __init__(self, config: EvaluatorConfig) -> None:
        super().__init__()
        self.config = config
        self.text_encoder = TextEncoderBiGRUCo(config.word_dim, config.pos_dim, config.text_hidden,
                                               config.embedding_dim)
        self.motion_encoder = MotionEncoderBiGRUCo(config.movement_latent, config.motion_hidden, config.embedding_dim)
        self.movement_encoder = MovementConvEncoder(config.movement_input_dim, config.movement_hidden,
                                                    config.movement_latent)

    def embed_texts(self, word_embs: torch.Tensor, pos_onehot: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """(B, L, word_dim) word vectors, (B, L, pos_dim) POS one-hots, (B,) token counts -> (B, E).

        Counts include sos and eos (as :meth:`WordFeatures.encode` returns them); rows need not be
        sorted. Autograd stays on (see the module docstring).
        """
        cfg = self.config
        if word_embs.ndim != 3 or word_embs.shape[-1] != cfg.word_dim:
            raise InputError(f"word vectors must have shape (B, L, {cfg.word_dim}), got {tuple(word_embs.shape)}")
        if pos_onehot.shape != (*word_embs.shape[:2], cfg.pos_dim):
            raise InputError(
                f"POS one-hots must have shape {(*word_embs.shape[:2], cfg.pos_dim)}, got {tuple(pos_onehot.shape)}"
            )
        lengths = _check_lengths(lengths, word_embs.shape[0], word_embs.shape[1], 1, "text")
        return self.text_encoder(word_embs, pos_onehot, lengths)

    def embed_motions(self, motions: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """Normalised motions (B, T, 263) and frame counts (B,) -> (B, E), rows in input order.

        Each length must be a multiple of ``unit_length`` in [unit_length, T]. Frames past a
        motion's length are ignored: they are replaced by zeros, which is what T2M's data loaders
        pad with in normalised space. That matters because the last snippet code's receptive field
        reaches 3 frames past the motion's end (T2M's "the conv encoder sees the padding").
        Departure: for a motion exactly as long as the official loader's maximum (196, or 392 for
        pairs), T2M's convolutions see their own edge padding there instead of a zero frame, so
        only that motion's last code differs slightly from the official value.
        Autograd stays on (see the module docstring).
        """
        cfg = self.config
        if motions.ndim != 3 or motions.shape[-1] != cfg.motion_features:
            raise InputError(f"motions must have shape (B, T, {cfg.motion_features}), got {tuple(motions.shape)}")
        lengths = _check_lengths(lengths, motions.shape[0], motions.shape[1], cfg.unit_length, "motion")
        if torch.any(lengths % cfg.unit_length):
            raise InputError(f"motion lengths must be multiples of {cfg.unit_length} frames, got {lengths.tolist()}")
        longest = int(lengths.max())
        frames = motions[:, :longest, :-CONTACT_DIMS]
        valid = torch.arange(longest, device=motions.device)[None, :] < lengths.to(motions.device)[:, None]
        # where(), not a multiply: padding may hold NaN, and NaN * 0 is NaN.
        frames = torch.where(valid[..., None], frames, torch.zeros((), dtype=frames.dtype, device=frames.device))
        # One snippet of zeros after the longest motion, so every motion's last code sees zeros
        # past its end, as in T2M's padded batches, however much padding the caller sent.
        frames = nn.functional.pad(frames, (0, 0, 0, cfg.unit_length))
        codes = self.movement_encoder(frames)
        return self.motion_encoder(codes, lengths // cfg.unit_length)

    def state_dict_official(self) -> dict[str, dict[str, torch.Tensor]]:
        """The three state dicts under the official checkpoint's top-level keys."""
        return {name: getattr(self, name).state_dict() for name in OFFICIAL_MODULES}


def _check_lengths(lengths: torch.Tensor, batch: int, max_len: int, min_len: int, what: str) -> torch.Tensor:
    lengths = torch.as_tensor(lengths)
    if lengths.shape != (batch,) or lengths.dtype.is_floating_point or lengths.dtype == torch.bool:
        raise InputError(
            f"{what} lengths must be {batch} integers, got {lengths.dtype} of shape {tuple(lengths.shape)}"
        )
    if torch.any(lengths < min_len) or torch.any(lengths > max_len):
        raise InputError(f"{what} lengths must lie in [{min_len}, {max_len}], got {lengths.tolist()}")
    return lengths.to(torch.int64)


# Loading and saving ------------------------------------------------------------------------


def load_official_checkpoint(
    source: str | os.PathLike[str] | Mapping[str, Any], config: EvaluatorConfig | None = None
) -> TextMotionEvaluator:
    """An official T2M / ST2M evaluator (``text_mot_match*/model/finest.tar``), in eval mode, on CPU.

    ``source`` is the ``.tar`` file, read with ``torch.load(weights_only=True)`` so it cannot run
    code, or an already loaded checkpoint dict. Its ``text_encoder``, ``motion_encoder`` and
    ``movement_encoder`` state dicts must match ``config`` (default: the official sizes) exactly;
    the optimiser states, ``epoch`` and ``iter`` beside them are ignored.
    """
    config = EvaluatorConfig.official() if config is None else config
    if isinstance(source, Mapping):
        checkpoint, where = source, "the given checkpoint dict"
    else:
        checkpoint, where = read_torch_checkpoint(Path(source), "evaluator checkpoint"), str(source)
    missing = [name for name in OFFICIAL_MODULES if name not in checkpoint]
    if missing:
        raise CheckpointError(
            f"{where} is not a T2M evaluator checkpoint: missing {', '.join(missing)} "
            f"(found {', '.join(map(str, list(checkpoint)[:8])) or 'nothing'})"
        )
    official = config == EvaluatorConfig.official()
    hint = "" if official else "official T2M / ST2M evaluators need EvaluatorConfig.official()"
    evaluator = TextMotionEvaluator(config)
    for name in OFFICIAL_MODULES:
        module = getattr(evaluator, name)
        state = _checked_state_dict(module, checkpoint[name], f"{where}: {name}", hint)
        module.load_state_dict(state, strict=True)
    return evaluator.eval()


def _checked_state_dict(module: nn.Module, given: Any, label: str, hint: str = "") -> dict[str, torch.Tensor]:
    """``given`` as a state dict for ``module``, or a CheckpointError naming the first bad keys."""
    if not isinstance(given, Mapping):
        raise CheckpointError(f"{label} must be a state dict, got {type(given).__name__}")
    expected = module.state_dict()
    problems = []
    missing = [k for k in expected if k not in given]
    unexpected = [str(k) for k in given if k not in expected]
    if missing:
        problems.append(f"missing {', '.join(missing[:3])}" + (" ..." if len(missing) > 3 else ""))
    if unexpected:
        problems.append(f"unexpected {', '.join(unexpected[:3])}" + (" ..." if len(unexpected) > 3 else ""))
    for key, reference in expected.items():
        if key not in given:
            continue
        value = given[key]
        if not isinstance(value, torch.Tensor):
            problems.append(f"{key} is of type {type(value).__name__}, not a tensor")
        elif value.shape != reference.shape:
            problems.append(f"{key} has shape {tuple(value.shape)}, expected {tuple(reference.shape)}")
        if len(problems) >= 4:
            break
    if problems:
        raise CheckpointError(
            f"{label} does not fit this evaluator config: {'; '.join(problems[:4])}" + (f" ({hint})" if hint else "")
        )
    return {key: given[key] for key in expected}


def save_evaluator(evaluator: TextMotionEvaluator, folder: str | os.PathLike[str], normalizer: Normalizer,
                   word_features_id: str, extra: Mapping[str, Any] | None = None) -> None:
    """Write an evaluator folder: config + metadata JSON, weights, and the normaliser its motions need.

    ``word_features_id`` is the :attr:`WordFeatures.identifier` the text encoder was trained on;
    ``extra`` is free JSON metadata (training data, epochs, ...). The config file is written last,
    so a folder with a config is complete.
    """
    if not isinstance(word_features_id, str) or not word_features_id:
        raise InputError("word_features_id must be a non-empty string")
    extra = dict(extra or {})
    try:
        json.dumps(extra)
    except (TypeError, ValueError) as exc:
        raise InputError(f"extra evaluator metadata must be JSON-serialisable: {exc}") from exc
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    save_weights(root / EVALUATOR_WEIGHTS_FILE, evaluator.state_dict())
    save_normalizer(root, normalizer, EVALUATOR_NORMALIZER_FILE)
    save_json(root / EVALUATOR_CONFIG_FILE, {
        "format": _FOLDER_FORMAT,
        "config": evaluator.config.to_dict(),
        "word_features": word_features_id,
        "extra": extra,
    })


def load_evaluator(folder: str | os.PathLike[str], word_features_id: str | None = None,
                   ) -> tuple[TextMotionEvaluator, Normalizer, dict[str, Any]]:
    """Read a :func:`save_evaluator` folder -> (evaluator in eval mode, normaliser, metadata).

    ``metadata`` is ``{"word_features": identifier, "extra": {...}}``. With ``word_features_id``, an
    evaluator trained on other word features is refused (its text embeddings would be meaningless).
    """
    root = Path(folder)
    if not root.is_dir():
        raise CheckpointError(f"evaluator folder not found: {root}")
    record = load_json(root / EVALUATOR_CONFIG_FILE)
    fields = {"format", "config", "word_features", "extra"}
    unknown = sorted(set(record) - fields)
    if unknown:
        raise CheckpointError(f"{root / EVALUATOR_CONFIG_FILE} has unknown field(s): {', '.join(unknown)}")
    if record.get("format") != _FOLDER_FORMAT:
        raise CheckpointError(f"{root} is not a seqmotion evaluator folder (format {record.get('format')!r})")
    if not isinstance(record.get("word_features"), str) or not isinstance(record.get("extra"), dict):
        raise CheckpointError(f"{root / EVALUATOR_CONFIG_FILE} needs a word_features string and an extra object")
    if word_features_id is not None and record["word_features"] != word_features_id:
        raise CheckpointError(f"the evaluator in {root} was trained with word features {record['word_features']!r}, "
                              f"not {word_features_id!r}; pass the matching word features (--word-features)")
    config = EvaluatorConfig.from_dict(record.get("config"))
    evaluator = TextMotionEvaluator(config)
    weights = load_weights(root / EVALUATOR_WEIGHTS_FILE)
    evaluator.load_state_dict(_checked_state_dict(evaluator, weights, str(root / EVALUATOR_WEIGHTS_FILE)))
    normalizer = load_normalizer(root, EVALUATOR_NORMALIZER_FILE)
    return evaluator.eval(), normalizer, {"word_features": record["word_features"], "extra": record["extra"]}


def export_evaluator(source: str | os.PathLike[str], target: str | os.PathLike[str], half: bool = True) -> Path:
    """Copy a trained evaluator folder for shipping: no training state or logs, float16 weights.

    Half precision halves the size (the package ships one); :func:`load_evaluator` computes in
    float32 either way, so an exported evaluator gives the same metrics to ~1e-3 relative.
    """
    evaluator, normalizer, metadata = load_evaluator(source)
    if half:
        evaluator = evaluator.half()
    save_evaluator(evaluator, target, normalizer, metadata["word_features"], metadata["extra"])
    return Path(target)


__all__ = [
    "CONTACT_DIMS",
    "EVALUATOR_CONFIG_FILE",
    "EVALUATOR_NORMALIZER_FILE",
    "EVALUATOR_WEIGHTS_FILE",
    "EvaluatorConfig",
    "MotionEncoderBiGRUCo",
    "MovementConvEncoder",
    "TextEncoderBiGRUCo",
    "TextMotionEvaluator",
    "export_evaluator",
    "load_evaluator",
    "load_official_checkpoint",
    "save_evaluator",
]
