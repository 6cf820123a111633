"""Do generated distances and turn angles follow the labelled ones? (text following of magnitudes)

    .venv/bin/python benchmarks/label_magnitudes.py --model default --data CORPUS [--sequences 300]

Generates the first N test sequences of a built-in corpus with their real texts and durations
(sequence i with seed i) and compares, segment by segment, the labelled distance of every
locomotion segment with the distance its root travelled, and the labelled angle of every turn
with the body's peak turn (the measures of :mod:`seqmotion.evaluation.label_following`).
Prints the ratio generated / labelled (percentiles, shares below 0.7 and above 1.5, the range the
label-following check accepts), its correlation with the label, and per family.
"""

from __future__ import annotations

import argparse
import logging

import numpy as np

from seqmotion.data import load_sequential
from seqmotion.evaluation.label_following import measure_segment, sample_labels
from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline

TRAVEL_FAMILIES = ("walk", "jog", "run", "tiptoe", "walk_and_wave", "walk_sideways")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="default")
    parser.add_argument("--data", required=True, help="built-in corpus folder")
    parser.add_argument("--sequences", type=int, default=300)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    pipe = SequentialMotionPipeline.from_pretrained(args.model, device="cpu")
    distances: list[tuple[float, float, str]] = []
    angles: list[tuple[float, float]] = []
    for i, sample in enumerate(load_sequential(args.data, "test")[: args.sequences]):
        texts = [segment.caption.text for segment in sample.segments]
        seconds = [segment.length / pipe.fps for segment in sample.segments]
        motion = pipe(texts, seconds, GenerationOptions(seed=i)).motions[0]
        for span, label in zip(motion.spans, sample_labels(sample), strict=True):
            if label is None:
                continue
            measures = measure_segment(motion.joints[span.start:span.end])
            if label.distance_m is not None and label.family in TRAVEL_FAMILIES:
                travelled = float(np.hypot(measures.forward_m, measures.leftward_m))
                distances.append((label.distance_m, travelled, label.family))
            if label.angle_deg is not None:
                angles.append((float(label.angle_deg), abs(measures.peak_turn_deg)))
    print("| quantity | segments | ratio p10 / p50 / p90 | below 0.7 | above 1.5 | correlation with the label |")
    print("|---|---|---|---|---|---|")
    rows = [("distance", [(a, b) for a, b, _ in distances])]
    rows += [(f"distance: {f}", [(a, b) for a, b, g in distances if g == f])
             for f in sorted({f for *_, f in distances})]
    rows.append(("turn angle", angles))
    for name, pairs in rows:
        if len(pairs) < 2:
            continue
        values = np.array(pairs)
        ratio = values[:, 1] / values[:, 0]
        p10, p50, p90 = np.percentile(ratio, [10, 50, 90])
        print(f"| {name} | {len(pairs)} | {p10:.2f} / {p50:.2f} / {p90:.2f} | {(ratio < 0.7).mean():.2f} | "
              f"{(ratio > 1.5).mean():.2f} | {np.corrcoef(values[:, 0], values[:, 1])[0, 1]:.2f} |")


if __name__ == "__main__":
    main()
