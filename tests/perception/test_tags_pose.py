"""Tag detection and PnP on synthetic images (a tag36h11 marker warped by a known pose)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from vision_transport.control.geometry import wrap_angle
from vision_transport.perception.camera_model import intrinsics_from_fov, pan_camera_in_body
from vision_transport.perception.pose import (
    PlanarModel,
    estimate_leader_pose,
    ground_pose,
    leader_in_body,
    refine_planar,
    solve_tag_pnp,
    tag_mount_on_leader,
    tag_object_points,
)
from vision_transport.perception.tags import TagDetector, grow_corners, tag_center_px
from vision_transport.records import TagDetection

W, H = 640, 480
K = intrinsics_from_fov(W, H, 70.0)
SIZE = 0.16
MOUNT = tag_mount_on_leader(0.21, 0.32)
MX, MZ = 0.05, 0.32


def tag_in_camera(leader_xyth, pan: float, mz: float = MZ) -> tuple[np.ndarray, np.ndarray]:
    """True camera <- tag transform for a leader pose in the body frame (camera height mz)."""
    x, y, th = leader_xyth
    c, s = math.cos(th), math.sin(th)
    R_bl = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    t_bl = np.array([x, y, 0.0])
    R_bt, t_bt = R_bl @ MOUNT.R_lt, R_bl @ MOUNT.t_lt + t_bl
    R_bc, t_bc = pan_camera_in_body(pan, MX, mz)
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


def leader_for(range_m: float, bearing: float, tilt: float, pan: float) -> tuple:
    """Leader pose whose tag centre is (range, bearing) from the camera, tag tilted by tilt."""
    ang = pan + bearing
    tag = np.array([MX, 0.0]) + range_m * np.array([math.cos(ang), math.sin(ang)])
    th = wrap_angle(ang + tilt)
    c, s = math.cos(th), math.sin(th)
    off = MOUNT.t_lt[:2]
    x, y = tag - np.array([c * off[0] - s * off[1], s * off[0] + c * off[1]])
    return (float(x), float(y), th)


def test_ambiguity_picks_solution_nearer_prediction():
    """Far and tilted: the two refined (planar) minima reproject alike; the prior decides."""
    pan = 0.0
    pose = leader_for(3.0, 0.05, math.radians(30.0), pan)
    R_ct, t_ct = tag_in_camera(pose, pan)
    rng = np.random.default_rng(3)
    uv = project_corners(R_ct, t_ct) + rng.normal(0.0, 0.05, (4, 2))
    det = TagDetection(0, uv, 0.0)
    sols = solve_tag_pnp(uv, K, None, SIZE)
    assert len(sols) == 2
    minima = [refine_planar(uv, K, None, SIZE, pan, MX, MZ, MOUNT,
                            ground_pose(*leader_in_body(s, pan, MX, MZ, MOUNT))) for s in sols]
    (q0, e0), (q1, e1) = sorted(minima, key=lambda m: m[1])
    assert abs(wrap_angle(q0[2] - q1[2])) > math.radians(20.0)
    assert e1 <= 4.0 * e0
    for q in (q0, q1):
        est = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT,
                                   prediction=q + np.array([0.02, -0.01, 0.05]))
        assert est.theta_rad == pytest.approx(q[2], abs=1e-3)
    # without a prediction: the lower refined reprojection error (here the true one)
    est = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT)
    assert est.theta_rad == pytest.approx(q0[2], abs=1e-3)
    assert est.reprojection_error_px == pytest.approx(e0, rel=1e-3)
    assert abs(wrap_angle(est.theta_rad - pose[2])) < math.radians(2.0)
    # ambiguity_ratio 1: the prediction cannot overrule the lower error
    est = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT, prediction=q1,
                               ambiguity_ratio=1.0)
    assert est.theta_rad == pytest.approx(q0[2], abs=1e-3)


def test_the_start_from_the_prediction_measures_what_the_three_starts_do():
    """Noisy corners (0.3 px) of tags at 0.8-4 m, the prediction off by the belief's
    usual error: the single start's pose is the three-start search's within the
    refinement's step tolerance, but where the two settle in different minima of an
    ambiguous pair (both within the ambiguity ratio: 1 of 200 here); a prediction in no
    basin near the tag's falls back to the search (its error is above the threshold)."""
    rng = np.random.default_rng(5)
    worst, other = 0.0, 0
    for _ in range(200):
        pan = float(rng.uniform(-0.5, 0.5))
        pose = leader_for(float(rng.uniform(0.8, 4.0)), float(rng.uniform(-0.4, 0.4)),
                          float(rng.uniform(-1.0, 1.0)), pan)
        uv = project_corners(*tag_in_camera(pose, pan)) + rng.normal(0.0, 0.3, (4, 2))
        det = TagDetection(0, uv, 0.0)
        pred = np.array(pose) + rng.normal(0.0, [0.03, 0.03, 0.05])
        one = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT, prediction=pred)
        three = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT, prediction=pred,
                                     single_start_px=0.0)
        d = one.as_array() - three.as_array()
        d[2] = wrap_angle(d[2])
        if np.max(np.abs(d)) > 1e-3:
            other += 1
            lo, hi = sorted((one.reprojection_error_px, three.reprojection_error_px))
            assert hi <= 4.0 * lo
        else:
            worst = max(worst, float(np.max(np.abs(d))))
    assert worst < 5e-4 and other <= 2
    pose, pan = leader_for(2.0, 0.1, 0.3, 0.0), 0.0
    det = TagDetection(0, project_corners(*tag_in_camera(pose, pan)), 0.0)
    away = np.array(pose) + np.array([1.5, -1.0, 2.5])
    est = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT, prediction=away)
    assert est.as_array()[:2] == pytest.approx(pose[:2], abs=1e-5)


def test_planar_jacobian_matches_finite_differences():
    model = PlanarModel.build(K, SIZE, 0.3, MX, MZ, MOUNT)
    q = np.array([[2.0, 0.4, 0.5], [1.2, -0.6, -2.8]])
    _, J, _ = model.project(q, jacobian=True)
    eps = 1e-6
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        fd = (model.project(q + d)[0] - model.project(q - d)[0]) / (2.0 * eps)
        assert np.max(np.abs(J[..., i] - fd)) < 1e-5 * max(1.0, np.max(np.abs(fd)))


def test_planar_model_matches_camera_chain():
    pose, pan = (2.3, -0.4, 0.6), -0.2
    uv = PlanarModel.build(K, SIZE, pan, MX, MZ, MOUNT).project(np.array([pose]))[0][0]
    assert uv == pytest.approx(project_corners(*tag_in_camera(pose, pan)), abs=1e-9)


def test_refine_planar_recovers_pose_from_synthetic_image():
    pose, pan = leader_for(1.6, 0.1, math.radians(30.0), 0.2), 0.2
    img, _ = render(*tag_in_camera(pose, pan))
    det = TagDetector(allowed_ids=[0]).detect(img)[0]
    init = np.array(pose) + np.array([0.05, -0.04, 0.1])
    q, rms = refine_planar(det.corners_px, K, None, SIZE, pan, MX, MZ, MOUNT, init)
    assert rms < 1.0
    assert math.hypot(q[0] - pose[0], q[1] - pose[1]) <= 0.01 * 1.6 + 0.01
    assert abs(math.degrees(wrap_angle(q[2] - pose[2]))) < 2.0
    est = estimate_leader_pose(det, K, None, SIZE, pan, MX, MZ, MOUNT)
    assert est.as_array() == pytest.approx(q, abs=1e-4)
    assert 0.0 < est.pnp_ms < math.inf  # a wall-clock figure: no bound (a loaded host)


@pytest.mark.parametrize("seed", [1, 2])
def test_planar_picks_true_branch_where_ippe_flips(seed):
    """A camera 0.28 m above the tag centre: the ground constraint rules the mirror out.

    (With the camera at the tag's height, as in the default config, the mirror pose is
    itself upright on the ground and only perspective separates it; see
    test_mirror_is_ground_feasible_at_tag_height.)
    """
    mz = 0.6
    pose, pan = (2.6, 0.4, math.radians(25.0)), 0.1
    uv = project_corners(*tag_in_camera(pose, pan, mz))
    uv = uv + np.random.default_rng(seed).normal(0.0, 0.3, (4, 2))
    ippe = ground_pose(*leader_in_body(solve_tag_pnp(uv, K, None, SIZE)[0], pan, MX, mz,
                                       MOUNT))
    assert abs(math.degrees(wrap_angle(ippe[2] - pose[2]))) > 20.0   # IPPE: the mirror
    est = estimate_leader_pose(TagDetection(0, uv, 0.0), K, None, SIZE, pan, MX, mz, MOUNT)
    assert abs(math.degrees(wrap_angle(est.theta_rad - pose[2]))) < 2.0
    assert math.hypot(est.x_m - pose[0], est.y_m - pose[1]) <= 0.01 * 2.6 + 0.01


def test_mirror_is_ground_feasible_at_tag_height():
    """Camera at the tag centre height: the mirrored yaw fits exact corners within 0.3 px
    at 3 m (the limit of any single-frame method at the renderer's ~0.33 px corner noise)."""
    pan = 0.0
    pose = leader_for(3.0, 0.1, math.radians(30.0), pan)
    uv = project_corners(*tag_in_camera(pose, pan))
    mirror = leader_for(3.0, 0.1, math.radians(-30.0), pan)
    q, rms = refine_planar(uv, K, None, SIZE, pan, MX, MZ, MOUNT, np.array(mirror))
    assert abs(wrap_angle(q[2] - pose[2])) > math.radians(40.0)
    assert 0.05 < rms < 0.3


def test_grow_corners():
    sq = np.array([[10.0, 10.0], [20.0, 10.0], [20.0, 20.0], [10.0, 20.0]])
    assert grow_corners(sq, 0.5) == pytest.approx(
        np.array([[9.5, 9.5], [20.5, 9.5], [20.5, 20.5], [9.5, 20.5]]))
    assert grow_corners(np.zeros((4, 2)), 0.5) == pytest.approx(np.zeros((4, 2)))


def test_rendered_frames_planar_pose():
    """Two TinyRenderer frames at 640x480 (near range): planar pose within the targets."""
    pytest.importorskip("pybullet")
    from vision_transport.config import CameraConfig, TagConfig
    from vision_transport.perception.pose import tag_mount_from_link_pose
    from vision_transport.sim.camera import PanCamera
    from vision_transport.sim.world import World

    tag = TagConfig()
    cam = CameraConfig(width_px=640, height_px=480, hfov_deg=70.0)
    with World(camera=cam, tag=tag, followers=1, obstacles=(), with_payload=False) as world:
        camera = PanCamera(world, "f1")
        world.set_robot_pose("f1", 0.0, 0.0, 0.0)
        world.set_robot_pose("leader", 0.0, 0.0, 0.0)
        mount = tag_mount_from_link_pose(np.eye(3), np.zeros(3),
                                         *world.link_pose("leader", "tag_back"))
        detector = TagDetector(allowed_ids=[tag.id])
        rng = np.random.default_rng(0)
        for range_m, bearing, tilt, pan in ((1.2, 0.1, 35.0, 0.3), (2.0, -0.2, -25.0, -0.4)):
            world.set_pan("f1", pan)
            ang = pan + bearing
            tag_xy = np.array([cam.mount_x_m, 0.0]) + range_m * np.array(
                [math.cos(ang), math.sin(ang)])
            th = wrap_angle(ang + math.radians(tilt))
            c, s = math.cos(th), math.sin(th)
            off = mount.t_lt[:2]
            xy = tag_xy - np.array([c * off[0] - s * off[1], s * off[0] + c * off[1]])
            world.set_robot_pose("leader", float(xy[0]), float(xy[1]), th)
            frame = camera.render(rng=rng)
            dets = detector.detect(frame.rgb)
            assert len(dets) == 1
            est = estimate_leader_pose(dets[0], camera.K, None, tag.size_m, pan, cam.mount_x_m,
                                       cam.mount_z_m, mount)
            assert est is not None
            assert math.hypot(est.x_m - xy[0], est.y_m - xy[1]) <= 0.01 * range_m + 0.01
            assert abs(math.degrees(wrap_angle(est.theta_rad - th))) < 2.0


def test_degenerate_corners_give_none():
    det = TagDetection(0, np.full((4, 2), 100.0), 0.0)
    assert estimate_leader_pose(det, K, None, SIZE, 0.0, MX, MZ, MOUNT) is None
