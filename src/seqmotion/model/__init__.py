"""Networks and losses of the sequential text-to-motion model (Li et al., ICCV 2023, §3).

One module per part of the paper: :mod:`.autoencoder` (snippet codes), :mod:`.text` (frozen
encoders, feature cache, BiGRU), :mod:`.fusion` (L2G fusion, Eq. 1-2), :mod:`.vae` (temporal
VAE), :mod:`.transition` (transition reasoning, Eq. 3-4), :mod:`.losses` (Eq. 5-6),
:mod:`.length` (text-to-length) and :mod:`.generator`, which ties them together.
"""

from seqmotion.model.autoencoder import (
    AutoencoderLosses,
    AutoencoderOutput,
    DecoderRefinementLosses,
    MotionAutoencoder,
    autoencoder_loss,
    decoder_refinement_loss,
)
from seqmotion.model.config import CONFIG_VERSION, PRESET_NAMES, ModelConfig
from seqmotion.model.generator import (
    MAX_TEMPERATURE,
    START_TEXT,
    GeneratedSegment,
    PairOutput,
    SegmentBatch,
    SegmentPrediction,
    SequentialMotionGenerator,
    TextConditioning,
    check_temperature,
    join_texts,
)
from seqmotion.model.length import LengthEstimator, length_loss, sample_num_snippets
from seqmotion.model.losses import GeneratorLosses
from seqmotion.model.text_cache import FrozenTextFeatureCache, build_text_feature_cache
from seqmotion.model.text_encoders import ClipTextEncoder, GloveTokenEncoder, MiniLMEncoder

__all__ = [
    "CONFIG_VERSION",
    "MAX_TEMPERATURE",
    "PRESET_NAMES",
    "START_TEXT",
    "AutoencoderLosses",
    "AutoencoderOutput",
    "ClipTextEncoder",
    "DecoderRefinementLosses",
    "FrozenTextFeatureCache",
    "GeneratedSegment",
    "GeneratorLosses",
    "GloveTokenEncoder",
    "LengthEstimator",
    "MiniLMEncoder",
    "ModelConfig",
    "MotionAutoencoder",
    "PairOutput",
    "SegmentBatch",
    "SegmentPrediction",
    "SequentialMotionGenerator",
    "TextConditioning",
    "autoencoder_loss",
    "build_text_feature_cache",
    "check_temperature",
    "decoder_refinement_loss",
    "join_texts",
    "length_loss",
    "sample_num_snippets",
]
