"""``seqmotion experiments paper-tables``: train what is missing, evaluate, write the paper's tables.

See :mod:`seqmotion.experiments.paper_tables` for the budgets and the work folder's layout.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from seqmotion.cli.options import add_threads, add_word_features, declare_outputs, parse_named_models
from seqmotion.presets import PRESETS


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("experiments", help="reproduce the paper's tables on a dataset",
                                   description="Experiments that reproduce the paper's tables.")
    commands = parser.add_subparsers(dest="experiment", metavar="EXPERIMENT", required=True)
    tables = commands.add_parser(
        "paper-tables", help="Tables 2, 4 and 5: baselines, ablations and K, trained and evaluated",
        description="Train the evaluator, the shared autoencoder and every generator variant that the work folder "
        "lacks, evaluate every row with the paper's protocol and write the tables as Markdown. Rerunning continues "
        "where a killed run stopped.",
    )
    tables.add_argument("--data", type=Path, required=True, metavar="DIR",
                        help="sequential dataset (the built-in corpus, BABEL-TEACH, STDM)")
    tables.add_argument("--budget", choices=sorted(p.budget_name for p in PRESETS.values()), default="cpu",
                        help="cpu: small sizes, short equal training, 5 replications (~2 h on 2 cores); "
                        "full: the paper's sizes and recipes, 20 replications (a GPU); tiny: seconds, for tests")
    tables.add_argument("--work", type=Path, required=True, metavar="DIR",
                        help="folder for the trained evaluator, autoencoder, variants and per-row results")
    tables.add_argument("--out", type=Path, default=Path("docs/results.md"), metavar="FILE.md",
                        help="the report (default docs/results.md)")
    tables.add_argument("--also", action="append", default=[], metavar="NAME=RUN",
                        help="evaluate an already trained model too, as an extra row NAME of Table 2 (repeatable)")
    add_threads(tables)
    add_word_features(tables)
    declare_outputs(tables, out="file", work="folder")
    tables.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import torch

    from seqmotion.experiments.paper_tables import PaperTables, budget_named

    if args.threads is not None:
        torch.set_num_threads(args.threads)
    experiment = PaperTables(args.data, args.work, budget_named(args.budget), args.word_features,
                             None if args.glove_dir is None else str(args.glove_dir),
                             also=parse_named_models(args.also))
    report = experiment.run(args.out)
    print(report)
    return 0
