"""Does the side / direction word reach what a generator reads? Linear probes on its text path.

    python benchmarks/side_probe.py CORPUS [MODEL]

For the explicitly sided segments (left / right) and the walks, jogs and runs (forward /
backward) of CORPUS's train split, a ridge-regression classifier is fitted on 80% and scored on
the other 20%, from three features of each caption: the mean frozen MiniLM token feature (the
input), the mean of the local word memory, and the fused feature F_sem at the first step (what
the prior and the decoder read). Prints one accuracy per feature and attribute.
"""

from __future__ import annotations

import logging
import sys

import numpy as np
import torch

from seqmotion.data import load_sequential
from seqmotion.data.labels import SegmentLabel
from seqmotion.pipeline import SequentialMotionPipeline

log = logging.getLogger("side_probe")
MAX_SEQUENCES = 2500


def _items(corpus: str) -> dict[str, list[tuple[str, str, str]]]:
    """(caption, previous caption, class) per attribute, from segments without a reference."""
    rows: dict[str, list[tuple[str, str, str]]] = {"side": [], "direction": []}
    for sample in load_sequential(corpus, "train")[:MAX_SEQUENCES]:
        previous = "start"
        for segment in sample.segments:
            label = SegmentLabel.from_json(segment.label)
            if label.reference is None and label.prelude is None:
                if label.spec.has_side and label.side is not None and label.side.name in ("LEFT", "RIGHT"):
                    rows["side"].append((segment.caption.text, previous, label.side.name))
                if label.family in ("walk", "jog", "run") and label.direction is not None:
                    rows["direction"].append((segment.caption.text, previous, label.direction.name))
            previous = segment.caption.text
    return rows


def _features(generator: torch.nn.Module, texts: list[str], previous: list[str]) -> dict[str, np.ndarray]:
    cache = generator._text_cache()
    out: dict[str, list[np.ndarray]] = {"token mean (input)": [], "local word memory mean": [],
                                        "fused F_sem at step 0": []}
    with torch.no_grad():
        for start in range(0, len(texts), 256):
            batch, before = texts[start:start + 256], previous[start:start + 256]
            tokens, lengths = cache.token_features(batch)
            mask = (torch.arange(tokens.shape[1])[None] < lengths[:, None]).float()[..., None]
            out["token mean (input)"].append(((tokens * mask).sum(1) / mask.sum(1)).numpy())
            words, _ = generator.local_text(tokens, lengths)
            out["local word memory mean"].append(((words * mask).sum(1) / mask.sum(1)).numpy())
            condition = generator.condition(batch, before)
            out["fused F_sem at step 0"].append(generator.fusion(condition.global_feature, condition.memory).numpy())
    return {name: np.concatenate(parts) for name, parts in out.items()}


def probe_accuracy(features: np.ndarray, classes: np.ndarray, seed: int = 0, ridge: float = 1.0) -> float:
    """Held-out accuracy of a one-vs-rest ridge classifier (80/20 split)."""
    order = np.random.default_rng(seed).permutation(len(classes))
    cut = int(0.8 * len(classes))
    train, test = order[:cut], order[cut:]
    names = sorted(set(classes))
    x = np.hstack([features, np.ones((len(features), 1))])
    targets = np.stack([(classes == n).astype(float) for n in names], axis=1)
    gram = x[train].T @ x[train] + ridge * np.eye(x.shape[1])
    weights = np.linalg.solve(gram, x[train].T @ targets[train])
    predicted = np.array(names)[np.argmax(x[test] @ weights, axis=1)]
    return float(np.mean(predicted == classes[test]))


def main(argv: list[str]) -> int:
    if len(argv) not in (1, 2):
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.WARNING)
    generator = SequentialMotionPipeline.from_pretrained(argv[1] if len(argv) > 1 else "default",
                                                         device="cpu").model.eval()
    print("| attribute | segments | feature | held-out probe accuracy |\n|---|---|---|---|")
    for attribute, items in _items(argv[0]).items():
        texts = [t for t, _, _ in items]
        previous = [p for _, p, _ in items]
        classes = np.array([c for _, _, c in items])
        for name, features in _features(generator, texts, previous).items():
            print(f"| {attribute} | {len(items)} | {name} | {probe_accuracy(features, classes):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
