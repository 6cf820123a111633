"""Stick-figure rendering: frame counts of real encodes, what the overlays mark, and error paths."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from conftest import GOLDEN_DIR
from seqmotion import skeleton as sk
from seqmotion.cli import main
from seqmotion.errors import InputError
from seqmotion.render import (
    ViewConfig,
    key_frames,
    render_frames,
    render_motion,
    save_animation,
    save_contact_sheet,
)
from seqmotion.render.stick_figure import (
    LEFT_COLOUR,
    RIGHT_COLOUR,
    TRANSITION_COLOUR,
    FollowCamera,
)
from seqmotion.timeline import SegmentSpan

SMALL = (160, 120)
EXACT = ViewConfig(supersample=1)  # no anti-aliasing, so drawn colours can be compared exactly
GOLDEN_SPANS = (
    SegmentSpan("a person walks forward", 0, 60),
    SegmentSpan("then turns around", 60, 120),
    SegmentSpan("and sits down", 120, 170),
)


def _near(pixels: np.ndarray, colour: tuple[int, int, int], tolerance: int = 30) -> np.ndarray:
    """Mask of pixels within ``tolerance`` of ``colour`` in every channel."""
    return np.all(np.abs(pixels.astype(int) - np.asarray(colour)) <= tolerance, axis=-1)


def _walk(frames: int = 200, metres: float = 10.0) -> np.ndarray:
    """The rest pose standing on the floor and gliding ``metres`` along +Z."""
    pose = sk.rest_pose_joints()
    pose[:, 1] -= pose[:, 1].min()
    forward = np.linspace(0.0, metres, frames)
    return pose[None] + np.stack([np.zeros(frames), np.zeros(frames), forward], axis=1)[:, None]


@pytest.fixture(scope="module")
def golden_frames(golden_joints: np.ndarray) -> np.ndarray:
    return render_frames(golden_joints, GOLDEN_SPANS, size=SMALL, view=EXACT)


def test_golden_sample_encodes_to_mp4_and_gif_with_every_frame(golden_joints: np.ndarray, tmp_path: Path) -> None:
    mp4, gif = tmp_path / "clip.mp4", tmp_path / "clip.gif"
    written = render_motion(golden_joints, [mp4, gif], spans=GOLDEN_SPANS, size=SMALL)
    assert written == (mp4, gif)

    video = iio.imread(mp4, plugin="FFMPEG")
    assert video.shape == (170, SMALL[1], SMALL[0], 3)
    meta = next(imageio_ffmpeg.read_frames(mp4))
    assert meta["codec"] == "h264"
    assert meta["pix_fmt"].startswith("yuv420p")
    assert meta["fps"] == 20.0

    animation = iio.imread(gif, index=None)
    assert animation.shape[:3] == (170, SMALL[1], SMALL[0])
    assert Image.open(gif).info["duration"] == 50  # 20 fps

    # Both files hold the same drawing: the lossless GIF is close to the lossy MP4.
    assert np.abs(video.astype(int) - animation[..., :3].astype(int)).mean() < 6
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.gif", "clip.mp4"]  # no temp files left


def test_decoded_mp4_matches_the_drawn_frames(golden_joints: np.ndarray, tmp_path: Path) -> None:
    frames = render_frames(golden_joints[:40], size=SMALL)
    save_animation(frames, tmp_path / "clip.mp4", fps=20)
    decoded = iio.imread(tmp_path / "clip.mp4", plugin="FFMPEG")
    assert decoded.shape == frames.shape
    assert np.abs(decoded.astype(int) - frames.astype(int)).mean() < 4


def test_frames_change_as_the_figure_moves(golden_frames: np.ndarray) -> None:
    assert golden_frames.shape == (170, SMALL[1], SMALL[0], 3)
    assert golden_frames.dtype == np.uint8
    differences = np.abs(np.diff(golden_frames.astype(np.int16), axis=0)).sum(axis=(1, 2, 3))
    assert np.all(differences > 0)  # the frame counter alone guarantees this
    body_moves = np.abs(golden_frames[100].astype(int) - golden_frames[0].astype(int)).max(axis=-1) > 60
    assert body_moves.sum() > 100


def test_transition_border_marks_only_frames_around_boundaries(golden_frames: np.ndarray) -> None:
    halo = EXACT.transition_halo
    marked = {f for boundary in (60, 120) for f in range(boundary - halo, boundary + halo)}
    left_edge = golden_frames[:, SMALL[1] // 2, 0]
    is_amber = _near(left_edge, TRANSITION_COLOUR, tolerance=0)
    assert set(np.flatnonzero(is_amber)) == marked


def test_caption_changes_with_the_segment(golden_joints: np.ndarray, golden_frames: np.ndarray) -> None:
    band = golden_frames[:, :10, : SMALL[0] // 2]  # caption band, left of the transition badge
    assert np.array_equal(band[10], band[40])  # same segment, same caption
    assert not np.array_equal(band[40], band[90])
    assert not np.array_equal(band[90], band[150])
    uncaptioned = render_frames(golden_joints[:20], size=SMALL, view=EXACT)
    assert (uncaptioned[:, :10, : SMALL[0] // 2] == 255).all()  # empty white band
    assert not (band[10] == 255).all()


def test_progress_bar_ticks_sit_at_the_boundaries(golden_frames: np.ndarray) -> None:
    # Frame 30 is in no transition, so the only amber is the ticks; its cursor is inside the bar.
    frame = golden_frames[30]
    rows, columns = np.nonzero(_near(frame, TRANSITION_COLOUR, tolerance=0))
    assert rows.min() > SMALL[1] * 0.8  # all near the bottom
    ticks = np.split(np.unique(columns), np.flatnonzero(np.diff(np.unique(columns)) > 1) + 1)
    assert len(ticks) == 2
    bar_row = int(np.median(rows))
    track = np.flatnonzero(np.any(frame[bar_row] != frame[bar_row, 0], axis=-1))
    left, right = track.min(), track.max()
    for tick, boundary in zip(ticks, (60, 120), strict=True):
        expected = left + (right - left) * boundary / 169
        assert abs(tick.mean() - expected) <= 2


def test_left_side_is_blue_and_appears_on_the_right_seen_from_the_front() -> None:
    frames = render_frames(_walk(3, 0.0), size=(200, 200), view=ViewConfig(azimuth_deg=0.0, supersample=1))
    _, left_columns = np.nonzero(_near(frames[0], LEFT_COLOUR, tolerance=0))
    _, right_columns = np.nonzero(_near(frames[0], RIGHT_COLOUR, tolerance=0))
    assert len(left_columns) > 50 and len(right_columns) > 50
    # The character faces +Z, towards the camera, so its left (+X) is on the image's right.
    assert left_columns.mean() > right_columns.mean() + 10


def test_camera_keeps_a_long_walk_in_frame() -> None:
    joints = _walk(200, 10.0)
    size = (160, 120)
    camera = FollowCamera.following(joints, 0.0, size, 20, ViewConfig())
    pixels = np.stack([camera.to_pixels(camera.to_camera(t, joints[t])) for t in range(len(joints))])
    assert pixels[..., 0].min() > 0 and pixels[..., 0].max() < size[0]
    assert pixels[..., 1].min() > 0 and pixels[..., 1].max() < size[1]
    # The grid is fixed to the world: it scrolls under a walking figure and stands still under a
    # standing one (the rows checked hold floor only, above the progress bar).
    floor_rows = slice(int(size[1] * 0.75), int(size[1] * 0.85))
    walking = render_frames(joints[[80, 90]], size=size, view=EXACT)[:, floor_rows]
    standing = render_frames(_walk(2, 0.0), size=size, view=EXACT)[:, floor_rows]
    assert np.array_equal(standing[0], standing[1])
    assert (np.abs(walking[1].astype(int) - walking[0].astype(int)).max(axis=-1) > 20).sum() > 20


def test_key_frames() -> None:
    assert key_frames(170, GOLDEN_SPANS) == (29, 60, 89, 120, 144)
    assert key_frames(170) == (0, 24, 48, 72, 97, 121, 145, 169)
    assert key_frames(170, GOLDEN_SPANS, count=3) == (0, 84, 169)
    assert key_frames(2, count=8) == (0, 1)


def test_contact_sheet_size_and_labels(golden_joints: np.ndarray, tmp_path: Path) -> None:
    tile = (120, 90)
    by_segment = save_contact_sheet(golden_joints, tmp_path / "segments.png", GOLDEN_SPANS, tile_size=tile)
    with Image.open(by_segment) as image:
        assert image.size == (4 * 120, 2 * 90)  # 5 key frames in 4 columns
        sheet = np.asarray(image.convert("RGB"))
    # Tiles of transition frames (60 and 120: the 2nd and 4th) have an amber border.
    assert _near(sheet[45, 120 + 1], TRANSITION_COLOUR).all()
    assert _near(sheet[45, 360 + 1], TRANSITION_COLOUR).all()
    assert not _near(sheet[45, 0], TRANSITION_COLOUR).any()

    evenly = save_contact_sheet(golden_joints, tmp_path / "even.png", num_frames=6, tile_size=tile, columns=3)
    with Image.open(evenly) as image:
        assert image.size == (3 * 120, 2 * 90)


@pytest.mark.parametrize(
    ("joints", "path", "message"),
    [
        (np.zeros((10, 21, 3)), "out.mp4", "shape"),
        (np.full((10, 22, 3), np.nan), "out.gif", "NaN"),
        (np.zeros((10, 22, 3)), "out.avi", "extension"),
    ],
)
def test_bad_input_raises_before_writing(joints: np.ndarray, path: str, message: str, tmp_path: Path) -> None:
    with pytest.raises(InputError, match=message):
        render_motion(joints, [tmp_path / "good.gif", tmp_path / path], size=SMALL)
    assert list(tmp_path.iterdir()) == []


def test_bad_frames_and_sizes_raise_before_writing(tmp_path: Path) -> None:
    joints = _walk(4, 0.0)
    with pytest.raises(InputError, match="uint8"):
        save_animation(np.zeros((3, 32, 32, 3), dtype=np.float32), tmp_path / "a.gif")
    with pytest.raises(InputError, match="shape"):
        save_animation(np.zeros((3, 32, 32), dtype=np.uint8), tmp_path / "a.gif")
    with pytest.raises(InputError, match="even"):
        render_motion(joints, [tmp_path / "a.mp4"], size=(161, 120))
    with pytest.raises(InputError, match="past the motion"):
        render_motion(joints, [tmp_path / "a.gif"], spans=[SegmentSpan("x", 0, 9)], size=SMALL)
    with pytest.raises(InputError, match="extension"):
        save_contact_sheet(joints, tmp_path / "a.jpg")
    assert list(tmp_path.iterdir()) == []


def test_cli_renders_joints_and_features(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gif, sheet = tmp_path / "joints.gif", tmp_path / "sheet.png"
    source = str(GOLDEN_DIR / "012314_new_joints.npy")
    captions = ["--captions", "walk#0#60", "turn around#60#120", "--captions", "sit#120#170"]
    code = main(["render", source, "-o", str(gif), "-o", str(sheet), "--size", "96x64", *captions])
    assert code == 0
    assert iio.imread(gif, index=None).shape[:3] == (170, 64, 96)
    with Image.open(sheet) as image:
        assert image.size == (4 * 320, 2 * 240)  # default tiles, 5 key frames
    assert "wrote" in capsys.readouterr().out

    features = GOLDEN_DIR / "012314_new_joint_vecs.npy"
    mp4 = tmp_path / "features.mp4"
    assert main(["render", str(features), "-o", str(mp4), "--size", "64x48", "--fps", "10"]) == 0
    assert iio.imread(mp4, plugin="FFMPEG").shape[0] == len(np.load(features))


@pytest.mark.parametrize(
    ("array", "out", "message"),
    [
        (None, "out.mp4", "not found"),
        (np.zeros((10, 22)), "out.mp4", "shape"),
        (np.full((10, 22, 3), np.nan), "out.gif", "NaN"),
        (np.zeros((10, 22, 3)), "out.webm", "extension"),
    ],
)
def test_cli_errors_are_one_line_and_exit_2(
    array: np.ndarray | None, out: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = tmp_path / "motion.npy"
    if array is not None:
        np.save(source, array)
    output_dir = tmp_path / "renders"
    assert main(["render", str(source), "-o", str(output_dir / out)]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1
    assert error.startswith("seqmotion render: error:") and message in error
    assert not output_dir.exists() or list(output_dir.iterdir()) == []


def test_cli_rejects_malformed_captions(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    source = tmp_path / "motion.npy"
    np.save(source, _walk(10, 1.0))
    assert main(["render", str(source), "-o", str(tmp_path / "a.gif"), "--captions", "walk#zero#5"]) == 2
    assert "integer" in capsys.readouterr().err
    assert main(["render", str(source), "-o", str(tmp_path / "a.gif"), "--captions", "walk#0#50"]) == 2
    assert "past the motion" in capsys.readouterr().err
    assert not (tmp_path / "a.gif").exists()


def test_mp4_memory_does_not_grow_with_the_number_of_frames(tmp_path, golden_joints):
    import tracemalloc

    peaks = {}
    for frames in (40, 160):
        joints = np.concatenate([golden_joints] * (frames // len(golden_joints) + 1))[:frames]
        tracemalloc.start()
        render_motion(joints, [tmp_path / f"clip{frames}.mp4"], size=SMALL)
        peaks[frames] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    frame_bytes = SMALL[0] * SMALL[1] * 3
    # Streaming: 4x the frames must not hold 120 more frames; a buffered render would.
    assert peaks[160] - peaks[40] < 30 * frame_bytes, peaks


def test_long_gif_is_refused_before_drawing(tmp_path, golden_joints):
    from seqmotion.render.encode import MAX_GIF_FRAMES

    joints = np.repeat(golden_joints[:1], MAX_GIF_FRAMES + 1, axis=0)
    with pytest.raises(InputError, match=r"write an \.mp4"):
        render_motion(joints, [tmp_path / "long.gif"], size=SMALL)
    assert not list(tmp_path.iterdir())
