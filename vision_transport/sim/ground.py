"""The ground plane drawn in closed form instead of by TinyRenderer.

TinyRenderer rasterises a triangle by testing every pixel of its bounding box. The
ground's two triangles span every image and window, so each costs a barycentric test
per pixel and the visible ground is shaded besides (measured on paper-experiment: 3.5 of
9.6 ms for a 151x150 window, 37 of 68 ms for a full frame). Under TinyRenderer's light
the ground is one colour: one normal, no texture, no shadows, and its shading depends on
the light's direction and coefficients only, not on where the plane is seen
(``Shader::fragment``: diffuse and reflection terms of the world normal and the light).

So the world keeps the ground's collision shape and hides its visual (a zero alpha,
which TinyRenderer skips), and the camera paints the ground into what was rendered: a
pixel whose ray meets the plane z = 0 inside the ground square, beyond the near plane,
and no farther than what was drawn there (the depth buffer), takes the ground's colour
(:func:`ground_mask`). The colour is read once per light from a one-pixel render of the
ground alone (:meth:`~vision_transport.sim.world.World.ground_colour`). The images
equal the ground mesh's (measured in ``tests/sim/test_ground.py``).
"""

from __future__ import annotations

import numpy as np

#: largest value of PyBullet's depth buffer where nothing was drawn (float32 below 1).
UNDRAWN_DEPTH = float(np.nextafter(np.float32(1.0), np.float32(0.0)))


def eye_depth(depth: np.ndarray, near_m: float, far_m: float) -> np.ndarray:
    """Distance along the optical axis, m, of PyBullet depth-buffer values in [0, 1].

    Args:
        depth: ``getCameraImage``'s depth buffer, any shape.
        near_m, far_m: the projection's clip planes, m.

    Returns:
        float64, the shape of ``depth``.
    """
    d = np.asarray(depth, dtype=np.float64)
    return far_m * near_m / (far_m - (far_m - near_m) * d)


def ground_mask(K: np.ndarray, width_px: int, height_px: int, R_wc: np.ndarray,
                t_wc: np.ndarray, depth: np.ndarray, near_m: float, far_m: float,
                half_m: float) -> np.ndarray:
    """Pixels of a render that show the ground plane z = 0, |x|, |y| <= ``half_m``.

    Pixel (u, v) looks along ``K^-1 [u, v, 1]`` (the project's pixel-centre convention,
    :func:`~vision_transport.perception.camera_model.gl_projection_from_k`), so its ray
    meets the plane at optical-axis depth ``t = -t_z / d_z`` with ``d = R_wc K^-1 [u, v, 1]``.
    The ground shows where the ray descends, ``t`` lies between the clip planes, the hit
    lies inside the square, and the depth buffer holds nothing nearer than ``t`` (ties go
    to the ground, as when TinyRenderer drew it last).

    Args:
        K: camera matrix of the rendered image (a window's own K), shape (3, 3).
        width_px, height_px: rendered image size, px.
        R_wc, t_wc: camera pose in the world (optical frame: x right, y down, z forward),
            shapes (3, 3) and (3,).
        depth: the render's depth buffer, shape (height_px, width_px), values in [0, 1].
        near_m, far_m: the projection's clip planes, m.
        half_m: half the ground square's side, m.

    Returns:
        bool, shape (height_px, width_px).
    """
    R = np.asarray(R_wc, dtype=float)
    c = np.asarray(t_wc, dtype=float)
    a = (np.arange(width_px) - K[0, 2]) / K[0, 0]          # (w,)
    b = (np.arange(height_px) - K[1, 2]) / K[1, 1]         # (h,)
    if c[2] <= 0.0:
        return np.zeros((height_px, width_px), dtype=bool)
    # vertical part of each pixel's ray, scaled to unit optical-axis depth; a ray that
    # does not descend gets t <= 0 or -inf and fails the clip test
    dz = (R[2, 1] * b)[:, None] + (R[2, 0] * a + R[2, 2])[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -c[2] / dz
    mask = (t >= near_m) & (t <= far_m)
    if not mask.any():
        return mask
    if np.max(np.abs(c[:2])) + far_m * _max_xy_step(R, a, b) > half_m:
        dx = (R[0, 1] * b)[:, None] + (R[0, 0] * a + R[0, 2])[None, :]
        dy = (R[1, 1] * b)[:, None] + (R[1, 0] * a + R[1, 2])[None, :]
        mask &= (np.abs(c[0] + t * dx) <= half_m) & (np.abs(c[1] + t * dy) <= half_m)
    d = np.asarray(depth)
    drawn = d < UNDRAWN_DEPTH
    if drawn.any():
        nearer = drawn & mask
        nearer[nearer] = eye_depth(d[nearer], near_m, far_m) < t[nearer]
        mask &= ~nearer
    return mask


def _max_xy_step(R: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """An upper bound of the horizontal run per metre of optical-axis depth over the
    image's rays (their largest |d_x| + |d_y|); it lets the square's bounds be skipped
    when no hit can leave it."""
    corners = np.array([[a[0], b[0], 1.0], [a[-1], b[0], 1.0], [a[0], b[-1], 1.0],
                        [a[-1], b[-1], 1.0]])
    d = corners @ R.T
    return float(np.max(np.abs(d[:, 0]) + np.abs(d[:, 1])))
