"""Stick-figure frames of a (T, 22, 3) motion, drawn with a small perspective camera and Pillow.

Every frame is drawn once into a uint8 RGB array; :mod:`seqmotion.render.encode` turns the same
frames into MP4, GIF or a PNG contact sheet. The camera looks at the character from a fixed
direction and follows its smoothed root, so a long walk stays in frame while the floor grid
scrolls past underneath: the scrolling grid is what makes forward motion visible.

Drawing is Pillow's ``ImageDraw`` on top of our own numpy projection (no matplotlib figure per
frame), which keeps a 200-frame clip at a second or two.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Iterator, Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from seqmotion.errors import InputError, SeqmotionError
from seqmotion.fileio import check_joints
from seqmotion.skeleton import FPS, KINEMATIC_CHAINS, LEFT_JOINTS, RIGHT_JOINTS
from seqmotion.timeline import SegmentSpan, check_spans, span_at, transition_frames

DEFAULT_SIZE = (640, 480)
DEFAULT_TILE_SIZE = (320, 240)
MIN_SIZE = 32  # pixels; below this the overlays no longer fit

Colour = tuple[int, int, int]

HEAD_JOINT = 15
ROOT_JOINT = 0

# Colours (RGB). Left/right follow the usual motion-paper convention of blue left, red right.
BACKGROUND = (246, 246, 242)
GRID = (150, 150, 160)
SHADOW = (212, 212, 208)
PATH_PAST = (70, 90, 200)
PATH_FUTURE = (185, 190, 215)
LEFT_COLOUR = (40, 110, 230)
RIGHT_COLOUR = (220, 60, 50)
SPINE_COLOUR = (55, 55, 65)
TEXT_COLOUR = (30, 30, 35)
CAPTION_BAND = (255, 255, 255)
TRANSITION_COLOUR = (245, 160, 20)
TRACK_COLOUR = (215, 215, 220)
SEGMENT_COLOURS = ((160, 185, 235), (150, 210, 175))  # alternate so neighbouring segments differ
CURSOR_COLOUR = (30, 30, 35)

# Sizes in metres, so that bones get thinner as they move away from the camera.
BONE_RADIUS_M = 0.022
HEAD_RADIUS_M = 0.09
SHADOW_RADIUS_M = 0.28
NEAR_PLANE_M = 0.05


@dataclasses.dataclass(frozen=True)
class ViewConfig:
    """Camera and overlay settings shared by animations and contact sheets.

    The camera sits ``distance`` metres from a look-at point that follows the root; with
    ``azimuth_deg=0`` it looks at a character facing +Z from the front.
    """

    azimuth_deg: float = 30.0
    elevation_deg: float = 18.0
    distance: float = 4.5
    vertical_fov_deg: float = 40.0
    follow_seconds: float = 1.0  # width of the moving average of the root that the camera follows
    grid_spacing: float = 0.5
    grid_radius: float = 4.0  # floor (and root path) fades out this far from the look-at point
    transition_halo: int = 4  # frames marked on each side of a segment boundary
    supersample: int = 2  # draw at this multiple of the size and box-filter down, for anti-aliasing
    overlays: bool = True  # caption, transition marks and progress bar

    def __post_init__(self) -> None:
        if not 0.0 < self.elevation_deg < 90.0:
            raise InputError(f"elevation_deg must be in (0, 90), got {self.elevation_deg}")
        if not 1.0 < self.vertical_fov_deg < 170.0:
            raise InputError(f"vertical_fov_deg must be in (1, 170), got {self.vertical_fov_deg}")
        for name in ("distance", "grid_spacing", "grid_radius"):
            if getattr(self, name) <= 0:
                raise InputError(f"{name} must be positive, got {getattr(self, name)}")
        if self.follow_seconds < 0 or self.transition_halo < 0:
            raise InputError("follow_seconds and transition_halo must not be negative")
        if self.supersample not in (1, 2, 3, 4):
            raise InputError(f"supersample must be 1, 2, 3 or 4, got {self.supersample}")


def check_size(size: Sequence[int], name: str = "size") -> tuple[int, int]:
    """Validate a (width, height) pair of pixels."""
    if len(size) != 2:
        raise InputError(f"{name} must be (width, height), got {tuple(size)}")
    width, height = (int(v) for v in size)
    if width != size[0] or height != size[1] or min(width, height) < MIN_SIZE:
        raise InputError(f"{name} must be two integers of at least {MIN_SIZE} pixels, got {tuple(size)}")
    return width, height


def check_fps(fps: int) -> int:
    """Validate a frame rate (frames per second, a positive integer)."""
    if isinstance(fps, bool) or int(fps) != fps or fps < 1:
        raise InputError(f"fps must be a positive integer, got {fps}")
    return int(fps)


def _moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0, edges padded with the end values (a new array)."""
    if window <= 1:
        return values.copy()
    before = window // 2
    padded = np.pad(values, ((before, window - 1 - before), (0, 0)), mode="edge")
    sums = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(padded, axis=0)])
    return (sums[window:] - sums[:-window]) / window


@dataclasses.dataclass(frozen=True)
class FollowCamera:
    """A pinhole camera with a fixed viewing direction whose eye moves with the character."""

    eye: np.ndarray  # (T, 3) world position per frame
    basis: np.ndarray  # (3, 3) rows: camera right, up, forward in world coordinates
    target: np.ndarray  # (T, 3) look-at point per frame
    focal: float  # pixels
    centre: tuple[float, float]  # principal point in pixels

    @classmethod
    def following(
        cls, joints: np.ndarray, floor: float, size: tuple[int, int], fps: int, view: ViewConfig
    ) -> FollowCamera:
        """Camera that keeps ``joints`` (T, 22, 3) in frame, looking at mid-body height."""
        window = max(1, round(view.follow_seconds * fps))
        root_xz = _moving_average(joints[:, ROOT_JOINT][:, [0, 2]], window)
        # Median body height, so a jump does not bob the camera but a crawl is still framed.
        look_height = floor + 0.5 * float(np.median(joints[:, :, 1].max(axis=1) - floor))
        target = np.stack([root_xz[:, 0], np.full(len(root_xz), look_height), root_xz[:, 1]], axis=1)

        azimuth, elevation = math.radians(view.azimuth_deg), math.radians(view.elevation_deg)
        towards_eye = np.array(
            [
                math.cos(elevation) * math.sin(azimuth),
                math.sin(elevation),
                math.cos(elevation) * math.cos(azimuth),
            ]
        )
        forward = -towards_eye
        right = np.cross(forward, [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        width, height = size
        focal = (height / 2) / math.tan(math.radians(view.vertical_fov_deg) / 2)
        return cls(
            eye=target + view.distance * towards_eye,
            basis=np.stack([right, up, forward]),
            target=target,
            focal=focal,
            centre=(width / 2, height / 2),
        )

    def to_camera(self, frame: int, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) to camera coordinates (x right, y up, z depth) at ``frame``."""
        return (points - self.eye[frame]) @ self.basis.T

    def to_pixels(self, camera_points: np.ndarray) -> np.ndarray:
        """Camera points (..., 3) with positive depth to pixel coordinates (..., 2)."""
        depth = camera_points[..., 2]
        x = self.centre[0] + self.focal * camera_points[..., 0] / depth
        y = self.centre[1] - self.focal * camera_points[..., 1] / depth
        return np.stack([x, y], axis=-1)


def _clip_to_near(start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip camera-space segments (N, 3) to depth >= NEAR_PLANE_M; returns start, end, kept mask."""
    z_start, z_end = start[:, 2], end[:, 2]
    kept = (z_start >= NEAR_PLANE_M) | (z_end >= NEAR_PLANE_M)
    with np.errstate(divide="ignore", invalid="ignore"):
        crossing = start + ((NEAR_PLANE_M - z_start) / (z_end - z_start))[:, None] * (end - start)
    start = np.where((z_start < NEAR_PLANE_M)[:, None], crossing, start)
    end = np.where((z_end < NEAR_PLANE_M)[:, None], crossing, end)
    return start[kept], end[kept], kept


def _blend(colour: Colour, weight: np.ndarray) -> np.ndarray:
    """Colours (N, 3) fading from BACKGROUND (weight 0) to ``colour`` (weight 1)."""
    background = np.asarray(BACKGROUND, dtype=np.float64)
    mixed = background + weight[:, None] * (np.asarray(colour, dtype=np.float64) - background)
    return np.round(mixed).astype(np.int64)


def _grid_pieces(spacing: float, radius: float) -> np.ndarray:
    """Unit-cell pieces (P, 2, 2) of a square floor grid around the origin, in (x, z)."""
    n = math.ceil(radius / spacing)
    lines = np.arange(-n, n + 1) * spacing
    cell_starts = np.arange(-n, n) * spacing
    along_z = np.stack(
        [
            np.stack(np.broadcast_arrays(lines[:, None], cell_starts[None, :]), axis=-1),
            np.stack(np.broadcast_arrays(lines[:, None], cell_starts[None, :] + spacing), axis=-1),
        ],
        axis=2,
    ).reshape(-1, 2, 2)
    along_x = along_z[:, :, ::-1]  # the same pieces with x and z swapped
    return np.concatenate([along_z, along_x])


def _bones() -> tuple[tuple[int, int, Colour], ...]:
    """(parent, child, colour) for every bone of the kinematic chains, coloured by body side."""
    bones = []
    for chain in KINEMATIC_CHAINS:
        if set(chain) & set(LEFT_JOINTS):
            colour = LEFT_COLOUR
        elif set(chain) & set(RIGHT_JOINTS):
            colour = RIGHT_COLOUR
        else:
            colour = SPINE_COLOUR
        bones.extend((parent, child, colour) for parent, child in itertools.pairwise(chain))
    return tuple(bones)


BONES = _bones()


def _font(pixels: int) -> ImageFont.FreeTypeFont:
    """Pillow's bundled scalable font (its wheels ship FreeType), so no system font is needed."""
    font = ImageFont.load_default(size=max(6, pixels))
    if not isinstance(font, ImageFont.FreeTypeFont):
        raise SeqmotionError("this Pillow build has no FreeType support, which the renderer's captions need")
    return font


def _fit_text(draw: ImageDraw.ImageDraw, text: str, font: ImageFont.FreeTypeFont, max_width: float) -> str:
    """``text`` shortened with '...' so that it fits in ``max_width`` pixels."""
    if draw.textlength(text, font=font) <= max_width:
        return text
    low, high = 0, len(text)
    while low < high:  # longest prefix that fits together with the ellipsis
        middle = (low + high + 1) // 2
        if draw.textlength(text[:middle].rstrip() + "...", font=font) <= max_width:
            low = middle
        else:
            high = middle - 1
    return text[:low].rstrip() + "..."


class StickFigureDrawer:
    """Draws single frames of one motion; everything that does not change per frame is computed once."""

    def __init__(
        self,
        joints: np.ndarray,
        spans: Sequence[SegmentSpan] = (),
        canvas_size: tuple[int, int] = DEFAULT_SIZE,
        fps: int = FPS,
        view: ViewConfig | None = None,
    ) -> None:
        self.joints = check_joints(joints)
        self.num_frames = len(self.joints)
        self.spans = check_spans(spans, self.num_frames)
        self.size = check_size(canvas_size, "canvas_size")
        self.fps = check_fps(fps)
        self.view = view or ViewConfig()
        self.floor = float(self.joints[:, :, 1].min())
        self.camera = FollowCamera.following(self.joints, self.floor, self.size, fps, self.view)
        self.grid = _grid_pieces(self.view.grid_spacing, self.view.grid_radius)
        self.root_path = np.stack(
            [
                self.joints[:, ROOT_JOINT, 0],
                np.full(self.num_frames, self.floor),
                self.joints[:, ROOT_JOINT, 2],
            ],
            axis=1,
        )
        angles = np.linspace(0.0, 2 * math.pi, 24, endpoint=False)
        self.shadow_ring = SHADOW_RADIUS_M * np.stack([np.cos(angles), np.zeros_like(angles), np.sin(angles)], axis=1)
        self.boundaries = transition_frames(self.spans)
        self.in_transition = np.zeros(self.num_frames, dtype=bool)
        for boundary in self.boundaries:
            halo = self.view.transition_halo
            self.in_transition[max(0, boundary - halo) : boundary + halo] = True
        height = self.size[1]
        self.caption_font = _font(round(height / 22))
        self.small_font = _font(round(height / 32))

    # -- world ----------------------------------------------------------------------------------

    def _floor_segments(
        self,
        draw: ImageDraw.ImageDraw,
        frame: int,
        start: np.ndarray,
        end: np.ndarray,
        colour: Colour,
        width: int,
    ) -> None:
        """Draw world segments on the floor, fading with distance from the look-at point."""
        middle = (start + end)[:, [0, 2]] / 2
        distance = np.linalg.norm(middle - self.camera.target[frame, [0, 2]], axis=1)
        weight = np.clip(1.0 - distance / self.view.grid_radius, 0.0, 1.0)
        visible = weight > 0
        start_cam, end_cam, kept = _clip_to_near(
            self.camera.to_camera(frame, start[visible]), self.camera.to_camera(frame, end[visible])
        )
        colours = _blend(colour, weight[visible][kept])
        start_px, end_px = self.camera.to_pixels(start_cam), self.camera.to_pixels(end_cam)
        for a, b, c in zip(start_px.tolist(), end_px.tolist(), colours.tolist(), strict=True):
            draw.line((a[0], a[1], b[0], b[1]), fill=tuple(c), width=width)

    def _draw_floor(self, draw: ImageDraw.ImageDraw, frame: int, line_width: int) -> None:
        spacing = self.view.grid_spacing
        # Snap the grid to world multiples of the spacing so it scrolls with the world, not the camera.
        snapped = np.round(self.camera.target[frame, [0, 2]] / spacing) * spacing
        pieces = self.grid + snapped
        pieces_3d = np.insert(pieces, 1, self.floor, axis=2)
        self._floor_segments(draw, frame, pieces_3d[:, 0], pieces_3d[:, 1], GRID, line_width)

        shadow_cam = self.camera.to_camera(frame, self.root_path[frame] + self.shadow_ring)
        if np.all(shadow_cam[:, 2] > NEAR_PLANE_M):
            draw.polygon([tuple(p) for p in self.camera.to_pixels(shadow_cam).tolist()], fill=SHADOW)

        if self.num_frames > 1:
            path_width = 2 * line_width
            past = slice(0, frame)
            self._floor_segments(
                draw, frame, self.root_path[:-1][past], self.root_path[1:][past], PATH_PAST, path_width
            )
            future = slice(frame, None)
            self._floor_segments(
                draw, frame, self.root_path[:-1][future], self.root_path[1:][future], PATH_FUTURE, path_width
            )

    def _draw_skeleton(self, draw: ImageDraw.ImageDraw, frame: int) -> None:
        joints_cam = self.camera.to_camera(frame, self.joints[frame])
        parents = np.array([bone[0] for bone in BONES])
        children = np.array([bone[1] for bone in BONES])
        start, end, kept = _clip_to_near(joints_cam[parents], joints_cam[children])
        colours = [bone[2] for bone, keep in zip(BONES, kept, strict=True) if keep]
        depth = (start[:, 2] + end[:, 2]) / 2
        start_px, end_px = self.camera.to_pixels(start), self.camera.to_pixels(end)
        focal = self.camera.focal

        items = [(float(d), "bone", i) for i, d in enumerate(depth)]
        head = joints_cam[HEAD_JOINT]
        if head[2] > HEAD_RADIUS_M + NEAR_PLANE_M:
            items.append((float(head[2]), "head", -1))
        # Painter's algorithm: far bones first, so a limb in front of the body covers it.
        for item_depth, kind, index in sorted(items, reverse=True):
            if kind == "head":
                centre = self.camera.to_pixels(head)
                radius = HEAD_RADIUS_M * focal / item_depth
                draw.ellipse(
                    (centre[0] - radius, centre[1] - radius, centre[0] + radius, centre[1] + radius),
                    fill=SPINE_COLOUR,
                )
                continue
            width = max(1, round(2 * BONE_RADIUS_M * focal / item_depth))
            a, b = start_px[index], end_px[index]
            draw.line((a[0], a[1], b[0], b[1]), fill=colours[index], width=width)
            # Round caps: Pillow's wide lines end flat, which leaves notches at the joints.
            cap = width / 2
            for x, y in (a, b):
                draw.ellipse((x - cap, y - cap, x + cap, y + cap), fill=colours[index])

    # -- overlays -------------------------------------------------------------------------------

    def _draw_overlays(self, draw: ImageDraw.ImageDraw, frame: int) -> None:
        width, height = self.size
        margin = max(2, round(height / 60))
        transition = bool(self.in_transition[frame])

        band_height = round(self.caption_font.size * 1.7)
        draw.rectangle((0, 0, width, band_height), fill=CAPTION_BAND)
        badge_text = "transition"
        badge_width = draw.textlength(badge_text, font=self.small_font) + 2 * margin
        span = span_at(self.spans, frame)
        if span is not None:
            index = self.spans.index(span)
            label = f"{index + 1}/{len(self.spans)}  {span.text}"
            label = _fit_text(draw, label, self.caption_font, width - badge_width - 4 * margin)
            draw.text((2 * margin, band_height / 2), label, fill=TEXT_COLOUR, font=self.caption_font, anchor="lm")
        if transition:
            left = width - badge_width - margin
            draw.rounded_rectangle(
                (left, margin, width - margin, band_height - margin), radius=margin, fill=TRANSITION_COLOUR
            )
            draw.text(
                ((left + width - margin) / 2, band_height / 2),
                badge_text,
                fill=(255, 255, 255),
                font=self.small_font,
                anchor="mm",
            )

        # Progress bar: segments shaded, boundaries ticked, the current frame as a cursor.
        bar_height = max(3, round(height / 60))
        left, right = 3 * margin, width - 3 * margin
        bottom = height - 2 * margin
        top = bottom - bar_height

        def x_of(f: float) -> float:
            return left + (right - left) * f / max(1, self.num_frames - 1)

        draw.rectangle((left, top, right, bottom), fill=TRACK_COLOUR)
        for i, segment in enumerate(self.spans):
            draw.rectangle(
                (x_of(segment.start), top, x_of(segment.end - 1), bottom),
                fill=SEGMENT_COLOURS[i % len(SEGMENT_COLOURS)],
            )
        tick_width = max(1, bar_height // 3)
        for boundary in self.boundaries:
            x = x_of(boundary)
            draw.line((x, top - bar_height, x, bottom + bar_height // 2), fill=TRANSITION_COLOUR, width=tick_width)
        cursor = x_of(frame)
        draw.ellipse(
            (
                cursor - bar_height,
                top + bar_height / 2 - bar_height,
                cursor + bar_height,
                top + bar_height / 2 + bar_height,
            ),
            fill=CURSOR_COLOUR,
        )
        draw.text(
            (right, top - bar_height - margin / 2),
            # 0-based like SegmentSpan and the contact sheet labels, so the numbers can be looked up.
            f"frame {frame}  {frame / self.fps:5.2f} s",
            fill=TEXT_COLOUR,
            font=self.small_font,
            anchor="rs",
        )

        if transition:
            border = max(2, round(height / 70))
            draw.rectangle((0, 0, width - 1, height - 1), outline=TRANSITION_COLOUR, width=border)

    # -- public ---------------------------------------------------------------------------------

    def draw_image(self, frame: int) -> Image.Image:
        """Frame ``frame`` as a Pillow RGB image of the canvas size."""
        if not 0 <= frame < self.num_frames:
            raise InputError(f"frame {frame} is outside the motion's {self.num_frames} frames")
        image = Image.new("RGB", self.size, BACKGROUND)
        draw = ImageDraw.Draw(image)
        self._draw_floor(draw, frame, line_width=max(1, round(self.size[1] / 400)))
        self._draw_skeleton(draw, frame)
        if self.view.overlays:
            self._draw_overlays(draw, frame)
        return image


def render_frames(
    joints: np.ndarray,
    spans: Sequence[SegmentSpan] | None = None,
    size: Sequence[int] = DEFAULT_SIZE,
    fps: int = FPS,
    view: ViewConfig | None = None,
) -> np.ndarray:
    """Draw every frame of a (T, 22, 3) motion (Y up, metres) as a stick figure.

    ``spans`` supply the caption of each frame and the transition marks. Returns a new
    (T, H, W, 3) uint8 array for ``size=(W, H)``; at the default size each frame is 0.9 MB.
    """
    width, height = check_size(size)
    frames = np.empty((len(joints), height, width, 3), dtype=np.uint8)
    for index, frame in enumerate(iter_frames(joints, spans, size, fps, view)):
        frames[index] = frame
    return frames


def iter_frames(
    joints: np.ndarray,
    spans: Sequence[SegmentSpan] | None = None,
    size: Sequence[int] = DEFAULT_SIZE,
    fps: int = FPS,
    view: ViewConfig | None = None,
) -> Iterator[np.ndarray]:
    """The frames of :func:`render_frames` one at a time, for encoders that take a stream: the
    memory then does not grow with the motion's length."""
    view = view or ViewConfig()
    width, height = check_size(size)
    scale = view.supersample
    drawer = StickFigureDrawer(joints, spans or (), (width * scale, height * scale), fps, view)
    for frame in range(drawer.num_frames):
        image = drawer.draw_image(frame)
        yield np.asarray(image.reduce(scale) if scale > 1 else image)


def key_frames(num_frames: int, spans: Sequence[SegmentSpan] = (), count: int | None = None) -> tuple[int, ...]:
    """Frames worth showing on a contact sheet.

    ``count`` evenly spaced frames (first and last included) when given; otherwise the middle
    of every segment plus every transition frame when there are spans, else 8 evenly spaced.
    """
    if num_frames < 1:
        raise InputError("a contact sheet needs at least one frame")
    if count is None and spans:
        picks = {(span.start + span.end - 1) // 2 for span in spans} | set(transition_frames(spans))
        return tuple(sorted(picks))
    count = 8 if count is None else count
    if count < 1:
        raise InputError(f"num_frames must be at least 1, got {count}")
    return tuple(int(f) for f in np.unique(np.round(np.linspace(0, num_frames - 1, min(count, num_frames)))))


def draw_contact_sheet(
    joints: np.ndarray,
    frames: Sequence[int],
    spans: Sequence[SegmentSpan] | None = None,
    tile_size: Sequence[int] = DEFAULT_TILE_SIZE,
    columns: int = 4,
    fps: int = FPS,
    view: ViewConfig | None = None,
) -> np.ndarray:
    """A grid of the given frames, each labelled with its frame index and segment text.

    The sheet is exactly ``min(columns, len(frames)) * tile_width`` wide and
    ``ceil(len(frames) / columns) * tile_height`` high; transition frames get an orange border.
    Returns a new (H, W, 3) uint8 array.
    """
    view = view or ViewConfig()
    tile_width, tile_height = check_size(tile_size, "tile_size")
    if columns < 1:
        raise InputError(f"columns must be at least 1, got {columns}")
    if not frames:
        raise InputError("a contact sheet needs at least one frame")
    scale = view.supersample
    drawer = StickFigureDrawer(
        joints,
        spans or (),
        (tile_width * scale, tile_height * scale),
        fps,
        dataclasses.replace(view, overlays=False),
    )
    columns = min(columns, len(frames))
    rows = math.ceil(len(frames) / columns)
    sheet = Image.new("RGB", (columns * tile_width, rows * tile_height), BACKGROUND)
    font = _font(round(tile_height / 16))
    for i, frame in enumerate(frames):
        tile = drawer.draw_image(frame)
        tile = tile.reduce(scale) if scale > 1 else tile
        draw = ImageDraw.Draw(tile)
        span = span_at(drawer.spans, frame)
        label = f"frame {frame}" + (f"  {span.text}" if span is not None else "")
        pad = max(2, tile_height // 60)
        band_top = tile_height - round(font.size * 1.6)
        draw.rectangle((0, band_top, tile_width, tile_height), fill=CAPTION_BAND)
        label = _fit_text(draw, label, font, tile_width - 2 * pad)
        draw.text((pad, (band_top + tile_height) / 2), label, fill=TEXT_COLOUR, font=font, anchor="lm")
        outline = TRANSITION_COLOUR if drawer.in_transition[frame] else TRACK_COLOUR
        border = pad if drawer.in_transition[frame] else 1
        draw.rectangle((0, 0, tile_width - 1, tile_height - 1), outline=outline, width=border)
        sheet.paste(tile, ((i % columns) * tile_width, (i // columns) * tile_height))
    return np.asarray(sheet).copy()
