"""``seqmotion actions``: what a model can do, with example phrasings from its training texts."""

from __future__ import annotations

import argparse

from seqmotion.cli.options import add_model

# Shown per action; the model folder's vocabulary.json holds more.
EXAMPLES_SHOWN = 3


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "actions",
        help="list the actions a model knows, with example phrasings",
        description="List the actions (and referential phrasings such as 'now with the other hand') that a model "
        "was trained on, each with example texts from its training split. Texts unlike all of them get a "
        "warning from `seqmotion generate`.",
    )
    add_model(parser)
    parser.add_argument("--examples", type=int, default=EXAMPLES_SHOWN, metavar="N",
                        help=f"example phrasings per action (default {EXAMPLES_SHOWN})")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from seqmotion.errors import CheckpointError, InputError
    from seqmotion.modelio import pretrained
    from seqmotion.pipeline.vocabulary import ActionVocabulary

    if args.examples < 0:
        raise InputError(f"--examples must be >= 0, got {args.examples}")
    folder = pretrained.resolve_model_dir(args.model)
    vocabulary = ActionVocabulary.load(folder)
    if vocabulary is None:
        raise CheckpointError(f"{folder} has no vocabulary.json; write one with `seqmotion data vocabulary CORPUS "
                              f"--model {folder}`")
    for action, texts in vocabulary.examples.items():
        shown = "; ".join(f'"{t}"' for t in texts[: args.examples])
        print(f"{action.replace('_', ' ')}: {shown}" if shown else action.replace("_", " "))
    print(f"({len(vocabulary.actions)} actions; texts less similar than {vocabulary.threshold:g} to every example "
          "get a warning)")
    return 0
