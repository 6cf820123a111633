"""``seqmotion render``: draw a motion file as a stick-figure MP4/GIF or a PNG contact sheet."""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np

from seqmotion.cli.options import add_fps, declare_outputs
from seqmotion.errors import InputError
from seqmotion.fileio import check_features, check_joints, load_npy
from seqmotion.render import DEFAULT_SIZE, OUTPUT_SUFFIXES, check_output_path, render_motion
from seqmotion.timeline import SegmentSpan

log = logging.getLogger(__name__)
MAX_FRAME_SIDE = 4096  # 4K: the largest frame an MP4 encoder commonly accepts


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480)."""
    width, sep, height = text.lower().partition("x")
    if not sep or not width.isdigit() or not height.isdigit():
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 640x480, got {text!r}")
    w, h = int(width), int(height)
    # Frames are drawn one at a time, but one frame of 100000x100000 alone would be 30 GB.
    if not (16 <= w <= MAX_FRAME_SIDE and 16 <= h <= MAX_FRAME_SIDE):
        raise argparse.ArgumentTypeError(f"--size sides must be 16 to {MAX_FRAME_SIDE} pixels, got {text!r}")
    return w, h


def parse_caption(text: str) -> SegmentSpan:
    """``"walk forward#0#60"`` -> SegmentSpan; the text itself may contain '#'."""
    parts = text.rsplit("#", 2)
    if len(parts) != 3:
        raise InputError(f"caption {text!r} must look like 'text#start#end'")
    caption, start, end = parts
    try:
        return SegmentSpan(caption.strip(), int(start), int(end))
    except ValueError as exc:
        raise InputError(f"caption {text!r}: start and end must be integer frame numbers") from exc


def load_motion_joints(path: Path) -> np.ndarray:
    """Joints (T, 22, 3) from a .npy of joints or of HumanML3D features (T, 263)."""
    array = load_npy(path)
    if array.ndim == 3 and array.shape[1:] == (22, 3):
        return check_joints(array, name=str(path))
    if array.ndim == 2 and array.shape[1] == 263:
        from seqmotion.representation import features_to_joints  # only the features path needs it

        joints = features_to_joints(check_features(array, name=str(path)), method="ric")
        return check_joints(joints, name=str(path))
    raise InputError(f"{path} has shape {tuple(array.shape)}; expected joints (T, 22, 3) or features (T, 263)")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "render",
        help="draw a motion as a stick-figure MP4/GIF or a PNG contact sheet",
        description="Draw a .npy motion (joints (T, 22, 3) or HumanML3D features (T, 263)) "
        "as a stick figure: MP4, GIF or a PNG contact sheet of key frames.",
    )
    parser.add_argument("input", type=Path, help=".npy file of joints (T, 22, 3) or features (T, 263)")
    # Repeatable, unlike options.add_output: one drawing pass feeds every output.
    parser.add_argument(
        "-o",
        "--out",
        type=Path,
        action="append",
        required=True,
        help=f"output file ({', '.join(OUTPUT_SUFFIXES)}; .png is a contact sheet); repeat for several",
    )
    declare_outputs(parser, out="file")
    parser.add_argument(
        "--captions",
        nargs="+",
        action="extend",
        default=[],
        metavar="TEXT#START#END",
        help="segment text shown over frames START (inclusive) to END (exclusive)",
    )
    parser.add_argument(
        "--size",
        type=parse_size,
        default=DEFAULT_SIZE,
        metavar="WxH",
        help=f"frame size in pixels (default {DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]})",
    )
    add_fps(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    for out in args.out:  # fail before loading and drawing, not after
        check_output_path(out)
    spans = sorted((parse_caption(text) for text in args.captions), key=lambda span: span.start)
    joints = load_motion_joints(args.input)
    started = time.perf_counter()
    written = render_motion(joints, args.out, spans=spans, fps=args.fps, size=args.size)
    elapsed = time.perf_counter() - started
    for path in written:
        print(f"wrote {path}")
    log.info("rendered %d frames to %d file(s) in %.1f s", len(joints), len(written), elapsed)
    return 0
