"""``seqmotion quality``: fluency, context and label following of a model on the corpus test split.

    seqmotion quality --model default --data CORPUS [--max-sequences N] [--json FILE]

Every test sequence is generated whole from its real texts and durations (sequence i with seed
``--seed + i``); :mod:`seqmotion.evaluation.quality` defines what is measured. Prints the
figures as JSON, and writes them to ``--json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from seqmotion.cli.options import (
    add_generation_options,
    add_label_seeds,
    add_model,
    add_refined_decoder,
    declare_outputs,
    generation_options,
)
from seqmotion.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "quality", help="transition fluency, context accuracy and label following on the corpus test split",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_model(parser)
    parser.add_argument("--data", type=Path, required=True, help="built-in corpus folder (seqmotion data synth)")
    parser.add_argument("--split", default="test", help="which split's sequences (default test)")
    parser.add_argument("--max-sequences", type=int, default=None, metavar="N",
                        help="evaluate only the first N sequences")
    add_generation_options(parser)  # what users of the pipeline get
    add_refined_decoder(parser)
    parser.add_argument("--spread-sequences", type=int, default=50, metavar="N",
                        help="sequences whose two samples measure the sample spread (default 50; 0 skips it)")
    add_label_seeds(parser)
    parser.add_argument("--json", type=Path, default=None, metavar="FILE", help="also write the figures here")
    declare_outputs(parser, json="file")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from seqmotion.data import load_sequential
    from seqmotion.data.folders import training_normalizer
    from seqmotion.evaluation.quality import evaluate_quality
    from seqmotion.fileio import write_text
    from seqmotion.pipeline import SequentialMotionPipeline

    options = generation_options(args)  # before the slow loads
    if args.max_sequences is not None and args.max_sequences < 1:
        raise InputError(f"--max-sequences must be >= 1, got {args.max_sequences}")
    pipeline = SequentialMotionPipeline.from_pretrained(args.model, device="cpu",
                                                        refined_decoder=not args.no_refined_decoder)
    samples = load_sequential(args.data, args.split)
    if args.max_sequences is not None:
        samples = samples[: args.max_sequences]
    if not samples:
        raise InputError(f"no {args.split} sequences in {args.data}")
    report = evaluate_quality(pipeline, samples, training_normalizer(args.data), options,
                              spread_sequences=args.spread_sequences, label_seeds=args.label_seeds,
                              data_root=args.data)
    text = json.dumps(report, indent=2)
    print(text)
    if args.json is not None:
        write_text(args.json, text + "\n")
    return 0
