"""Inference: sequential texts -> one continuous motion, one-shot or streamed.

:class:`SequentialMotionPipeline` loads a model folder; calling it with texts and
:class:`GenerationOptions` returns a :class:`GenerationOutput` of :class:`MotionSequence`
samples; :class:`GenerationSession` feeds it one text at a time. Inside: :mod:`.stream` (the
engine both drive), :mod:`.script` (``text#seconds`` scripts), :mod:`.references` ("now with
the other hand"), :mod:`.slerp` (boundary post-processing), :mod:`.joints` and
:mod:`.foot_lock` (features to output joints), :mod:`.vocabulary` (unknown-text warnings).
"""

from seqmotion.pipeline.motion_sequence import GenerationOutput, MotionSequence
from seqmotion.pipeline.options import GenerationOptions
from seqmotion.pipeline.pipeline import SequentialMotionPipeline
from seqmotion.pipeline.script import ScriptItem, load_script, parse_script
from seqmotion.pipeline.session import GenerationSession

__all__ = [
    "GenerationOptions",
    "GenerationOutput",
    "GenerationSession",
    "MotionSequence",
    "ScriptItem",
    "SequentialMotionPipeline",
    "load_script",
    "parse_script",
]
