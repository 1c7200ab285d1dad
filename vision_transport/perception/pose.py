"""Tag corners -> solvePnP (IPPE_SQUARE) -> the leader's pose in the follower body frame.

Frames (``R_ab, t_ab`` maps frame b to frame a, ``x_a = R_ab x_b + t_ab``, as in
:mod:`vision_transport.perception.camera_model`):

- tag frame t: origin at the tag centre, x right and y up as printed, z out of the
  printed face (towards a viewer). SOLVEPNP_IPPE_SQUARE wants the corners at
  TL (-s/2, s/2, 0), TR (s/2, s/2, 0), BR (s/2, -s/2, 0), BL (-s/2, -s/2, 0), the aruco order.
- camera optical frame c (x right, y down, z forward), from ``solvePnP``: ``R_ct, t_ct``.
- follower body frame b (x forward, y left, z up, origin on the ground):
  ``R_bc, t_bc = camera_model.pan_camera_in_body(psi, mount_x, mount_z)``.
- leader body frame l. The panel is on the leader's back with its normal along the
  leader's -x, centred at (-panel_offset_x, 0, center_z) (:func:`tag_mount_on_leader`).
  Seen from behind the leader the printed x axis points to the leader's right (-y_l) and
  the printed y axis up (+z_l).

``R_bl = R_bc R_ct R_lt^T``; the leader pose on the ground is ``(t_bl[0], t_bl[1],
atan2(R_bl[1, 0], R_bl[0, 0]))``.

IPPE_SQUARE returns two poses; for a vertical tag seen by a level camera at the tag's
height they differ (almost exactly) by mirroring the tag yaw about the line of sight, so
at small tilt and long range both reproject equally well. Where the reprojection errors
are within ``ambiguity_ratio`` the solution nearer the prediction (the estimator's belief)
wins, else the one with the lower reprojection error.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import cv2
import numpy as np

from vision_transport.perception.camera_model import pan_camera_in_body
from vision_transport.records import RelativePose, TagDetection

#: Rotation leader <- tag of a tag on the leader's back (columns: tag x, y, z in leader
#: coordinates): printed x -> -y_l, printed y -> +z_l, normal z -> -x_l.
R_LEADER_TAG = np.array([[0.0, 0.0, -1.0],
                         [-1.0, 0.0, 0.0],
                         [0.0, 1.0, 0.0]])
R_LEADER_TAG.setflags(write=False)

#: Half-turn about x: coordinates in the tag frame -> the turned-over frame solved for.
_R_X_PI = np.diag([1.0, -1.0, -1.0])


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi], rad."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def tag_object_points(size_m: float) -> np.ndarray:
    """Tag corners in the tag frame in IPPE_SQUARE order (TL, TR, BR, BL), shape (4, 3), m."""
    h = 0.5 * float(size_m)
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


@dataclass(frozen=True)
class TagMount:
    """Where the tag sits on the leader: transform leader <- tag.

    Attributes:
        R_lt: rotation, shape (3, 3).
        t_lt: tag centre in the leader frame, shape (3,), m.
    """

    R_lt: np.ndarray
    t_lt: np.ndarray


def tag_mount_on_leader(panel_offset_x_m: float, center_z_m: float) -> TagMount:
    """The tag on the leader's back: centre (-panel_offset_x_m, 0, center_z_m), normal -x_l.

    Args:
        panel_offset_x_m: distance of the tag's printed face behind the leader's centre, m
            (from the world/asset builder, ``vision_transport.sim.world``).
        center_z_m: tag centre height above the ground, m (``TagConfig.center_z_m``).
    """
    return TagMount(R_LEADER_TAG.copy(), np.array([-float(panel_offset_x_m), 0.0,
                                                   float(center_z_m)]))


#: Rotation link <- tag of a panel link as built by ``vision_transport.sim.assets`` (the
#: printed face faces the link's +x; seen from +x the printed x is +y_link, printed y +z_link).
R_LINK_TAG = np.array([[0.0, 0.0, 1.0],
                       [1.0, 0.0, 0.0],
                       [0.0, 1.0, 0.0]])
R_LINK_TAG.setflags(write=False)


def tag_mount_from_link_pose(R_wb: np.ndarray, t_wb: np.ndarray, R_wk: np.ndarray,
                             t_wk: np.ndarray) -> TagMount:
    """The tag mount from the placed leader and its panel link (e.g. ``tag_back``).

    Read the placement off the loaded URDF rather than copying its numbers::

        x, y, th = world.robot_pose("leader")
        R_wk, t_wk = world.link_pose("leader", "tag_back")
        mount = tag_mount_from_link_pose(rot_z(th), np.array([x, y, 0.0]), R_wk, t_wk)

    Args:
        R_wb, t_wb: leader base pose in the world, shapes (3, 3), (3,).
        R_wk, t_wk: panel link pose in the world (origin at the printed face's centre).
    """
    R_bw = np.asarray(R_wb, dtype=float).T
    R_bk = R_bw @ np.asarray(R_wk, dtype=float)
    t_bk = R_bw @ (np.asarray(t_wk, dtype=float) - np.asarray(t_wb, dtype=float))
    return TagMount(R_bk @ R_LINK_TAG, t_bk)


@dataclass(frozen=True)
class PnPSolution:
    """One solution of solvePnP: tag pose in the camera frame.

    Attributes:
        R_ct: rotation camera <- tag, shape (3, 3).
        t_ct: tag centre in the camera frame, shape (3,), m.
        reprojection_error_px: RMS reprojection error over the 4 corners, px.
    """

    R_ct: np.ndarray
    t_ct: np.ndarray
    reprojection_error_px: float


def solve_tag_pnp(corners_px: np.ndarray, K: np.ndarray, dist: np.ndarray | None,
                  size_m: float) -> list[PnPSolution]:
    """Both IPPE_SQUARE solutions of one tag, lower reprojection error first.

    Args:
        corners_px: aruco-order corners, shape (4, 2), px.
        K: camera matrix, shape (3, 3).
        dist: distortion coefficients or None (none).
        size_m: edge of the tag's black square, m.

    Returns:
        Up to two :class:`PnPSolution`; empty if OpenCV found none or the tag would lie
        behind the camera.
    """
    obj = tag_object_points(size_m)
    # Solve for the tag frame turned over (R_X_PI: printed y down, z into the face): its
    # TL, TR, BR, BL sit at IPPE's points 3, 2, 1, 0. The true R_ct of a tag seen by a level
    # camera at the tag's height is a half-turn (trace -1), where OpenCV's IPPE rot2vec
    # divides by sin(pi) and returns NaN or poses tens of degrees off (measured: 140-180 deg
    # rotation error on exact corners, 1-8 deg with 0.3 px noise at 1 m); in the turned
    # frame the same pose is a rotation by the tag's tilt, far from pi.
    c = np.asarray(corners_px, dtype=np.float64).reshape(4, 2)
    K = np.asarray(K, np.float64)
    dist = np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64)
    out = _ippe(obj, c[::-1], K, dist, _R_X_PI)
    if not out:
        # IPPE can also return NaN on exact, noise-free corners of a few other poses (a
        # square root of a rounding-negative number); a 1e-6 px nudge, far below any
        # measurement noise, moves off that set
        nudge = 1e-6 * np.array([[1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]])
        out = _ippe(obj, c[::-1] + nudge, K, dist, _R_X_PI)
    out.sort(key=lambda s: s.reprojection_error_px)
    return out


def _ippe(obj: np.ndarray, img: np.ndarray, K: np.ndarray, dist: np.ndarray,
          R_frame_tag: np.ndarray) -> list[PnPSolution]:
    """Finite IPPE_SQUARE solutions for image points ``img`` (4, 2) matched to ``obj``;
    ``R_frame_tag`` maps tag coordinates to the frame the points were ordered for."""
    try:
        n, rvecs, tvecs, errs = cv2.solvePnPGeneric(
            obj, np.ascontiguousarray(img.reshape(4, 1, 2)), K, dist,
            flags=cv2.SOLVEPNP_IPPE_SQUARE)
    except cv2.error:
        return []
    errs = np.asarray(errs, dtype=float).ravel()
    out = []
    for k in range(int(n)):
        rv = np.asarray(rvecs[k], dtype=float)
        t = np.asarray(tvecs[k], dtype=float).reshape(3)
        if not (np.all(np.isfinite(rv)) and np.all(np.isfinite(t)) and t[2] > 0.0
                and np.isfinite(errs[k])):
            continue
        R, _ = cv2.Rodrigues(rv)
        out.append(PnPSolution(R @ R_frame_tag, t, float(errs[k])))
    return out


def leader_in_body(solution: PnPSolution, pan_rad: float, mount_x_m: float, mount_z_m: float,
                   mount: TagMount) -> tuple[np.ndarray, np.ndarray]:
    """Compose body <- camera <- tag <- leader.

    Returns:
        (R_bl, t_bl): the leader's 3D pose in the follower body frame, shapes (3, 3), (3,).
    """
    R_bc, t_bc = pan_camera_in_body(pan_rad, mount_x_m, mount_z_m)
    R_bt = R_bc @ solution.R_ct
    t_bt = R_bc @ solution.t_ct + t_bc
    R_tl = mount.R_lt.T
    t_tl = -R_tl @ mount.t_lt
    return R_bt @ R_tl, R_bt @ t_tl + t_bt


def ground_pose(R_bl: np.ndarray, t_bl: np.ndarray) -> np.ndarray:
    """Project a 3D pose to the ground plane: ``[x, y, yaw]``, shape (3,) (m, m, rad)."""
    return np.array([t_bl[0], t_bl[1], math.atan2(R_bl[1, 0], R_bl[0, 0])])


def camera_bearing(t_ct: np.ndarray) -> float:
    """Bearing of a camera-frame point projected to the ground plane, rad, left positive.

    The camera is level (pan only), so its x-z plane is horizontal: ``atan2(-x, z)``.
    """
    return math.atan2(-float(t_ct[0]), float(t_ct[2]))


def _pose_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between two ground poses: |heading difference| (rad) + position (m / 1 m)."""
    return abs(wrap_angle(float(a[2] - b[2]))) + float(np.hypot(a[0] - b[0], a[1] - b[1]))


def estimate_leader_pose(detection: TagDetection, K: np.ndarray, dist: np.ndarray | None,
                         size_m: float, pan_rad: float, mount_x_m: float, mount_z_m: float,
                         mount: TagMount, t_s: float = 0.0,
                         prediction: np.ndarray | None = None,
                         ambiguity_ratio: float = 4.0) -> RelativePose | None:
    """The leader's pose in the follower body frame from one tag detection.

    Args:
        detection: the leader's tag in this frame.
        K, dist: intrinsics (dist None: none).
        size_m: tag edge (black square), m.
        pan_rad: pan angle psi at the exposure, rad.
        mount_x_m, mount_z_m: pan axis ahead of the body centre and optical-centre height, m
            (``CameraConfig.mount_x_m``, ``mount_z_m``).
        mount: where the tag sits on the leader (:func:`tag_mount_on_leader`).
        t_s: exposure time, s (copied into the result).
        prediction: the expected leader pose ``[x, y, theta]`` in the body frame, shape
            (3,), or None. Used only to pick between ambiguous IPPE solutions.
        ambiguity_ratio: the two solutions are ambiguous when the worse reprojection error
            is at most this many times the better one.

    Returns:
        :class:`RelativePose`, or None if PnP failed (never raises on a bad detection).
        ``delta_rad`` is the bearing of the tag centre in the camera frame.
    """
    t0 = time.perf_counter()
    sols = solve_tag_pnp(detection.corners_px, K, dist, size_m)
    if not sols:
        return None
    poses = [ground_pose(*leader_in_body(s, pan_rad, mount_x_m, mount_z_m, mount))
             for s in sols]
    pick = 0
    if (len(sols) == 2 and prediction is not None
            and sols[1].reprojection_error_px
            <= ambiguity_ratio * max(sols[0].reprojection_error_px, 1e-9)):
        pred = np.asarray(prediction, dtype=float)
        pick = int(np.argmin([_pose_distance(p, pred) for p in poses]))
    sol, pose = sols[pick], poses[pick]
    ms = (time.perf_counter() - t0) * 1e3
    return RelativePose(x_m=float(pose[0]), y_m=float(pose[1]),
                        theta_rad=wrap_angle(float(pose[2])),
                        delta_rad=camera_bearing(sol.t_ct), tag_id=int(detection.tag_id),
                        t_s=float(t_s), pnp_ms=ms,
                        reprojection_error_px=float(sol.reprojection_error_px))
