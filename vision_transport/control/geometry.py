"""SE(2) poses, angle wrapping, frame transforms and exact unicycle integration.

A pose is ``(x, y, theta)``: metres, metres, radians, shape (3,). ``compose(a, b)`` is
``a ∘ b``: if ``b`` is expressed in the frame ``a`` and ``a`` in frame W, the result is
``b`` expressed in W. Angles are wrapped to (-pi, pi] as DESIGN.md fixes.

The unicycle model is eq. (1) of the paper: x' = v cos(theta), y' = v sin(theta),
theta' = omega.
"""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi


def wrap_angle(a):
    """Wrap an angle (float or array, rad) to (-pi, pi].

    ``-((-a + pi) mod 2pi - pi)``: Python's and numpy's modulo return [0, 2pi), so the inner
    expression lies in [-pi, pi) and its negation in (-pi, pi], which maps -pi to +pi.
    """
    if isinstance(a, np.ndarray):
        return -(np.mod(math.pi - a, _TWO_PI) - math.pi)
    return -(((math.pi - a) % _TWO_PI) - math.pi)


def compose(a, b) -> np.ndarray:
    """``a ∘ b`` for poses a, b of shape (3,); returns shape (3,)."""
    ax, ay, at = float(a[0]), float(a[1]), float(a[2])
    c, s = math.cos(at), math.sin(at)
    bx, by = float(b[0]), float(b[1])
    return np.array([ax + c * bx - s * by, ay + s * bx + c * by, wrap_angle(at + float(b[2]))])


def inverse(a) -> np.ndarray:
    """``a^-1`` for a pose of shape (3,), so that ``compose(a, inverse(a))`` is identity."""
    ax, ay, at = float(a[0]), float(a[1]), float(a[2])
    c, s = math.cos(at), math.sin(at)
    return np.array([-c * ax - s * ay, s * ax - c * ay, wrap_angle(-at)])


def relative(a, b) -> np.ndarray:
    """``a^-1 ∘ b``: pose b (in W) expressed in the frame of pose a (in W); shape (3,)."""
    return compose(inverse(a), b)


def transform_points(pose, points) -> np.ndarray:
    """Points (M, 2) given in the frame ``pose`` expressed in its parent frame; (M, 2).

    ``R(theta) p + t`` for every row p.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    rot_t = np.array([[c, s], [-s, c]])  # R^T, so that pts @ R^T = (R pts^T)^T
    return pts @ rot_t + np.array([float(pose[0]), float(pose[1])])


def inverse_transform_points(pose, points) -> np.ndarray:
    """Points (M, 2) given in the parent frame expressed in the frame ``pose``; (M, 2)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    rot = np.array([[c, -s], [s, c]])  # (R^T (p - t))^T = (p - t) R
    return (pts - np.array([float(pose[0]), float(pose[1])])) @ rot


def _sinc(u: float) -> float:
    """sin(u)/u, with its Taylor series near 0 (no division by ~0)."""
    if abs(u) < 1e-6:
        return 1.0 - u * u / 6.0
    return math.sin(u) / u


def unicycle_integrate(x: float, y: float, theta: float, v: float, omega: float,
                       dt: float) -> tuple[float, float, float]:
    """Exact solution of the unicycle kinematics, eq. (1), with constant (v, omega) over
    dt seconds.

    Paper: eq. (1)

    The chord of the arc is ``v dt sinc(omega dt / 2)`` long at the mean heading
    ``theta + omega dt / 2``; this form is exact for every omega, including 0.

    Returns:
        (x, y, theta) after dt; m, m, rad (theta wrapped to (-pi, pi]).
    """
    half = 0.5 * omega * dt
    chord = v * dt * _sinc(half)
    mid = theta + half
    return (x + chord * math.cos(mid), y + chord * math.sin(mid), wrap_angle(theta + omega * dt))
