"""Motion capture in: read a BVH file and retarget it onto the SMPL 22-joint skeleton at 20 fps.

:func:`load_bvh_joints` is the whole path: :func:`parse_bvh` reads the hierarchy and the motion;
:func:`bvh_positions` runs forward kinematics (a joint's position channels, when it has them,
replace its offset, as BVH defines); :func:`retarget` picks the 22 SMPL joints by name with a
:class:`JointMap` (built in for SMPL names, which our own BVH export writes, for the Bandai Namco
skeleton, for CMU and for Mixamo; a JSON file for anything else); the length unit and the up
axis are read off the standing body (:func:`detect_units`, :func:`detect_up_axis`); and
:func:`resample` brings the clip to 20 fps with a cubic spline over time, keeping its duration.

Joints come out in metres, Y up, in the capture's own world frame (not canonicalised: the
HumanML3D feature extraction does that). Skeletons with fewer spine joints than SMPL's three get
the missing ones placed along their spine (the map says where).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from seqmotion import skeleton as sk
from seqmotion.errors import DataFormatError, InputError
from seqmotion.rotations import euler_to_matrix

# A BVH file larger than this is refused before it is read (about 2 h of 60-joint capture at 120 fps).
MAX_BVH_BYTES = 1 << 30
TARGET_FPS = sk.FPS
_POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
_ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")


@dataclasses.dataclass(frozen=True)
class BvhClip:
    """A parsed BVH file: the joint tree, each joint's channels, and the channel values per frame."""

    names: tuple[str, ...]
    parents: tuple[int, ...]  # -1 for a root
    offsets: np.ndarray  # (J, 3), file units
    channels: tuple[tuple[str, ...], ...]  # per joint, in file order
    values: np.ndarray  # (T, total channels)
    frame_time: float

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def num_frames(self) -> int:
        return len(self.values)


def parse_bvh(text: str, source: str = "BVH") -> BvhClip:
    """Parse the text of a BVH file; DataFormatError (naming ``source``) for anything malformed."""
    tokens = text.split()
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[tuple[str, ...]] = []
    stack: list[int] = []
    position = 0

    def take() -> str:
        nonlocal position
        if position >= len(tokens):
            raise DataFormatError(f"{source}: the file ends inside its HIERARCHY")
        position += 1
        return tokens[position - 1]

    def numbers(count: int, what: str) -> list[float]:
        try:
            return [float(take()) for _ in range(count)]
        except ValueError:
            raise DataFormatError(f"{source}: {what} must be {count} numbers") from None

    if take() != "HIERARCHY":
        raise DataFormatError(f"{source} is not a BVH file (it does not start with HIERARCHY)")
    pending_end_site = 0  # End Site blocks are read and dropped: they carry no motion
    while True:
        token = take()
        if token in ("ROOT", "JOINT"):
            name = take()
            if token == "JOINT" and not stack:
                raise DataFormatError(f"{source}: JOINT {name} outside any ROOT")
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0])
            channels.append(())
            if take() != "{":
                raise DataFormatError(f"{source}: expected '{{' after {token} {name}")
            stack.append(len(names) - 1)
        elif token == "End":
            take()  # "Site"
            if take() != "{":
                raise DataFormatError(f"{source}: expected '{{' after End Site")
            pending_end_site += 1
        elif token == "OFFSET":
            values = numbers(3, "OFFSET")
            if not pending_end_site:
                if not stack:
                    raise DataFormatError(f"{source}: OFFSET outside a joint")
                offsets[stack[-1]] = values
        elif token == "CHANNELS":
            if not stack or pending_end_site:
                raise DataFormatError(f"{source}: CHANNELS outside a joint")
            try:
                count = int(take())
            except ValueError:
                raise DataFormatError(f"{source}: CHANNELS needs a count") from None
            names_ = tuple(take() for _ in range(count))
            unknown = [c for c in names_ if c not in _POSITION_CHANNELS + _ROTATION_CHANNELS]
            if unknown:
                raise DataFormatError(f"{source}: unknown channel(s) {unknown} of joint {names[stack[-1]]}")
            channels[stack[-1]] = names_
        elif token == "}":
            if pending_end_site:
                pending_end_site -= 1
            elif stack:
                stack.pop()
            else:
                raise DataFormatError(f"{source}: unbalanced '}}' in HIERARCHY")
        elif token == "MOTION":
            break
        else:
            raise DataFormatError(f"{source}: unexpected {token!r} in HIERARCHY")
    if stack or not names:
        raise DataFormatError(f"{source}: HIERARCHY is incomplete")
    if take() != "Frames:":
        raise DataFormatError(f"{source}: expected 'Frames:' after MOTION")
    try:
        frames = int(take())
    except ValueError:
        raise DataFormatError(f"{source}: 'Frames:' needs a whole number") from None
    if take() != "Frame" or take() != "Time:":
        raise DataFormatError(f"{source}: expected 'Frame Time:'")
    frame_time = numbers(1, "Frame Time")[0]
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise DataFormatError(f"{source}: Frame Time must be a positive number of seconds, got {frame_time}")
    width = sum(len(c) for c in channels)
    data = tokens[position:]
    if frames < 1 or len(data) != frames * width:
        raise DataFormatError(f"{source}: {frames} frames of {width} channels need {frames * width} values, "
                              f"the file has {len(data)}")
    try:
        values = np.asarray(data, dtype=np.float64).reshape(frames, width)
    except ValueError:
        raise DataFormatError(f"{source}: the MOTION section has values that are not numbers") from None
    if not np.isfinite(values).all():
        raise DataFormatError(f"{source}: the MOTION section has NaN or infinite values")
    return BvhClip(tuple(names), tuple(parents), np.asarray(offsets, dtype=np.float64), tuple(channels), values,
                   float(frame_time))


def read_bvh(path: str | os.PathLike[str]) -> BvhClip:
    """Parse a BVH file; InputError for a missing or oversized file."""
    file = Path(path)
    if not file.is_file():
        raise InputError(f"BVH file not found: {file}")
    if file.stat().st_size > MAX_BVH_BYTES:
        raise InputError(f"{file} is {file.stat().st_size} bytes; BVH files over {MAX_BVH_BYTES} bytes are refused")
    try:
        text = file.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError:
        raise DataFormatError(f"{file} is not a text BVH file") from None
    return parse_bvh(text, str(file))


def bvh_positions(clip: BvhClip) -> np.ndarray:
    """Global joint positions (T, J, 3) in file units and axes, by forward kinematics.

    A joint's rotation is the product of its rotation channels in file order (intrinsic, as
    BVH defines); its translation from the parent is its position channels when it has them,
    else its OFFSET.
    """
    frames, count = clip.num_frames, len(clip.names)
    positions = np.zeros((frames, count, 3))
    rotations = np.zeros((frames, count, 3, 3))
    column = 0
    for joint in range(count):
        names = clip.channels[joint]
        values = clip.values[:, column:column + len(names)]
        column += len(names)
        translation = np.broadcast_to(clip.offsets[joint], (frames, 3)).copy()
        order = "".join(c[0] for c in names if c in _ROTATION_CHANNELS)
        angles = np.radians(np.stack([values[:, i] for i, c in enumerate(names) if c in _ROTATION_CHANNELS], -1)
                            ) if order else np.zeros((frames, 0))
        for i, c in enumerate(names):
            if c in _POSITION_CHANNELS:
                translation[:, _POSITION_CHANNELS.index(c)] = values[:, i]
        local = euler_to_matrix(angles, order) if order else np.broadcast_to(np.eye(3), (frames, 3, 3))
        parent = clip.parents[joint]
        if parent < 0:
            positions[:, joint] = translation
            rotations[:, joint] = local
        else:
            positions[:, joint] = positions[:, parent] + np.einsum("tij,tj->ti", rotations[:, parent], translation)
            rotations[:, joint] = rotations[:, parent] @ local
    return positions


# Joint maps --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Between:
    """A joint placed a fraction ``at`` of the way from source joint ``start`` to ``end``."""

    start: str
    end: str
    at: float


Source = str | Between


@dataclasses.dataclass(frozen=True)
class JointMap:
    """Where each of the 22 SMPL joints is in a source skeleton (names compared case-insensitively)."""

    name: str
    joints: Mapping[str, Source]

    def __post_init__(self) -> None:
        missing = [j for j in sk.JOINT_NAMES if j not in self.joints]
        extra = [j for j in self.joints if j not in sk.JOINT_NAMES]
        if missing or extra:
            raise InputError(f"joint map {self.name!r}: " + "; ".join(
                part for part in (f"no entry for {', '.join(missing)}" if missing else "",
                                  f"unknown SMPL joint(s) {', '.join(extra)}" if extra else "") if part))

    def source_names(self) -> set[str]:
        out: set[str] = set()
        for source in self.joints.values():
            out |= {source.start, source.end} if isinstance(source, Between) else {source}
        return {name.lower() for name in out}

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> JointMap:
        """A map from JSON: ``{"pelvis": "Hips", "spine1": {"between": ["Hips", "Spine"], "at": 0.5}, ...}``."""
        file = Path(path)
        try:
            data = json.loads(file.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"cannot read joint map {file}: {exc}") from None
        if not isinstance(data, dict):
            raise InputError(f"joint map {file} must be a JSON object of SMPL joint -> source joint")
        joints: dict[str, Source] = {}
        for key, value in data.items():
            if isinstance(value, str):
                joints[key] = value
            elif (isinstance(value, dict) and isinstance(value.get("between"), list) and len(value["between"]) == 2
                  and all(isinstance(v, str) for v in value["between"])
                  and isinstance(value.get("at"), int | float) and 0.0 <= value["at"] <= 1.0):
                joints[key] = Between(value["between"][0], value["between"][1], float(value["at"]))
            else:
                raise InputError(f"joint map {file}: {key!r} must be a joint name or "
                                 '{"between": [A, B], "at": 0..1}')
        return cls(file.stem, joints)


def _sided(left: str, right: str, parts: Mapping[str, str]) -> dict[str, str]:
    """SMPL's left_/right_ joints from a pattern per side, e.g. parts={"hip": "{}UpLeg"} with left="Left"."""
    return {f"{side}_{joint}": pattern.format(prefix) for joint, pattern in parts.items()
            for side, prefix in (("left", left), ("right", right))}


_LIMBS = ("hip", "knee", "ankle", "foot", "collar", "shoulder", "elbow", "wrist")
JOINT_MAPS: dict[str, JointMap] = {
    # Our own BVH export (and SMPL-named rigs).
    "smpl": JointMap("smpl", {name: name for name in sk.JOINT_NAMES}),
    # Bandai Namco Research Motion: three spine joints along Hips -> Spine -> Chest (the reference conversion's
    # fractions), Chest as SMPL's spine3.
    "bandai": JointMap("bandai", {
        "pelvis": "Hips", "spine1": Between("Hips", "Spine", 0.624), "spine2": Between("Spine", "Chest", 0.535),
        "spine3": "Chest", "neck": "Neck", "head": "Head",
        **{f"{side}_{joint}": f"{part}_{s}" for side, s in (("left", "L"), ("right", "R"))
           for joint, part in zip(_LIMBS, ("UpperLeg", "LowerLeg", "Foot", "Toes", "Shoulder", "UpperArm",
                                           "LowerArm", "Hand"), strict=True)},
    }),
    # CMU motion capture BVH (the ASF/AMC conversions): LowerBack sits at the hips, Spine and Spine1 above.
    "cmu": JointMap("cmu", {
        "pelvis": "Hips", "spine1": Between("Hips", "Spine", 0.5), "spine2": "Spine", "spine3": "Spine1",
        "neck": "Neck", "head": "Head",
        **_sided("Left", "Right", {"hip": "{}UpLeg", "knee": "{}Leg", "ankle": "{}Foot", "foot": "{}ToeBase",
                                   "collar": "{}Shoulder", "shoulder": "{}Arm", "elbow": "{}ForeArm",
                                   "wrist": "{}Hand"}),
    }),
    # Mixamo rigs (the "mixamorig:" namespace is dropped before matching).
    "mixamo": JointMap("mixamo", {
        "pelvis": "Hips", "spine1": "Spine", "spine2": "Spine1", "spine3": "Spine2", "neck": "Neck", "head": "Head",
        **_sided("Left", "Right", {"hip": "{}UpLeg", "knee": "{}Leg", "ankle": "{}Foot", "foot": "{}ToeBase",
                                   "collar": "{}Shoulder", "shoulder": "{}Arm", "elbow": "{}ForeArm",
                                   "wrist": "{}Hand"}),
    }),
}


def _plain(name: str) -> str:
    """A joint name without a namespace ("mixamorig:Hips" -> "hips"), lower case."""
    return name.rsplit(":", 1)[-1].lower()


def detect_joint_map(names: Sequence[str]) -> JointMap:
    """The built-in map that fits ``names`` most directly; InputError naming what is missing.

    Of the maps whose every source joint is present, the one that places the most SMPL joints
    on a joint of their own (not between two) wins: a Mixamo rig also has every joint the CMU
    map reads, but the Mixamo map uses its three spine joints directly.
    """
    present = {_plain(n) for n in names}
    fitting = [m for m in JOINT_MAPS.values() if not m.source_names() - present]
    if fitting:
        return max(fitting, key=lambda m: sum(not isinstance(s, Between) for s in m.joints.values()))
    best, best_missing = None, None
    for joint_map in JOINT_MAPS.values():
        missing = sorted(joint_map.source_names() - present)
        if best_missing is None or len(missing) < len(best_missing):
            best, best_missing = joint_map, missing
    assert best is not None and best_missing is not None
    unmapped = [smpl for smpl, source in best.joints.items()
                if ({source.start.lower(), source.end.lower()} if isinstance(source, Between) else {source.lower()})
                - present]
    raise InputError(
        f"no built-in joint map ({', '.join(JOINT_MAPS)}) fits this skeleton; closest is {best.name!r}, which "
        f"cannot place {', '.join(unmapped)} (missing source joints {', '.join(best_missing)}); the file has "
        f"{', '.join(names)}. Pass --joint-map FILE (JSON: SMPL joint -> source joint name)")


def retarget(positions: np.ndarray, names: Sequence[str], joint_map: JointMap) -> np.ndarray:
    """The 22 SMPL joints (T, 22, 3) from source positions (T, J, 3) and their ``names``."""
    index = {_plain(n): i for i, n in enumerate(names)}

    def at(name: str) -> np.ndarray:
        key = _plain(name)
        if key not in index:
            raise InputError(f"joint map {joint_map.name!r} names {name!r}, which the file does not have")
        return positions[:, index[key]]

    out = np.empty((len(positions), sk.NUM_JOINTS, 3))
    for k, smpl in enumerate(sk.JOINT_NAMES):
        source = joint_map.joints[smpl]
        if isinstance(source, Between):
            start = at(source.start)
            out[:, k] = start + source.at * (at(source.end) - start)
        else:
            out[:, k] = at(source)
    return out


# Units, axes, frame rate -------------------------------------------------------------------------

# Standing height (head over the lower foot) per unit; a body 0.5-3 m tall fixes the unit.
_UNIT_SCALES = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def detect_up_axis(joints: np.ndarray) -> str:
    """``"y"`` or ``"z"``: the axis along which the head is above the feet in the first frame."""
    body = joints[0, sk.JOINT_INDEX["head"]] - 0.5 * (joints[0, sk.JOINT_INDEX["left_ankle"]]
                                                       + joints[0, sk.JOINT_INDEX["right_ankle"]])
    axis = int(np.argmax(np.abs(body)))
    if axis == 0 or body[axis] < 0:
        raise InputError("cannot tell the up axis: in the first frame the head is not above the feet along +Y or +Z")
    return "y" if axis == 1 else "z"


def to_y_up(joints: np.ndarray, up: str) -> np.ndarray:
    """Joints with Y up: a Z-up capture is rotated -90° about X ((x, y, z) -> (x, z, -y))."""
    if up == "y":
        return joints
    if up != "z":
        raise InputError(f"up axis must be 'y' or 'z', got {up!r}")
    return np.stack((joints[..., 0], joints[..., 2], -joints[..., 1]), axis=-1)


def detect_units(joints: np.ndarray) -> str:
    """``"m"``, ``"cm"`` or ``"mm"``, whichever makes the first frame's body 0.5-3 m tall (Y up)."""
    height = float(joints[0, :, 1].max() - joints[0, :, 1].min())
    for unit, scale in _UNIT_SCALES.items():
        if 0.5 <= height * scale <= 3.0:
            return unit
    raise InputError(f"cannot tell the length unit: the body is {height:g} file units tall; pass --units")


def resample(joints: np.ndarray, source_fps: float, target_fps: float = TARGET_FPS) -> np.ndarray:
    """(T, 22, 3) at ``target_fps`` with a cubic spline over time; the duration is kept."""
    if not (math.isfinite(source_fps) and source_fps > 0):
        raise InputError(f"source fps must be positive, got {source_fps}")
    if abs(source_fps - target_fps) < 1e-9 or len(joints) < 2:
        return joints.copy()
    duration = (len(joints) - 1) / source_fps
    times = np.arange(math.floor(duration * target_fps + 1e-6) + 1) / target_fps
    spline = CubicSpline(np.arange(len(joints)) / source_fps, joints, axis=0)
    return spline(times)


@dataclasses.dataclass(frozen=True)
class ImportedClip:
    """SMPL-22 joints of a BVH file and how they were read."""

    joints: np.ndarray  # (T, 22, 3) float32, metres, Y up, 20 fps
    joint_map: str
    units: str
    up: str
    source_fps: float


def load_bvh_joints(path: str | os.PathLike[str], joint_map: JointMap | None = None, units: str | None = None,
                    up: str | None = None, fps: float = TARGET_FPS) -> ImportedClip:
    """Read a BVH file as SMPL-22 joints (see the module docstring); units and up axis detected unless given."""
    clip = read_bvh(path)
    joint_map = joint_map or detect_joint_map(clip.names)
    joints = retarget(bvh_positions(clip), clip.names, joint_map)
    up = up or detect_up_axis(joints)
    joints = to_y_up(joints, up)
    units = units or detect_units(joints)
    if units not in _UNIT_SCALES:
        raise InputError(f"units must be one of {', '.join(_UNIT_SCALES)}, got {units!r}")
    joints = resample(joints * _UNIT_SCALES[units], clip.fps, fps)
    return ImportedClip(joints.astype(np.float32), joint_map.name, units, up, clip.fps)


# File-name labels --------------------------------------------------------------------------------

BANDAI_PATTERN = r"dataset-(?P<dataset>\d+)_(?P<content>[a-z-]+)_(?P<style>[a-z-]+)_(?P<take>\d+)"


def labels_from_filename(name: str, pattern: str) -> dict[str, str]:
    """The named groups of ``pattern`` matched against a file stem; InputError when it does not match."""
    try:
        compiled = re.compile(pattern)
    except re.error as exc:
        raise InputError(f"bad --labels-from-filename pattern {pattern!r}: {exc}") from None
    match = compiled.fullmatch(name)
    if match is None:
        raise InputError(f"file name {name!r} does not match the label pattern {pattern!r}")
    return {k: v for k, v in match.groupdict().items() if v is not None}
