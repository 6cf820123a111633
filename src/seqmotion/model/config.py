"""The model's configuration: one frozen dataclass, three size presets, versioned JSON.

Every switch that the paper's tables turn (Tab. 2-5: baselines, ablations, the number K of
transition tokens, the transition-loss weight, the length curriculum) is a field here, so a
checkpoint's ``config.json`` says exactly which variant produced it.

Modes (paper §4.3):

* ``st2m``: the paper's model (L2G fusion, transition reasoning, transition loss).
* ``t2m``: T2M [11]: one text in, one motion out, no history; every segment starts from the
  mean-pose code.
* ``t2m_joint``: T2M trained on two adjacent texts joined with a comma, generating the two
  segments as one motion.
* ``compulsion_code``: T2M whose start code is the previous motion's last snippet code, in
  training and inference, without a transformer.

The three baselines have neither the L2G fusion nor the transition module, so a config that
asks for a baseline with ``use_l2g`` or ``use_transition_module`` on is rejected rather than
silently changed; :meth:`ModelConfig.preset` builds consistent ones.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import typing
from typing import Any, Literal, get_args

from seqmotion.errors import CheckpointError, InputError
from seqmotion.fileio import atomic_write, read_text_file

CONFIG_VERSION = 1

Mode = Literal["st2m", "t2m", "t2m_joint", "compulsion_code"]
GlobalTextEncoderKind = Literal["minilm", "clip"]
LocalTextEncoderKind = Literal["minilm", "glove"]
PriorPathScope = Literal["all", "prior_mean"]
TimeToArrival = Literal["remaining", "official"]
FirstQuery = Literal["global", "generator_state"]
ValidationLatent = Literal["prior", "posterior"]
# No layer, table or sequence length of a real model comes near this; a config beyond it is a
# typo or a tampered file, refused before anything is allocated.
_MAX_SIZE = 65536

PRESET_NAMES = ("paper", "small", "tiny")

# Widths of the frozen encoders' outputs; they fix the input size of the trainable layers.
_SENTENCE_DIMS = {"minilm": 384, "clip": 512}
_TOKEN_DIMS = {"minilm": 384, "glove": 300}
_POS_DIMS = {"minilm": 0, "glove": 15}


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Sizes, switches and loss weights of the sequential text-to-motion model.

    Defaults are the paper's sizes (the ``paper`` preset). Use :meth:`preset` for the others and
    ``dataclasses.replace`` for single changes; every instance is validated on creation.
    """

    version: int = CONFIG_VERSION
    mode: Mode = "st2m"

    # Motion format: HumanML3D features, one snippet code per ``unit_length`` frames.
    feature_dim: int = 263
    contact_dim: int = 4
    unit_length: int = 4
    max_segment_frames: int = 196

    # Motion autoencoder.
    ae_hidden_dim: int = 512
    code_dim: int = 512
    ae_dropout: float = 0.2

    # Text encoders: frozen feature extractors + trainable layers on top.
    global_text_encoder: GlobalTextEncoderKind = "minilm"
    local_text_encoder: LocalTextEncoderKind = "minilm"
    max_text_tokens: int = 32
    text_hidden_dim: int = 512

    # Local-to-global semantic fusion (Eq. 1-2).
    use_l2g: bool = True
    att_dim: int = 512
    # Not in the paper: the attention also reads the previous text's words (marked by a learned
    # embedding), so a referential text ("now with the other hand") can look up what the previous
    # one named. The paper gives the previous text only as one sentence feature G_pre, in which
    # "... the left hand" and "... the right hand" differ little; see docs/training.md.
    fusion_previous_words: bool = False

    # Temporal VAE.
    hidden_dim: int = 1024
    latent_dim: int = 128
    num_gru_layers: int = 1
    max_positions: int = 300

    # Transition reasoning (Eq. 3-4).
    use_transition_module: bool = True
    num_trans_tokens: int = 2
    trans_layers: int = 4
    trans_heads: int = 4
    trans_ff_dim: int = 1024
    trans_dropout: float = 0.1

    # Loss weights (Eq. 6) and the autoencoder's regularisers.
    lambda_code: float = 1.0
    lambda_motion: float = 1.0
    lambda_kl: float = 0.01
    lambda_trans: float = 0.1
    ae_lambda_sparsity: float = 0.001
    ae_lambda_smooth: float = 0.001

    # Training schedule that the trainer reads (teacher forcing, segmented training).
    teacher_forcing_ratio: float = 0.4
    # Share of training segments decoded from the prior's z instead of the posterior's (not in the
    # paper, which always decodes the posterior's): trains the path that generation uses.
    prior_ratio: float = 0.0
    # What the prior-decoded segments train. "all": every module, the decoder included, which
    # learns to ignore the noisy z and collapses the latent (measured in docs/training.md).
    # "prior_mean": only the prior's mean and the text path; the decoder and the prior's variance
    # are trained by the posterior path and the KL term alone, so z keeps its share of the motion.
    prior_path_scope: PriorPathScope = "all"
    # Share of training segments whose posterior reads the left/right mirror image of the target
    # motion (not in the paper). Its z then cannot tell which side acts or which way the body
    # turns, so the decoder has to take the side from the text; the losses keep the true target.
    posterior_mirror_ratio: float = 0.0
    curriculum: bool = True
    curriculum_start_snippets: int = 10
    curriculum_max_sub_epochs: int = 50
    curriculum_patience: int = 3
    curriculum_rise_tolerance: float = 0.1

    # Text-to-length estimator.
    length_hidden_dim: int = 512

    # Official-behaviour switches. The defaults are ours and differ from the released ST2M code
    # on purpose (each module says why where the switch acts); `seqmotion convert-checkpoint`
    # sets them so a released checkpoint computes exactly as the official code does.
    # "remaining": the time-to-arrival input counts the snippets still to generate (T2M's rule);
    # "official": ST2M's `max_motion_length // unit_length - t`, blind to the segment's length.
    time_to_arrival: TimeToArrival = "remaining"
    # The official word BiGRU time-reverses the backward half of its outputs once more.
    flip_backward_words: bool = False
    # "global": the first attention query is G itself (Eq. 2); "generator_state": the official
    # code's z2init(G), the generator's initial hidden state.
    first_query: FirstQuery = "global"
    # The official attention has no padding mask: padded positions take part in the softmax.
    attention_padding_mask: bool = True
    # Segmented training: the official code skips a stage with fewer than 32 training or
    # validation pairs (ours: 1, no stage is skipped).
    curriculum_min_stage_items: int = 1
    # What the validation loss decodes: the prior's z, as generation does (ours), or the
    # posterior's without teacher forcing (the official validation).
    validation_latent: ValidationLatent = "prior"

    def __post_init__(self) -> None:
        _check_field_types(self)
        if self.version != CONFIG_VERSION:
            raise InputError(f"model config version {self.version} is not supported (expected {CONFIG_VERSION})")
        for name in ("mode", "global_text_encoder", "local_text_encoder", "prior_path_scope", "time_to_arrival",
                     "first_query", "validation_latent"):
            allowed = get_args(_FIELD_TYPES[name])
            if getattr(self, name) not in allowed:
                raise InputError(f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if _FIELD_TYPES[f.name] is int and f.name != "version" and value <= 0:
                raise InputError(f"{f.name} must be a positive integer, got {value}")
            if _FIELD_TYPES[f.name] is int and value > _MAX_SIZE:
                raise InputError(f"{f.name} = {value} is beyond any model seqmotion builds (at most {_MAX_SIZE})")
            if _FIELD_TYPES[f.name] is float and not math.isfinite(value):
                raise InputError(f"{f.name} must be a finite number, got {value}")
            if _FIELD_TYPES[f.name] is float and value < 0:
                raise InputError(f"{f.name} must be >= 0, got {value}")
        if self.contact_dim >= self.feature_dim:
            raise InputError("contact_dim must be smaller than feature_dim")
        if self.unit_length != 4:
            # The autoencoder's two stride-2 convolutions fix one code per 4 frames.
            raise InputError(f"unit_length must be 4 (two stride-2 convolutions), got {self.unit_length}")
        if self.max_segment_frames % self.unit_length:
            raise InputError(f"max_segment_frames must be a multiple of {self.unit_length}")
        for name in ("ae_dropout", "trans_dropout", "teacher_forcing_ratio", "prior_ratio",
                     "posterior_mirror_ratio"):
            if getattr(self, name) > 1:
                raise InputError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.code_dim % self.trans_heads:
            raise InputError(f"code_dim ({self.code_dim}) must be divisible by trans_heads ({self.trans_heads})")
        if self.num_trans_tokens > self.max_snippets:
            raise InputError(f"num_trans_tokens must be at most {self.max_snippets}")
        # Two segments joined (t2m_joint) must still fit the positional table.
        if self.max_positions <= 2 * self.max_snippets:
            raise InputError(f"max_positions must exceed {2 * self.max_snippets} (two joined segments)")
        if self.curriculum_start_snippets > self.max_snippets:
            raise InputError(f"curriculum_start_snippets must be at most {self.max_snippets}")
        if self.mode != "st2m" and (self.use_l2g or self.use_transition_module):
            raise InputError(
                f"mode {self.mode!r} is a T2M baseline without L2G fusion or transition module: set "
                "use_l2g=False and use_transition_module=False (ModelConfig.preset(name, mode) does this)"
            )
        if self.fusion_previous_words and not self.uses_previous_text:
            raise InputError("fusion_previous_words needs the L2G fusion (mode 'st2m' with use_l2g=True)")
        if self.mode == "t2m_joint" and self.lambda_trans > 0:
            raise InputError("mode 't2m_joint' generates both texts as one motion, so lambda_trans must be 0")

    # Derived sizes -------------------------------------------------------------------------

    @property
    def max_snippets(self) -> int:
        """Snippet codes in the longest segment (196 frames -> 49)."""
        return self.max_segment_frames // self.unit_length

    @property
    def encoder_input_dim(self) -> int:
        """Feature dims the motion encoder reads: everything but the foot contacts."""
        return self.feature_dim - self.contact_dim

    @property
    def sentence_feature_dim(self) -> int:
        """Width of the frozen global (sentence) text feature."""
        return _SENTENCE_DIMS[self.global_text_encoder]

    @property
    def token_feature_dim(self) -> int:
        """Width of the frozen per-token word feature (without the POS one-hot)."""
        return _TOKEN_DIMS[self.local_text_encoder]

    @property
    def pos_dim(self) -> int:
        """Width of the part-of-speech one-hot appended to each token feature (0 for MiniLM)."""
        return _POS_DIMS[self.local_text_encoder]

    @property
    def word_feature_dim(self) -> int:
        """Width of the BiGRU's per-token output (forward and backward halves)."""
        return 2 * self.text_hidden_dim

    @property
    def uses_previous_text(self) -> bool:
        """True when the previous text's global feature initialises the hidden states (L2G)."""
        return self.mode == "st2m" and self.use_l2g

    @property
    def start_code_source(self) -> Literal["transition", "mean_pose", "previous_code"]:
        """Where a segment's first gate code(s) come from."""
        if self.mode == "st2m" and self.use_transition_module:
            return "transition"
        if self.mode == "compulsion_code":
            return "previous_code"
        return "mean_pose"

    @property
    def num_start_codes(self) -> int:
        """How many leading gate codes are given rather than generated (K, or 1 without transformer)."""
        return self.num_trans_tokens if self.start_code_source == "transition" else 1

    # Presets -------------------------------------------------------------------------------

    @classmethod
    def preset(cls, name: str, mode: Mode = "st2m") -> ModelConfig:
        """The ``paper``, ``small`` or ``tiny`` sizes, for the paper's model or one of the baselines."""
        if name not in PRESET_NAMES:
            raise InputError(f"unknown model preset {name!r}; choose one of {', '.join(PRESET_NAMES)}")
        sizes = _PRESET_SIZES[name]
        if mode == "st2m":
            switches: dict[str, Any] = {}
        elif mode in get_args(Mode):
            switches = {"use_l2g": False, "use_transition_module": False, "lambda_trans": 0.0}
        else:
            raise InputError(f"mode must be one of {', '.join(get_args(Mode))}, got {mode!r}")
        return cls(mode=mode, **sizes, **switches)

    # JSON ----------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """All fields as plain JSON values."""
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        """The config as an indented JSON object (with its ``version``)."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"

    @classmethod
    def from_dict(cls, data: Any) -> ModelConfig:
        """Rebuild a config; unknown or missing fields and other versions raise CheckpointError."""
        if not isinstance(data, dict):
            raise CheckpointError(f"model config must be a JSON object, got {type(data).__name__}")
        version = data.get("version")
        if version != CONFIG_VERSION:
            raise CheckpointError(
                f"model config version {version!r} is not supported by this seqmotion (expected {CONFIG_VERSION}); "
                "retrain or use the matching seqmotion release"
            )
        # Fields added after a version was released load with the value that reproduces the
        # older models, so their checkpoints keep working without a version bump.
        data = {**_ADDED_FIELD_DEFAULTS, **data}
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        missing = sorted(names - set(data))
        if unknown:
            raise CheckpointError(f"model config has unknown field(s): {', '.join(unknown)}")
        if missing:
            raise CheckpointError(f"model config is missing field(s): {', '.join(missing)}")
        try:
            return cls(**data)
        except InputError as exc:
            raise CheckpointError(f"invalid model config: {exc}") from exc

    @classmethod
    def from_json(cls, text: str) -> ModelConfig:
        """Parse :meth:`to_json`'s output."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CheckpointError(f"model config is not valid JSON: {exc}") from exc
        return cls.from_dict(data)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the JSON atomically."""
        with atomic_write(path) as handle:
            handle.write(self.to_json())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ModelConfig:
        """Read a config written by :meth:`save`."""
        return cls.from_json(read_text_file(path, CheckpointError, "model config"))


_FIELD_TYPES: dict[str, Any] = typing.get_type_hints(ModelConfig)

_ADDED_FIELD_DEFAULTS: dict[str, Any] = {"fusion_previous_words": False, "prior_ratio": 0.0,
                                         "prior_path_scope": "all", "posterior_mirror_ratio": 0.0,
                                         "time_to_arrival": "remaining", "flip_backward_words": False,
                                         "first_query": "global", "attention_padding_mask": True,
                                         "curriculum_min_stage_items": 1, "validation_latent": "prior"}


def _check_field_types(config: ModelConfig) -> None:
    # JSON from disk can carry "1024" or 1.0 where an int belongs; catch it here, by name.
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        expected = _FIELD_TYPES[f.name]
        if typing.get_origin(expected) is Literal:
            ok = isinstance(value, str)
        elif expected is bool:
            ok = isinstance(value, bool)
        elif expected is int:
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif expected is float:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if ok:
                object.__setattr__(config, f.name, float(value))
        else:  # pragma: no cover - a new field type must be added above
            raise TypeError(f"unhandled config field type {expected!r} for {f.name}")
        if not ok:
            raise InputError(f"model config field {f.name} must be {_type_name(expected)}, got {value!r}")


def _type_name(expected: Any) -> str:
    if typing.get_origin(expected) is Literal:
        return "one of " + ", ".join(get_args(expected))
    return expected.__name__


_PRESET_SIZES: dict[str, dict[str, int]] = {
    # The paper's / official code's sizes.
    "paper": {
        "ae_hidden_dim": 512, "code_dim": 512, "text_hidden_dim": 512, "att_dim": 512,
        "hidden_dim": 1024, "latent_dim": 128, "trans_layers": 4, "trans_heads": 4,
        "trans_ff_dim": 1024, "length_hidden_dim": 512,
    },
    # Trainable on two CPU cores in about 90 minutes on ~20 h of motion (the shipped default).
    "small": {
        "ae_hidden_dim": 256, "code_dim": 128, "text_hidden_dim": 128, "att_dim": 128,
        "hidden_dim": 256, "latent_dim": 32, "trans_layers": 2, "trans_heads": 4,
        "trans_ff_dim": 256, "length_hidden_dim": 128,
    },
    # For tests: builds and steps in milliseconds.
    "tiny": {
        "ae_hidden_dim": 16, "code_dim": 16, "text_hidden_dim": 8, "att_dim": 16,
        "hidden_dim": 32, "latent_dim": 8, "trans_layers": 1, "trans_heads": 2,
        "trans_ff_dim": 32, "length_hidden_dim": 16,
    },
}
