"""The model's configuration: one frozen dataclass, saved as versioned JSON; sizes from the presets.

Every switch that the paper's tables turn (Tab. 2-5: baselines, ablations, K (num_trans_tokens),
the transition-loss weight, the length curriculum) is a field here, so a checkpoint's
``model_config.json`` says exactly which variant produced it. The preset sizes live in
:mod:`seqmotion.presets`; the JSON handling in :mod:`seqmotion.configs`.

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
from types import MappingProxyType
from typing import Any, Literal, get_args

from seqmotion.configs import VersionedConfig
from seqmotion.errors import InputError
from seqmotion.presets import PRESET_NAMES, PRESETS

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

# Widths of the frozen encoders' outputs; they fix the input size of the trainable layers.
_SENTENCE_DIMS = {"minilm": 384, "clip": 512}
_TOKEN_DIMS = {"minilm": 384, "glove": 300}
_POS_DIMS = {"minilm": 0, "glove": 15}


# What the autoencoder stage reads: a folder holding only that stage can still take another
# generator recipe (training.run_folder.prepare_model_folder), never another autoencoder.
AUTOENCODER_FIELDS = frozenset({
    "version", "feature_dim", "contact_dim", "unit_length", "ae_hidden_dim", "code_dim", "ae_dropout",
    "ae_lambda_sparsity", "ae_lambda_smooth", "lambda_root_path",
})


@dataclasses.dataclass(frozen=True)
class ModelConfig(VersionedConfig):
    """Sizes, switches and loss weights of the sequential text-to-motion model.

    Defaults are the paper's sizes (the ``paper`` preset). Use :meth:`preset` for the others and
    ``dataclasses.replace`` for single changes; every instance is validated on creation. Saved
    as ``model_config.json`` (:class:`~seqmotion.configs.VersionedConfig`: a bad file raises
    ``CheckpointError``).
    """

    config_label = "model config"
    config_version = CONFIG_VERSION
    # Fields added after version 1 was released, with the value that reproduces the older models,
    # so their checkpoints keep working without a version bump.
    added_field_defaults = MappingProxyType({
        "fusion_previous_words": False, "prior_ratio": 0.0, "prior_path_scope": "all", "posterior_mirror_ratio": 0.0,
        "time_to_arrival": "remaining", "flip_backward_words": False, "first_query": "global",
        "attention_padding_mask": True, "curriculum_min_stage_items": 1, "validation_latent": "prior",
        "posterior_travel_scale": 1.0, "lambda_root_path": 0.0, "lambda_amplitude": 0.0,
        "feedback_gradient": False, "amplitude_root_velocity": True, "amplitude_root_weight": 1.0,
    })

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

    # Transition reasoning (Eq. 3-4). K (num_trans_tokens): the learnable transition tokens, whose
    # transformer outputs are the segment's first K start codes (Tab. 5 varies K: 1, 2, 3, 5).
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
    # Not in the paper (0 = off): weight of the root path loss (model.losses.root_path_loss: the
    # error of the root's heading and travel summed over 1.2 s) in the autoencoder's, the
    # generator's and the decoder refinement's motion reconstruction. Without it the per-frame
    # L1 shrinks turns: the autoencoder gave back 180-degree turns as 45-60 degree ones.
    lambda_root_path: float = 0.0
    # Not in the paper (0 = off): weight of the amplitude loss (model.losses.motion_amplitude_loss:
    # each channel's spread over a segment against the target's) in the generator's loss, which
    # asks a free-running rollout for the target's stepping without asking for its gait phase.
    lambda_amplitude: float = 0.0
    # Whether that spread includes the root's velocity channels (layout.ROOT_VELOCITY_CHANNELS).
    # The spread of a velocity says how much it varies, not how far a segment goes; False asks
    # for stepping from the body's channels only (docs/training.md, seventh try).
    amplitude_root_velocity: bool = True
    # How much each root channel (layout.ROOT: yaw rate, travel velocity, height) counts in that
    # spread against one other channel (1 = equally). They are 4 of 263 channels, so at 1 the term
    # is met as well by swinging the arms as by getting up or walking off (docs/training.md,
    # eighth try); 16 gives the root a fifth of the term.
    amplitude_root_weight: float = 1.0

    # Training schedule that the trainer reads (teacher forcing, segmented training).
    teacher_forcing_ratio: float = 0.4
    # Not in the paper (False: T2M's and ST2M's training detach it): let the loss reach through the
    # code a free-running training segment feeds back as the next step's input. Detached, a
    # rollout is never taught to keep its own input usable: fed the real previous code the shipped
    # generator stepped as high as the corpus (ankle lift 10 cm), fed its own it glided (5 cm).
    feedback_gradient: bool = False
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
    # Largest factor by which the posterior's view of the target scales its travel and turn rate
    # (not in the paper; 1 = off): each training segment draws s log-uniformly in [1/F, F] and the
    # posterior reads the motion whose root turns and travels s times as fast, limbs unchanged. Its
    # z then cannot tell how far the body goes or turns, so the decoder takes it from the text.
    posterior_travel_scale: float = 1.0
    # Segmented training (§3.4): the rule that records which variant a checkpoint is. The training
    # preset may only tighten it for wall time; training.config.curriculum_config merges the two.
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

    def validate(self) -> None:
        for name in self.fields_of_type(int):
            value = getattr(self, name)
            if name != "version" and value <= 0:
                raise InputError(f"{name} must be a positive integer, got {value}")
            if value > _MAX_SIZE:
                raise InputError(f"{name} = {value} is beyond any model seqmotion builds (at most {_MAX_SIZE})")
        for name in self.fields_of_type(float):
            if getattr(self, name) < 0:
                raise InputError(f"{name} must be >= 0, got {getattr(self, name)}")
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
        if self.amplitude_root_weight > 100.0:
            raise InputError(f"amplitude_root_weight must be in [0, 100], got {self.amplitude_root_weight}")
        if not 1.0 <= self.posterior_travel_scale <= 10.0:
            raise InputError(f"posterior_travel_scale must be in [1, 10] (1 = off), got {self.posterior_travel_scale}")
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
        """The ``paper``, ``small`` or ``tiny`` sizes (:mod:`seqmotion.presets`), for the paper's model
        or one of the baselines."""
        if name not in PRESET_NAMES:
            raise InputError(f"unknown model preset {name!r}; choose one of {', '.join(PRESET_NAMES)}")
        if mode == "st2m":
            switches: dict[str, Any] = {}
        elif mode in get_args(Mode):
            switches = {"use_l2g": False, "use_transition_module": False, "lambda_trans": 0.0}
        else:
            raise InputError(f"mode must be one of {', '.join(get_args(Mode))}, got {mode!r}")
        return cls(mode=mode, **PRESETS[name].model, **switches)
