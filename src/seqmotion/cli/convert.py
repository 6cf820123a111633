"""``seqmotion convert``: features <-> joints ``.npy``, and joints -> ``.bvh`` / ``.json``.

The input kind is read from the array's shape: (T, 263) are HumanML3D features, (T, 22, 3)
joint positions. The output kind comes from the output's extension:

* ``.npy``: the other representation (features -> joints, joints -> features);
* ``.bvh``: a BVH animation (features are first recovered to joints);
* ``.json``: joint positions for a web viewer.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

from seqmotion.cli.options import add_fps, add_output
from seqmotion.errors import InputError
from seqmotion.fileio import check_features, check_joints, load_npy, save_npy
from seqmotion.representation import features_to_joints, joints_to_features

log = logging.getLogger(__name__)

OUTPUT_SUFFIXES = (".npy", ".bvh", ".json")


def load_motion(path: Path) -> tuple[str, np.ndarray]:
    """Load a ``.npy`` motion and say what it is: ``("features", (T,263))`` or ``("joints", (T,22,3))``."""
    if path.suffix.lower() != ".npy":
        raise InputError(f"input must be a .npy file of features (T, 263) or joints (T, 22, 3), got {path.name}")
    array = load_npy(path)
    if array.ndim == 2 and array.shape[1] == 263:
        return "features", check_features(array, name=str(path))
    if array.ndim == 3 and array.shape[1:] == (22, 3):
        return "joints", check_joints(array, name=str(path))
    raise InputError(f"{path} has shape {array.shape}; expected features (T, 263) or joints (T, 22, 3)")


def convert(source: Path, target: Path, method: str = "ric", clean: bool = False, fps: int = 20,
            units: str = "m") -> str:
    """Convert ``source`` into ``target``; returns a one-line description of what was written."""
    suffix = target.suffix.lower()
    if suffix not in OUTPUT_SUFFIXES:
        raise InputError(f"unknown output extension {target.suffix!r}; use one of {', '.join(OUTPUT_SUFFIXES)}")
    kind, array = load_motion(source)
    if suffix == ".npy":
        if kind == "features":
            joints = features_to_joints(array, method=method)  # type: ignore[arg-type]
            save_npy(target, joints.astype(np.float32))
            return f"joints {joints.shape} -> {target}"
        features = joints_to_features(array, clean=clean)
        save_npy(target, features.astype(np.float32))
        return f"features {features.shape} -> {target}"
    joints = features_to_joints(array, method=method) if kind == "features" else array  # type: ignore[arg-type]
    if suffix == ".bvh":
        from seqmotion.export import save_bvh

        save_bvh(joints, target, fps=fps, units=units)
        return f"BVH with {len(joints)} frames at {fps} fps -> {target}"
    from seqmotion.export import save_web_json

    save_web_json(joints, target, fps=fps)
    return f"web JSON with {len(joints)} frames -> {target}"


def run(args: argparse.Namespace) -> int:
    message = convert(args.input, args.out, method=args.method, clean=args.clean, fps=args.fps, units=args.units)
    print(message)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "convert",
        help="convert features <-> joints (.npy), or to .bvh / .json",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("input", type=Path, help="features (T, 263) or joints (T, 22, 3) .npy")
    add_output(parser, help_text="output file: .npy, .bvh or .json")
    parser.add_argument("--method", choices=("ric", "rot"), default="ric",
                        help="joint recovery from features: root-relative positions (ric, default) or FK of rotations")
    parser.add_argument(
        "--clean",
        action="store_true",
        help="joints -> features without HumanML3D's hip-order quirk (not compatible with published data)",
    )
    parser.add_argument("--units", choices=("m", "cm"), default="m", help="BVH length unit (default metres)")
    add_fps(parser)
    parser.set_defaults(func=run)
