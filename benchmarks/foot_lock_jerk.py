"""What foot locking does to a generated gait: knee and ankle jerk against foot skating.

    .venv/bin/python benchmarks/foot_lock_jerk.py [--model default] [--seeds 6]

Generates "a person walks forward", "a person jogs forward" and "a person walks in a circle"
(4 s each) at seeds 0..N-1 with the lock off, then locks the same joints with each variant in
one process: the shipped eased fade over 3 and 6 frames, and the linear fade used before
(``pipeline.foot_lock._fade_share`` swapped for the row). Prints the median over the motions of
the 95th percentile of knee and ankle jerk (m/s^3) and of the GMD skating ratio
(``evaluation.metrics.foot_skating_ratio``). Real walks' knee jerk: 209-482 (Bandai, p10-p90).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
from collections.abc import Callable, Iterator

import numpy as np

from seqmotion import skeleton as sk
from seqmotion.evaluation.metrics import foot_skating_ratio
from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline, foot_lock

TEXTS = ("a person walks forward", "a person jogs forward", "a person walks in a circle")
SECONDS = 4.0


def jerk_p95(joints: np.ndarray, joint: str) -> float:
    """95th percentile over both sides' ``joint`` of the third difference's magnitude, in m/s^3."""
    values = [np.linalg.norm(np.diff(joints[:, sk.JOINT_INDEX[f"{side}_{joint}"]], n=3, axis=0), axis=-1)
              for side in ("left", "right")]
    return float(np.percentile(np.concatenate(values), 95)) * sk.FPS**3


@contextlib.contextmanager
def linear_fade() -> Iterator[None]:
    """The fade before the eased one: the correction's share falls by 1/(blend+1) per frame."""
    eased = foot_lock._fade_share
    foot_lock._fade_share = lambda left, blend: left / (blend + 1)
    try:
        yield
    finally:
        foot_lock._fade_share = eased


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="default")
    parser.add_argument("--seeds", type=int, default=6)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    pipe = SequentialMotionPipeline.from_pretrained(args.model, device="cpu")
    motions = [pipe([text], [SECONDS], GenerationOptions(seed=seed, foot_lock=False)).motions[0]
               for text in TEXTS for seed in range(args.seeds)]
    cases = [(m.joints.astype(np.float64), m.features) for m in motions]

    def lock(blend: int) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        return lambda joints, features: foot_lock.lock_feet(joints, features, blend=blend)[0]

    variants: list[tuple[str, Callable[[np.ndarray, np.ndarray], np.ndarray], contextlib.AbstractContextManager]] = [
        ("off", lambda joints, features: joints, contextlib.nullcontext()),
        ("linear fade, 3 frames (before)", lock(3), linear_fade()),
        ("eased fade, 3 frames (shipped)", lock(3), contextlib.nullcontext()),
        ("eased fade, 6 frames", lock(6), contextlib.nullcontext()),
    ]
    print(f"{len(cases)} motions: {', '.join(TEXTS)}; {SECONDS:g} s, seeds 0-{args.seeds - 1}")
    print("| foot lock | knee jerk p95 (m/s³) | ankle jerk p95 | skating ratio, median |")
    print("|---|---|---|---|")
    for name, apply, context in variants:
        with context:
            locked = [apply(joints, features) for joints, features in cases]
        print(f"| {name} | {np.median([jerk_p95(j, 'knee') for j in locked]):.0f} | "
              f"{np.median([jerk_p95(j, 'ankle') for j in locked]):.0f} | "
              f"{np.median([foot_skating_ratio(j) for j in locked]):.3f} |")


if __name__ == "__main__":
    main()
