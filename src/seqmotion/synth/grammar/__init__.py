"""Captions of the synthetic corpus: a structured label in, a HumanML3D-style caption out.

* :mod:`~seqmotion.synth.grammar.templates`: the paraphrase templates (data only);
* :mod:`~seqmotion.synth.grammar.notation`: what a template item may be, and the parser;
* :mod:`~seqmotion.synth.grammar.slots`: words computed from the label, and the renderer;
* :mod:`~seqmotion.synth.grammar.rates`: how often optional wording is used;
* :mod:`~seqmotion.synth.grammar.engine`: template compiling and :func:`describe`.

Imports point one way: notation and rates <- slots <- engine, and templates <- engine.
"""

from seqmotion.synth.grammar.engine import (
    Description,
    Split,
    describe,
    template_ids,
    test_only_template_ids,
    vocabulary_size,
)
from seqmotion.synth.grammar.rates import RATES, MentionRates

__all__ = [
    "RATES",
    "Description",
    "MentionRates",
    "Split",
    "describe",
    "template_ids",
    "test_only_template_ids",
    "vocabulary_size",
]
