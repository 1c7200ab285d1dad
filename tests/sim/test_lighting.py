"""camera.light_*_spread: lighting drawn per run from the seed (sim/camera.py)."""

from __future__ import annotations

import cv2
import numpy as np
import pybullet as p

from vision_transport.config import CameraConfig, TagConfig, load_scenario
from vision_transport.perception.camera_model import gl_view_matrix
from vision_transport.sim.camera import (
    LIGHT_AMBIENT,
    LIGHT_DIFFUSE,
    LIGHT_SPECULAR,
    Lighting,
    PanCamera,
    draw_lighting,
    lighting_varies,
)
from vision_transport.sim.simulation import Simulation
from vision_transport.sim.world import World

CFG = CameraConfig(width_px=320, height_px=240, pixel_noise_std=0.0)


def _shot(lighting):
    with World(camera=CFG, tag=TagConfig(id=7), followers=1) as w:
        w.set_robot_pose("leader", 2.0, 0.0, 0.0)
        w.set_robot_pose("f1", 0.0, 0.0, 0.0)
        return PanCamera(w, 1, lighting=lighting).render().rgb


def _historical_shot():
    """The image as the renderer drew it before lighting could vary: getCameraImage
    called directly with the fixed LIGHT_* terms and the light above/behind the camera,
    the ground drawn as a mesh."""
    with World(camera=CFG, tag=TagConfig(id=7), followers=1) as w:
        w.set_ground_mesh(True)
        w.set_robot_pose("leader", 2.0, 0.0, 0.0)
        w.set_robot_pose("f1", 0.0, 0.0, 0.0)
        cam = PanCamera(w, 1)
        R_wc, t_wc = cam.pose_world()
        out = p.getCameraImage(
            CFG.width_px, CFG.height_px, viewMatrix=gl_view_matrix(R_wc, t_wc),
            projectionMatrix=cam.model.projection_matrix(), renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK, shadow=0,
            lightDirection=(-R_wc[:, 2] + np.array([0.0, 0.0, 1.0])).tolist(),
            lightAmbientCoeff=LIGHT_AMBIENT, lightDiffuseCoeff=LIGHT_DIFFUSE,
            lightSpecularCoeff=LIGHT_SPECULAR, physicsClientId=w.client)
        rgba = np.asarray(out[2], dtype=np.uint8).reshape(CFG.height_px, CFG.width_px, 4)
        return np.ascontiguousarray(rgba[:, :, :3])


def test_the_default_light_is_the_historical_one_and_a_dimmer_one_darkens():
    base = _shot(None)
    assert base.tobytes() == _historical_shot().tobytes()
    assert base.tobytes() == _shot(Lighting()).tobytes()
    dim = _shot(Lighting(ambient=0.3, diffuse=0.2))
    turned = _shot(Lighting(azimuth_rad=0.8, elevation_rad=-0.3))
    ground = slice(2 * CFG.height_px // 3, None)  # the sky is unlit white
    assert dim[ground].mean() < 0.8 * base[ground].mean()
    assert turned.tobytes() != base.tobytes()
    # the tag is still found in both
    det = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11))
    for rgb in (dim, turned):
        _, ids, _ = det.detectMarkers(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
        assert ids is not None and 7 in ids.ravel()


def test_draws_stay_in_their_ranges_and_follow_the_seed():
    cfg = CameraConfig(light_ambient_spread=0.3, light_diffuse_spread=0.2,
                       light_direction_spread_rad=0.5)
    assert lighting_varies(cfg) and not lighting_varies(CameraConfig())
    draws = [draw_lighting(cfg, np.random.default_rng(s)) for s in range(200)]
    amb = np.array([d.ambient for d in draws])
    assert np.all(np.abs(amb - LIGHT_AMBIENT) <= 0.3 + 1e-12) and amb.std() > 0.1
    assert all(abs(d.azimuth_rad) <= 0.5 and abs(d.elevation_rad) <= 0.5 for d in draws)
    assert draw_lighting(cfg, np.random.default_rng(3)) == draw_lighting(
        cfg, np.random.default_rng(3))


def test_a_simulation_draws_its_lighting_from_the_seed_and_no_other_stream_moves():
    over = ["camera.width_px=160", "camera.height_px=120", "scenario.duration_s=0.2"]
    lit = over + ["camera.light_ambient_spread=0.3", "camera.light_direction_spread_rad=0.4"]

    def first_frame(extra, seed):
        sc = load_scenario("paper-experiment", [*extra, f"scenario.seed={seed}"])
        with Simulation(sc) as sim:
            rec = sim.step()
            return sim.lighting, rec.sensors.scans[0].ranges.copy()

    none, scan0 = first_frame(over, 1)
    a, scan_a = first_frame(lit, 1)
    b, _ = first_frame(lit, 1)
    c, _ = first_frame(lit, 2)
    assert none is None and a == b and a != c
    np.testing.assert_array_equal(scan0, scan_a)  # the lidar's stream did not move
