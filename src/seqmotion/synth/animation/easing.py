"""Time curves: easing, keyframe splines, envelopes, cycle phases and smoothing.

Everything works on whole frame ranges at once; times are in frames (floats allowed).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d


def smoothstep(x: np.ndarray | float) -> np.ndarray:
    """C1 ease-in-out of ``x`` clipped to [0, 1]."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def smootherstep(x: np.ndarray | float) -> np.ndarray:
    """C2 ease-in-out (zero velocity and acceleration at both ends) of ``x`` clipped to [0, 1]."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


def frames(n: int) -> np.ndarray:
    return np.arange(n, dtype=np.float64)


def ramp(n: int, start: float, end: float) -> np.ndarray:
    """Eased 0 -> 1 over frames ``start..end`` (0 before, 1 after)."""
    width = max(end - start, 1e-6)
    return smootherstep((frames(n) - start) / width)


def envelope(n: int, start: float, end: float, rise: float, fall: float | None = None) -> np.ndarray:
    """0 -> 1 over ``[start, start + rise]``, 1 until ``end - fall``, back to 0 at ``end``."""
    fall = rise if fall is None else fall
    return ramp(n, start, start + rise) * (1.0 - ramp(n, end - fall, end))


def interpolate_keys(times: np.ndarray, values: np.ndarray, n: int, tension: float = 0.0) -> np.ndarray:
    """Cardinal-spline interpolation of keyframes, sampled at frames ``0..n-1``.

    ``times (K,)`` must increase; ``values (K, ...)``. ``tension`` 0 gives a Catmull-Rom
    spline (motion flows through the keys), 1 stops at every key (ease in and out). The
    curve holds the first and last value outside the keyed range and has zero velocity at
    the first and last key, so a performance starts and ends at rest.
    """
    times = np.asarray(times, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    count = len(times)
    if count > 1 and np.any(np.diff(times) <= 0.0):
        raise ValueError("keyframe times must strictly increase")
    if count == 1:
        return np.broadcast_to(values[0], (n, *values.shape[1:])).copy()
    tangents = np.zeros_like(values)
    if count > 2:
        span = (times[2:] - times[:-2]).reshape((-1,) + (1,) * (values.ndim - 1))
        tangents[1:-1] = (1.0 - tension) * (values[2:] - values[:-2]) / span
    t = np.clip(frames(n), times[0], times[-1])
    index = np.clip(np.searchsorted(times, t, side="right") - 1, 0, count - 2)
    width = times[index + 1] - times[index]
    u = (t - times[index]) / width
    shape = (-1,) + (1,) * (values.ndim - 1)
    u = u.reshape(shape)
    width = width.reshape(shape)
    u2, u3 = u * u, u * u * u
    h00 = 2 * u3 - 3 * u2 + 1
    h10 = u3 - 2 * u2 + u
    h01 = -2 * u3 + 3 * u2
    h11 = u3 - u2
    return (h00 * values[index] + h10 * width * tangents[index] + h01 * values[index + 1]
            + h11 * width * tangents[index + 1])


def cycle_phase(n: int, start: float, end: float, cycles: float) -> np.ndarray:
    """Phase in cycles (0 at ``start`` rising to ``cycles`` at ``end``), clipped outside."""
    width = max(end - start, 1e-6)
    return cycles * np.clip((frames(n) - start) / width, 0.0, 1.0)


def smooth(values: np.ndarray, sigma: float, axis: int = 0) -> np.ndarray:
    """Gaussian low-pass along ``axis`` (edges held), ``sigma`` in frames."""
    if sigma <= 0:
        return np.array(values, dtype=np.float64, copy=True)
    return gaussian_filter1d(np.asarray(values, dtype=np.float64), sigma, axis=axis, mode="nearest")
