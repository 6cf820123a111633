"""Procedural generator of the built-in sequential text-motion corpus.

One job per module, so each part can grow without touching the others. The structured label
of a segment, the contract between them and with training and evaluation, is
:mod:`seqmotion.data.labels`.

* :mod:`~seqmotion.synth.script`: which actions a sequence shows, with body states;
* :mod:`~seqmotion.synth.animation`: how a label moves (joints on the SMPL skeleton);
* :mod:`~seqmotion.synth.grammar`: how a label is worded (captions with ``word/POS`` tokens);
* :mod:`~seqmotion.synth.plausibility`: physical checks measured on joints;
* :mod:`~seqmotion.synth.corpus`: presets, parallel generation, files and the manifest;
* :mod:`~seqmotion.synth.preview`: drawings of a few sequences for a person to look at.

Nothing is imported here, so importing one part (``animation`` from ``corpus``, say) does not
pull in the rest.
"""
