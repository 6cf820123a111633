"""``seqmotion evaluate``: the paper's metrics for a model (and baselines) on a dataset's test pairs.

    seqmotion evaluate --model default --data CORPUS [--baseline T2M=RUN ...] [--replications 20]

Prints a Markdown table with the rows "Real motions", the model and every ``--baseline`` (see
:mod:`seqmotion.evaluation.protocol` for the protocol and the metrics), and writes it with
``--out`` (Markdown) / ``--json``. The evaluator is a folder trained with ``seqmotion train
evaluator`` (default: ``DATA/evaluator``; for a built-in corpus without one, the evaluator
shipped with the package, trained on the default corpus), or T2M's official ``finest.tar`` with ``--glove-dir``
and ``--evaluator-meta`` (the folder with the official ``mean.npy`` / ``std.npy``).
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

from seqmotion.cli.options import (
    add_clip_source,
    add_generation_options,
    add_label_seeds,
    add_model,
    add_refined_decoder,
    add_threads,
    add_word_features,
    declare_outputs,
    generation_options,
    parse_named_models,
    positive_int,
    text_encoder_sources,
)
from seqmotion.errors import CheckpointError, InputError

log = logging.getLogger(__name__)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evaluate", help="R-precision, FID, transition fluency, ... of a model on a dataset's test pairs",
        description="Evaluate a model (and baselines) on the adjacent test pairs of a sequential dataset with the "
        "paper's protocol; every metric is the mean ± 95%% CI over --replications.",
    )
    add_model(parser, "model folder to evaluate, or 'default' for the shipped model")
    parser.add_argument("--data", type=Path, required=True, metavar="DIR",
                        help="sequential dataset with a test split (the built-in corpus, BABEL-TEACH, STDM)")
    parser.add_argument("--split", default="test", help="which split's adjacent pairs to evaluate (default test)")
    parser.add_argument("--baseline", action="append", default=[], metavar="NAME=RUN",
                        help="another model folder to evaluate as a row NAME (repeatable)")
    parser.add_argument("--evaluator", type=Path, default=None, metavar="PATH",
                        help="evaluator folder (seqmotion train evaluator) or T2M's finest.tar "
                        "(default DATA/evaluator, else for a built-in corpus the shipped one)")
    parser.add_argument("--evaluator-meta", type=Path, default=None, metavar="DIR",
                        help="with an official finest.tar: the folder holding its mean.npy and std.npy")
    add_word_features(parser)
    add_clip_source(parser)
    parser.add_argument("--replications", type=positive_int, default=20, help="replications per metric (default 20)")
    parser.add_argument("--mm-repeats", type=positive_int, default=30,
                        help="generations per text for MultiModality (default 30, the official value)")
    parser.add_argument("--protocol", choices=("seqmotion", "official"), default="seqmotion",
                        help="'official': the official evaluation's choices throughout: the evaluator text is the "
                        "joined tokens cropped to 40 (ours: 20 per text), --slerp interpolates every dim "
                        "linearly (ours slerps the rotations), every segment is decoded on its own, "
                        "temperature 1 (docs/official-checkpoints.md)")
    # The paper's protocol decodes every segment on its own and samples at temperature 1.
    add_generation_options(parser, decoding="segment")
    add_refined_decoder(parser)
    add_label_seeds(parser)
    add_threads(parser)
    parser.add_argument("--out", type=Path, default=None, metavar="FILE.md", help="also write the table here")
    parser.add_argument("--json", type=Path, default=None, metavar="FILE", help="write every estimate as JSON")
    declare_outputs(parser, out="file", json="file")
    parser.set_defaults(func=run)


def _load_evaluator(args: argparse.Namespace):
    from seqmotion.data import load_mean_std
    from seqmotion.data.sequential import corpus_identity
    from seqmotion.evaluation.evaluator import load_evaluator, load_official_checkpoint
    from seqmotion.evaluation.word_features import build_word_features
    from seqmotion.representation import Normalizer

    path, shipped = _evaluator_location(args)
    words = build_word_features(args.word_features, None if args.glove_dir is None else str(args.glove_dir))
    if path.is_file():
        if args.word_features != "glove" or args.evaluator_meta is None:
            raise InputError("an official evaluator checkpoint needs --word-features glove --glove-dir DIR and "
                             "--evaluator-meta DIR (its mean.npy / std.npy)")
        mean, std = load_mean_std(args.evaluator_meta, mean_file="mean.npy", std_file="std.npy")
        return load_official_checkpoint(path), Normalizer(mean, std), words
    if not path.is_dir():
        raise CheckpointError(f"no evaluator at {path}: train one with `seqmotion train evaluator --data "
                              f"{args.data} --out {path}` or pass --evaluator")
    evaluator, normalizer, metadata = load_evaluator(path, words.identifier)
    if shipped:
        _check_shipped_evaluator_fits(metadata, corpus_identity(args.data))
    return evaluator, normalizer, words


def _evaluator_location(args: argparse.Namespace) -> tuple[Path, bool]:
    """(evaluator path, whether it is the shipped one): --evaluator, DATA/evaluator, or for a built-in
    corpus the evaluator shipped with the package."""
    from seqmotion.data.sequential import corpus_identity
    from seqmotion.modelio import pretrained

    if args.evaluator is not None:
        return args.evaluator, False
    local = args.data / "evaluator"
    if local.exists() or corpus_identity(args.data) is None or not pretrained.default_evaluator_dir().is_dir():
        return local, False
    return pretrained.default_evaluator_dir(), True


def _check_shipped_evaluator_fits(metadata: dict, identity: dict | None) -> None:
    trained_on = metadata["extra"].get("data", {}).get("corpus")
    described = "the built-in corpus" if not trained_on else (
        f"the built-in corpus (generator version {trained_on['generator_version']}, preset "
        f"{trained_on['preset']!r}, seed {trained_on['seed']})")
    log.info("using the shipped evaluator, trained on %s; pass --evaluator to use another", described)
    if trained_on and identity and trained_on["generator_version"] != identity["generator_version"]:
        log.warning("the shipped evaluator was trained on corpus generator version %s, --data is version %s: "
                    "FID and R-precision are comparable only between runs on one version; train a matching "
                    "evaluator with `seqmotion train evaluator`", trained_on["generator_version"],
                    identity["generator_version"])


def run(args: argparse.Namespace) -> int:
    import contextlib

    from seqmotion.fileio import folder_lock

    # One evaluation writes its report folder at a time (the table and the JSON of one run).
    folders = sorted({path.parent for path in (args.out, args.json) if path is not None})
    with contextlib.ExitStack() as locks:
        for folder in folders:
            locks.enter_context(folder_lock(folder, "evaluate"))
        return _evaluate(args)


def _evaluate(args: argparse.Namespace) -> int:
    import torch

    from seqmotion.data import load_sequential
    from seqmotion.data.folders import training_normalizer
    from seqmotion.evaluation.label_following import evaluate_label_following, pipeline_generator
    from seqmotion.evaluation.protocol import (
        EvaluatorEmbedder,
        ModelPairSource,
        Protocol,
        ProtocolConfig,
        estimates_to_json,
        format_table,
        load_test_pairs,
    )
    from seqmotion.fileio import write_text
    from seqmotion.model.config import ModelConfig
    from seqmotion.modelio import pretrained
    from seqmotion.pipeline import SequentialMotionPipeline

    official = args.protocol == "official"
    options = generation_options(args, linear_slerp=official)  # before the slow loads
    if official and (options.decoding == "joint" or options.temperature != 1.0):
        raise InputError("--protocol official decodes every segment on its own at temperature 1: drop "
                         "--decoding joint / --temperature")
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    if not args.data.is_dir():
        raise InputError(f"--data folder not found: {args.data}")
    models = [("Ours", args.model), *parse_named_models(args.baseline, '--baseline')]
    folders = [(name, pretrained.resolve_model_dir(run)) for name, run in models]
    for name, folder in folders:  # refuse a checkpoint of another representation before any work
        config = ModelConfig.load(folder / pretrained.MODEL_CONFIG_FILE)
        if config.feature_dim != 263:
            raise CheckpointError(f"{name} ({folder}) was trained on {config.feature_dim}-d features; the "
                                  "evaluation needs HumanML3D's 263-d representation")
    protocol_config = ProtocolConfig(replications=args.replications, mm_repeats=args.mm_repeats,
                                     mm_times=min(10, args.mm_repeats), seed=options.seed)
    evaluator, normalizer, words = _load_evaluator(args)
    pairs = load_test_pairs(str(args.data), args.split, min_pairs=protocol_config.batch_size,
                            official_text_crop=official)
    samples = load_sequential(args.data, args.split)
    # Label following needs the built-in corpus's structured labels; other data skips it.
    labelled = samples if samples and all(seg.label is not None for s in samples for seg in s.segments) else []
    protocol = Protocol(pairs, EvaluatorEmbedder(evaluator, normalizer, words), training_normalizer(args.data),
                        protocol_config)
    rows = {"Real motions": protocol.evaluate_real()}
    label_tables: dict[str, str] = {}
    label_json: dict[str, object] = {}
    for name, folder in folders:
        pipe = SequentialMotionPipeline.from_pretrained(folder, device="cpu",
                                                        refined_decoder=not args.no_refined_decoder,
                                                        **text_encoder_sources(args))
        source = ModelPairSource(pipe, options, batch_of_one=official)
        log.info("evaluating %s (%s) on %d test pairs, %d replications", name, folder, len(pairs),
                 protocol_config.replications)
        # What differs from the paper's model is part of what was measured: say so in the row's name.
        notes = [f"temperature {options.temperature:g}"] if options.temperature != 1.0 else []
        notes += ["refined decoder"] if pipe.refined_decoder else []
        row = f"{name} ({', '.join(notes)})" if notes else name
        rows[row] = protocol.evaluate(source.generate)
        if args.label_seeds and labelled:
            # Whole sequences as a user's pipeline generates them: the row's options, but the
            # pipeline's own (rotation) Slerp; the official protocol's linear one is for its pairs.
            generate = pipeline_generator(pipe, options.replace(linear_slerp=False))
            report = evaluate_label_following(labelled, args.data, generate,
                                              [options.seed + 1000 * s for s in range(args.label_seeds)])
            label_tables[row] = f"{report.table()}\n\nEvery check right, per action family:\n\n{report.family_table()}"
            label_json[row] = report.as_dict()
    table = format_table(rows)
    for row, label_table in label_tables.items():
        table += (f"\n\nLabel following of {row} (whole test sequences, every labelled attribute; mean ± 95% CI "
                  f"over {args.label_seeds} seeds):\n\n{label_table}")
    print(table)
    if args.out is not None:
        write_text(args.out, table + "\n")
    if args.json is not None:
        report_json = {name: estimates_to_json(row) for name, row in rows.items()}
        if label_json:
            report_json["label_following"] = label_json
        write_text(args.json, json.dumps(report_json, indent=2))
    return 0
