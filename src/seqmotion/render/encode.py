"""Writing rendered frames: H.264 MP4 (bundled ffmpeg), GIF (Pillow) and PNG contact sheets.

Every writer validates first and writes through :func:`seqmotion.fileio.atomic_path`, so a bad
argument or a failing encoder leaves no file behind. :func:`render_motion` draws the frames
once and streams each one to every requested MP4 as it is drawn, so its memory does not grow
with the motion's length; a GIF keeps every frame (Pillow's writer does), so it is capped at
:data:`MAX_GIF_FRAMES`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import imageio_ffmpeg
import numpy as np
from PIL import Image

from seqmotion.errors import InputError
from seqmotion.fileio import atomic_path, check_joints, check_output_location
from seqmotion.render.stick_figure import (
    DEFAULT_SIZE,
    DEFAULT_TILE_SIZE,
    ViewConfig,
    check_fps,
    check_size,
    draw_contact_sheet,
    iter_frames,
    key_frames,
    render_frames,
)
from seqmotion.skeleton import FPS
from seqmotion.timeline import SegmentSpan, check_spans

log = logging.getLogger(__name__)

ANIMATION_SUFFIXES = (".mp4", ".gif")
OUTPUT_SUFFIXES = (*ANIMATION_SUFFIXES, ".png")  # .png is a contact sheet

# x264 constant-quality setting: 20 keeps thin bones crisp at a few hundred kB per clip.
H264_CRF = "20"
GIF_PALETTE_SAMPLES = 16  # frames pooled to build the one palette every GIF frame shares
MAX_GIF_FRAMES = 2400  # two minutes at 20 fps, ~0.7 GB while encoding at 640x480; use MP4 beyond


def check_output_path(path: str | os.PathLike[str], allowed: Sequence[str] = OUTPUT_SUFFIXES) -> Path:
    """``path`` as a Path if its extension is one of ``allowed``, else InputError."""
    path = Path(path)
    if path.suffix.lower() not in allowed:
        expected = ", ".join(allowed)
        raise InputError(f"cannot write {path}: unknown extension {path.suffix!r}, expected one of {expected}")
    return path


def _check_frames(frames: np.ndarray) -> np.ndarray:
    arr = np.asarray(frames)
    if arr.ndim != 4 or arr.shape[-1] != 3 or arr.shape[0] < 1:
        raise InputError(f"frames must have shape (T, H, W, 3) with T >= 1, got {tuple(arr.shape)}")
    if arr.dtype != np.uint8:
        raise InputError(f"frames must be uint8 RGB, got dtype {arr.dtype}")
    return arr


def _check_even(width: int, height: int, path: Path) -> None:
    if width % 2 or height % 2:
        raise InputError(f"cannot write {path}: H.264 yuv420p needs an even width and height, not {width}x{height}")


def _write_mp4(frames: np.ndarray, path: Path, fps: int) -> None:
    height, width = frames.shape[1:3]
    _stream_mp4(iter(frames), [path], (width, height), fps)


def _stream_mp4(frames: Iterator[np.ndarray], paths: Sequence[Path], size: tuple[int, int], fps: int) -> int:
    """Send each frame to one encoder per path as it comes; returns the number of frames."""
    writers = [_mp4_writer(path, size, fps) for path in paths]
    count = 0
    try:
        for frame in frames:
            contiguous = np.ascontiguousarray(frame)
            for writer in writers:
                writer.send(contiguous)
            count += 1
    finally:
        for writer in writers:
            writer.close()
    return count


def _mp4_writer(path: Path, size: tuple[int, int], fps: int):
    width, height = size
    writer = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        fps=fps,
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",  # the only H.264 layout that browsers and QuickTime all play
        quality=None,
        macro_block_size=1,  # sizes are checked to be even; don't let imageio-ffmpeg rescale
        ffmpeg_log_level="error",
        output_params=["-crf", H264_CRF, "-preset", "fast", "-movflags", "+faststart"],
    )
    writer.send(None)  # the generator starts ffmpeg on the first send
    return writer


def _write_gif(frames: np.ndarray, path: Path, fps: int) -> None:
    # One palette for the whole clip: per-frame palettes make flat colours flicker between frames.
    samples = frames[np.unique(np.linspace(0, len(frames) - 1, GIF_PALETTE_SAMPLES).round().astype(int))]
    palette = Image.fromarray(np.concatenate(list(samples), axis=0)).quantize(
        colors=256, method=Image.Quantize.MEDIANCUT
    )
    images = [Image.fromarray(frame).quantize(palette=palette, dither=Image.Dither.NONE) for frame in frames]
    # GIF delays are in hundredths of a second, so fps that do not divide 100 play slightly off.
    # Pillow merges identical consecutive frames into one longer frame; frames drawn with overlays
    # always differ (the cursor and frame counter move), so then the count matches the motion.
    delay_ms = round(1000 / fps)
    images[0].save(path, save_all=True, append_images=images[1:], duration=delay_ms, loop=0, optimize=False)


def save_animation(frames: np.ndarray, path: str | os.PathLike[str], fps: int = FPS) -> Path:
    """Write (T, H, W, 3) uint8 frames to ``path``: H.264 yuv420p ``.mp4`` or looping ``.gif``.

    Raises InputError (before writing anything) for another extension, bad frames, a bad fps
    or, for MP4, an odd width or height.
    """
    target = check_output_path(path, ANIMATION_SUFFIXES)
    frames = _check_frames(frames)
    fps = check_fps(fps)
    if target.suffix.lower() == ".mp4":
        _check_even(frames.shape[2], frames.shape[1], target)
    started = time.perf_counter()
    with atomic_path(target) as tmp:
        if target.suffix.lower() == ".mp4":
            _write_mp4(frames, tmp, fps)
        else:
            _write_gif(frames, tmp, fps)
    log.debug("wrote %s (%d frames) in %.2f s", target, len(frames), time.perf_counter() - started)
    return target


def save_image(image: np.ndarray, path: str | os.PathLike[str]) -> Path:
    """Write one (H, W, 3) uint8 image as a PNG."""
    target = check_output_path(path, (".png",))
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[-1] != 3 or arr.dtype != np.uint8:
        raise InputError(f"image must be a (H, W, 3) uint8 array, got {tuple(arr.shape)} {arr.dtype}")
    with atomic_path(target) as tmp:
        Image.fromarray(arr).save(tmp, format="PNG")
    return target


def save_contact_sheet(
    joints: np.ndarray,
    path: str | os.PathLike[str],
    spans: Sequence[SegmentSpan] | None = None,
    num_frames: int | None = None,
    tile_size: Sequence[int] = DEFAULT_TILE_SIZE,
    columns: int = 4,
    fps: int = FPS,
    view: ViewConfig | None = None,
) -> Path:
    """Write a PNG grid of key frames of a (T, 22, 3) motion (see :func:`key_frames`).

    ``num_frames`` evenly spaced frames when given; by default each segment's middle and every
    transition frame when ``spans`` are given, else 8 evenly spaced frames.
    """
    target = check_output_path(path, (".png",))
    joints = check_joints(joints)
    spans = check_spans(spans or (), len(joints))
    frames = key_frames(len(joints), spans, num_frames)
    sheet = draw_contact_sheet(joints, frames, spans, tile_size, columns, check_fps(fps), view)
    return save_image(sheet, target)


def render_motion(
    joints: np.ndarray,
    outputs: Sequence[str | os.PathLike[str]],
    spans: Sequence[SegmentSpan] | None = None,
    fps: int = FPS,
    size: Sequence[int] = DEFAULT_SIZE,
    view: ViewConfig | None = None,
) -> tuple[Path, ...]:
    """Draw a (T, 22, 3) motion once and write it to every path in ``outputs``.

    ``.mp4`` and ``.gif`` get the animation at ``size``, ``.png`` a contact sheet of key frames
    in :data:`DEFAULT_TILE_SIZE` tiles. Every argument is validated before anything is drawn or
    written; returns the written paths.
    """
    if not outputs:
        raise InputError("render_motion needs at least one output path")
    targets = tuple(check_output_path(path, OUTPUT_SUFFIXES) for path in outputs)
    for target in targets:
        check_output_location(target, "file")
    joints = check_joints(joints)
    spans = check_spans(spans or (), len(joints))
    fps = check_fps(fps)
    width, height = check_size(size)
    view = view or ViewConfig()
    for target in targets:
        if target.suffix.lower() == ".mp4":
            _check_even(width, height, target)

    gifs = [t for t in targets if t.suffix.lower() == ".gif"]
    mp4s = [t for t in targets if t.suffix.lower() == ".mp4"]
    if gifs and len(joints) > MAX_GIF_FRAMES:
        raise InputError(f"a GIF keeps every frame in memory; {len(joints)} frames is more than {MAX_GIF_FRAMES}: "
                         "write an .mp4 instead")
    started = time.perf_counter()
    if gifs:
        # One drawing pass feeds the GIFs (which need every frame) and the MP4s alike.
        frames = render_frames(joints, spans, (width, height), fps, view)
        for target in gifs:
            save_animation(frames, target, fps)
        stream: Iterator[np.ndarray] = iter(frames)
    else:
        stream = iter_frames(joints, spans, (width, height), fps, view)
    if mp4s:
        with contextlib.ExitStack() as stack:
            temporary = [stack.enter_context(atomic_path(target)) for target in mp4s]
            _stream_mp4(stream, temporary, (width, height), fps)
    if gifs or mp4s:
        log.info("drew %d frames at %dx%d in %.2f s", len(joints), width, height, time.perf_counter() - started)
    for target in targets:
        if target.suffix.lower() == ".png":
            save_contact_sheet(joints, target, spans, fps=fps, view=view)
    return targets
