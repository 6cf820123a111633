"""Stick-figure rendering of motions: frames drawn once, then written as MP4, GIF or a PNG contact sheet."""

from seqmotion.render.encode import (
    ANIMATION_SUFFIXES,
    OUTPUT_SUFFIXES,
    check_output_path,
    render_motion,
    save_animation,
    save_contact_sheet,
    save_image,
)
from seqmotion.render.stick_figure import (
    DEFAULT_SIZE,
    DEFAULT_TILE_SIZE,
    ViewConfig,
    draw_contact_sheet,
    key_frames,
    render_frames,
)

__all__ = [
    "ANIMATION_SUFFIXES",
    "DEFAULT_SIZE",
    "DEFAULT_TILE_SIZE",
    "OUTPUT_SUFFIXES",
    "ViewConfig",
    "check_output_path",
    "draw_contact_sheet",
    "key_frames",
    "render_frames",
    "render_motion",
    "save_animation",
    "save_contact_sheet",
    "save_image",
]
