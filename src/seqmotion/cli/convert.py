"""``seqmotion convert``: features <-> joints ``.npy``, and joints -> ``.bvh`` / ``.json``.

The input kind is read from the array's shape: (T, 263) are HumanML3D features, (T, 22, 3)
joint positions; a ``.bvh`` input is motion capture, retargeted onto the SMPL 22 joints at
20 fps (:mod:`seqmotion.data.bvh_import`). The output kind comes from the output's extension:

* ``.npy``: the other representation (features -> joints, joints -> features); for a BVH input,
  joints, or features with ``--to features``;
* ``.bvh``: a BVH animation (features are first recovered to joints);
* ``.json``: joint positions for a web viewer.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

from seqmotion.cli.options import add_fps, add_joint_map, add_output
from seqmotion.errors import InputError
from seqmotion.fileio import check_features, check_joints, load_npy, save_npy
from seqmotion.representation import features_to_joints, joints_to_features

log = logging.getLogger(__name__)

OUTPUT_SUFFIXES = (".npy", ".bvh", ".json")


def load_motion(path: Path, joint_map: Path | None = None, units: str | None = None,
                up: str | None = None) -> tuple[str, np.ndarray]:
    """Load a motion and say what it is: ``("features", (T,263))`` or ``("joints", (T,22,3))``.

    ``.npy`` files are read as they are; ``.bvh`` files are retargeted to SMPL-22 joints at 20 fps
    (``joint_map`` a JSON map for skeletons the built-in maps do not cover; ``units`` / ``up``
    override the detected length unit and up axis).
    """
    if path.suffix.lower() == ".bvh":
        from seqmotion.data.bvh_import import JointMap, load_bvh_joints

        clip = load_bvh_joints(path, None if joint_map is None else JointMap.from_file(joint_map), units=units, up=up)
        log.info("%s: %s skeleton, %s, %s up, %g fps -> %d frames at 20 fps", path, clip.joint_map, clip.units,
                 clip.up.upper(), clip.source_fps, len(clip.joints))
        return "joints", check_joints(clip.joints, name=str(path))
    if path.suffix.lower() != ".npy":
        raise InputError(f"input must be a .npy file of features (T, 263) or joints (T, 22, 3), or a .bvh file, "
                         f"got {path.name}")
    array = load_npy(path)
    if array.ndim == 2 and array.shape[1] == 263:
        return "features", check_features(array, name=str(path))
    if array.ndim == 3 and array.shape[1:] == (22, 3):
        return "joints", check_joints(array, name=str(path))
    raise InputError(f"{path} has shape {array.shape}; expected features (T, 263) or joints (T, 22, 3)")


def convert(source: Path, target: Path, method: str = "ric", clean: bool = False, fps: int = 20,
            units: str = "m", to: str | None = None, joint_map: Path | None = None, source_units: str | None = None,
            up: str | None = None) -> str:
    """Convert ``source`` into ``target``; returns a one-line description of what was written."""
    suffix = target.suffix.lower()
    if suffix not in OUTPUT_SUFFIXES:
        raise InputError(f"unknown output extension {target.suffix!r}; use one of {', '.join(OUTPUT_SUFFIXES)}")
    from_bvh = source.suffix.lower() == ".bvh"
    if to is not None and not (from_bvh and suffix == ".npy"):
        raise InputError("--to applies to a .bvh input converted to .npy")
    if (joint_map is not None or source_units is not None or up is not None) and not from_bvh:
        raise InputError("--joint-map, --source-units and --up apply to a .bvh input")
    kind, array = load_motion(source, joint_map, source_units, up)
    if suffix == ".npy":
        if from_bvh and to != "features":
            save_npy(target, array.astype(np.float32))
            return f"joints {array.shape} -> {target}"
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
    message = convert(args.input, args.out, method=args.method, clean=args.clean, fps=args.fps, units=args.units,
                      to=args.to, joint_map=args.joint_map, source_units=args.source_units, up=args.up)
    print(message)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "convert",
        help="convert features <-> joints (.npy), or to .bvh / .json",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("input", type=Path, help="features (T, 263) or joints (T, 22, 3) .npy, or a .bvh file")
    add_output(parser, "file", help_text="output file: .npy, .bvh or .json")
    parser.add_argument("--method", choices=("ric", "rot"), default="ric",
                        help="joint recovery from features: root-relative positions (ric, default) or FK of rotations")
    parser.add_argument(
        "--clean",
        action="store_true",
        help="joints -> features without HumanML3D's hip-order quirk (not compatible with published data)",
    )
    parser.add_argument("--units", choices=("m", "cm"), default="m", help="BVH length unit (default metres)")
    add_fps(parser)
    bvh = parser.add_argument_group("BVH input (motion capture)")
    bvh.add_argument("--to", choices=("joints", "features"), default=None,
                     help="what a .bvh input becomes in a .npy: SMPL-22 joints (default) or HumanML3D features")
    add_joint_map(bvh)
    bvh.add_argument("--source-units", choices=("m", "cm", "mm"), default=None,
                     help="length unit of the BVH (default: detected from the body's height)")
    bvh.add_argument("--up", choices=("y", "z"), default=None, help="up axis of the BVH (default: detected)")
    parser.set_defaults(func=run)
