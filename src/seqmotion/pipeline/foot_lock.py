"""Planted feet stay planted: remove foot skating using the model's own foot-contact channels.

The 263-d features end with four foot contacts (left heel, left toe, right heel, right toe;
HumanML3D's velocity-and-height labels, predicted by the network like every other feature). A
foot whose heel or toe contact is on is *planted*; while planted its horizontal position should
not change, but generated motion lets it slide. :func:`lock_feet` holds each planted foot where
it was at the first planted frame, eases the correction out over ``blend`` frames after it
lifts (or when holding it would pull it more than :data:`MAX_HOLD_M` from where it is
generated), and re-solves the leg with two-bone IK (hip fixed, knee in the plane the generated knee
chose), so bone lengths stay exactly what they were. Only an upright body's feet are held (a
seated or crouching figure's feet move with the pose). It only looks back, so a streaming session
locks piece by piece with the same result. Heights are left as generated: the contacts say when
a foot is down, not where the floor is.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from seqmotion import skeleton as sk
from seqmotion.errors import InputError
from seqmotion.representation import layout

_J = sk.JOINT_INDEX
# (hip, knee, ankle, toe) per side, and the side's two contact channels in layout.CONTACTS.
_LEGS = {"left": (_J["left_hip"], _J["left_knee"], _J["left_ankle"], _J["left_foot"], (0, 1)),
         "right": (_J["right_hip"], _J["right_knee"], _J["right_ankle"], _J["right_foot"], (2, 3))}
CONTACT_THRESHOLD = 0.5
DEFAULT_BLEND_FRAMES = 3
# Pelvis height (m) above which the body counts as upright (standing, walking, running).
UPRIGHT_MIN_PELVIS_M = 0.72
# The farthest (m) a planted foot is held from where it is generated. Skating of a planted foot
# is a few centimetres per step; more is a figure gliding with its contacts on (the whole body
# travels without stepping), and holding its feet would stretch the legs behind it.
MAX_HOLD_M = 0.15


def _two_bone(hip: np.ndarray, knee: np.ndarray, target: np.ndarray, thigh: float, shin: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """Knee and ankle (T, 3) reaching ``target`` from ``hip`` with the given bone lengths.

    The knee stays on the side of the hip-target line where the original ``knee`` was; a target
    out of reach is approached as far as the leg goes.
    """
    reach = target - hip
    distance = np.linalg.norm(reach, axis=-1, keepdims=True)
    axis = reach / np.maximum(distance, 1e-9)
    distance = np.clip(distance, abs(thigh - shin) + 1e-6, thigh + shin - 1e-6)
    along = (thigh**2 - shin**2 + distance**2) / (2.0 * distance)
    height = np.sqrt(np.maximum(thigh**2 - along**2, 0.0))
    pole = knee - hip
    pole = pole - np.sum(pole * axis, axis=-1, keepdims=True) * axis
    pole_norm = np.linalg.norm(pole, axis=-1, keepdims=True)
    # A straight leg has no pole: bend forward of the body (+Z of the heading is unknown here),
    # which the original knee direction already approximates closely enough for a tiny bend.
    fallback = np.cross(axis, np.array([1.0, 0.0, 0.0]))
    pole = np.where(pole_norm > 1e-6, pole / np.maximum(pole_norm, 1e-9), fallback)
    new_knee = hip + along * axis + height * pole
    return new_knee, hip + distance * axis


def _fade_share(left: int, blend: int) -> float:
    """Share of a released foot's correction still applied with ``left`` of ``blend`` fade frames to go.

    Smoothstep, not linear: the correction starts and ends its fade without a kink. A linear
    fade put a corner in the knee's path at every lift, and on generated walks,
    jogs and circles (6 seeds each) the knee jerk's 95th percentile was 670 m/s^3 against 599
    eased, 330 unlocked (real walks: 209-482); skating was the same.
    """
    linear = left / (blend + 1)
    return linear * linear * (3.0 - 2.0 * linear)


@dataclasses.dataclass(frozen=True)
class FootLockState:
    """Where each foot is held, carried from one piece of a streamed motion to the next.

    Per side (left, right): the held horizontal toe position (None when the foot is free), the
    correction still fading out after the foot lifted or was let go, with its remaining frames,
    and how many more frames a foot that was let go stays free.
    """

    anchors: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
    fading: tuple[np.ndarray, np.ndarray] = (np.zeros(2), np.zeros(2))
    fade_left: tuple[int, int] = (0, 0)
    hold_off: tuple[int, int] = (0, 0)


def _foot_offsets(toe_xz: np.ndarray, planted: np.ndarray, anchor: np.ndarray | None, fade: np.ndarray,
                  left: int, hold_off: int, blend: int
                  ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, int, int]:
    """Horizontal correction (T, 2) of one foot, frame by frame, and the state after the last frame.

    A planted foot is held where it is shown at its first planted frame (its fading correction
    included, so it does not jump); once it lifts, its last correction fades out over ``blend``
    frames. A hold that would pull the foot more than :data:`MAX_HOLD_M` from where it is
    generated is let go the same way, and the foot stays free until that correction has faded:
    the figure is gliding (it travels with its contacts on), and holding the foot would stretch
    the leg towards a point the body has left behind.
    """
    # Plain Python floats: this runs once per frame and foot, and numpy's per-call overhead on
    # 2-vectors would cost more than the generation of a large batch.
    xs, zs = toe_xz[:, 0].tolist(), toe_xz[:, 1].tolist()
    down = planted.tolist()
    ax, az = (None, None) if anchor is None else (float(anchor[0]), float(anchor[1]))
    fx, fz = float(fade[0]), float(fade[1])
    out: list[tuple[float, float]] = []
    for x, z, is_down in zip(xs, zs, down, strict=True):
        if ax is not None and not is_down:
            ax, left = None, blend  # lifted: the last held correction fades from here
        if ax is None and is_down and hold_off == 0:
            share = _fade_share(left, blend) if left else 0.0
            ax, az, left = x + fx * share, z + fz * share, 0
        if ax is not None:
            hx, hz = ax - x, az - z
            if hx * hx + hz * hz <= MAX_HOLD_M * MAX_HOLD_M:
                fx, fz = hx, hz
                out.append((hx, hz))
                continue
            ax, left, hold_off = None, blend, blend  # gliding: let go of the last correction it held
        if left > 0:
            share = _fade_share(left, blend)
            out.append((fx * share, fz * share))
            left -= 1
        else:
            out.append((0.0, 0.0))
        hold_off = max(hold_off - 1, 0)
    offset = np.array(out, dtype=np.float64).reshape(len(xs), 2)
    anchor = None if ax is None else np.array([ax, az])
    fade = np.array([fx, fz])
    return offset, anchor, fade, left, hold_off


def lock_feet(joints: np.ndarray, features: np.ndarray, state: FootLockState | None = None,
              blend: int = DEFAULT_BLEND_FRAMES) -> tuple[np.ndarray, FootLockState]:
    """Joints (T, 22, 3) with planted feet held still (a new array), and the state after the last frame.

    ``features`` (T, 263) give the contacts. The correction is causal: a foot is held where it
    is shown at the first planted frame, and when it lifts, the correction fades out over
    ``blend`` frames. Passing the returned state with the next piece of a streamed motion gives
    the same joints as locking the whole motion at once.
    """
    joints = np.asarray(joints, dtype=np.float64)
    features = np.asarray(features)
    if joints.ndim != 3 or joints.shape[1:] != (sk.NUM_JOINTS, 3):
        raise InputError(f"joints must be (T, {sk.NUM_JOINTS}, 3), got {joints.shape}")
    if features.ndim != 2 or features.shape != (len(joints), layout.NUM_FEATURES):
        raise InputError(f"features must be ({len(joints)}, {layout.NUM_FEATURES}), got {features.shape}")
    if isinstance(blend, bool) or not isinstance(blend, int) or blend < 0:
        raise InputError(f"blend must be a whole number of frames >= 0, got {blend!r}")
    state = state or FootLockState()
    contacts = features[:, layout.CONTACTS] > CONTACT_THRESHOLD
    # Only an upright body's feet are held: sitting down, kneeling or lying, the feet move with
    # the pose (and the contacts stay on), and holding them put the body in the wrong pose.
    upright = joints[:, _J["pelvis"], 1] >= UPRIGHT_MIN_PELVIS_M
    out = joints.copy()
    anchors, fading, fade_left = list(state.anchors), list(state.fading), list(state.fade_left)
    hold_off = list(state.hold_off)
    for side, (hip, knee, ankle, toe, channels) in enumerate(_LEGS.values()):
        planted = (contacts[:, channels[0]] | contacts[:, channels[1]]) & upright
        toe_xz = joints[:, toe][:, [0, 2]]
        offset, anchors[side], fading[side], fade_left[side], hold_off[side] = _foot_offsets(
            toe_xz, planted, anchors[side], fading[side], fade_left[side], hold_off[side], blend)
        if not offset.any():
            continue
        shift = np.zeros((len(joints), 3))
        shift[:, [0, 2]] = offset
        thigh = float(np.linalg.norm(joints[0, knee] - joints[0, hip]))
        shin = float(np.linalg.norm(joints[0, ankle] - joints[0, knee]))
        new_knee, new_ankle = _two_bone(joints[:, hip], joints[:, knee], joints[:, ankle] + shift, thigh, shin)
        out[:, knee] = new_knee
        out[:, toe] = new_ankle + (joints[:, toe] - joints[:, ankle])
        out[:, ankle] = new_ankle
    return out, FootLockState(tuple(anchors), tuple(fading), tuple(fade_left), tuple(hold_off))  # type: ignore[arg-type]
