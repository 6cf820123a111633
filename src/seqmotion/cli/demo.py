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
from seqmotion.pipeline import DEFAULT_TEMPERATURE
from seqmotion.pretrained import DEFAULT_NAME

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
    generate_args = argparse.Namespace(
        texts=list(DEMO_SCRIPT), file=None, out=args.out, name="demo", model=args.model, seed=args.seed,
        num_samples=1, slerp=False, temperature=DEFAULT_TEMPERATURE, no_resolve_references=False,
        segment_decoding=False, quantize=None, device=args.device, no_video=False, units="m",
    )
    return generate.run(generate_args)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("demo", help="generate the built-in demo sequence into OUT (default out/)",
                                   description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-o", "--out", type=Path, default=Path("out"), help="output folder (default out/)")
    parser.add_argument("--model", default=DEFAULT_NAME, help="model folder, or 'default' for the shipped model")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--device", default="auto", help="auto (CUDA if available), cpu or cuda (default auto)")
    parser.set_defaults(func=run)
