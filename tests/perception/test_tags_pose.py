"""Tag detection and PnP on synthetic images (a tag36h11 marker warped by a known pose)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from vision_transport.perception.camera_model import intrinsics_from_fov, pan_camera_in_body
from vision_transport.perception.pose import (
    estimate_leader_pose,
    leader_in_body,
    solve_tag_pnp,
    tag_mount_on_leader,
    tag_object_points,
    wrap_angle,
)
from vision_transport.perception.tags import TagDetector, tag_center_px

W, H = 640, 480
K = intrinsics_from_fov(W, H, 70.0)
SIZE = 0.16
MOUNT = tag_mount_on_leader(0.21, 0.32)
MX, MZ = 0.05, 0.32


def tag_in_camera(leader_xyth, pan: float) -> tuple[np.ndarray, np.ndarray]:
    """True camera <- tag transform for a leader pose in the body frame."""
    x, y, th = leader_xyth
    c, s = math.cos(th), math.sin(th)
    R_bl = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    t_bl = np.array([x, y, 0.0])
    R_bt, t_bt = R_bl @ MOUNT.R_lt, R_bl @ MOUNT.t_lt + t_bl
    R_bc, t_bc = pan_camera_in_body(pan, MX, MZ)
    return R_bc.T @ R_bt, R_bc.T @ (t_bt - t_bc)


def project_corners(R_ct, t_ct) -> np.ndarray:
    pc = tag_object_points(SIZE) @ R_ct.T + t_ct
    uv = pc @ K.T
    return uv[:, :2] / uv[:, 2:]


def render(R_ct, t_ct, tag_id: int = 0, cell_px: int = 24, bg: int = 110) -> tuple:
    """Warp a generated marker (with a 2-module white quiet zone) into a grey image."""
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    n = 8 * cell_px
    pad = 2 * cell_px
    src = cv2.copyMakeBorder(cv2.aruco.generateImageMarker(dictionary, tag_id, n, borderBits=1),
                             pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    # black-square corners in src, pixel-centre convention: edges at -0.5 of a pixel
    s0, s1 = pad - 0.5, pad + n - 0.5
    src_c = np.array([[s0, s0], [s1, s0], [s1, s1], [s0, s1]], np.float32)
    uv = project_corners(R_ct, t_ct)
    Hm = cv2.getPerspectiveTransform(src_c, uv.astype(np.float32))
    img = cv2.warpPerspective(src, Hm, (W, H), flags=cv2.INTER_LINEAR, borderValue=bg)
    mask = cv2.warpPerspective(np.full_like(src, 255), Hm, (W, H), flags=cv2.INTER_NEAREST)
    return np.where(mask > 0, img, bg).astype(np.uint8), uv


@pytest.mark.parametrize("refinement", ["none", "subpix", "apriltag", "lines"])
def test_detection_corner_order(refinement):
    R_ct, t_ct = tag_in_camera((1.6, 0.2, math.radians(25.0)), pan=0.1)
    img, uv = render(R_ct, t_ct, tag_id=7)
    dets = TagDetector(allowed_ids=None, refinement=refinement).detect(img)
    assert [d.tag_id for d in dets] == [7]
    c = dets[0].corners_px
    assert c.shape == (4, 2) and c.dtype == np.float64
    # same order as the projected TL, TR, BR, BL
    assert np.max(np.linalg.norm(c - uv, axis=1)) < 1.5
    assert np.linalg.norm(tag_center_px(dets[0]) - uv.mean(axis=0)) < 2.0
    rgb = np.dstack([img] * 3)
    assert len(TagDetector(refinement=refinement).detect(rgb)) == 1


def test_allowed_ids_and_no_tag():
    R_ct, t_ct = tag_in_camera((1.5, 0.0, 0.0), pan=0.0)
    img, _ = render(R_ct, t_ct, tag_id=3)
    assert TagDetector(allowed_ids=[0]).detect(img) == []
    assert [d.tag_id for d in TagDetector(allowed_ids=[3]).detect(img)] == [3]
    rng = np.random.default_rng(0)
    clutter = rng.integers(0, 256, (H, W), dtype=np.uint8)
    assert TagDetector(allowed_ids=[0]).detect(clutter) == []
    assert TagDetector().detect(np.full((H, W, 3), 128, np.uint8)) == []


@pytest.mark.parametrize("pose,pan", [((1.2, 0.0, 0.0), 0.0), ((2.0, 0.5, 0.4), 0.3),
                                      ((1.5, -0.9, -0.6), -0.7), ((3.0, 1.0, 0.9), 0.45)])
def test_body_frame_composition_exact(pose, pan):
    """Exact corners through pan and mount give the leader pose back (incl. the level,
    facing-tag case where OpenCV's IPPE rotation is a half-turn)."""
    R_ct, t_ct = tag_in_camera(pose, pan)
    uv = project_corners(R_ct, t_ct)
    from vision_transport.records import TagDetection
    det = TagDetection(0, uv, 0.0)
    est = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT, prediction=np.array(pose))
    assert est is not None
    assert est.as_array()[:2] == pytest.approx(pose[:2], abs=1e-6)
    assert abs(wrap_angle(est.theta_rad - pose[2])) < 1e-6
    assert est.reprojection_error_px < 1e-6
    # delta: bearing of the tag centre from the optical axis, left positive
    R_bc, t_bc = pan_camera_in_body(pan, MX, MZ)
    tag_b = R_bc @ t_ct + t_bc
    assert est.delta_rad == pytest.approx(
        wrap_angle(math.atan2(tag_b[1], tag_b[0] - MX) - pan), abs=1e-9)


def test_pose_from_synthetic_image():
    pose, pan = (1.8, 0.3, math.radians(30.0)), 0.2
    img, _ = render(*tag_in_camera(pose, pan))
    det = TagDetector(allowed_ids=[0]).detect(img)[0]
    est = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT, t_s=1.5)
    assert est is not None and est.t_s == 1.5 and est.tag_id == 0
    assert math.hypot(est.x_m - pose[0], est.y_m - pose[1]) < 0.02 + 0.01 * 1.8
    assert abs(math.degrees(wrap_angle(est.theta_rad - pose[2]))) < 3.0


def test_ambiguity_picks_solution_nearer_prediction():
    """Far and nearly facing: both IPPE solutions reproject alike; the prior decides."""
    pose, pan = (4.0, 0.1, math.radians(4.0)), 0.0
    R_ct, t_ct = tag_in_camera(pose, pan)
    rng = np.random.default_rng(3)
    uv = project_corners(R_ct, t_ct) + rng.normal(0.0, 0.05, (4, 2))
    from vision_transport.records import TagDetection
    det = TagDetection(0, uv, 0.0)
    sols = solve_tag_pnp(uv, K, None, SIZE)
    assert len(sols) == 2
    assert sols[1].reprojection_error_px <= 4.0 * sols[0].reprojection_error_px
    from vision_transport.perception.pose import ground_pose
    poses = [ground_pose(*leader_in_body(s, pan, MX, MZ, MOUNT)) for s in sols]
    assert abs(wrap_angle(poses[0][2] - poses[1][2])) > math.radians(2.0)
    for k in (0, 1):
        est = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT,
                                   prediction=poses[k] + np.array([0.02, -0.01, 0.01]))
        assert est.theta_rad == pytest.approx(wrap_angle(poses[k][2]), abs=1e-9)
    # without a prediction: the lower reprojection error
    est = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT)
    assert est.theta_rad == pytest.approx(wrap_angle(poses[0][2]), abs=1e-9)


def test_degenerate_corners_give_none():
    from vision_transport.records import TagDetection
    det = TagDetection(0, np.full((4, 2), 100.0), 0.0)
    assert estimate_leader_pose(det, K, None, SIZE, 0.0, MX, MZ, MOUNT) is None
