"""Camera model: K, OpenGL projection, view matrix, pan extrinsics, YAML (no pybullet)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from vision_transport.perception import camera_model as cm


def test_k_from_fov():
    K = cm.intrinsics_from_fov(640, 480, 90.0)
    assert K[0, 0] == pytest.approx(320.0)
    assert K[1, 1] == pytest.approx(320.0)
    assert (K[0, 2], K[1, 2]) == (319.5, 239.5)
    assert cm.vfov_deg(640, 480, 90.0) == pytest.approx(
        math.degrees(2 * math.atan(0.75)))


@pytest.mark.parametrize("size", [(640, 480), (320, 240), (161, 121)])
def test_k_projection_round_trip(size):
    w, h = size
    K = cm.intrinsics_from_fov(w, h, 70.0)
    K[0, 2] += 3.25  # an off-centre principal point must survive too
    K[1, 1] *= 1.01
    proj = cm.gl_projection_from_k(K, w, h, 0.05, 30.0)
    assert len(proj) == 16
    np.testing.assert_allclose(cm.k_from_gl_projection(proj, w, h), K, atol=1e-9)


def test_gl_projection_matches_pinhole():
    """Eye-space points through the GL matrix land at K's pixel plus the renderer offset."""
    w, h = 320, 240
    K = cm.intrinsics_from_fov(w, h, 60.0)
    P = np.asarray(cm.gl_projection_from_k(K, w, h, 0.1, 10.0)).reshape(4, 4, order="F")
    rng = np.random.default_rng(0)
    pts_cv = np.column_stack((rng.uniform(-1, 1, 20), rng.uniform(-1, 1, 20),
                              rng.uniform(1, 5, 20)))
    gl = np.column_stack((pts_cv[:, 0], -pts_cv[:, 1], -pts_cv[:, 2], np.ones(20)))
    clip = gl @ P.T
    ndc = clip[:, :3] / clip[:, 3:]
    # ideal GL convention: NDC [-1, 1] covers pixel edges [-0.5, W - 0.5]
    u = (ndc[:, 0] + 1) * w / 2 - 0.5 + cm.TINY_RENDERER_OFFSET_PX[0]
    v = (1 - ndc[:, 1]) * h / 2 - 0.5 + cm.TINY_RENDERER_OFFSET_PX[1]
    expected = cm.project(K, np.eye(3), np.zeros(3), pts_cv)
    np.testing.assert_allclose(np.column_stack((u, v)), expected, atol=1e-9)
    assert np.all((ndc[:, 2] > -1) & (ndc[:, 2] < 1))


def test_view_matrix_is_inverse_pose():
    R_wc, t_wc = cm.pan_camera_in_world(1.0, 2.0, 0.3, -0.4, 0.05, 0.32)
    V = np.asarray(cm.gl_view_matrix(R_wc, t_wc)).reshape(4, 4, order="F")
    # the optical centre maps to the eye origin; a point ahead maps to -z (GL looks down -z)
    np.testing.assert_allclose(V @ np.append(t_wc, 1.0), [0, 0, 0, 1], atol=1e-12)
    ahead = t_wc + 2.0 * R_wc[:, 2]
    np.testing.assert_allclose(V @ np.append(ahead, 1.0), [0, 0, -2, 1], atol=1e-12)
    down = t_wc + R_wc[:, 1]  # optical +y is down, GL +y is up
    np.testing.assert_allclose(V @ np.append(down, 1.0), [0, -1, 0, 1], atol=1e-12)


def test_pan_extrinsics_composition():
    x, y, theta, psi, mx, mz = 1.5, -0.7, 0.8, 0.6, 0.05, 0.32
    R_wc, t_wc = cm.pan_camera_in_world(x, y, theta, psi, mx, mz)
    R_bc, t_bc = cm.pan_camera_in_body(psi, mx, mz)
    np.testing.assert_allclose(R_wc, cm.rot_z(theta) @ R_bc, atol=1e-12)
    np.testing.assert_allclose(t_wc, cm.rot_z(theta) @ t_bc + [x, y, 0.0], atol=1e-12)
    np.testing.assert_allclose(t_wc, [x + mx * math.cos(theta), y + mx * math.sin(theta), mz])
    # optical axis horizontal at yaw theta + psi; image x points right (yaw - 90 deg); y down
    yaw = theta + psi
    np.testing.assert_allclose(R_wc[:, 2], [math.cos(yaw), math.sin(yaw), 0], atol=1e-12)
    np.testing.assert_allclose(R_wc[:, 0], [math.sin(yaw), -math.cos(yaw), 0], atol=1e-12)
    np.testing.assert_allclose(R_wc[:, 1], [0, 0, -1], atol=1e-12)
    assert np.linalg.det(R_wc) == pytest.approx(1.0)
    # positive pan turns the camera left: a point to the robot's left becomes centred
    R_cw, t_cw = cm.invert_pose(R_wc, t_wc)
    K = cm.intrinsics_from_fov(640, 480, 70.0)
    target = t_wc + 3.0 * R_wc[:, 2]
    np.testing.assert_allclose(cm.project(K, R_cw, t_cw, target), K[:2, 2], atol=1e-9)


def test_project_matches_cv2_and_rejects_behind():
    K = cm.intrinsics_from_fov(640, 480, 70.0)
    R_wc, t_wc = cm.pan_camera_in_world(0.0, 0.0, 0.2, 0.1, 0.05, 0.32)
    R_cw, t_cw = cm.invert_pose(R_wc, t_wc)
    pts = np.array([[3.0, 0.5, 0.4], [2.0, -0.3, 0.1], [5.0, 1.0, 1.0]])
    ref, _ = cv2.projectPoints(pts, cv2.Rodrigues(R_cw)[0], t_cw, K, np.zeros(5))
    np.testing.assert_allclose(cm.project(K, R_cw, t_cw, pts), ref.reshape(-1, 2), atol=1e-9)
    behind = cm.project(K, R_cw, t_cw, np.array([-3.0, 0.0, 0.3]))
    assert np.all(np.isnan(behind))


def test_camera_model_dataclass():
    from vision_transport.config import CameraConfig

    model = cm.CameraModel.from_config(CameraConfig(width_px=320, height_px=240))
    np.testing.assert_allclose(model.K, cm.intrinsics_from_fov(320, 240, 70.0))
    with pytest.raises(AttributeError):
        model.width_px = 10  # frozen
    np.testing.assert_allclose(
        cm.k_from_gl_projection(model.projection_matrix(), 320, 240), model.K)


def test_camera_yaml_round_trip(tmp_path):
    K = cm.intrinsics_from_fov(640, 480, 70.0)
    dist = np.array([0.01, -0.002, 0.0, 0.0, 0.0])
    path = cm.write_camera_yaml(tmp_path / "sub" / "camera.yaml", K, dist, 640, 480, 0.16,
                                reprojection_rms=0.2)
    assert path.exists() and not path.with_suffix(".tmp.yaml").exists()
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    np.testing.assert_allclose(fs.getNode("camera_matrix").mat(), K)
    fs.release()
    back = cm.read_camera_yaml(path)
    np.testing.assert_allclose(back.K, K)
    np.testing.assert_allclose(back.dist, dist)
    assert (back.width, back.height, back.tag_size_m, back.reprojection_rms) == (
        640, 480, 0.16, 0.2)
