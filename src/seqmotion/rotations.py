"""Vectorised rotation helpers on numpy arrays.

Quaternions are ``(..., 4)`` arrays in (w, x, y, z) order, as HumanML3D stores them.
Rotation matrices act on column vectors. The 6-D representation is the first two *columns*
of the matrix, ``[R00, R10, R20, R01, R11, R21]`` (HumanML3D's convention; TEACH uses rows).
All functions return new arrays and never modify their inputs.
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-9


def _normalize(v: np.ndarray, axis: int = -1) -> np.ndarray:
    norm = np.linalg.norm(v, axis=axis, keepdims=True)
    return v / np.maximum(norm, _EPS)


def qidentity(shape: tuple[int, ...] = ()) -> np.ndarray:
    """Identity quaternions of the given batch shape."""
    q = np.zeros((*shape, 4))
    q[..., 0] = 1.0
    return q


def qnormalize(q: np.ndarray) -> np.ndarray:
    return _normalize(np.asarray(q, dtype=np.float64))


def qinv(q: np.ndarray) -> np.ndarray:
    """Inverse of a unit quaternion (its conjugate)."""
    q = np.asarray(q)
    return q * np.array([1.0, -1.0, -1.0, -1.0], dtype=q.dtype if q.dtype.kind == "f" else np.float64)


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (apply b first, then a)."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)`` (broadcasting)."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    w = q[..., :1]
    u = q[..., 1:]
    uv = np.cross(u, v)
    uuv = np.cross(u, uv)
    return v + 2.0 * (w * uv + uuv)


def qbetween(v0: np.ndarray, v1: np.ndarray) -> np.ndarray:
    """Shortest-arc rotation taking direction ``v0`` onto direction ``v1``.

    Same formula as HumanML3D (w = |v0||v1| + v0.v1, xyz = v0 x v1), plus a well-defined
    answer for opposite vectors (a half turn about an axis perpendicular to v0), where the
    original returns NaN.
    """
    v0, v1 = np.broadcast_arrays(np.asarray(v0, dtype=np.float64), np.asarray(v1, dtype=np.float64))
    axis = np.cross(v0, v1)
    w = np.sqrt((v0**2).sum(-1) * (v1**2).sum(-1)) + (v0 * v1).sum(-1)
    q = np.concatenate((w[..., None], axis), axis=-1)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    degenerate = norm[..., 0] < 1e-8 * np.maximum(np.sqrt((v0**2).sum(-1) * (v1**2).sum(-1)), _EPS)
    if np.any(degenerate):
        # Opposite vectors: rotate by pi about any axis perpendicular to v0.
        d = v0[degenerate]
        trial = np.where(np.abs(d[:, :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
        perp = _normalize(np.cross(d, trial))
        q = q.copy()
        q[degenerate] = np.concatenate((np.zeros((len(d), 1)), perp), axis=-1)
        norm = np.linalg.norm(q, axis=-1, keepdims=True)
    return q / np.maximum(norm, _EPS)


def qfrom_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternion rotating by ``angle`` radians about unit ``axis`` (broadcasting)."""
    axis = _normalize(np.asarray(axis, dtype=np.float64))
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate((np.cos(half), np.sin(half) * axis), axis=-1)


def qyaw(angle: np.ndarray) -> np.ndarray:
    """Rotation about +Y by ``angle`` radians."""
    return qfrom_axis_angle(np.array([0.0, 1.0, 0.0]), angle)


def qslerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation from ``a`` (t=0) to ``b`` (t=1), shortest path."""
    a = qnormalize(a)
    b = qnormalize(b)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = (a * b).sum(-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-6
    safe = np.where(near, 1.0, sin_theta)
    wa = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(near, t, np.sin(t * theta) / safe)
    return qnormalize(wa * a + wb * b)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) -> rotation matrices (..., 3, 3)."""
    q = qnormalize(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    m = np.stack(
        (
            1 - 2 * (y * y + z * z),
            2 * (x * y - w * z),
            2 * (x * z + w * y),
            2 * (x * y + w * z),
            1 - 2 * (x * x + z * z),
            2 * (y * z - w * x),
            2 * (x * z - w * y),
            2 * (y * z + w * x),
            1 - 2 * (x * x + y * y),
        ),
        axis=-1,
    )
    return m.reshape((*q.shape[:-1], 3, 3))


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) with w >= 0.

    Uses the numerically stable branch on the largest diagonal term.
    """
    m = np.asarray(m, dtype=np.float64)
    batch = m.shape[:-2]
    flat = m.reshape(-1, 3, 3)
    m00, m11, m22 = flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]
    trace = m00 + m11 + m22
    candidates = np.stack(
        (
            np.stack((1 + trace, flat[:, 2, 1] - flat[:, 1, 2], flat[:, 0, 2] - flat[:, 2, 0],
                      flat[:, 1, 0] - flat[:, 0, 1]), -1),
            np.stack((flat[:, 2, 1] - flat[:, 1, 2], 1 + m00 - m11 - m22, flat[:, 0, 1] + flat[:, 1, 0],
                      flat[:, 0, 2] + flat[:, 2, 0]), -1),
            np.stack((flat[:, 0, 2] - flat[:, 2, 0], flat[:, 0, 1] + flat[:, 1, 0], 1 - m00 + m11 - m22,
                      flat[:, 1, 2] + flat[:, 2, 1]), -1),
            np.stack((flat[:, 1, 0] - flat[:, 0, 1], flat[:, 0, 2] + flat[:, 2, 0], flat[:, 1, 2] + flat[:, 2, 1],
                      1 - m00 - m11 + m22), -1),
        ),
        axis=1,
    )
    choice = np.argmax(np.stack((trace, m00, m11, m22), -1), axis=-1)
    q = candidates[np.arange(len(flat)), choice]
    q = _normalize(q)
    q = np.where(q[:, :1] < 0, -q, q)
    return q.reshape((*batch, 4))


def matrix_to_cont6d(m: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> 6-D (first two columns, concatenated)."""
    m = np.asarray(m, dtype=np.float64)
    return np.concatenate((m[..., :, 0], m[..., :, 1]), axis=-1)


def cont6d_to_matrix(d6: np.ndarray) -> np.ndarray:
    """6-D (..., 6) -> rotation matrices (..., 3, 3) by Gram-Schmidt, HumanML3D's way.

    a = normalize(c1); b3 = normalize(a x c2); b2 = b3 x a; columns [a | b2 | b3].
    """
    d6 = np.asarray(d6, dtype=np.float64)
    a = _normalize(d6[..., 0:3])
    b3 = _normalize(np.cross(a, d6[..., 3:6]))
    b2 = np.cross(b3, a)
    return np.stack((a, b2, b3), axis=-1)


def quat_to_cont6d(q: np.ndarray) -> np.ndarray:
    return matrix_to_cont6d(quat_to_matrix(q))


def cont6d_to_quat(d6: np.ndarray) -> np.ndarray:
    return matrix_to_quat(cont6d_to_matrix(d6))


def matrix_to_euler(m: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic Euler angles (radians) for rotation order like ``"ZXY"``.

    ``order`` names the axes as they are multiplied: R = R_{order[0]} R_{order[1]} R_{order[2]}
    (the BVH channel order). Returns (..., 3) angles in that order.
    """
    order = order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"rotation order must be a permutation of XYZ, got {order!r}")
    m = np.asarray(m, dtype=np.float64)
    i, j, k = ("XYZ".index(c) for c in order)
    # Sign of the permutation (i, j, k): +1 for cyclic orders (XYZ, YZX, ZXY).
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    # R = R_i(a) R_j(b) R_k(c): R[i, k] = sign * sin(b).
    sin_b = np.clip(sign * m[..., i, k], -1.0, 1.0)
    b = np.arcsin(sin_b)
    cos_b = np.cos(b)
    gimbal = cos_b < 1e-6
    a = np.arctan2(-sign * m[..., j, k], m[..., k, k])
    c = np.arctan2(-sign * m[..., i, j], m[..., i, i])
    # In gimbal lock only a + c (or a - c) is defined: put it all on a.
    a_lock = np.arctan2(sign * m[..., k, j], m[..., j, j])
    a = np.where(gimbal, a_lock, a)
    c = np.where(gimbal, 0.0, c)
    return np.stack((a, b, c), axis=-1)


def euler_to_matrix(angles: np.ndarray, order: str) -> np.ndarray:
    """Inverse of :func:`matrix_to_euler`: R = R_{order[0]}(a0) R_{order[1]}(a1) R_{order[2]}(a2)."""
    angles = np.asarray(angles, dtype=np.float64)
    result = np.broadcast_to(np.eye(3), (*angles.shape[:-1], 3, 3))
    for n, axis_name in enumerate(order.upper()):
        result = result @ axis_rotation_matrix(axis_name, angles[..., n])
    return result


def axis_rotation_matrix(axis_name: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrix about a coordinate axis ``"X"``, ``"Y"`` or ``"Z"``."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    rows = {
        "X": ((one, zero, zero), (zero, c, -s), (zero, s, c)),
        "Y": ((c, zero, s), (zero, one, zero), (-s, zero, c)),
        "Z": ((c, -s, zero), (s, c, zero), (zero, zero, one)),
    }[axis_name.upper()]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)
