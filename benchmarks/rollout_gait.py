"""Where does the stepping get lost? The generator's rollout fed real or its own snippet codes.

    .venv/bin/python benchmarks/rollout_gait.py --model MODEL --data CORPUS [--sequences 400]

For every test sequence (of the first N) whose first segment is a labelled walk or turn, runs the
generator's training forward on that segment and the next one, with the posterior's z and with
the prior's, once fed the *real* previous code at every step (teacher forcing) and once its own
(as generation is), and prints the walks' distance against their label and ankle lift per
stride, and the turns' peak angle against their label (medians). docs/training.md, "Fifth try".
"""

from __future__ import annotations

import argparse
import logging

import numpy as np
import torch

from autoencoder_turns import ankle_lift  # the same lift measure, from the script beside this one
from seqmotion.data import load_sequential
from seqmotion.evaluation.label_following import measure_segment, sample_labels
from seqmotion.model import SegmentBatch
from seqmotion.pipeline import SequentialMotionPipeline
from seqmotion.representation import features_to_joints

SOURCES = ("corpus", "real codes, posterior z", "real codes, prior z", "own codes, posterior z",
           "own codes, prior z")


def measures(joints: np.ndarray) -> tuple[float, float, float]:
    """(distance travelled m, |peak turn| degrees, ankle lift m) of a segment."""
    m = measure_segment(joints)
    return float(np.hypot(m.forward_m, m.leftward_m)), abs(m.peak_turn_deg), ankle_lift(joints)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="default")
    parser.add_argument("--data", required=True, help="built-in corpus folder")
    parser.add_argument("--sequences", type=int, default=400)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    torch.manual_seed(0)
    pipe = SequentialMotionPipeline.from_pretrained(args.model, device="cpu")
    model, normalizer = pipe.model, pipe.normalizer
    model.eval()
    rows: dict[str, list[tuple[float, list[tuple[float, float, float]]]]] = {"walk": [], "turn": []}
    for sample in load_sequential(args.data, "test")[: args.sequences]:
        label = sample_labels(sample)[0]
        if len(sample.segments) < 2 or label is None:
            continue
        kind = "walk" if label.family == "walk" and label.distance_m else "turn" if label.angle_deg else None
        if kind is None:
            continue
        pair = []
        for segment in sample.segments[:2]:
            frames = segment.length // 4 * 4
            motion = torch.tensor(normalizer.normalize(segment.features[:frames]), dtype=torch.float32)[None]
            pair.append(SegmentBatch([segment.caption.text], motion, torch.tensor([frames])))
        frames = int(pair[0].lengths[0])
        found = [measures(features_to_joints(sample.segments[0].features[:frames]))]
        with torch.no_grad():
            for teacher_forcing in (True, False):
                for use_prior in (False, True):
                    out = model.forward_pair(pair[0], pair[1], teacher_forcing=teacher_forcing, use_prior=use_prior)
                    decoded = normalizer.denormalize(out.first.motion[0, :frames].numpy())
                    found.append(measures(features_to_joints(decoded)))
        rows[kind].append((float(label.distance_m or label.angle_deg), found))
    print("| rollout | walks: distance / label | walks: ankle lift (m) | turns: angle / label |")
    print("|---|---|---|---|")
    walks = np.array([r for _, r in rows["walk"]])
    walk_labels = np.array([lab for lab, _ in rows["walk"]])
    turns = np.array([r for _, r in rows["turn"]])
    turn_labels = np.array([lab for lab, _ in rows["turn"]])
    for i, source in enumerate(SOURCES):
        print(f"| {source} | {np.median(walks[:, i, 0] / walk_labels):.2f} | {np.median(walks[:, i, 2]):.3f} | "
              f"{np.median(turns[:, i, 1] / turn_labels):.2f} |")
    print(f"\n{len(walks)} walks, {len(turns)} turns (first segments of the first {args.sequences} test sequences)")


if __name__ == "__main__":
    main()
