"""Quality check of a trained model on the corpus test split: fluency, context and label following.

    python -m seqmotion.evaluation.quality --model default --data CORPUS [--max-sequences N]

For every test sequence the model gets the real texts and the real segment durations, and
the generated motion is compared with the real one on:

* **transition fluency** (paper Eq. 7, the official code's definition): mean over the 263
  normalised dimensions of |x[b-1] - x[b]| at every text boundary b, both normalised as the
  models are (the dataset's Mean, its Std with T2M's feature weights, as in
  :func:`~seqmotion.training.datasets.training_normalizer`; the same as ``seqmotion evaluate``);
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

import argparse
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from seqmotion.cli.options import add_refined_decoder, add_resolve_references, add_temperature
from seqmotion.data import SequentialSample, load_sequential
from seqmotion.errors import InputError, SeqmotionError
from seqmotion.evaluation.context import ContextResult, check_sequence
from seqmotion.evaluation.label_following import evaluate_label_following, pipeline_generator, sample_labels
from seqmotion.evaluation.transitions import transition_fluency
from seqmotion.model import check_temperature
from seqmotion.pipeline.pipeline import DEFAULT_TEMPERATURE, SequentialMotionPipeline
from seqmotion.representation import Normalizer, features_to_joints
from seqmotion.training.datasets import training_normalizer

log = logging.getLogger(__name__)


def _boundaries(lengths: Sequence[int]) -> list[int]:
    return [0, *np.cumsum(lengths)[:-1].tolist()]


def sample_spread(pipeline: SequentialMotionPipeline, samples: Sequence[SequentialSample], normalizer: Normalizer,
                  seed: int = 0, joint_decoding: bool = True, slerp: bool = False,
                  temperature: float = DEFAULT_TEMPERATURE, resolve_references: bool = True) -> float:
    """Mean distance per frame between two samples of each script, in normalised feature units."""
    distances = []
    for index, sample in enumerate(samples):
        texts = [segment.caption.text for segment in sample.segments]
        seconds = [segment.length / pipeline.fps for segment in sample.segments]
        first, second = pipeline.generate(texts, seconds, seed=seed + index, num_samples=2,
                                          joint_decoding=joint_decoding, slerp=slerp, temperature=temperature,
                                          resolve_references=resolve_references)
        difference = normalizer.normalize(first.features) - normalizer.normalize(second.features)
        distances.append(np.linalg.norm(difference, axis=-1).mean())
    return float(np.mean(distances))


def evaluate_quality(pipeline: SequentialMotionPipeline, samples: Sequence[SequentialSample],
                     normalizer: Normalizer, seed: int = 0, joint_decoding: bool = True, slerp: bool = False,
                     temperature: float = DEFAULT_TEMPERATURE, resolve_references: bool = True,
                     spread_sequences: int = 50, label_seeds: int = 5, data_root: str | Path | None = None) -> dict:
    """Transition fluency, context accuracy, label following and sample spread of ``pipeline``.

    The first three are also reported for the real motions. ``data_root`` is the corpus folder
    (for the held-out template row; without it that row is empty); ``label_seeds`` 0 skips the
    label following.
    """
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
        motion = pipeline(texts, seconds, seed=seed + index, joint_decoding=joint_decoding, slerp=slerp,
                          temperature=temperature, resolve_references=resolve_references)
        bounds = [span.start for span in motion.spans]
        generated_fluency += transition_fluency(motion.features, bounds, normalizer)
        generated_context += check_sequence(motion.joints, bounds, labels)
    real_tf, generated_tf = float(np.mean(real_fluency)), float(np.mean(generated_fluency))
    spread_samples = samples[:spread_sequences]
    spread = (sample_spread(pipeline, spread_samples, normalizer, seed, joint_decoding, slerp, temperature,
                            resolve_references) if spread_samples else float("nan"))
    label_following = None
    if label_seeds:
        generate = pipeline_generator(pipeline, joint_decoding=joint_decoding, slerp=slerp, temperature=temperature,
                                      resolve_references=resolve_references)
        # Seed s of sequence i is seed + 1000 s + i, so the first seed repeats the motions above.
        report = evaluate_label_following(samples, data_root, generate, [seed + 1000 * s for s in range(label_seeds)])
        label_following = report.as_dict()
    return {
        "sequences": len(samples),
        "temperature": temperature,
        "resolve_references": resolve_references,
        "refined_decoder": pipeline.refined_decoder,
        "transitions": len(generated_fluency),
        "transition_fluency": {"real": real_tf, "generated": generated_tf, "ratio": generated_tf / real_tf},
        "context": {"real": real_context.as_dict(), "generated": generated_context.as_dict()},
        "sample_spread": {"sequences": len(spread_samples), "generated": spread},
        "label_following": label_following,
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m seqmotion.evaluation.quality", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="default", help="model folder or 'default'")
    parser.add_argument("--data", type=Path, required=True, help="built-in corpus folder (seqmotion data synth)")
    parser.add_argument("--split", default="test")
    parser.add_argument("--max-sequences", type=int, default=None, help="evaluate only the first N sequences")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument("--segment-decoding", action="store_true",
                        help="decode every segment on its own (the official decoding) instead of jointly")
    parser.add_argument("--slerp", action="store_true", help="the official Slerp at every boundary")
    add_temperature(parser, DEFAULT_TEMPERATURE)  # what users of the pipeline get
    add_resolve_references(parser)
    add_refined_decoder(parser)
    parser.add_argument("--spread-sequences", type=int, default=50, metavar="N",
                        help="sequences whose two samples measure the sample spread (default 50; 0 skips it)")
    parser.add_argument("--label-seeds", type=int, default=5, metavar="N",
                        help="seeds over which label following is measured (default 5; 0 skips it)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        temperature = check_temperature(args.temperature)  # spread_sequences: evaluate_quality checks it
        pipeline = SequentialMotionPipeline.from_pretrained(args.model, device="cpu",
                                                            refined_decoder=not args.no_refined_decoder)
        samples = load_sequential(args.data, args.split)
        if args.max_sequences is not None:
            samples = samples[: args.max_sequences]
        if not samples:
            raise InputError(f"no {args.split} sequences in {args.data}")
        report = evaluate_quality(pipeline, samples, training_normalizer(args.data), seed=args.seed,
                                  joint_decoding=not args.segment_decoding, slerp=args.slerp,
                                  temperature=temperature, resolve_references=not args.no_resolve_references,
                                  spread_sequences=args.spread_sequences, label_seeds=args.label_seeds,
                                  data_root=args.data)
    except SeqmotionError as exc:
        print(f"quality: error: {exc}", file=sys.stderr)
        return 2
    text = json.dumps(report, indent=2)
    print(text)
    if args.json is not None:
        from seqmotion.fileio import atomic_write

        with atomic_write(args.json) as handle:
            handle.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
