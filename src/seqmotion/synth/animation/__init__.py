"""Animation vocabulary of the built-in corpus: segment labels in, joint motion out.

``animate_sequence(labels, rng, style)`` performs a sequence of
:class:`~seqmotion.data.labels.SegmentLabel` s as one continuous motion of the SMPL 22-joint
skeleton (``(T, 22, 3)`` metres, Y up, 20 fps, feet on the floor). Modules, one job each:

* ``rig``: bind pose, angle channels, forward kinematics, floor clearances;
* ``ik``: two-bone IK for legs (every frame) and arms (keyframes);
* ``easing``: easing curves, keyframe splines, envelopes;
* ``poses``: resting stances of every body state and the arm-pose vocabulary;
* ``style``: per-performance variation and smooth noise;
* ``track``: the per-segment targets performers produce;
* ``gait``: footstep engine and locomotion; ``actions``: in-place actions, jumps, composites;
  ``transitions``: changes of body state;
* ``blend``: chaining, cross-fades, IK/FK and floor contact; ``sequence``: the entry point.
"""

from seqmotion.synth.animation.blend import SequenceMotion
from seqmotion.synth.animation.sequence import PERFORMERS, animate_sequence
from seqmotion.synth.animation.style import Style, sample_style

__all__ = ["PERFORMERS", "SequenceMotion", "Style", "animate_sequence", "sample_style"]
