"""``seqmotion generate``: texts (with durations) -> one continuous motion as npy, BVH and MP4.

    seqmotion generate "a person walks forward#4" "he sits down on a chair#3" -o out
    seqmotion generate --file script.txt -o out --name demo --num-samples 3 --slerp
    seqmotion generate --file script.txt -o out --temperature 0.8   # smoother, less varied

Texts are ``text#seconds`` (``#seconds`` optional: the model estimates the duration). A script
file holds one per line; blank lines and lines starting with ``//`` are ignored. Writes, in OUT:
``<name>.npy`` (HumanML3D features, T x 263), ``<name>_joints.npy`` (T x 22 x 3, metres),
``<name>.bvh`` and ``<name>.mp4`` (skipped with ``--no-video``); with ``--num-samples K > 1``
every name gets a ``_s<k>`` suffix. Everything is checked before anything is written, and the
files appear together at the end, so a failure leaves no partial output.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

from seqmotion.cli.options import (
    add_clip_source,
    add_device,
    add_generation_options,
    add_glove_dir,
    add_model,
    add_output,
    add_refined_decoder,
    generation_options,
    text_encoder_sources,
)
from seqmotion.errors import InputError
from seqmotion.fileio import folder_lock
from seqmotion.model import ModelConfig
from seqmotion.modelio.pretrained import MODEL_CONFIG_FILE, resolve_model_dir
from seqmotion.pipeline import MotionSequence, ScriptItem, SequentialMotionPipeline, load_script
from seqmotion.pipeline.quantize import QUANTIZATIONS
from seqmotion.pipeline.script import parse_item, plan_segments

log = logging.getLogger(__name__)
_STAGING_PREFIX = ".seqmotion-generate-"

DEFAULT_OUTPUT_NAME = "motion"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "generate",
        help="generate one continuous motion from a sequence of texts",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_arguments(parser)
    parser.set_defaults(func=run)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Every option of ``generate`` (also what ``seqmotion demo`` parses its fixed script with)."""
    parser.add_argument("texts", nargs="*", metavar="TEXT[#SECONDS]", help="texts in order, e.g. 'walk forward#4'")
    parser.add_argument("-f", "--file", type=Path, help="script file: one TEXT[#SECONDS] per line")
    add_output(parser, "folder", help_text="output folder (created if missing)")
    parser.add_argument("--name", default=DEFAULT_OUTPUT_NAME,
                        help=f"base name of the files (default {DEFAULT_OUTPUT_NAME})")
    add_model(parser)
    add_generation_options(parser, num_samples=True)
    add_refined_decoder(parser)
    parser.add_argument("--quantize", choices=QUANTIZATIONS,
                        help="int8: dynamic quantisation (CPU only); bf16: the rollout in bfloat16 (fast on CPUs "
                        "with AMX / AVX-512 BF16 and on GPUs)")
    add_device(parser)
    add_clip_source(parser)
    add_glove_dir(parser)
    parser.add_argument("--no-video", action="store_true", help="do not render the MP4")
    parser.add_argument("--units", choices=("m", "cm"), default="m", help="BVH length unit (default metres)")


def read_items(texts: list[str], script: Path | None) -> tuple[ScriptItem, ...]:
    """The script from the positional texts or from ``--file`` (exactly one of them)."""
    if texts and script is not None:
        raise InputError("give the texts as arguments or with --file, not both")
    if script is not None:
        return load_script(script)
    if not texts:
        raise InputError("no texts given: pass 'text#seconds' arguments or --file script.txt")
    return tuple(parse_item(entry, f"argument {i}") for i, entry in enumerate(texts, start=1))


def check_name(name: str) -> str:
    """A base file name without folders or a leading dot."""
    if not name or name != Path(name).name or name.startswith(".") or os.sep in name or "/" in name:
        raise InputError(f"--name must be a plain file name such as 'demo', got {name!r}")
    return name


def output_names(name: str, num_samples: int) -> list[str]:
    """One base name per sample: ``name``, or ``name_s0``, ``name_s1``... for several samples."""
    return [name] if num_samples == 1 else [f"{name}_s{k}" for k in range(num_samples)]


def write_outputs(motion: MotionSequence, folder: Path, name: str, video: bool, units: str) -> list[str]:
    """Write one sample's files into ``folder``; returns their file names."""
    features_path, joints_path = motion.save_npy(folder / f"{name}.npy")
    motion.save_bvh(folder / f"{name}.bvh", units=units)
    written = [features_path.name, joints_path.name, f"{name}.bvh"]
    if video:
        motion.render(folder / f"{name}.mp4")
        written.append(f"{name}.mp4")
    return written


def run(args: argparse.Namespace) -> int:
    items = read_items(args.texts, args.file)
    name = check_name(args.name)
    options = generation_options(args).with_seed()
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise InputError(f"output folder {out} exists and is not a folder")
    # The segment cap depends on the model's segment length: check it before the slow model load.
    config = ModelConfig.load(resolve_model_dir(args.model) / MODEL_CONFIG_FILE)
    plan_segments(items, config.max_snippets)

    pipe = SequentialMotionPipeline.from_pretrained(args.model, device=args.device, quantize=args.quantize,
                                                    refined_decoder=not args.no_refined_decoder,
                                                    **text_encoder_sources(args))
    motions = pipe([item.text for item in items], [item.seconds for item in items], options).motions

    created = not out.exists()
    with folder_lock(out, "generate"):
        _write_all(motions, out, name, created, args)
    for motion, base in zip(motions, output_names(name, len(motions)), strict=True):
        print(f"wrote {out / base}.* ({motion.num_frames} frames, {motion.seconds:.1f} s, seed {motion.seed}, "
              f"temperature {motion.temperature:g}, {len(motion.spans)} texts)")
    return 0


def _write_all(motions: Sequence[MotionSequence], out: Path, name: str, created: bool,
               args: argparse.Namespace) -> None:
    """Write every output through a staging folder, moved into ``out`` file by file at the end."""
    # Holding the folder's lock, any staging folder left here is a killed run's: remove it.
    for stale in out.glob(f"{_STAGING_PREFIX}*"):
        shutil.rmtree(stale, ignore_errors=True)
    staging = Path(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=out))
    try:
        files = []
        for motion, base in zip(motions, output_names(name, len(motions)), strict=True):
            files += write_outputs(motion, staging, base, video=not args.no_video, units=args.units)
        for file_name in files:
            os.replace(staging / file_name, out / file_name)
    except BaseException:
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        with contextlib.suppress(FileNotFoundError):
            shutil.rmtree(staging)
