"""``seqmotion convert-checkpoint``: a released ST2M / T2M generator run -> a seqmotion model folder.

RUN_DIR is the official run folder, ``checkpoints/<dataset>/<name>/``: its ``opt.txt`` gives the
sizes and ``model/latest.tar`` the weights (read with ``torch.load(weights_only=True)``). The
output folder loads like any other model (``from_pretrained``, ``generate``, ``evaluate``,
sessions); the converted model computes as the official code does. Converted ST2M models read
the previous text with CLIP ViT-B/32 (``--clip``) and both kinds read GloVe word vectors
(``--glove-dir``, T2M's ``our_vab_*`` files); nothing is downloaded.
See docs/official-checkpoints.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from seqmotion.cli.options import add_output
from seqmotion.official.convert import OFFICIAL_SOURCES, convert_checkpoint


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "convert-checkpoint",
        help="convert a released ST2M or T2M generator run into a seqmotion model folder",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                        help="the official run folder (opt.txt, model/latest.tar, meta/)")
    parser.add_argument("--from", dest="source", choices=OFFICIAL_SOURCES, required=True,
                        help="which official code wrote the run: st2m (ST2M) or t2m (T2M's CompTrainerV6)")
    parser.add_argument("--decomp", type=Path, default=None, metavar="DIR",
                        help="the motion autoencoder's run (Decomp_SP001_SM001_H512): cross-checks the encoder "
                             "and supplies meta/mean.npy, std.npy when RUN_DIR has none")
    parser.add_argument("--checkpoint-file", default="latest.tar", metavar="NAME",
                        help="which file of RUN_DIR/model to convert (default latest.tar)")
    parser.add_argument("--normalizer", type=Path, default=None, metavar="DIR",
                        help="folder with the dataset's Mean.npy / Std.npy (default: RUN_DIR/meta, then the "
                             "--decomp run's meta)")
    add_output(parser, "folder", help_text="the seqmotion model folder to write")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    result = convert_checkpoint(args.source, args.run_dir, args.out, decomp_dir=args.decomp,
                                checkpoint_file=args.checkpoint_file, normalizer_dir=args.normalizer)
    config = result.config
    print(f"converted {result.source.upper()} {args.run_dir} ({result.num_values:,} values; hidden "
          f"{config.hidden_dim}, codes {config.code_dim}, z {config.latent_dim}) -> {result.model_dir}")
    return 0
