"""Pictures of the realism report: a walk's speed over time, joint-speed histograms, a contact sheet."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from seqmotion.fileio import atomic_path
from seqmotion.skeleton import FPS


def _figure():
    import matplotlib

    matplotlib.use("Agg")  # files only; never a window
    import matplotlib.pyplot as plt

    return plt


def _save(plt, figure, axis, path: Path) -> Path:
    axis.legend()
    figure.tight_layout()
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format="png")
    plt.close(figure)
    return path


def plot_walk_speed(reference: np.ndarray, corpus: np.ndarray, path: Path) -> Path:
    """Pelvis horizontal speed of one reference walk and one corpus walk, over time."""
    plt = _figure()
    figure, axis = plt.subplots(figsize=(8, 3.2), dpi=100)
    for joints, label in ((reference, "real"), (corpus, "corpus")):
        speed = np.linalg.norm(np.diff(joints[:, 0, [0, 2]], axis=0), axis=-1) * FPS
        axis.plot(np.arange(len(speed)) / FPS, speed, label=label)
    axis.set_xlabel("time (s)")
    axis.set_ylabel("pelvis speed (m/s)")
    return _save(plt, figure, axis, path)


def plot_joint_speeds(reference: Sequence[np.ndarray], corpus: Sequence[np.ndarray], path: Path) -> Path:
    """Histograms of every joint's speed over the clips of each set (log counts)."""
    plt = _figure()
    figure, axis = plt.subplots(figsize=(8, 3.2), dpi=100)
    bins = np.linspace(0.0, 8.0, 81)
    for clips, label in ((reference, "real"), (corpus, "corpus")):
        speeds = np.concatenate([np.linalg.norm(np.diff(c, axis=0), axis=-1).ravel() * FPS for c in clips])
        axis.hist(np.clip(speeds, 0, 8.0), bins=bins, histtype="step", density=True, label=label, log=True)
    axis.set_xlabel("joint speed (m/s)")
    axis.set_ylabel("density")
    return _save(plt, figure, axis, path)


def side_by_side_sheet(reference: np.ndarray, corpus: np.ndarray, path: Path) -> Path:
    """Contact sheets of a reference clip (top) and a corpus clip (bottom) in one PNG."""
    from PIL import Image

    from seqmotion.render.stick_figure import draw_contact_sheet, key_frames

    images = [Image.fromarray(draw_contact_sheet(joints, key_frames(len(joints), count=8), (), (160, 160), 8, FPS))
              for joints in (reference, corpus)]
    width = max(i.width for i in images)
    canvas = Image.new("RGB", (width, sum(i.height for i in images)), "white")
    top = 0
    for image in images:
        canvas.paste(image, (0, top))
        top += image.height
    with atomic_path(path) as tmp:
        canvas.save(tmp, format="PNG")
    return path
