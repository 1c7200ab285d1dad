"""PyBullet world and pan-camera renderer: geometry agrees with camera_model, pixel-exact."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pybullet as p
import pytest

from vision_transport.config import CameraConfig, ObstacleConfig, TagConfig
from vision_transport.errors import ConfigError
from vision_transport.perception import camera_model as cm
from vision_transport.records import Frame
from vision_transport.sim.camera import PanCamera
from vision_transport.sim.world import World

SMALL = CameraConfig(width_px=160, height_px=120, pixel_noise_std=0.0)


def _red_square(world: World, centre, half_m: float) -> int:
    """A thin red box facing -x (towards a camera looking along +x)."""
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.002, half_m, half_m],
                              rgbaColor=[1, 0, 0, 1], physicsClientId=world.client)
    return p.createMultiBody(0, -1, vis, basePosition=list(centre),
                             physicsClientId=world.client)


def test_world_closes_client():
    world = World(camera=SMALL, followers=2)
    with world as w:
        cid = w.client
        assert p.isConnected(physicsClientId=cid)
        assert w.robot_names == ("leader", "f1", "f2")
    assert not p.isConnected(physicsClientId=cid)
    assert not world.is_open
    world.close()  # idempotent


def test_principal_point_where_renderer_draws():
    """Centroids of fronto-parallel squares (affine image: centroid = projected centre)."""
    errors = []
    for w_px, h_px in ((160, 120), (161, 121)):
        cam_cfg = CameraConfig(width_px=w_px, height_px=h_px, pixel_noise_std=0.0)
        with World(camera=cam_cfg, followers=1, with_payload=False, with_ground=False) as w:
            w.set_robot_pose("leader", 50.0, 50.0, 0.0)
            w.set_robot_pose("f1", 0.0, 0.0, 0.0)
            cam = PanCamera(w, "f1")
            R_cw, t_cw = cam.extrinsics()
            for centre in ((2.0, 0.0, 0.32), (2.0, 0.5, 0.6), (2.5, -0.7, 0.0)):
                body = _red_square(w, centre, 0.15)
                rgb = cam.render().rgb
                p.removeBody(body, physicsClientId=w.client)
                mask = (rgb[:, :, 0] > 128) & (rgb[:, :, 1] < 80)
                vv, uu = np.nonzero(mask)
                face = np.array(centre) - [0.002, 0.0, 0.0]
                errors.append([uu.mean(), vv.mean()] - cam.model.project(R_cw, t_cw, face))
    errors = np.array(errors)
    assert np.abs(errors).max() < 0.5, errors
    # the other candidate convention (a half pixel off) would show a mean bias of 0.5
    assert np.abs(errors.mean(axis=0)).max() < 0.25, errors


def test_frame_type_shape_orientation():
    with World(camera=SMALL, followers=1, with_ground=False) as w:
        w.set_robot_pose("leader", 50.0, 50.0, 0.0)
        w.set_robot_pose("f1", 0.0, 0.0, 0.0)
        _red_square(w, (2.0, 0.6, 0.9), 0.1)  # above the axis and to the left
        frame = PanCamera(w, "f1").render(t_s=1.5)
    assert isinstance(frame, Frame)
    assert frame.rgb.shape == (120, 160, 3) and frame.rgb.dtype == np.uint8
    assert (frame.follower, frame.index, frame.t_s) == (1, 0, 1.5)
    assert frame.render_ms > 0.0
    vv, uu = np.nonzero((frame.rgb[:, :, 0] > 128) & (frame.rgb[:, :, 1] < 80))
    assert vv.size > 0
    assert vv.max() < 60 and uu.max() < 80  # row 0 is the top, column 0 the left


def test_pan_moves_camera_like_camera_model():
    cam_cfg = CameraConfig(width_px=160, height_px=120, mount_x_m=0.07, mount_z_m=0.4)
    with World(camera=cam_cfg, tag=TagConfig(center_z_m=0.4), followers=1) as w:
        w.set_robot_pose("f1", 1.0, -2.0, 0.7)
        w.set_pan("f1", -0.9)
        assert w.pan("f1") == pytest.approx(-0.9)
        R_wl, t_wl = w.link_pose("f1", "camera_link")
        R_wc, t_wc = PanCamera(w, "f1").pose_world()
    np.testing.assert_allclose(t_wl, t_wc, atol=1e-6)
    np.testing.assert_allclose(R_wl @ cm.R_LINK_OPTICAL, R_wc, atol=1e-6)
    expected = cm.pan_camera_in_world(1.0, -2.0, 0.7, -0.9, 0.07, 0.4)
    np.testing.assert_allclose(R_wc, expected[0], atol=1e-6)


def test_tag_decodes_at_projected_corners():
    cam_cfg = CameraConfig(width_px=320, height_px=240, pixel_noise_std=0.0)
    with World(camera=cam_cfg, tag=TagConfig(id=7), followers=1) as w:
        w.set_robot_pose("leader", 2.0, 0.3, 0.25)
        w.set_robot_pose("f1", 0.0, 0.0, 0.0)
        w.set_pan("f1", 0.15)
        cam = PanCamera(w, "f1")
        rgb = cam.render().rgb
        R_wt, t_wt = w.link_pose("leader", "tag_back")
        R_cw, t_cw = cam.extrinsics()
    s = TagConfig().size_m / 2
    # printed top-left, top-right, bottom-right, bottom-left in the panel link frame
    local = np.array([[0, -s, s], [0, s, s], [0, s, -s], [0, -s, -s]], dtype=float)
    expected = cam.model.project(R_cw, t_cw, local @ R_wt.T + t_wt)
    det = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11))
    corners, ids, _ = det.detectMarkers(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
    assert ids is not None and ids.ravel().tolist() == [7]
    np.testing.assert_allclose(corners[0][0], expected, atol=1.5)


def test_same_seed_same_bytes():
    cfg = CameraConfig(width_px=96, height_px=72, pixel_noise_std=2.0)

    def shot(seed):
        with World(camera=cfg, followers=1) as w:
            w.set_robot_pose("leader", 1.5, 0.0, 0.0)
            w.set_robot_pose("f1", 0.0, 0.0, 0.0)
            return PanCamera(w, 1).render(rng=np.random.default_rng(seed)).rgb

    a, b, c = shot(3), shot(3), shot(4)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


def test_obstacles_hit_by_rays_and_payload_placed():
    obstacles = (ObstacleConfig(shape="cylinder", x_m=3.0, y_m=0.0, radius_m=0.5),
                 ObstacleConfig(shape="box", x_m=0.0, y_m=3.0, size_x_m=1.0, size_y_m=2.0,
                                yaw_rad=math.pi / 2))
    with World(camera=SMALL, followers=1, obstacles=obstacles) as w:
        assert len(w.obstacle_body_ids) == 2
        hits = p.rayTestBatch([[0, 0, 0.25]] * 2, [[6, 0, 0.25], [0, 6, 0.25]],
                              physicsClientId=w.client)
        assert [h[0] for h in hits] == list(w.obstacle_body_ids)
        assert hits[0][2] * 6 == pytest.approx(2.5, abs=1e-3)
        # yawed 90 deg: the 1 m x extent lies along world y (unyawed it would be 2.0)
        assert hits[1][2] * 6 == pytest.approx(2.5, abs=1e-3)
        w.set_payload_pose(1.0, 2.0, 0.6)
        pos, _ = p.getBasePositionAndOrientation(w.payload_body_id, physicsClientId=w.client)
        assert pos == pytest.approx((1.0, 2.0, 0.6))


def test_calibration_recovers_k(tmp_path):
    from vision_transport.sim.calibrate import run_calibration

    cfg = CameraConfig(width_px=320, height_px=240)
    result = run_calibration(tmp_path, cfg, n_poses=30, seed=0)
    assert abs(result.fx_rel_error) < 0.005 and abs(result.fy_rel_error) < 0.005
    assert abs(result.cx_error_px) < 1.0 and abs(result.cy_error_px) < 1.0
    assert result.rms_px < 0.5
    back = cm.read_camera_yaml(result.path)
    np.testing.assert_allclose(back.K, result.K)
    assert (back.width, back.height) == (320, 240)
    assert any("RMS" in line for line in result.summary_lines())


def test_calibration_needs_15_poses(tmp_path):
    from vision_transport.sim.calibrate import run_calibration

    with pytest.raises(ConfigError) as info:
        run_calibration(tmp_path, CameraConfig(), n_poses=14, seed=0)
    assert info.value.source == "--poses"
