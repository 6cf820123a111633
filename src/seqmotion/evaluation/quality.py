"""Quality check of a trained model on the corpus test split: fluency, context and label following.

    seqmotion quality --model default --data CORPUS [--max-sequences N]

For every test sequence the model gets the real texts and the real segment durations, and
the generated motion is compared with the real one on:

* **transition fluency** (paper Eq. 7, the official code's definition): mean over the 263
  normalised dimensions of |x[b-1] - x[b]| at every text boundary b, both normalised as the
  models are (the dataset's Mean, its Std with T2M's feature weights, as in
  :func:`~seqmotion.data.folders.training_normalizer`; the same as ``seqmotion evaluate``);
  reported for real and generated motions and as their ratio;
* **context accuracy** (see :mod:`seqmotion.evaluation.context`): on segments whose right
  performance depends on the previous text, is the final body state right (pelvis height,
  knees, thighs), and does "the other hand" move the opposite wrist. The same checker is run
  on the real motions, whose accuracy bounds what the checker can tell;
* **label following** (see :mod:`seqmotion.evaluation.label_following`): on every segment, is
  every attribute its structured label fixes right (action, direction, side, distance, turn
  angle, final state), over ``label_seeds`` seeds (mean ± 95% CI), with the segments whose
  captions come from test-only templates as a separate row;
* **sample spread**: how different two samples of the same script are (mean per-frame distance
  between their normalised features, over the first ``spread_sequences`` sequences). It has
  no target; it shows what a lower sampling ``temperature`` costs in variety.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from seqmotion.data import SequentialSample
from seqmotion.errors import InputError
from seqmotion.evaluation.context import ContextResult, check_sequence
from seqmotion.evaluation.label_following import evaluate_label_following, pipeline_generator, sample_labels
from seqmotion.evaluation.transitions import transition_fluency
from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline
from seqmotion.representation import Normalizer, features_to_joints

log = logging.getLogger(__name__)


def _boundaries(lengths: Sequence[int]) -> list[int]:
    return [0, *np.cumsum(lengths)[:-1].tolist()]


def sample_spread(pipeline: SequentialMotionPipeline, samples: Sequence[SequentialSample], normalizer: Normalizer,
                  options: GenerationOptions) -> float:
    """Mean distance per frame between two samples of each script, in normalised feature units
    (sequence i generated with seed ``options.seed + i``, two samples in one batch)."""
    distances = []
    for index, sample in enumerate(samples):
        texts = [segment.caption.text for segment in sample.segments]
        seconds = [segment.length / pipeline.fps for segment in sample.segments]
        first, second = pipeline(texts, seconds, options.replace(seed=options.seed + index, num_samples=2)).motions
        difference = normalizer.normalize(first.features) - normalizer.normalize(second.features)
        distances.append(np.linalg.norm(difference, axis=-1).mean())
    return float(np.mean(distances))


def evaluate_quality(pipeline: SequentialMotionPipeline, samples: Sequence[SequentialSample],
                     normalizer: Normalizer, options: GenerationOptions | None = None,
                     spread_sequences: int = 50, label_seeds: int = 5, data_root: str | Path | None = None) -> dict:
    """Transition fluency, context accuracy, label following and sample spread of ``pipeline``.

    Sequence i is generated with seed ``options.seed + i`` (one sample each; ``options`` default:
    the pipeline's defaults, seed 0). The first three are also reported for the real motions.
    ``data_root`` is the corpus folder
    (for the held-out template row; without it that row is empty); ``label_seeds`` 0 skips the
    label following.
    """
    options = GenerationOptions.of(options).with_seed()
    if options.num_samples != 1:
        raise InputError("evaluate_quality generates one sample per sequence: use num_samples=1")
    seed = options.seed
    if spread_sequences < 0:
        raise InputError(f"spread_sequences must be >= 0, got {spread_sequences}")
    if label_seeds < 0:
        raise InputError(f"label_seeds must be >= 0, got {label_seeds}")
    real_fluency: list[float] = []
    generated_fluency: list[float] = []
    real_context = ContextResult()
    generated_context = ContextResult()
    for index, sample in enumerate(samples):
        labels = sample_labels(sample)
        real_features = sample.concatenated_features()
        real_bounds = _boundaries(sample.segment_lengths)
        real_fluency += transition_fluency(real_features, real_bounds, normalizer)
        real_context += check_sequence(features_to_joints(real_features), real_bounds, labels)

        texts = [segment.caption.text for segment in sample.segments]
        seconds = [segment.length / pipeline.fps for segment in sample.segments]
        motion = pipeline(texts, seconds, options.replace(seed=seed + index)).motions[0]
        bounds = [span.start for span in motion.spans]
        generated_fluency += transition_fluency(motion.features, bounds, normalizer)
        generated_context += check_sequence(motion.joints, bounds, labels)
    real_tf, generated_tf = float(np.mean(real_fluency)), float(np.mean(generated_fluency))
    spread_samples = samples[:spread_sequences]
    spread = sample_spread(pipeline, spread_samples, normalizer, options) if spread_samples else float("nan")
    label_following = None
    if label_seeds:
        generate = pipeline_generator(pipeline, options)
        # Seed s of sequence i is seed + 1000 s + i, so the first seed repeats the motions above.
        report = evaluate_label_following(samples, data_root, generate, [seed + 1000 * s for s in range(label_seeds)])
        label_following = report.as_dict()
    return {
        "sequences": len(samples),
        "temperature": options.temperature,
        "resolve_references": options.resolve_references,
        "refined_decoder": pipeline.refined_decoder,
        "transitions": len(generated_fluency),
        "transition_fluency": {"real": real_tf, "generated": generated_tf, "ratio": generated_tf / real_tf},
        "context": {"real": real_context.as_dict(), "generated": generated_context.as_dict()},
        "sample_spread": {"sequences": len(spread_samples), "generated": spread},
        "label_following": label_following,
    }
