"""The camera's lens (camera.distortion, camera.calibration) and motion blur
(camera.exposure_ms): rendered through, detected through, fitted, and each a no-op at its
default."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vision_transport.config import CameraConfig, TagConfig, load_scenario
from vision_transport.errors import ConfigError
from vision_transport.perception.camera_model import (
    intrinsics_from_fov,
    project,
    rot_z,
    write_camera_yaml,
)
from vision_transport.perception.pose import estimate_leader_pose, tag_mount_from_link_pose
from vision_transport.perception.tags import TagDetector
from vision_transport.perception.visibility import tag_corners_px
from vision_transport.sim.calibrate import run_calibration
from vision_transport.sim.camera import PanCamera
from vision_transport.sim.simulation import Simulation
from vision_transport.sim.world import World

WEBCAM_DIST = (-0.25, 0.08, 0.0, 0.0, 0.0)
TAG = TagConfig()


def _scene(camera: CameraConfig):
    world = World(camera=camera, tag=TAG, followers=1)
    world.open()
    world.set_robot_pose("leader", 0.0, 0.0, 0.0)
    mount = tag_mount_from_link_pose(rot_z(0.0), np.zeros(3),
                                     *world.link_pose("leader", "tag_back"))
    world.set_robot_pose("f1", -1.6, 0.0, 0.0)
    return world, mount


@pytest.mark.parametrize("pan", [0.0, 0.45])
def test_a_tag_seen_through_the_webcam_lens_is_where_the_lens_model_puts_it(pan):
    """Rendered through k1 = -0.25, k2 = 0.08 (at pan 0.45 rad the tag is near the image
    edge, where the lens moves it by tens of pixels): the detected corners agree with the
    distorted projection to 1.5 px, and PnP with the distortion recovers the
    leader's pose (at the edge, PnP that ignores the lens does worse)."""
    cam_cfg = CameraConfig(width_px=640, height_px=480, pixel_noise_std=0.0,
                           distortion=WEBCAM_DIST)
    world, mount = _scene(cam_cfg)
    try:
        world.set_pan("f1", pan)
        cam = PanCamera(world, 1)
        det = TagDetector(allowed_ids=[TAG.id]).detect(cam.render().rgb)
        assert det, "the tag is detected through the lens"
        rel = np.array([1.6, 0.0, 0.0])
        args = (pan, cam_cfg.mount_x_m, cam_cfg.mount_z_m, rel, mount, TAG.size_m)
        lens = tag_corners_px(cam.K, *args, cam.model.dist)
        pinhole = tag_corners_px(cam.K, *args)
        shift = np.max(np.linalg.norm(lens - pinhole, axis=1))
        err = max(np.min(np.linalg.norm(det[0].corners_px - c, axis=1)) for c in lens)
        # (0.4-0.5 px on a pinhole image; the lens bends the tag's edges, and the
        # detector fits straight lines to them)
        assert err < 1.5 and (shift > 10.0 if pan else True)

        def off(dist):
            pose = estimate_leader_pose(det[0], cam.K, dist, TAG.size_m, pan,
                                        cam_cfg.mount_x_m, cam_cfg.mount_z_m, mount)
            return math.hypot(pose.x_m - rel[0], pose.y_m - rel[1])

        assert off(cam.model.dist) < 0.02
        if pan:
            assert off(None) > 2.0 * off(cam.model.dist)
    finally:
        world.close()


def test_the_lens_bends_straight_lines_and_is_off_by_default():
    K = intrinsics_from_fov(640, 480, 70.0)
    pts = np.array([[x, -0.6, 2.0] for x in np.linspace(-1.2, 1.2, 9)])
    straight = project(K, np.eye(3), np.zeros(3), pts)
    bent = project(K, np.eye(3), np.zeros(3), pts, WEBCAM_DIST)
    assert np.ptp(straight[:, 1]) < 1e-9                 # a row of points stays a row
    assert np.ptp(bent[:, 1]) > 5.0                      # barrel: the row bows
    np.testing.assert_allclose(project(K, np.eye(3), np.zeros(3), pts, np.zeros(5)),
                               straight)
    assert CameraConfig().distortion == (0.0,) * 5


def test_calibrate_recovers_the_webcam_k1_within_5_percent(tmp_path):
    cam = CameraConfig(width_px=640, height_px=480, distortion=WEBCAM_DIST)
    result = run_calibration(tmp_path, cam, n_poses=20, seed=0)
    assert abs(result.k1_rel_error) < 0.05
    assert abs(result.dist[1] - WEBCAM_DIST[1]) < 0.03
    assert abs(result.fx_rel_error) < 0.005
    assert result.path.is_file()


def test_the_followers_use_the_calibration_file_when_the_scenario_names_one(tmp_path):
    K = intrinsics_from_fov(160, 120, 70.0)
    K[0, 0] *= 1.01
    path = write_camera_yaml(tmp_path / "cam.yaml", K, np.array([-0.2, 0.05, 0, 0, 0]),
                             160, 120, 0.2)
    base = ["camera.width_px=160", "camera.height_px=120", "scenario.duration_s=0.2"]
    with Simulation(load_scenario("paper-experiment",
                                  base + [f'camera.calibration="{path}"'])) as sim:
        np.testing.assert_allclose(sim.K, K)
        assert sim.dist[0] == pytest.approx(-0.2)
    with Simulation(load_scenario("paper-experiment", base)) as sim:
        np.testing.assert_allclose(sim.K, intrinsics_from_fov(160, 120, 70.0))
        assert not np.any(sim.dist)
    wrong = write_camera_yaml(tmp_path / "wrong.yaml", K, np.zeros(5), 320, 240, 0.2)
    for bad in (wrong, Path(tmp_path / "missing.yaml")):
        with pytest.raises(ConfigError, match="camera.calibration"):
            Simulation(load_scenario("paper-experiment",
                                     base + [f'camera.calibration="{bad}"']))


def test_motion_blur_averages_renders_across_the_exposure_and_smears_a_fast_pan():
    """A pan of 3 rad/s over a 40 ms exposure sweeps the tag ~50 px: the averaged image
    is smeared (no sharp edge left) and the tag is lost; the same exposure standing
    still is the sharp image; the scene is left at the exposure's end."""
    cam_cfg = CameraConfig(width_px=320, height_px=240, pixel_noise_std=0.0,
                           exposure_ms=40.0, blur_samples=8)
    world, _ = _scene(cam_cfg)
    try:
        cam = PanCamera(world, 1)
        detector = TagDetector(allowed_ids=[TAG.id])
        sharp = cam.render().rgb
        still = cam.render(motion=lambda tau: world.set_pan("f1", 0.0)).rgb
        np.testing.assert_array_equal(still, sharp)
        placed = []

        def pan_sweep(tau):
            placed.append(tau)
            world.set_pan("f1", 3.0 * tau)

        blurred = cam.render(motion=pan_sweep).rgb
        assert len(placed) == 9 and placed[0] == pytest.approx(-0.04) and placed[-1] == 0.0
        assert world.pan("f1") == 0.0
        assert detector.detect(sharp) and not detector.detect(blurred)
        grad = lambda im: np.abs(np.diff(im.astype(float).mean(axis=2), axis=1)).max()  # noqa: E731
        assert grad(blurred) < 0.5 * grad(sharp)
    finally:
        world.close()


def test_blur_in_a_closed_loop_is_seeded_and_off_by_default():
    """With camera.exposure_ms the frames of a moving formation differ from the sharp
    ones and the tag views carry the corners' travel; same seed, same frames; without it
    every frame is the instantaneous one."""
    base = ["camera.width_px=160", "camera.height_px=120", "scenario.duration_s=1.5",
            "camera.render_mode=\"full\""]

    def frames(extra):
        out, blur = [], []
        with Simulation(load_scenario("paper-experiment", base + extra)) as sim:
            while not sim.done:
                rec = sim.step()
                for fs in rec.followers:
                    if fs.frame is not None:
                        out.append(fs.frame.rgb.copy())
                blur += [v.blur_px for views in rec.tag_views for v in views]
        return out, blur

    sharp, blur0 = frames([])
    blurred, _ = frames(["camera.exposure_ms=30", "camera.blur_samples=4"])
    again, _ = frames(["camera.exposure_ms=30", "camera.blur_samples=4"])
    assert all(np.array_equal(a, b) for a, b in zip(blurred, again, strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(sharp, blurred, strict=True))
    assert all(b == 0.0 for b in blur0)


def test_tag_views_carry_how_far_the_corners_travelled_over_the_exposure():
    """TagViewer's blur_px: the leader 2 m ahead moving 5 cm sideways over the exposure
    moves the tag's corners by ~fx * 0.05 / 2 px; without an exposure path, 0."""
    import dataclasses as dc

    from vision_transport.perception.camera_model import intrinsics_from_fov
    from vision_transport.perception.pose import R_LEADER_TAG, TagMount
    from vision_transport.perception.visibility import tag_view
    from vision_transport.sim.exposure import ExposureSample
    from vision_transport.sim.tag_views import TagViewer

    cam = CameraConfig(width_px=640, height_px=480)
    K = intrinsics_from_fov(640, 480, 70.0)
    mount = TagMount(R_LEADER_TAG.copy(), np.array([-0.27, 0.0, 0.4]))
    viewer = TagViewer(None, cam, 0.2, K, np.zeros(5), {0: mount}, (0, 1))
    end = np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    start = end.copy()
    start[0, 1] = -0.05
    rel = np.array([2.0, 0.0, 0.0])
    view = tag_view(K, 640, 480, 0.0, cam.mount_x_m, cam.mount_z_m, rel, mount, 0.2, 0)
    path = (ExposureSample(-0.01, start, np.zeros(1)), ExposureSample(0.0, end, np.zeros(1)))
    blurred = viewer._with_blur(0, 0.0, rel, view, path)
    expected = K[0, 0] * 0.05 / (2.0 - 0.27 - cam.mount_x_m)
    assert blurred.blur_px == pytest.approx(expected, rel=0.1)
    assert viewer._with_blur(0, 0.0, rel, view, None) == view
    assert dc.replace(blurred, blur_px=0.0) == view
