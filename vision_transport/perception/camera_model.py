"""Pinhole camera model of a follower's pan camera (cv2 + numpy, no pybullet).

Conventions:

- Pixels: OpenCV convention, (u, v) with u right and v down, the *centre* of the top-left
  pixel at (0, 0). K puts the principal point at the exact image centre,
  ``cx = (W - 1) / 2, cy = (H - 1) / 2``.
- PyBullet's TinyRenderer does not sample pixel centres: measured on fronto-parallel
  squares (any size, odd or even), a frustum symmetric about the optical axis draws the
  axis at ``(W / 2, H / 2 - 1)``, i.e. +0.5 px in u and -0.5 px in v from the ideal
  OpenGL pixel-centre convention. :func:`gl_projection_from_k` shifts the frustum by that
  half pixel so that the rendered image obeys K exactly;
  ``tests/sim/test_world_camera.py`` checks it by comparing rendered centroids with
  :func:`project` (agreement well under 0.2 px).
- Camera optical frame: x right, y down, z along the optical axis (OpenCV).
- OpenGL eye frame (for the view matrix): x right, y up, z backwards.
- Rotations named ``R_ab`` map coordinates in frame b to frame a: ``x_a = R_ab x_b + t_ab``.
  ``R_wc, t_wc`` is the camera pose in the world (world <- camera); ``R_cw, t_cw`` is its
  inverse (camera <- world), the extrinsics OpenCV's ``projectPoints``/``solvePnP`` use.
- Matrices handed to PyBullet are column-major lists of 16 floats.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from vision_transport.errors import VisionTransportError

#: optical frame (x right, y down, z forward) expressed in a camera link frame whose x points
#: forward, y left and z up: the columns are the optical axes in link coordinates.
R_LINK_OPTICAL = np.array([[0.0, 0.0, 1.0],
                           [-1.0, 0.0, 0.0],
                           [0.0, -1.0, 0.0]])
R_LINK_OPTICAL.setflags(write=False)

#: OpenGL eye frame (x right, y up, z back) expressed in the optical frame.
_R_OPTICAL_GL = np.diag([1.0, -1.0, -1.0])


def rot_z(angle_rad: float) -> np.ndarray:
    """Rotation about z by ``angle_rad`` (counter-clockwise seen from above), shape (3, 3)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def intrinsics_from_fov(width_px: int, height_px: int, hfov_deg: float) -> np.ndarray:
    """Camera matrix K from the image size and the horizontal field of view.

    Square pixels (fy = fx) and the principal point at the image centre,
    ``((W - 1) / 2, (H - 1) / 2)`` (see the module docstring). fx follows from the FOV
    spanning the full image width W (pixel edges): ``fx = (W / 2) / tan(hfov / 2)``.

    Args:
        width_px, height_px: image size, px.
        hfov_deg: horizontal field of view, deg, in (0, 180).

    Returns:
        K, float64, shape (3, 3).
    """
    if not 0.0 < hfov_deg < 180.0:
        raise VisionTransportError(f"hfov_deg must be in (0, 180), got {hfov_deg}")
    fx = 0.5 * width_px / math.tan(math.radians(hfov_deg) / 2.0)
    return np.array([[fx, 0.0, (width_px - 1) / 2.0],
                     [0.0, fx, (height_px - 1) / 2.0],
                     [0.0, 0.0, 1.0]])


def vfov_deg(width_px: int, height_px: int, hfov_deg: float) -> float:
    """Vertical field of view, deg, of square pixels with the given horizontal FOV."""
    t = math.tan(math.radians(hfov_deg) / 2.0) * height_px / width_px
    return math.degrees(2.0 * math.atan(t))


#: where TinyRenderer draws a point relative to the ideal OpenGL pixel-centre convention, px
#: (u right, v down); measured, see the module docstring.
TINY_RENDERER_OFFSET_PX = (0.5, -0.5)


def gl_projection_from_k(K: np.ndarray, width_px: int, height_px: int, near_m: float,
                         far_m: float) -> list[float]:
    """OpenGL projection matrix with which PyBullet's TinyRenderer renders what K projects.

    In the ideal OpenGL convention NDC [-1, 1] covers the pixel *edges* [-0.5, W - 0.5],
    so a point lands at ``u = fx x / z + cx_gl`` with ``cx_gl = (1 - P02) W / 2 - 0.5``.
    TinyRenderer draws it :data:`TINY_RENDERER_OFFSET_PX` further, so the frustum is
    shifted by that much (``cx_gl = cx - 0.5``, ``cy_gl = cy + 0.5``). Image rows grow
    downwards (PyBullet returns row 0 at the top), NDC y grows upwards.

    Args:
        K: camera matrix, shape (3, 3) (skew must be 0).
        width_px, height_px: image size, px.
        near_m, far_m: clip planes, m, 0 < near < far.

    Returns:
        The 4x4 matrix, column-major, as a list of 16 floats (for ``getCameraImage``).
    """
    fx, fy = K[0, 0], K[1, 1]
    cx_gl = K[0, 2] - TINY_RENDERER_OFFSET_PX[0]
    cy_gl = K[1, 2] - TINY_RENDERER_OFFSET_PX[1]
    w, h, n, f = float(width_px), float(height_px), float(near_m), float(far_m)
    P = np.array([
        [2.0 * fx / w, 0.0, 1.0 - 2.0 * (cx_gl + 0.5) / w, 0.0],
        [0.0, 2.0 * fy / h, 2.0 * (cy_gl + 0.5) / h - 1.0, 0.0],
        [0.0, 0.0, -(f + n) / (f - n), -2.0 * f * n / (f - n)],
        [0.0, 0.0, -1.0, 0.0],
    ])
    return [float(x) for x in P.flatten(order="F")]


def k_from_gl_projection(projection: list[float] | np.ndarray, width_px: int,
                         height_px: int) -> np.ndarray:
    """Inverse of :func:`gl_projection_from_k`: K, shape (3, 3), from a column-major list."""
    P = np.asarray(projection, dtype=float).reshape(4, 4, order="F")
    w, h = float(width_px), float(height_px)
    fx = P[0, 0] * w / 2.0
    fy = P[1, 1] * h / 2.0
    cx = (1.0 - P[0, 2]) * w / 2.0 - 0.5 + TINY_RENDERER_OFFSET_PX[0]
    cy = (P[1, 2] + 1.0) * h / 2.0 - 0.5 + TINY_RENDERER_OFFSET_PX[1]
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def gl_view_matrix(R_wc: np.ndarray, t_wc: np.ndarray) -> list[float]:
    """OpenGL view matrix (world -> eye) of a camera at pose (R_wc, t_wc).

    Args:
        R_wc: rotation world <- optical frame (x right, y down, z forward), shape (3, 3).
        t_wc: optical centre in the world, m, shape (3,).

    Returns:
        The 4x4 matrix, column-major, as a list of 16 floats (for ``getCameraImage``).
    """
    R_w_gl = np.asarray(R_wc, dtype=float) @ _R_OPTICAL_GL
    V = np.eye(4)
    V[:3, :3] = R_w_gl.T
    V[:3, 3] = -R_w_gl.T @ np.asarray(t_wc, dtype=float)
    return [float(x) for x in V.flatten(order="F")]


def pan_camera_in_body(psi_rad: float, mount_x_m: float, mount_z_m: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Transform body <- camera optical frame of a pan camera.

    The pan axis is the body z axis moved to (mount_x_m, 0); the optical centre sits on it
    at height mount_z_m above the ground (the body frame's origin is on the ground). The
    camera looks horizontally along the body x axis turned by psi (positive left).

    Returns:
        (R_bc, t_bc): rotation shape (3, 3) and translation shape (3,), m.
    """
    R_bc = rot_z(psi_rad) @ R_LINK_OPTICAL
    t_bc = np.array([mount_x_m, 0.0, mount_z_m])
    return R_bc, t_bc


def camera_from_leader(leader_pose_body, pan_rad: float, mount_x_m: float, mount_z_m: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(R_cl, t_cl): camera <- leader body, from the leader's pose (x, y, theta) in the
    follower body frame (m, m, rad) and the pan angle, rad."""
    x, y, th = (float(v) for v in np.asarray(leader_pose_body, dtype=float).reshape(3))
    R_bc, t_bc = pan_camera_in_body(pan_rad, mount_x_m, mount_z_m)
    R_cb = R_bc.T
    return R_cb @ rot_z(th), R_cb @ (np.array([x, y, 0.0]) - t_bc)


def pan_camera_in_world(x_m: float, y_m: float, theta_rad: float, psi_rad: float,
                        mount_x_m: float, mount_z_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Camera pose world <- optical frame of a follower at (x, y, theta) in G with pan psi.

    Returns:
        (R_wc, t_wc): rotation shape (3, 3) and optical centre shape (3,), m.
    """
    R_wb = rot_z(theta_rad)
    t_wb = np.array([x_m, y_m, 0.0])
    R_bc, t_bc = pan_camera_in_body(psi_rad, mount_x_m, mount_z_m)
    return R_wb @ R_bc, R_wb @ t_bc + t_wb


def invert_pose(R_ab: np.ndarray, t_ab: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R_ba, t_ba) from (R_ab, t_ab)."""
    R_ba = np.asarray(R_ab, dtype=float).T
    return R_ba, -R_ba @ np.asarray(t_ab, dtype=float)


def has_distortion(dist) -> bool:
    """True when ``dist`` (None or OpenCV coefficients) distorts at all."""
    return dist is not None and bool(np.any(np.asarray(dist, dtype=float) != 0.0))


def _coefficients(dist) -> tuple[float, float, float, float, float]:
    d = np.zeros(5)
    given = np.asarray(dist, dtype=float).ravel()[:5]
    d[:given.size] = given
    return tuple(float(v) for v in d)


@functools.lru_cache(maxsize=16)
def _radius_limit(coefficients: tuple[float, ...]) -> float:
    k1, k2, _, _, k3 = coefficients
    r = np.linspace(0.0, 10.0, 20001)
    grow = 1.0 + 3.0 * k1 * r ** 2 + 5.0 * k2 * r ** 4 + 7.0 * k3 * r ** 6
    bad = np.nonzero(grow <= 0.0)[0]
    return math.inf if bad.size == 0 else float(r[bad[0]])


def distortion_radius_limit(dist) -> float:
    """The normalised radius r = |(x/z, y/z)| up to which OpenCV's radial factor
    r (1 + k1 r^2 + k2 r^4 + k3 r^6) still grows (inf if it grows up to r = 10).

    Beyond it the polynomial folds back (a strong barrel term maps far-off rays into the
    image), so :func:`distort_normalized` marks such points NaN: no real lens images them.
    Scanned once per lens (cached): :func:`project` needs it for every point set.
    """
    return _radius_limit(_coefficients(dist))


def distort_normalized(xy: np.ndarray, dist) -> np.ndarray:
    """OpenCV's distortion model on normalised image coordinates (x/z, y/z), (N, 2).

    x'' = x r_f + 2 p1 x y + p2 (r^2 + 2 x^2), y'' = y r_f + p1 (r^2 + 2 y^2) + 2 p2 x y,
    r_f = 1 + k1 r^2 + k2 r^4 + k3 r^6 (as ``cv2.projectPoints``); points beyond
    :func:`distortion_radius_limit` give NaN.
    """
    k1, k2, p1, p2, k3 = _coefficients(dist)
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    out = np.stack([x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                    y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y], axis=1)
    limit = distortion_radius_limit(dist)
    if math.isfinite(limit):
        out[r2 > limit * limit] = np.nan
    return out


def project(K: np.ndarray, R_cw: np.ndarray, t_cw: np.ndarray,
            points_world: np.ndarray, dist=None) -> np.ndarray:
    """Project world points to pixels with the extrinsics camera <- world.

    Args:
        K: camera matrix, shape (3, 3).
        R_cw, t_cw: ``x_cam = R_cw @ x_world + t_cw``, shapes (3, 3) and (3,).
        points_world: shape (N, 3) or (3,), m.
        dist: None (an ideal pinhole) or OpenCV's (k1, k2, p1, p2, k3)
            (:func:`distort_normalized`).

    Returns:
        Pixels (u, v), float64, shape (N, 2) (or (2,) for one point). Points behind the
        camera (z <= 0), and with distortion points beyond its fold, give NaN.
    """
    pts = np.asarray(points_world, dtype=float)
    single = pts.ndim == 1
    pts = pts.reshape(-1, 3)
    pc = pts @ np.asarray(R_cw, dtype=float).T + np.asarray(t_cw, dtype=float)
    z = pc[:, 2]
    K = np.asarray(K, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        if has_distortion(dist):
            xy = distort_normalized(pc[:, :2] / z[:, None], dist)
            uv = xy @ K[:2, :2].T + K[:2, 2]
        else:
            uvw = pc @ K.T
            uv = uvw[:, :2] / z[:, None]
    uv[z <= 0.0] = np.nan
    return uv[0] if single else uv


def undistortion_map(K: np.ndarray, dist, width_px: int, height_px: int
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Where each pixel of the distorted image looks in the ideal pinhole image of the
    same K: ``(map_u, map_v)``, float32 (H, W) each, for ``cv2.remap`` of an ideal render
    (the renderer draws the ideal image; a lens makes the distorted one).

    Computed with ``cv2.undistortPointsIter`` (to 1e-10 in normalised coordinates, at
    most 50 iterations); ``tests/perception/test_distortion.py`` checks that
    distorting the result again returns every pixel centre within 1e-3 px.
    """
    u, v = np.meshgrid(np.arange(width_px, dtype=np.float64),
                       np.arange(height_px, dtype=np.float64))
    pix = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
    K = np.asarray(K, dtype=np.float64)
    ideal = cv2.undistortPointsIter(pix, K, np.asarray(_coefficients(dist), np.float64),
                                    None, K, crit).reshape(height_px, width_px, 2)
    return (np.ascontiguousarray(ideal[..., 0], dtype=np.float32),
            np.ascontiguousarray(ideal[..., 1], dtype=np.float32))


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera with OpenCV's lens distortion and an OpenGL twin for rendering
    (the renderer draws the ideal image, :func:`undistortion_map` makes the lens's).

    Attributes:
        width_px, height_px: image size, px.
        hfov_deg: horizontal field of view, deg (of the ideal pinhole: K's focal length).
        near_m, far_m: render clip planes, m.
        distortion: (k1, k2, p1, p2, k3); all 0 (default): an ideal pinhole.
    """

    width_px: int
    height_px: int
    hfov_deg: float
    near_m: float = 0.05
    far_m: float = 30.0
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @classmethod
    def from_config(cls, camera) -> CameraModel:
        """From a :class:`vision_transport.config.CameraConfig`."""
        return cls(int(camera.width_px), int(camera.height_px), float(camera.hfov_deg),
                   float(camera.near_m), float(camera.far_m),
                   tuple(float(v) for v in camera.distortion))

    @property
    def K(self) -> np.ndarray:  # noqa: N802 (K is the standard name)
        """Analytic camera matrix, shape (3, 3)."""
        return intrinsics_from_fov(self.width_px, self.height_px, self.hfov_deg)

    @property
    def dist(self) -> np.ndarray:
        """Distortion coefficients (k1, k2, p1, p2, k3), shape (5,)."""
        return np.asarray(_coefficients(self.distortion))

    def projection_matrix(self) -> list[float]:
        """OpenGL projection matrix, column-major list of 16 floats."""
        return gl_projection_from_k(self.K, self.width_px, self.height_px, self.near_m,
                                    self.far_m)

    def window_projection_matrix(self, window) -> list[float]:
        """:func:`gl_window_projection` of ``window = (x0, y0, w, h)`` (checked to lie in
        the image, :func:`check_window`), column-major list of 16 floats."""
        win = check_window(window, self.width_px, self.height_px)
        return gl_window_projection(self.K, win, self.near_m, self.far_m)

    def project(self, R_cw: np.ndarray, t_cw: np.ndarray, points_world: np.ndarray
                ) -> np.ndarray:
        """:func:`project` with this camera's K and distortion."""
        return project(self.K, R_cw, t_cw, points_world, self.dist)


def write_camera_yaml(path: Path, K: np.ndarray, dist: np.ndarray, width: int, height: int,
                      tag_size_m: float, reprojection_rms: float | None = None) -> Path:
    """Write intrinsics as OpenCV FileStorage YAML, atomically.

    Keys: camera_matrix (3x3), distortion_coefficients (1xN), image_width, image_height,
    tag_size_m (edge of the tag's black square, m) and, if given, reprojection_rms (px).
    cv2.FileStorage needs a real path, so the file is written next to ``path`` as
    ``*.tmp.yaml`` and moved into place with os.replace.

    Returns:
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.yaml")
    fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
    if not fs.isOpened():
        raise VisionTransportError(f"cannot write {tmp}")
    try:
        fs.write("image_width", int(width))
        fs.write("image_height", int(height))
        fs.write("camera_matrix", np.asarray(K, dtype=np.float64).reshape(3, 3))
        fs.write("distortion_coefficients",
                 np.asarray(dist, dtype=np.float64).reshape(1, -1))
        fs.write("tag_size_m", float(tag_size_m))
        if reprojection_rms is not None:
            fs.write("reprojection_rms", float(reprojection_rms))
    finally:
        fs.release()
    os.replace(tmp, path)
    return path


@dataclass(frozen=True)
class CameraYaml:
    """Contents of a camera YAML written by :func:`write_camera_yaml`."""

    K: np.ndarray
    dist: np.ndarray
    width: int
    height: int
    tag_size_m: float
    reprojection_rms: float | None


def read_camera_yaml(path: Path) -> CameraYaml:
    """Read a file written by :func:`write_camera_yaml`.

    Raises:
        VisionTransportError: the file is missing or lacks a key.
    """
    path = Path(path)
    if not path.is_file():
        raise VisionTransportError(f"{path}: no such file")
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        def node(key: str):
            n = fs.getNode(key)
            if n.empty():
                raise VisionTransportError(f"{path}: missing key {key}")
            return n

        K = node("camera_matrix").mat()
        dist = node("distortion_coefficients").mat().ravel()
        width = int(node("image_width").real())
        height = int(node("image_height").real())
        tag = float(node("tag_size_m").real())
        rms_node = fs.getNode("reprojection_rms")
        rms = None if rms_node.empty() else float(rms_node.real())
    finally:
        fs.release()
    return CameraYaml(K, dist, width, height, tag, rms)


def check_window(window, width_px: int, height_px: int) -> tuple[int, int, int, int]:
    """Validate a window ``(x0, y0, w, h)`` of a ``width_px`` x ``height_px`` image.

    The window covers pixel columns ``x0 .. x0 + w - 1`` and rows ``y0 .. y0 + h - 1``
    (``image[y0:y0 + h, x0:x0 + w]``), all integers, and must lie inside the image.

    Returns:
        The window as a tuple of 4 Python ints.

    Raises:
        VisionTransportError: a non-integer value, an empty window or one leaving the image.
    """
    vals = tuple(window)
    if len(vals) != 4 or any(isinstance(v, bool) or int(v) != v for v in vals):
        raise VisionTransportError(f"a window is 4 integers (x0, y0, w, h), got {window!r}")
    x0, y0, w, h = (int(v) for v in vals)
    if w < 1 or h < 1 or x0 < 0 or y0 < 0 or x0 + w > width_px or y0 + h > height_px:
        raise VisionTransportError(f"window {window!r} is empty or leaves the "
                                   f"{width_px}x{height_px} image")
    return x0, y0, w, h


def window_intrinsics(K: np.ndarray, window) -> np.ndarray:
    """Camera matrix of the sub-image ``window = (x0, y0, w, h)`` of an image with matrix K.

    A pixel (u, v) of the full image is (u - x0, v - y0) in the window: the principal point
    moves by the (integer) offset, the focal lengths stay. Shape (3, 3).
    """
    x0, y0 = int(window[0]), int(window[1])
    Kw = np.array(K, dtype=float)
    Kw[0, 2] -= x0
    Kw[1, 2] -= y0
    return Kw


def gl_window_projection(K: np.ndarray, window, near_m: float, far_m: float) -> list[float]:
    """Off-axis OpenGL projection that renders only ``window = (x0, y0, w, h)`` of the image.

    The frustum of the same camera (same view matrix, same K) cut down to the window's
    pixels: :func:`gl_projection_from_k` of :func:`window_intrinsics` at the window size,
    so TinyRenderer's half-pixel offset (:data:`TINY_RENDERER_OFFSET_PX`) is handled the
    same way. With integer offsets the window samples the same pixel centres as the full
    frame, so a render with it equals the crop ``full[y0:y0 + h, x0:x0 + w]`` (measured:
    ``tests/sim/test_window_render.py``). The window is not checked against the image
    size here (see :func:`check_window`).

    Args:
        K: camera matrix of the full image, shape (3, 3) (skew 0).
        window: (x0, y0, w, h), integer pixels of the full image.
        near_m, far_m: clip planes, m.

    Returns:
        The 4x4 matrix, column-major, as a list of 16 floats (for ``getCameraImage``).
    """
    w, h = int(window[2]), int(window[3])
    return gl_projection_from_k(window_intrinsics(K, window), w, h, near_m, far_m)
