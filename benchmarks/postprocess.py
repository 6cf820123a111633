"""Cost of the pipeline's post-processing: the skeleton projection, foot locking and the unknown-text check.

    .venv/bin/python benchmarks/postprocess.py [--batches 1 32] [--repeats 5]

Runs the shipped model's whole ``pipe(...)`` call on a 4-text script of full 196-frame segments
(as ``benchmarks/generation.py``'s "pipeline frames/s") in one process, with each post-processing
step switched on in turn, interleaving the variants within every repeat so they see the same
machine state. Reports the best of ``--repeats`` per variant and the overhead against the raw
recovered joints.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline

TEXTS = ("a person walks forward slowly", "the person turns around to the left", "he sits down on a chair",
         "then stands up and waves with the right hand")
SECONDS = 9.8


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 32])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    pipe = SequentialMotionPipeline.from_pretrained("default", device="cpu")
    project = pipe.onto_skeleton
    checker = pipe._vocabulary_checker

    def configure(variant: str) -> None:
        pipe.onto_skeleton = project if variant != "raw" else (lambda joints: np.asarray(joints, dtype=np.float32))
        pipe._vocabulary_checker = checker if variant == "+ text check" else None

    variants = ("raw", "+ skeleton", "+ foot lock", "+ text check")
    print(f"torch threads: {torch.get_num_threads()}")
    print("| batch | variant | pipeline frames/s | overhead vs raw |")
    print("|---|---|---|---|")
    for batch in args.batches:
        best = dict.fromkeys(variants, float("inf"))
        for _ in range(args.repeats):
            for variant in variants:
                configure(variant)
                started = time.perf_counter()
                options = GenerationOptions(seed=0, num_samples=batch,
                                            foot_lock=variant in ("+ foot lock", "+ text check"))
                motions = pipe(list(TEXTS), [SECONDS] * len(TEXTS), options).motions
                best[variant] = min(best[variant], time.perf_counter() - started)
        frames = batch * motions[0].num_frames
        for variant in variants:
            print(f"| {batch} | {variant} | {frames / best[variant]:,.0f} | "
                  f"{100 * (best[variant] / best['raw'] - 1):+.1f}% |")


if __name__ == "__main__":
    main()
