"""``seqmotion demo``: the main job on the built-in default.

Generates one continuous motion for a short built-in script with the shipped model
(``--model default``) and writes ``OUT/demo.npy`` (features), ``OUT/demo_joints.npy``,
``OUT/demo.bvh`` and ``OUT/demo.mp4``. It is ``seqmotion generate`` with a fixed script, so
every option of that command behaves the same here.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from seqmotion.cli import generate
from seqmotion.cli.options import add_device, add_model, add_seed, declare_outputs

# The paper's motivating situation: the third and fourth texts only make sense after the
# ones before them (a seated wave; "the other hand").
DEMO_SCRIPT: tuple[str, ...] = (
    "a person walks forward#4",
    "the person sits down on a chair#3",
    "he waves with his right hand#3",
    "now with the other hand#3",
    "he stands up and walks forward#4",
)


def run(args: argparse.Namespace) -> int:
    # Parsed by generate's own parser, so every option generate gains gets its default here too.
    parser = argparse.ArgumentParser(prog="seqmotion demo")
    generate.add_arguments(parser)
    generate_args = parser.parse_args([*DEMO_SCRIPT, "--out", str(args.out), "--name", "demo",
                                       "--model", str(args.model), "--seed", str(args.seed), "--device", args.device])
    return generate.run(generate_args)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("demo", help="generate the built-in demo sequence into OUT (default out/)",
                                   description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-o", "--out", type=Path, default=Path("out"), help="output folder (default out/)")
    add_model(parser)
    add_seed(parser)
    add_device(parser)
    declare_outputs(parser, out="folder")
    parser.set_defaults(func=run)
