"""Camera calibration of the rendered follower camera with a chessboard.

A chessboard (:func:`vision_transport.sim.assets.write_chessboard`) is placed at random
tilted poses in front of a follower's pan camera, rendered with
:class:`~vision_transport.sim.camera.PanCamera`, and its inner corners are found with
``cv2.findChessboardCorners`` + ``cv2.cornerSubPix``. ``cv2.calibrateCamera`` then
estimates K and distortion, which should agree with the analytic K and the lens's
``camera.distortion`` (all 0 by default: the renderer is an ideal pinhole); that checks
the whole render -> pixel chain. ``calibrate --distortion k1,k2,p1,p2,k3`` renders
through that lens (:class:`~vision_transport.sim.camera.PanCamera`) and fits it: k1, k2
always, p1, p2 and k3 only when the lens has them (free, they trade off against the
principal point).
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from vision_transport.config import CameraConfig, TagConfig
from vision_transport.errors import ConfigError, VisionTransportError
from vision_transport.perception.camera_model import (
    CameraModel,
    invert_pose,
    project,
    write_camera_yaml,
)
from vision_transport.sim import assets
from vision_transport.sim.camera import PanCamera
from vision_transport.sim.world import World

#: fewest chessboard poses accepted.
MIN_POSES = 15
#: pixels kept free between a projected inner corner and the image border.
_BORDER_PX_FRACTION = 0.06


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`run_calibration`.

    Attributes:
        K: estimated camera matrix, shape (3, 3).
        dist: estimated distortion coefficients, shape (5,).
        K_analytic: camera matrix from the FOV, shape (3, 3).
        dist_true: the rendered lens's distortion, shape (5,).
        rms_px: RMS reprojection error of cv2.calibrateCamera, px.
        width_px, height_px: image size, px.
        n_poses: poses rendered.
        n_used: poses whose corners were found and used.
        path: the YAML written.
    """

    K: np.ndarray
    dist: np.ndarray
    K_analytic: np.ndarray
    dist_true: np.ndarray
    rms_px: float
    width_px: int
    height_px: int
    n_poses: int
    n_used: int
    path: Path

    @property
    def fx_rel_error(self) -> float:
        """(fx - fx_analytic) / fx_analytic."""
        return float(self.K[0, 0] / self.K_analytic[0, 0] - 1.0)

    @property
    def fy_rel_error(self) -> float:
        """(fy - fy_analytic) / fy_analytic."""
        return float(self.K[1, 1] / self.K_analytic[1, 1] - 1.0)

    @property
    def cx_error_px(self) -> float:
        """cx - cx_analytic, px."""
        return float(self.K[0, 2] - self.K_analytic[0, 2])

    @property
    def cy_error_px(self) -> float:
        """cy - cy_analytic, px."""
        return float(self.K[1, 2] - self.K_analytic[1, 2])

    @property
    def k1_rel_error(self) -> float:
        """(k1 - k1_true) / k1_true (nan for a lens without k1)."""
        k1 = float(self.dist_true[0])
        return float(self.dist[0] / k1 - 1.0) if k1 != 0.0 else math.nan

    def summary_lines(self) -> list[str]:
        """Human-readable lines: RMS, estimated vs analytic K, where the file went."""
        Ka, K = self.K_analytic, self.K
        return [
            f"calibration {self.width_px}x{self.height_px}: {self.n_used}/{self.n_poses} "
            f"chessboard poses used",
            f"reprojection RMS: {self.rms_px:.3f} px",
            f"fx {K[0, 0]:.2f} (analytic {Ka[0, 0]:.2f}, {100 * self.fx_rel_error:+.3f} %)",
            f"fy {K[1, 1]:.2f} (analytic {Ka[1, 1]:.2f}, {100 * self.fy_rel_error:+.3f} %)",
            f"cx {K[0, 2]:.2f} (analytic {Ka[0, 2]:.2f}, {self.cx_error_px:+.2f} px)",
            f"cy {K[1, 2]:.2f} (analytic {Ka[1, 2]:.2f}, {self.cy_error_px:+.2f} px)",
            "distortion " + " ".join(f"{d:+.4f}" for d in self.dist)
            + " (rendered " + " ".join(f"{d:+.4f}" for d in self.dist_true) + ")"
            + ("" if math.isnan(self.k1_rel_error)
               else f", k1 {100 * self.k1_rel_error:+.2f} %"),
            f"wrote {self.path}",
        ]


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=float)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def _quat_from_matrix(R: np.ndarray) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        w, x = 0.25 * s, (R[2, 1] - R[1, 2]) / s
        y, z = (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x = (R[2, 1] - R[1, 2]) / s, 0.25 * s
        y, z = (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s
        y, z = 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s
        y, z = (R[1, 2] + R[2, 1]) / s, 0.25 * s
    return float(x), float(y), float(z), float(w)


def board_corners_local(inner: tuple[int, int] = assets.CHESSBOARD_INNER,
                        square_m: float = assets.CHESSBOARD_SQUARE_M) -> np.ndarray:
    """Inner corners in the board link frame, row-major (top row first), shape (N, 3), m.

    The printed face lies in the y-z plane at x = 0 (see :mod:`assets`); texture columns run
    along +y and rows along -z, centred on the link origin.
    """
    cols, rows = inner
    j, i = np.mgrid[0:rows, 0:cols]
    y = (i.ravel() - (cols - 1) / 2.0) * square_m
    z = -(j.ravel() - (rows - 1) / 2.0) * square_m
    return np.column_stack((np.zeros_like(y), y, z))


def sample_board_poses(camera: CameraConfig, R_wc: np.ndarray, t_wc: np.ndarray,
                       n_poses: int, rng: np.random.Generator,
                       inner: tuple[int, int] = assets.CHESSBOARD_INNER,
                       square_m: float = assets.CHESSBOARD_SQUARE_M
                       ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random board poses (world <- board) whose inner corners all fall inside the image.

    Distances put the board's width over 80 % to 35 % of the image width, centres are
    spread over the image and the board is tilted up to 40 deg about its two in-plane axes
    and rolled up to 25 deg.
    """
    model = CameraModel.from_config(camera)
    K = model.K
    w, h = model.width_px, model.height_px
    local = board_corners_local(inner, square_m)
    board_w = (inner[0] + 1) * square_m
    margin = _BORDER_PX_FRACTION * w
    R_cw, t_cw = invert_pose(R_wc, t_wc)
    # board frame -> optical frame at zero tilt: printed face (+x) towards the camera (-z),
    # board +y (texture right) along optical +x, board +z (texture up) along optical -y
    R_c_board0 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    fx = K[0, 0]
    # the inner-corner span covers about 80 % (nearest) to 35 % (farthest) of the width
    d_min = board_w * fx / (0.8 * w)
    d_max = board_w * fx / (0.35 * w)
    poses = []
    for _ in range(200 * n_poses):
        if len(poses) == n_poses:
            break
        d = rng.uniform(d_min, d_max)
        u, v = rng.uniform(0.2 * w, 0.8 * w), rng.uniform(0.2 * h, 0.8 * h)
        centre_c = d * np.array([(u - K[0, 2]) / fx, (v - K[1, 2]) / K[1, 1], 1.0])
        tilt = (_rot("x", rng.uniform(-0.7, 0.7)) @ _rot("y", rng.uniform(-0.7, 0.7))
                @ _rot("z", rng.uniform(-0.45, 0.45)))
        R_c_board = tilt @ R_c_board0
        pts_c = local @ R_c_board.T + centre_c
        R_w_board = R_wc @ R_c_board
        t_w_board = R_wc @ centre_c + t_wc
        uv = project(K, R_cw, t_cw, local @ R_w_board.T + t_w_board, model.dist)
        if (np.all(pts_c[:, 2] > 0.1) and np.all(np.isfinite(uv))
                and uv[:, 0].min() > margin and uv[:, 0].max() < w - 1 - margin
                and uv[:, 1].min() > margin and uv[:, 1].max() < h - 1 - margin):
            poses.append((R_w_board, t_w_board))
    if len(poses) < n_poses:
        raise VisionTransportError("could not place the chessboard inside the image")
    return poses


def run_calibration(out_dir: Path, camera: CameraConfig, n_poses: int, seed: int,
                    tag_size_m: float = TagConfig.size_m) -> CalibrationResult:
    """Calibrate the rendered follower camera and write ``follower_<W>x<H>.yaml``
    (``follower_<W>x<H>_lens.yaml`` for a camera with ``distortion``).

    Args:
        out_dir: folder for the YAML (created if missing).
        camera: the camera to calibrate (size, FOV, pixel noise, lens distortion).
        n_poses: chessboard poses to render, >= 15.
        seed: seed of the pose sampler and pixel noise.
        tag_size_m: written into the YAML with the intrinsics.

    Raises:
        ConfigError: ``--poses`` below 15.
        VisionTransportError: too few boards detected to calibrate.
    """
    if n_poses < MIN_POSES:
        raise ConfigError("--poses", "poses", f"at least {MIN_POSES} chessboard poses are "
                          f"needed, got {n_poses}")
    rng = np.random.default_rng(seed)
    inner = assets.CHESSBOARD_INNER
    local = board_corners_local(inner)
    # OpenCV wants board-plane coordinates; any planar frame works, use (y, -z) of the link
    obj = np.column_stack((local[:, 1], -local[:, 2], np.zeros(len(local)))).astype(np.float32)
    model = CameraModel.from_config(camera)
    w, h = model.width_px, model.height_px
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    win = max(3, min(11, w // 160 + 2))
    obj_points, img_points = [], []
    with tempfile.TemporaryDirectory(prefix="vision_transport_board_") as tmp, \
            World(camera=camera, followers=1, with_payload=False, with_ground=False) as world:
        board_urdf = assets.write_chessboard(Path(tmp), inner)
        board = world.add_urdf(board_urdf, position=(5.0, 0.0, -5.0))
        world.set_robot_pose("f1", 0.0, 0.0, 0.0)
        world.set_pan("f1", 0.0)
        cam = PanCamera(world, "f1", camera)
        R_wc, t_wc = cam.pose_world()
        for R_wb, t_wb in sample_board_poses(camera, R_wc, t_wc, n_poses, rng, inner):
            world.set_body_pose(board, t_wb, _quat_from_matrix(R_wb))
            grey = cv2.cvtColor(cam.render(rng=rng).rgb, cv2.COLOR_RGB2GRAY)
            found, corners = cv2.findChessboardCorners(
                grey, inner, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
            if not found:
                continue
            corners = cv2.cornerSubPix(grey, corners, (win, win), (-1, -1), criteria)
            obj_points.append(obj)
            img_points.append(corners)
    if len(img_points) < max(10, MIN_POSES // 2):
        raise VisionTransportError(f"chessboard found in only {len(img_points)} of {n_poses} "
                                   "renders; cannot calibrate")
    # radial k1, k2 only unless the lens has more: tangential terms and k3 trade off
    # against the principal point and are not needed for a lens without them
    true = model.dist
    flags = (0 if true[4] != 0.0 else cv2.CALIB_FIX_K3) | (
        0 if np.any(true[2:4] != 0.0) else cv2.CALIB_ZERO_TANGENT_DIST)
    rms, K, dist, _, _ = cv2.calibrateCamera(
        obj_points, img_points, (w, h), None, None, flags=flags)
    dist = np.asarray(dist, dtype=float).ravel()[:5]
    # a lens's fit does not overwrite the pinhole's
    name = f"follower_{w}x{h}" + ("_lens" if np.any(true != 0.0) else "") + ".yaml"
    path = write_camera_yaml(Path(out_dir) / name, K, dist, w, h, tag_size_m,
                             reprojection_rms=rms)
    return CalibrationResult(K=np.asarray(K, dtype=float), dist=dist, K_analytic=model.K,
                             dist_true=true,
                             rms_px=float(rms), width_px=w, height_px=h, n_poses=n_poses,
                             n_used=len(img_points), path=path)
