"""Command-line options used by more than one sub-command, defined once."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from seqmotion.errors import InputError
from seqmotion.modelio.pretrained import DEFAULT_NAME
from seqmotion.pipeline.options import DECODINGS, DEFAULT_TEMPERATURE, Decoding, GenerationOptions


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from exc
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from exc
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def add_seed(parser: argparse.ArgumentParser, default: int = 0) -> None:
    parser.add_argument("--seed", type=int, default=default, help=f"random seed (default {default})")


def add_model(parser: argparse.ArgumentParser, help_text: str = "model folder, or 'default' for the shipped model"
              ) -> None:
    """``--model DIR``: the one spelling of "which model folder" on every command."""
    parser.add_argument("--model", default=DEFAULT_NAME, help=f"{help_text} (default {DEFAULT_NAME})")


def add_device(parser: argparse.ArgumentParser) -> None:
    """``--device``: where torch runs; :func:`seqmotion.devices.resolve_device` checks it."""
    parser.add_argument("--device", default="auto", metavar="DEV",
                        help="auto (CUDA when available), cpu or cuda[:i] (default auto)")


def add_threads(parser: argparse.ArgumentParser) -> None:
    """``--threads N``: torch's CPU threads."""
    parser.add_argument("--threads", type=positive_int, default=None, metavar="N",
                        help="CPU threads for torch (default: torch's choice, one per core); on a machine "
                        "shared with other jobs 1 is much faster, as waiting threads stall every operation")


def add_label_seeds(parser: argparse.ArgumentParser) -> None:
    """``--label-seeds N``: seeds of the label-following table (0 skips it)."""
    parser.add_argument("--label-seeds", type=non_negative_int, default=5, metavar="N",
                        help="on labelled data (the built-in corpus): seeds over which every test sequence is "
                        "generated whole for the label-following table (default 5; 0 skips it)")


def add_generation_options(parser: argparse.ArgumentParser, decoding: Decoding = "joint",
                           num_samples: bool = False) -> None:
    """The options of :class:`~seqmotion.pipeline.GenerationOptions`, one spelling on every command.

    ``decoding`` is the command's default (``evaluate`` follows the paper's protocol and decodes
    segment by segment); ``num_samples`` adds ``--num-samples``. Values are checked by
    :func:`generation_options`, so a bad one is the same one-line error as other bad input.
    """
    add_seed(parser)
    if num_samples:
        parser.add_argument("--num-samples", type=int, default=1, metavar="N",
                            help="independent samples, generated as one batch (default 1)")
    parser.add_argument("--temperature", type=float, default=DEFAULT_TEMPERATURE, metavar="T",
                        help=f"scale of the latent sampling noise (default {DEFAULT_TEMPERATURE:g}): 1 samples as "
                        "trained, lower is smoother and less varied, 0 the prior's mean")
    parser.add_argument("--decoding", choices=DECODINGS, default=decoding,
                        help=f"'joint' decodes the snippet codes as one sequence across text boundaries, 'segment' "
                        f"every segment on its own as the official code does (default {decoding})")
    parser.add_argument("--slerp", action="store_true",
                        help="the official Slerp post-processing at every segment boundary (implies segment decoding)")
    parser.add_argument("--no-resolve-references", action="store_true",
                        help="give the model a text that only asks for the other side ('now with the other hand') "
                        "as it is, instead of the previous text with its sides swapped")
    parser.add_argument("--no-foot-lock", action="store_true",
                        help="leave planted feet as generated instead of holding them still")


def generation_options(args: argparse.Namespace, linear_slerp: bool = False) -> GenerationOptions:
    """The checked :class:`~seqmotion.pipeline.GenerationOptions` of :func:`add_generation_options`' flags."""
    return GenerationOptions(seed=args.seed, num_samples=getattr(args, "num_samples", 1),
                             temperature=args.temperature, decoding=args.decoding, slerp=args.slerp,
                             linear_slerp=linear_slerp and args.slerp,
                             resolve_references=not args.no_resolve_references, foot_lock=not args.no_foot_lock)


def add_refined_decoder(parser: argparse.ArgumentParser) -> None:
    """``--no-refined-decoder``: decode with the generator stage's decoder, the paper's model."""
    parser.add_argument("--no-refined-decoder", action="store_true",
                        help="ignore the model folder's refined decoder, if it has one (seqmotion train decoder; the "
                        "shipped model has none) and decode with the generator stage's own, as the paper's model does")


def add_output(parser: argparse.ArgumentParser, kind: str, required: bool = True,
               help_text: str = "output path") -> None:
    """``-o/--out``, a ``kind`` ("file" or "folder") that :func:`seqmotion.cli.main` checks is
    writable before the command does any work."""
    parser.add_argument("-o", "--out", type=Path, required=required, help=help_text)
    declare_outputs(parser, out=kind)


def declare_outputs(parser: argparse.ArgumentParser, **kinds: str) -> None:
    """Name the options (by dest) that are output paths, with their kind ("file" or "folder")."""
    declared = dict(parser.get_default("output_kinds") or {})
    declared.update(kinds)
    parser.set_defaults(output_kinds=declared)


def add_fps(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--fps", type=positive_int, default=20, help="frame rate of the motion (default 20)")


def add_workers(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=positive_int, default=1, help="worker processes (default 1)")


def add_word_features(parser: argparse.ArgumentParser) -> None:
    """``--word-features`` / ``--glove-dir``: the word vectors the evaluator's text encoder reads."""
    group = parser.add_argument_group("evaluator word features")
    group.add_argument("--word-features", choices=("minilm", "glove"), default="minilm",
                       help="word vectors of the evaluator's text encoder: the bundled MiniLM's (default) or "
                       "T2M's GloVe our_vab files (--glove-dir)")
    add_glove_dir(group)


def add_clip_source(parser: argparse.ArgumentParser) -> None:
    """``--clip``: where a model whose config names CLIP (converted ST2M models) finds it locally."""
    parser.add_argument("--clip", type=Path, default=None, metavar="DIR",
                        help="local folder of a transformers CLIP ViT-B/32 checkpoint, for models that read the "
                        "previous text with CLIP (converted official ST2M models); nothing is downloaded")


def add_glove_dir(parser: argparse.ArgumentParser) -> None:
    """``--glove-dir``: T2M's GloVe files, for models (and evaluators) that read GloVe word vectors."""
    parser.add_argument("--glove-dir", type=Path, default=None, metavar="DIR",
                        help="folder with T2M's our_vab_data.npy, our_vab_words.pkl, our_vab_idx.pkl (models and "
                        "evaluators with GloVe word features, such as converted official ones)")


def text_encoder_sources(args: argparse.Namespace) -> dict[str, Any]:
    """``from_pretrained``'s ``clip_source`` / ``glove_dir`` from ``--clip`` / ``--glove-dir``."""
    sources: dict[str, Any] = {"glove_dir": args.glove_dir}
    if args.clip is not None:
        sources["clip_source"] = args.clip
    return sources


def parse_named_models(items: list[str], flag: str = "--also") -> list[tuple[str, str]]:
    """``NAME=RUN`` options as (name, model folder) pairs; a malformed one raises InputError."""
    out = []
    for item in items:
        name, sep, run = item.partition("=")
        if not sep or not name.strip() or not run.strip():
            raise InputError(f"{flag} must be NAME=RUN, got {item!r}")
        out.append((name.strip(), run.strip()))
    return out


def add_joint_map(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--joint-map FILE``: where the SMPL joints are in a BVH skeleton the built-in maps do not cover."""
    parser.add_argument("--joint-map", type=Path, default=None, metavar="FILE",
                        help="JSON map SMPL joint -> source joint name, for BVH skeletons the built-in maps (SMPL "
                        "names, Bandai, CMU, Mixamo) do not cover")
