"""Windowed rendering: a window equals the crop of the full frame; detections and poses agree."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.config import CameraConfig, TagConfig
from vision_transport.errors import VisionTransportError
from vision_transport.perception.camera_model import rot_z
from vision_transport.perception.pose import estimate_leader_pose, tag_mount_from_link_pose
from vision_transport.perception.tags import TagDetector
from vision_transport.perception.window import (
    belief_margin_px,
    panel_reach_m,
    panels_from_mounts,
    predict_window,
)
from vision_transport.sim.assets import panel_side_m
from vision_transport.sim.camera import PanCamera, add_pixel_noise
from vision_transport.sim.world import World

CAM = CameraConfig(width_px=320, height_px=240, pixel_noise_std=0.0)
TAG = TagConfig()
SIDE_IDS = (1, 2)
PAD = 16


def _mounts(world: World) -> dict:
    """Tag mounts read off the built leader, as the runner does."""
    world.set_robot_pose("leader", 0.0, 0.0, 0.0)
    links = {TAG.id: "tag_back", SIDE_IDS[0]: "tag_left", SIDE_IDS[1]: "tag_right"}
    return {i: tag_mount_from_link_pose(rot_z(0.0), np.zeros(3),
                                        *world.link_pose("leader", link))
            for i, link in links.items()}


def _relative(follower, leader) -> np.ndarray:
    """Leader (x, y, theta) in the follower body frame."""
    d = rot_z(-follower[2])[:2, :2] @ (np.asarray(leader[:2]) - np.asarray(follower[:2]))
    return np.array([d[0], d[1], leader[2] - follower[2]])


def _poses(n: int, seed: int, r_min: float = 1.1, r_max: float = 2.2):
    """Leader r_min-r_max m ahead of a follower at the origin, a little off-axis and yawed."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        r, b = rng.uniform(r_min, r_max), rng.uniform(-0.3, 0.3)
        leader = (r * math.cos(b), r * math.sin(b), rng.uniform(-0.6, 0.6))
        yield leader, rng.uniform(-0.15, 0.15)


@pytest.fixture(scope="module")
def scene():
    with World(camera=CAM, tag=TAG, followers=1, side_tag_ids=SIDE_IDS) as w:
        w.set_robot_pose("f1", 0.0, 0.0, 0.0)
        mounts = _mounts(w)
        panels = panels_from_mounts(mounts.values(), panel_side_m(TAG.size_m))
        yield w, PanCamera(w, 1), mounts, panels


def _window(cam: PanCamera, rel: np.ndarray, panels, clip: bool = True
            ) -> tuple[int, int, int, int] | None:
    """The predicted window; clipped to the image (below ~1.5 m the grown box of the
    panel leaves the bottom of the image: the camera is 0.28 m above the tag)."""
    c = cam.config
    return predict_window(cam.K, c.width_px, c.height_px, cam.world.pan("f1"), c.mount_x_m,
                          c.mount_z_m, rel, panels, clip=clip)


def _differing_pixels(win: np.ndarray, full: np.ndarray, window) -> int:
    x0, y0, ww, hh = window
    return int(np.any(win != full[y0:y0 + hh, x0:x0 + ww], axis=2).sum())


def test_window_equals_crop_of_full_frame(scene):
    w, cam, _mounts_, panels = scene
    rng = np.random.default_rng(1)
    n_px = n_diff = n_windows = 0
    for leader, pan in _poses(10, seed=0):
        w.set_robot_pose("leader", *leader)
        w.set_pan("f1", pan)
        full, _ = cam.render_rgb()
        predicted = _window(cam, _relative((0, 0, 0), leader), panels)
        assert predicted is not None
        ww, hh = int(rng.integers(16, 200)), int(rng.integers(16, 160))
        arbitrary = (int(rng.integers(0, 320 - ww + 1)), int(rng.integers(0, 240 - hh + 1)),
                     ww, hh)
        for window in (predicted, arbitrary):
            win, ms = cam.render_window(window)
            assert win.shape == (window[3], window[2], 3) and win.dtype == np.uint8
            assert ms > 0.0
            d = _differing_pixels(win, full, window)
            assert d <= 2, (window, d)
            n_px += window[2] * window[3]
            n_diff += d
            n_windows += 1
    # Measured (predicted windows, 1.0-2.6 m): 320x240 0 of 2.9e6 pixels in 200 windows
    # differ; 640x480 2 of 8.9e6 (2 windows, one pixel each: a pixel centre on a
    # triangle edge, whose coverage TinyRenderer's float32 rasteriser decides either way
    # at the two screen offsets; the grey level then differs by up to the edge contrast).
    assert n_windows == 20
    assert n_diff <= 1e-4 * n_px, (n_diff, n_px)


def test_window_must_lie_in_image(scene):
    _w, cam, _m, _p = scene
    for bad in ((-1, 0, 10, 10), (0, 0, 321, 10), (300, 200, 30, 10), (0, 0, 0, 5),
                (1.5, 0, 10, 10)):
        with pytest.raises(VisionTransportError):
            cam.render_window(bad)


def test_detections_and_poses_from_padded_window_equal_full_frame(scene):
    """A window padded by PAD finds what the full frame padded by PAD finds, at the same
    corners (windows clipped at the image edge replicate the same edge row), and at least
    every tag of the unpadded full frame (measured on 300 poses at 320x240 and 640x480:
    the padded window also finds 0.5-2 % more tags than the unpadded full frame)."""
    w, cam, mounts, panels = scene
    det = TagDetector(TAG.family, allowed_ids=list(mounts))
    c = cam.config
    n_tags = 0
    for leader, pan in _poses(12, seed=2):
        w.set_robot_pose("leader", *leader)
        w.set_pan("f1", pan)
        rel = _relative((0, 0, 0), leader)
        window = _window(cam, rel, panels)
        assert window is not None
        full_rgb, _ = cam.render_rgb()
        full = det.detect(full_rgb, pad_px=PAD)
        bare = {d.tag_id: d.corners_px for d in det.detect(full_rgb)}
        win_rgb, _ = cam.render_window(window)
        padded = det.detect(win_rgb, offset_px=window[:2], pad_px=PAD)
        assert [d.tag_id for d in padded] == [d.tag_id for d in full]
        assert set(bare) <= {d.tag_id for d in padded}
        assert full, "every pose of this set shows the back tag"
        for a, b in zip(full, padded, strict=True):
            np.testing.assert_allclose(b.corners_px, a.corners_px, rtol=0, atol=1e-6)
            if a.tag_id in bare:
                np.testing.assert_allclose(b.corners_px, bare[a.tag_id], rtol=0, atol=1e-6)
            args = (cam.K, np.zeros(5), TAG.size_m, pan, c.mount_x_m, c.mount_z_m,
                    mounts[a.tag_id])
            pa = estimate_leader_pose(a, *args, prediction=rel)
            pb = estimate_leader_pose(b, *args, prediction=rel)
            assert pa is not None and pb is not None
            np.testing.assert_allclose(pb.as_array(), pa.as_array(), rtol=0, atol=1e-9)
            n_tags += 1
    assert n_tags >= 12


def _true_panel_pixels(w: World, cam: PanCamera, links=("tag_back",)) -> np.ndarray:
    h = panel_side_m(TAG.size_m) / 2.0
    local = np.array([[0.0, -h, h], [0.0, h, h], [0.0, h, -h], [0.0, -h, -h]])
    R_cw, t_cw = cam.extrinsics()
    out = []
    for link in links:
        R_wk, t_wk = w.link_pose("leader", link)
        out.append(cam.model.project(R_cw, t_cw, local @ R_wk.T + t_wk))
    return np.vstack(out)


@pytest.mark.parametrize("perturb", [False, True])
def test_predicted_window_contains_true_panel(scene, perturb):
    w, cam, _mounts_, panels = scene
    rng = np.random.default_rng(3)
    for leader, pan in _poses(15, seed=4, r_min=1.6, r_max=2.5):
        w.set_robot_pose("leader", *leader)
        w.set_pan("f1", pan)
        rel = _relative((0, 0, 0), leader)
        if perturb:  # a typical prediction error: 5 cm in a random direction, 3 deg
            a = rng.uniform(-math.pi, math.pi)
            rel = rel + [0.05 * math.cos(a), 0.05 * math.sin(a),
                         math.radians(3.0) * rng.choice([-1.0, 1.0])]
        x0, y0, ww, hh = _window(cam, rel, panels, clip=False)
        uv = _true_panel_pixels(w, cam)
        # every true corner's pixel is inside, with at least the aruco padding to spare
        assert np.all(uv[:, 0] >= x0 + 4) and np.all(uv[:, 0] <= x0 + ww - 5), (uv, x0, ww)
        assert np.all(uv[:, 1] >= y0 + 4) and np.all(uv[:, 1] <= y0 + hh - 5), (uv, y0, hh)


def test_render_window_frame_and_counter(scene):
    w, cam, _mounts_, _panels = scene
    w.set_robot_pose("leader", 1.53, 0.04, 0.07)
    w.set_pan("f1", 0.02)
    cam._index = 0
    with pytest.raises(VisionTransportError):
        cam.render(same_exposure=True)  # nothing exposed yet
    f0 = cam.render(t_s=0.1, window=(100, 60, 96, 80))
    f0b = cam.render(t_s=0.1, same_exposure=True)  # fallback: full frame, same exposure
    f1 = cam.render(t_s=0.2)
    assert (f0.index, f0b.index, f1.index) == (0, 0, 1)
    assert f0.window_px == (100, 60, 96, 80) and f0.rgb.shape == (80, 96, 3)
    assert f0b.window_px is None and f1.window_px is None and f1.rgb.shape == (240, 320, 3)
    assert _differing_pixels(f0.rgb, f0b.rgb, f0.window_px) <= 2


def test_noise_is_drawn_for_the_rendered_pixels_only(scene):
    w, _cam, _mounts_, _panels = scene
    cam = PanCamera(w, 1, CameraConfig(width_px=320, height_px=240, pixel_noise_std=2.0))
    w.set_robot_pose("leader", 1.5, 0.0, 0.0)
    clean, _ = cam.render_rgb()
    frame = cam.render(rng=np.random.default_rng(7))
    expected = add_pixel_noise(clean, 2.0, np.random.default_rng(7))
    assert frame.rgb.tobytes() == expected.tobytes() and frame.noise_ms > 0.0
    fast = cam.render(rng=np.random.default_rng(7), window=(10, 20, 64, 48))
    assert fast.rgb.tobytes() == add_pixel_noise(clean[20:68, 10:74], 2.0,
                                                 np.random.default_rng(7)).tobytes()


def test_fast_noise_statistics_and_determinism():
    flat = np.full((240, 320, 3), 128, np.uint8)
    a = add_pixel_noise(flat, 2.0, np.random.default_rng(5))
    b = add_pixel_noise(flat, 2.0, np.random.default_rng(5))
    c = add_pixel_noise(flat, 2.0, np.random.default_rng(6))
    assert a.dtype == np.uint8 and a.shape == flat.shape
    assert a.tobytes() == b.tobytes() and a.tobytes() != c.tobytes()
    d = a.astype(float) - 128.0
    assert abs(d.mean()) < 0.02
    # rounding adds 1/12 grey level^2: std sqrt(4 + 1/12) = 2.02
    assert abs(d.std() - math.sqrt(4.0 + 1.0 / 12.0)) < 0.02
    # draws exactly one float32 normal per value, so the stream goes on where it should
    rng = np.random.default_rng(5)
    add_pixel_noise(flat[:10, :10], 2.0, rng)
    ref = np.random.default_rng(5)
    ref.standard_normal((10, 10, 3), dtype=np.float32)
    assert rng.bit_generator.state == ref.bit_generator.state
    # clipped at both ends
    ends = add_pixel_noise(np.array([[[0, 255, 3]]] * 2000, np.uint8), 5.0,
                           np.random.default_rng(0))
    assert ends[..., 0].min() == 0 and ends[..., 1].max() == 255 and ends[..., 0].max() > 0


def test_the_followers_default_window_detects_what_the_full_frame_does(scene):
    """The window a follower asks for with the camera's defaults (the black square and
    one module of its quiet zone, 4 px, three 1-sigma of a tracking belief) around a
    prediction off by about 1-sigma: the padded window finds the full frame's tags at
    the same corners, and the window is smaller than the old whole-panel window."""
    w, cam, mounts, panels = scene
    c = CameraConfig()
    tight = panels_from_mounts(mounts.values(), panel_side_m(TAG.size_m, c.window_quiet_modules))
    det = TagDetector(TAG.family, allowed_ids=list(mounts))
    sigma_m, sigma_rad = 0.004, math.radians(0.45)
    reach = panel_reach_m(tight)
    rng = np.random.default_rng(5)
    n_tags = 0
    areas = []
    for leader, pan in _poses(12, seed=6):
        w.set_robot_pose("leader", *leader)
        w.set_pan("f1", pan)
        a = rng.uniform(-math.pi, math.pi)
        rel = _relative((0, 0, 0), leader) + [sigma_m * math.cos(a), sigma_m * math.sin(a),
                                              sigma_rad * rng.choice([-1.0, 1.0])]
        margin = c.window_margin_px + c.window_sigmas * belief_margin_px(
            cam.K, rel, CAM.mount_x_m, sigma_m, sigma_rad, reach)
        window = predict_window(cam.K, CAM.width_px, CAM.height_px, pan, CAM.mount_x_m,
                                CAM.mount_z_m, rel, tight, margin_scale=c.window_margin_scale,
                                margin_px=margin, clip=True)
        old = predict_window(cam.K, CAM.width_px, CAM.height_px, pan, CAM.mount_x_m,
                             CAM.mount_z_m, rel, panels, margin_scale=1.2, margin_px=8.0,
                             clip=True)
        assert window is not None and old is not None
        areas.append((window[2] * window[3], old[2] * old[3]))
        full = det.detect(cam.render_rgb()[0], pad_px=PAD)
        win_rgb, _ = cam.render_window(window)
        padded = det.detect(win_rgb, offset_px=window[:2], pad_px=PAD)
        assert [d.tag_id for d in padded] == [d.tag_id for d in full]
        for fa, fb in zip(full, padded, strict=True):
            np.testing.assert_allclose(fb.corners_px, fa.corners_px, rtol=0, atol=1e-6)
            n_tags += 1
    assert n_tags >= 12
    # measured 0.66 here (320x240, small tags near the 64 px floor); 0.53 in 640x480 runs
    new_px, old_px = np.sum(areas, axis=0)
    assert new_px < 0.75 * old_px, (new_px, old_px)
