"""Does a model's motion autoencoder keep turn angles, distances and the feet's lift? (docs/training.md)

    .venv/bin/python benchmarks/autoencoder_turns.py --model MODEL --data CORPUS [--sequences 600]
        [--generator-decoder]

Encodes and decodes the first N test sequences of a built-in corpus with the autoencoder of
MODEL (a model folder, or one holding only the autoencoder stage; ``autoencoder.safetensors``,
the autoencoder stage's weights; with ``--generator-decoder``, the decoder the generator stage
fine-tuned, which is the one generation uses) and compares, segment by segment, what the decoded joints show
with what the corpus's own joints show: the body's peak turn of every labelled turn (median per
labelled angle), the distance of every walk, jog and run, and the ankles' lift; then the label
checker (``seqmotion.evaluation.label_following``) on both: the decoded motion's score bounds what
any generator on this autoencoder can reach. Prints two tables.
"""

from __future__ import annotations

import argparse
import logging

import numpy as np
import torch

from seqmotion.data import load_sequential
from seqmotion.evaluation.label_following import LabelFollowing, check_motion, measure_segment, sample_labels
from seqmotion.model import ModelConfig, MotionAutoencoder
from seqmotion.modelio import pretrained
from seqmotion.modelio.checkpoint import load_weights
from seqmotion.representation import features_to_joints
from seqmotion.skeleton import JOINT_INDEX

ANKLES = [JOINT_INDEX["left_ankle"], JOINT_INDEX["right_ankle"]]
TRAVEL_FAMILIES = ("walk", "jog", "run")


def ankle_lift(joints: np.ndarray) -> float:
    """Mean over both ankles of their height range (m) in a segment."""
    heights = joints[:, ANKLES, 1]
    return float((heights.max(axis=0) - heights.min(axis=0)).mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="default")
    parser.add_argument("--data", required=True, help="built-in corpus folder")
    parser.add_argument("--sequences", type=int, default=600)
    parser.add_argument("--generator-decoder", action="store_true",
                        help="decode with the generator stage's decoder (trained on at a tenth of the learning rate)")
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    folder = pretrained.resolve_model_dir(args.model)
    autoencoder = MotionAutoencoder(ModelConfig.load(folder / pretrained.MODEL_CONFIG_FILE))
    autoencoder.load_state_dict(load_weights(folder / pretrained.AUTOENCODER_FILE))
    if args.generator_decoder:
        generator = load_weights(folder / pretrained.GENERATOR_FILE)
        autoencoder.decoder.load_state_dict({key.removeprefix("autoencoder.decoder."): value
                                             for key, value in generator.items()
                                             if key.startswith("autoencoder.decoder.")})
    autoencoder.eval()
    normalizer = pretrained.load_normalizer(folder)
    turns, distances, lifts, errors = [], [], [], []
    corpus_labels, decoded_labels = LabelFollowing(), LabelFollowing()
    for sample in load_sequential(args.data, "test")[: args.sequences]:
        features = sample.concatenated_features()
        usable = len(features) // 4 * 4
        normalised = torch.tensor(normalizer.normalize(features[:usable]), dtype=torch.float32)[None]
        with torch.no_grad():
            decoded = autoencoder.decode(autoencoder.encode(normalised, apply_dropout=False))[0].numpy()
        errors.append(float(np.abs(decoded - normalised[0].numpy()).mean()))
        original = features_to_joints(features[:usable])
        rebuilt = features_to_joints(normalizer.denormalize(decoded))
        labels = sample_labels(sample)
        starts = np.cumsum([0, *sample.segment_lengths[:-1]]).tolist()
        corpus_labels.merge(check_motion(original, starts, labels)[0])
        decoded_labels.merge(check_motion(rebuilt, starts, labels)[0])
        start = 0
        for segment, label in zip(sample.segments, labels, strict=True):
            end = min(start + segment.length, usable)
            if label is not None and end - start > 8:
                before, after = measure_segment(original[start:end]), measure_segment(rebuilt[start:end])
                if label.angle_deg is not None:
                    turns.append((label.angle_deg, abs(before.peak_turn_deg), abs(after.peak_turn_deg)))
                if label.distance_m is not None and label.family in TRAVEL_FAMILIES:
                    distances.append((np.hypot(before.forward_m, before.leftward_m),
                                      np.hypot(after.forward_m, after.leftward_m)))
                    lifts.append((ankle_lift(original[start:end]), ankle_lift(rebuilt[start:end])))
            start += segment.length
    print("| measure | segments | corpus | decoded |")
    print("|---|---|---|---|")
    values = np.array(turns)
    for angle in sorted(set(values[:, 0])):
        chosen = values[values[:, 0] == angle]
        print(f"| turn of {angle:.0f}° (median peak, °) | {len(chosen)} | {np.median(chosen[:, 1]):.0f} | "
              f"{np.median(chosen[:, 2]):.0f} |")
    travel, lift = np.array(distances), np.array(lifts)
    print(f"| walk / jog / run distance (median decoded / corpus) | {len(travel)} | 1.00 | "
          f"{np.median(travel[:, 1] / travel[:, 0]):.2f} |")
    print(f"| ankle lift (median, m) | {len(lift)} | {np.median(lift[:, 0]):.3f} | {np.median(lift[:, 1]):.3f} |")
    print(f"| reconstruction L1 (normalised, mean) | {len(errors)} | | {np.mean(errors):.4f} |")
    print()
    print("| label following: every check right | segments | corpus | decoded |")
    print("|---|---|---|---|")
    print(f"| overall | {corpus_labels.total['overall']} | {corpus_labels.accuracies()['overall']:.3f} | "
          f"{decoded_labels.accuracies()['overall']:.3f} |")
    corpus_families, decoded_families = corpus_labels.family_accuracies(), decoded_labels.family_accuracies()
    for family in sorted(decoded_families, key=lambda name: (decoded_families[name], name)):
        if decoded_families[family] < 0.9:
            print(f"| {family} | {decoded_labels.family_total[family]} | {corpus_families[family]:.3f} | "
                  f"{decoded_families[family]:.3f} |")


if __name__ == "__main__":
    main()
