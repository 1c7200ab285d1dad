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

IPPE_SQUARE returns two poses (mirror images of each other about the line of sight).
:func:`estimate_leader_pose` projects both to the ground and refines each, and the
prediction if given, with :func:`refine_planar`: the level camera and the upright tag at a
known height leave only the leader's (x, y, yaw), fitted to the 8 corner residuals by
Levenberg-Marquardt. The lowest refined reprojection error wins; where distinct minima are
within ``ambiguity_ratio`` of it, the one nearest the prediction wins. A prediction that
alone refines to within 1 px is taken without the search.

Limit (measured, tests/perception/test_tags_pose.py): the ground constraint rules the
mirror out only when the camera sits above or below the tag centre. The default config
puts the camera 0.28 m above it (``camera.mount_z_m`` 0.6 m, ``tag.center_z_m`` 0.32 m):
far-range flips drop from 18 % to 3 % at 0.5 px corner noise. With the camera at the
tag's height the mirror pose is itself upright on the ground and only perspective
separates it (0.23 px RMS at 3 m, 30 deg tilt), below the renderer's corner noise, so
single-frame flips remain at long range and the estimator's prediction decides.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import cv2
import numpy as np

from vision_transport.control.geometry import wrap_angle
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


# ---------------------------------------------------------------------------------------
# ground-plane constrained PnP


@dataclass(frozen=True)
class PlanarModel:
    """The four tag corners as a function of the leader's ground pose (x, y, yaw).

    The camera is level (pan about the body z axis at a known height) and the leader
    stands on the same flat ground with the tag at a known mount, so the tag's height,
    roll and pitch in the follower body frame are fixed and only the leader's
    ``(x, y, yaw)`` in the body frame is unknown. With ``M = K R_cb`` the homogeneous
    image of corner k is ``h_k = cos(yaw) a_k + sin(yaw) b_k + x M[:, 0] + y M[:, 1] + h0_k``,
    which makes the projection and its Jacobian a few array operations.

    Attributes:
        M: ``K R_cb`` (body direction -> homogeneous pixel), shape (3, 3).
        a, b: the yaw terms of the four corners (TL, TR, BR, BL), shapes (4, 3), px m.
        h0: the constant terms (corner height, optical centre), shape (4, 3), px m.
    """

    M: np.ndarray
    a: np.ndarray
    b: np.ndarray
    h0: np.ndarray

    @classmethod
    def build(cls, K: np.ndarray, size_m: float, pan_rad: float, mount_x_m: float,
              mount_z_m: float, mount: TagMount) -> PlanarModel:
        """From the intrinsics, tag size, pan angle, camera mount and tag mount."""
        R_bc, t_bc = pan_camera_in_body(pan_rad, mount_x_m, mount_z_m)
        M = np.asarray(K, dtype=float) @ R_bc.T
        # corners in the leader frame, shape (4, 3)
        P_l = tag_object_points(size_m) @ np.asarray(mount.R_lt, float).T \
            + np.asarray(mount.t_lt, float)
        px, py, pz = P_l[:, 0:1], P_l[:, 1:2], P_l[:, 2:3]
        # rot_z(yaw) (px, py) = cos (px, py) + sin (-py, px)
        a = px * M[:, 0] + py * M[:, 1]
        b = px * M[:, 1] - py * M[:, 0]
        h0 = pz * M[:, 2] - M @ t_bc
        return cls(M, a, b, h0)

    def project(self, xyyaw: np.ndarray, jacobian: bool = False
                ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """Corner pixels of N leader poses.

        Args:
            xyyaw: leader poses ``[x, y, yaw]`` in the body frame, shape (N, 3) (m, m, rad).
            jacobian: also return d(uv)/d(x, y, yaw).

        Returns:
            (uv (N, 4, 2) px, J (N, 4, 2, 3) px per m / rad or None, depth (N, 4) m: the
            corners' z in the camera frame; <= 0 is behind the camera).
        """
        q = np.asarray(xyyaw, dtype=float).reshape(-1, 3)
        c = np.cos(q[:, 2])[:, None, None]
        s = np.sin(q[:, 2])[:, None, None]
        h = (c * self.a + s * self.b + self.h0
             + q[:, 0, None, None] * self.M[:, 0] + q[:, 1, None, None] * self.M[:, 1])
        z = h[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_z = 1.0 / z
            uv = h[..., :2] * inv_z[..., None]
            if not jacobian:
                return uv, None, z
            # dh/dx = M[:, 0], dh/dy = M[:, 1], dh/dyaw = -sin a + cos b; shape (N, 4, 3, 3)
            dh = np.empty(h.shape + (3,))
            dh[..., 0] = self.M[:, 0]
            dh[..., 1] = self.M[:, 1]
            dh[..., 2] = c * self.b - s * self.a
            J = (dh[..., :2, :] - uv[..., None] * dh[..., 2:3, :]) * inv_z[..., None, None]
        return uv, J, z


def _refine_planar_batch(model: PlanarModel, uv_obs: np.ndarray, init: np.ndarray,
                         max_iter: int = 20, rel_tol: float = 1e-6,
                         step_tol: float = 5e-5
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Levenberg-Marquardt on N starting poses at once (shares numpy calls between them).

    Minimises the sum of the 8 squared corner residuals over (x, y, yaw); each start keeps
    its own damping (Marquardt's diagonal scaling, so m and rad need no weights). Returns
    ``(xyyaw (N, 3), rms_px (N,))``; rms is inf where a start has a corner behind the
    camera.
    """
    q = np.array(init, dtype=float).reshape(-1, 3)
    n = q.shape[0]
    obs = np.asarray(uv_obs, dtype=float).reshape(1, 8)
    idx = np.arange(3)

    def cost(qq: np.ndarray):
        uv, J, z = model.project(qq, jacobian=True)
        r = uv.reshape(n, 8) - obs
        f = np.sum(r * r, axis=1)
        bad = ~(np.all(z > 1e-6, axis=1) & np.isfinite(f))
        f[bad] = np.inf
        r[bad] = 0.0
        J = J.reshape(n, 8, 3)
        J[bad] = 0.0
        return r, J, f

    r, J, f = cost(q)
    lam = np.full(n, 1e-3)
    active = np.isfinite(f)
    for _ in range(max_iter):
        if not active.any():
            break
        Jt = J.transpose(0, 2, 1)
        A = Jt @ J
        g = (Jt @ r[..., None])[..., 0]
        Ad = A.copy()
        Ad[:, idx, idx] += lam[:, None] * A[:, idx, idx] + 1e-9
        Ad[~active] = np.eye(3)
        step = -np.linalg.solve(Ad, g[..., None])[..., 0]
        step[~active] = 0.0
        # done: the linearisation promises (almost) nothing more, or the step is below
        # step_tol (m, rad: 0.05 mm, 0.003 deg, far below the noise). Why the step test: in
        # the flat yaw valley of a far, facing tag Gauss-Newton converges only linearly
        promised = -(2.0 * np.sum(g * step, axis=1)
                     + np.sum(step * (A @ step[..., None])[..., 0], axis=1))
        done = active & ((promised <= rel_tol * f + 1e-12)
                         | (np.max(np.abs(step), axis=1) < step_tol))
        if np.all(done | ~active):
            break  # the remaining steps are below tolerance: no need to evaluate them
        r_new, J_new, f_new = cost(q + step)
        better = active & (f_new < f)
        q[better] += step[better]
        r[better], J[better], f[better] = r_new[better], J_new[better], f_new[better]
        lam = np.where(better, np.maximum(lam * 0.3, 1e-7), lam * 10.0)
        active &= ~done & (lam < 1e8)
    q[:, 2] = np.remainder(q[:, 2] + np.pi, 2.0 * np.pi) - np.pi
    return q, np.sqrt(f / 8.0)


def refine_planar(corners_px: np.ndarray, K: np.ndarray, dist: np.ndarray | None,
                  size_m: float, pan_rad: float, mount_x_m: float, mount_z_m: float,
                  mount: TagMount, init_xyyaw: np.ndarray) -> tuple[np.ndarray, float]:
    """Ground-plane constrained PnP: the leader's (x, y, yaw) from the four tag corners.

    The level pan camera and the vertical tag at a known height on a leader standing on
    the same flat ground leave 3 unknowns; Levenberg-Marquardt with the analytic Jacobian
    of the 8 corner residuals fits them, starting from ``init_xyyaw``. With 8 residuals
    for 3 unknowns the ~0.5 px corner noise of the renderer averages out far better than
    in 6-DOF IPPE, whose extra roll/pitch freedom absorbs the noise as a yaw error.

    Args:
        corners_px: aruco-order corners (TL, TR, BR, BL), shape (4, 2), px.
        K, dist: intrinsics (dist None or zeros: none; otherwise the corners are
            undistorted to ideal pixels first).
        size_m: tag edge (black square), m.
        pan_rad: pan angle psi at the exposure, rad.
        mount_x_m, mount_z_m: pan axis ahead of the body centre and optical-centre height, m.
        mount: where the tag sits on the leader.
        init_xyyaw: start pose ``[x, y, yaw]`` of the leader in the body frame, shape (3,).

    Returns:
        (xyyaw, rms_px): the refined pose, shape (3,) (m, m, rad, yaw wrapped), and the
        RMS reprojection error per coordinate over the 8 residuals, px (OpenCV's
        definition in solvePnPGeneric); inf if a corner ends behind the camera.
    """
    model = PlanarModel.build(K, size_m, pan_rad, mount_x_m, mount_z_m, mount)
    uv = _ideal_pixels(corners_px, K, dist)
    q, rms = _refine_planar_batch(model, uv, np.asarray(init_xyyaw, float).reshape(1, 3))
    return q[0], float(rms[0])


def _ideal_pixels(corners_px: np.ndarray, K: np.ndarray, dist: np.ndarray | None
                  ) -> np.ndarray:
    """Corners as an ideal pinhole with matrix K would see them, shape (4, 2), px."""
    c = np.asarray(corners_px, dtype=np.float64).reshape(4, 2)
    if dist is None or not np.any(np.asarray(dist, dtype=float)):
        return c
    K = np.asarray(K, np.float64)
    return cv2.undistortPoints(c.reshape(4, 1, 2), K, np.asarray(dist, np.float64),
                               P=K).reshape(4, 2)


#: The single start's largest refined RMS error, px (rendered corners fit to ~0.2 px).
SINGLE_START_PX = 1.0


def estimate_leader_pose(detection: TagDetection, K: np.ndarray, dist: np.ndarray | None,
                         size_m: float, pan_rad: float, mount_x_m: float, mount_z_m: float,
                         mount: TagMount, t_s: float = 0.0,
                         prediction: np.ndarray | None = None,
                         ambiguity_ratio: float = 4.0,
                         single_start_px: float = SINGLE_START_PX) -> RelativePose | None:
    """The leader's pose in the follower body frame from one tag detection.

    With a prediction (and ``ambiguity_ratio`` > 1) the refinement starts from it alone,
    and takes that pose if its reprojection error is at most ``single_start_px``. Else
    both IPPE_SQUARE solutions (on the ground) and the prediction start it; the lowest
    error wins, or among distinct minima within ``ambiguity_ratio`` of it the one nearest
    the prediction. The single start found the three starts' minimum on all 1192
    detections of a paper-experiment run (to 7.5e-5 m), at a third of the time; of an
    ambiguous pair it can settle in the other one (1 of 200 noisy synthetic detections).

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
            (3,), or None. A starting point of the refinement and the tie-breaker between
            refined minima whose errors are within ``ambiguity_ratio``.
        ambiguity_ratio: refined minima are ambiguous when their reprojection error is at
            most this many times the lowest one (>= 1; 1 disables the prediction's vote).
        single_start_px: the start from the prediction alone is taken when its refined
            RMS error is at most this, px (0: always the three starts).

    Returns:
        :class:`RelativePose`, or None if PnP failed (never raises on a bad detection).
        ``delta_rad`` is the bearing of the tag centre in the camera frame of the chosen
        pose; ``reprojection_error_px`` its refined RMS error (per coordinate);
        ``pnp_ms`` covers IPPE, the refinement and the choice.
    """
    t0 = time.perf_counter()
    try:
        uv = _ideal_pixels(detection.corners_px, K, dist)
        if not np.all(np.isfinite(uv)):
            return None
        pred = None
        if prediction is not None:
            pred = np.asarray(prediction, dtype=float).reshape(3)
            if not np.all(np.isfinite(pred)):
                pred = None
        model = PlanarModel.build(K, size_m, pan_rad, mount_x_m, mount_z_m, mount)
        # The single start stands in for the prediction's vote between ambiguous minima,
        # so it needs that vote (ambiguity_ratio > 1).
        if pred is not None and single_start_px > 0.0 and ambiguity_ratio > 1.0:
            q, rms = _refine_planar_batch(model, uv, pred.reshape(1, 3))
            if rms[0] <= single_start_px:
                return _chosen(q, rms, None, ambiguity_ratio, detection, mount, pan_rad,
                               mount_x_m, mount_z_m, t_s, t0)
        sols = solve_tag_pnp(uv, K, None, size_m)
        inits = [ground_pose(*leader_in_body(s, pan_rad, mount_x_m, mount_z_m, mount))
                 for s in sols]
        if pred is not None:
            inits.append(pred)
        if not inits:
            return None
        q, rms = _refine_planar_batch(model, uv, np.array(inits))
    except (cv2.error, np.linalg.LinAlgError, ValueError):
        return None
    return _chosen(q, rms, pred, ambiguity_ratio, detection, mount, pan_rad, mount_x_m,
                   mount_z_m, t_s, t0)


def _chosen(q: np.ndarray, rms: np.ndarray, pred: np.ndarray | None, ambiguity_ratio: float,
            detection: TagDetection, mount: TagMount, pan_rad: float, mount_x_m: float,
            mount_z_m: float, t_s: float, t0: float) -> RelativePose | None:
    """:func:`estimate_leader_pose`'s pick of refined poses ``q`` (N, 3), errors (N,)."""
    if not np.any(np.isfinite(rms)):
        return None
    pick = int(np.argmin(rms))
    if pred is not None:
        near = np.flatnonzero(rms <= max(ambiguity_ratio, 1.0) * max(rms[pick], 1e-9))
        pick = int(near[np.argmin([_pose_distance(q[k], pred) for k in near])])
    pose = q[pick]
    # tag centre in the camera frame of the chosen pose, for the bearing
    c, s = math.cos(pose[2]), math.sin(pose[2])
    t_bt = np.array([c * mount.t_lt[0] - s * mount.t_lt[1] + pose[0],
                     s * mount.t_lt[0] + c * mount.t_lt[1] + pose[1], mount.t_lt[2]])
    R_bc, t_bc = pan_camera_in_body(pan_rad, mount_x_m, mount_z_m)
    t_ct = R_bc.T @ (t_bt - t_bc)
    ms = (time.perf_counter() - t0) * 1e3
    return RelativePose(x_m=float(pose[0]), y_m=float(pose[1]),
                        theta_rad=wrap_angle(float(pose[2])),
                        delta_rad=camera_bearing(t_ct), tag_id=int(detection.tag_id),
                        t_s=float(t_s), pnp_ms=ms, reprojection_error_px=float(rms[pick]),
                        corners_px=np.array(detection.corners_px, dtype=float))
