"""Inference: sequential texts -> one continuous motion, one-shot or streamed.

:class:`SequentialMotionPipeline` loads a model folder and generates :class:`MotionSequence`
results; :class:`GenerationSession` feeds it one text at a time; :mod:`.script` reads
``text#seconds`` scripts; :mod:`.references` reads "now with the other hand" as the explicit
text; :mod:`.slerp` is the optional boundary post-processing.
"""

from seqmotion.pipeline.motion_sequence import MotionSequence
from seqmotion.pipeline.pipeline import (
    DEFAULT_TEMPERATURE,
    MAX_NUM_SAMPLES,
    QUANTIZATIONS,
    GenerationStream,
    SequentialMotionPipeline,
    cast_rollout_bf16,
    quantize_int8,
    resolve_device,
    resolve_seed,
)
from seqmotion.pipeline.references import is_side_reference, resolve_side_reference, resolve_texts
from seqmotion.pipeline.script import (
    DEFAULT_SECONDS,
    MAX_SECONDS_PER_TEXT,
    MAX_SEGMENTS,
    MIN_SECONDS,
    ScriptItem,
    load_script,
    parse_item,
    parse_script,
)
from seqmotion.pipeline.session import GenerationSession
from seqmotion.pipeline.slerp import SLERP_WINDOW, fill_gap, fill_gaps

__all__ = [
    "DEFAULT_SECONDS",
    "DEFAULT_TEMPERATURE",
    "MAX_NUM_SAMPLES",
    "MAX_SECONDS_PER_TEXT",
    "MAX_SEGMENTS",
    "MIN_SECONDS",
    "QUANTIZATIONS",
    "SLERP_WINDOW",
    "GenerationSession",
    "GenerationStream",
    "MotionSequence",
    "ScriptItem",
    "SequentialMotionPipeline",
    "cast_rollout_bf16",
    "fill_gap",
    "fill_gaps",
    "is_side_reference",
    "load_script",
    "parse_item",
    "parse_script",
    "quantize_int8",
    "resolve_device",
    "resolve_seed",
    "resolve_side_reference",
    "resolve_texts",
]
