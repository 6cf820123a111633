"""Property tests of the rotation helpers."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from seqmotion.rotations import (
    cont6d_to_matrix,
    cont6d_to_quat,
    euler_to_matrix,
    matrix_to_cont6d,
    matrix_to_euler,
    matrix_to_quat,
    qbetween,
    qinv,
    qmul,
    qnormalize,
    qrot,
    qslerp,
    quat_to_cont6d,
    quat_to_matrix,
)

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
quats = (
    arrays(np.float64, (8, 4), elements=finite)
    .filter(lambda q: np.all(np.linalg.norm(q, axis=-1) > 1e-2))
    .map(qnormalize)
)
vectors = arrays(np.float64, (8, 3), elements=finite).filter(lambda v: np.all(np.linalg.norm(v, axis=-1) > 1e-2))


def _same_rotation(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(np.abs(np.abs((a * b).sum(-1)) - 1.0) < 1e-9))


@settings(max_examples=60, deadline=None)
@given(quats)
def test_quaternion_matrix_round_trip(q):
    m = quat_to_matrix(q)
    np.testing.assert_allclose(m @ np.swapaxes(m, -1, -2), np.broadcast_to(np.eye(3), m.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(m), 1.0, atol=1e-9)
    assert _same_rotation(matrix_to_quat(m), q)


@settings(max_examples=60, deadline=None)
@given(quats, vectors)
def test_matrix_and_quaternion_rotate_alike(q, v):
    np.testing.assert_allclose(qrot(q, v), (quat_to_matrix(q) @ v[..., None])[..., 0], atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(quats)
def test_cont6d_round_trips(q):
    d6 = quat_to_cont6d(q)
    assert d6.shape == (8, 6)
    np.testing.assert_allclose(cont6d_to_matrix(d6), quat_to_matrix(q), atol=1e-9)
    assert _same_rotation(cont6d_to_quat(d6), q)
    # 6-D is the first two columns.
    np.testing.assert_allclose(d6[:, :3], quat_to_matrix(q)[:, :, 0], atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, (8, 6), elements=finite).filter(
    lambda d: np.all(np.linalg.norm(np.cross(d[:, :3], d[:, 3:]), axis=-1) > 1e-2)))
def test_cont6d_decoding_is_a_rotation_and_idempotent(d6):
    m = cont6d_to_matrix(d6)
    np.testing.assert_allclose(np.linalg.det(m), 1.0, atol=1e-9)
    np.testing.assert_allclose(cont6d_to_matrix(matrix_to_cont6d(m)), m, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(quats, quats, vectors)
def test_inverse_and_product(q, p, v):
    np.testing.assert_allclose(qrot(qmul(q, qinv(q)), v), v, atol=1e-9)
    np.testing.assert_allclose(qrot(qmul(q, p), v), qrot(q, qrot(p, v)), atol=1e-9)


@settings(max_examples=80, deadline=None)
@given(vectors, vectors)
def test_qbetween_maps_direction(a, b):
    q = qbetween(a, b)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-9)
    unit = lambda x: x / np.linalg.norm(x, axis=-1, keepdims=True)  # noqa: E731
    np.testing.assert_allclose(qrot(q, unit(a)), unit(b), atol=1e-7)


def test_qbetween_opposite_vectors_is_a_half_turn():
    a = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.3, -0.2, 0.9]])
    q = qbetween(a, -a)
    assert np.all(np.isfinite(q))
    np.testing.assert_allclose(qrot(q, a), -a, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(quats, quats, st.floats(0, 1))
def test_slerp_endpoints_and_constant_speed(a, b, t):
    assert _same_rotation(qslerp(a, b, np.zeros(8)), a)
    assert _same_rotation(qslerp(a, b, np.ones(8)), b)
    mid = qslerp(a, b, np.full(8, t))
    full = np.arccos(np.clip(np.abs((a * b).sum(-1)), 0, 1))
    part = np.arccos(np.clip(np.abs((a * mid).sum(-1)), 0, 1))
    np.testing.assert_allclose(part, t * full, atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(quats, st.sampled_from(["XYZ", "ZXY", "ZYX", "YXZ", "YZX", "XZY"]))
def test_euler_round_trip(q, order):
    m = quat_to_matrix(q)
    # Near gimbal lock the angle extraction (arcsin of a value near ±1) is ill-conditioned: a
    # float64 round trip there is good to about 1e-7, not to the last bit.
    np.testing.assert_allclose(euler_to_matrix(matrix_to_euler(m, order), order), m, atol=1e-6)
