"""Window prediction, the off-axis projection and detection on a padded window (no pybullet)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from vision_transport.errors import VisionTransportError
from vision_transport.perception import camera_model as cm
from vision_transport.perception.pose import R_LEADER_TAG, TagMount, tag_mount_on_leader
from vision_transport.perception.tags import TagDetector
from vision_transport.perception.window import (
    Panel,
    panel_from_mount,
    panel_pixels,
    predict_window,
)

W, H = 640, 480
K = cm.intrinsics_from_fov(W, H, 70.0)
MOUNT_X, MOUNT_Z = 0.05, 0.60
BACK = tag_mount_on_leader(0.21, 0.32)
SIDE = 0.3  # panel edge of a 0.2 m tag with a 2-module quiet zone, m


def _win(pose, panels=None, **kw):
    panels = [panel_from_mount(BACK, SIDE)] if panels is None else panels
    return predict_window(K, W, H, kw.pop("pan", 0.0), MOUNT_X, MOUNT_Z, pose, panels, **kw)


def test_panel_from_mount_corners_and_backing():
    p = panel_from_mount(BACK, SIDE)
    assert p.points_l.shape == (4, 3)
    np.testing.assert_allclose(p.centre_l, [-0.21, 0.0, 0.32])
    np.testing.assert_allclose(p.normal_l, [-1.0, 0.0, 0.0])
    np.testing.assert_allclose(p.points_l[:, 0], -0.21)  # the printed face, facing -x_l
    np.testing.assert_allclose(np.sort(np.unique(np.round(p.points_l[:, 1], 9))),
                               [-0.15, 0.15])
    np.testing.assert_allclose(np.sort(np.unique(np.round(p.points_l[:, 2], 9))),
                               [0.17, 0.47])
    thick = panel_from_mount(BACK, SIDE, thickness_m=0.004)
    assert thick.points_l.shape == (8, 3)
    np.testing.assert_allclose(thick.points_l[4:, 0], -0.21 + 0.004)  # behind the face


def test_window_is_grown_box_of_projected_panel():
    pose = np.array([2.0, 0.1, 0.2])
    uv = panel_pixels(K, 0.0, MOUNT_X, MOUNT_Z, pose, [panel_from_mount(BACK, SIDE)])[0]
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    x0, y0, w, h = _win(pose)
    np.testing.assert_allclose([w, h], (hi - lo) + 0.4 * (hi - lo).max() + 32.0, atol=2.0)
    np.testing.assert_allclose([x0 + (w - 1) / 2, y0 + (h - 1) / 2], (lo + hi) / 2, atol=1.0)
    x0, y0, w, h = _win(pose, margin_scale=1.0, margin_px=0.0, min_px=1)
    assert x0 <= lo[0] + 0.5 and x0 + w - 1 >= hi[0] - 0.5  # every touched pixel kept
    assert y0 <= lo[1] + 0.5 and y0 + h - 1 >= hi[1] - 0.5
    assert w <= hi[0] - lo[0] + 2 and h <= hi[1] - lo[1] + 2


def test_min_size_and_far_leader():
    x0, y0, w, h = _win([12.0, 0.0, 0.0], min_px=96)
    assert (w, h) in ((96, 96), (97, 97), (96, 97), (97, 96))


def test_no_window_when_nothing_visible_or_outside():
    assert _win([-2.0, 0.0, 0.0]) is None  # behind the camera
    assert _win([2.0, 0.0, math.pi]) is None  # the back panel faces away
    assert _win([2.0, 0.0, 0.0], panels=[]) is None
    # far to the left: the grown box leaves the image; clipped it stays inside
    pose = [1.5, 1.0, 0.0]
    assert _win(pose) is None
    x0, y0, w, h = _win(pose, clip=True)
    assert x0 == 0 and w >= 16 and y0 >= 0 and y0 + h <= H
    # a panel straddling the camera plane has no bounded image
    straddle = Panel(points_l=np.array([[1.0, -0.1, 0.6], [-1.0, -0.1, 0.6],
                                        [-1.0, 0.1, 0.6], [1.0, 0.1, 0.6]]),
                     centre_l=np.array([1.0, 0.0, 0.6]), normal_l=np.array([-1.0, 0.0, 0.0]))
    assert _win([0.0, 0.0, 0.0], panels=[straddle]) is None


def test_side_panels_counted_up_to_past_edge_on():
    # a left panel (normal +y_l): the back mount turned by -90 deg about z
    left = TagMount(cm.rot_z(-math.pi / 2) @ R_LEADER_TAG, np.array([0.0, 0.21, 0.32]))
    panels = [panel_from_mount(BACK, SIDE), panel_from_mount(left, SIDE)]
    np.testing.assert_allclose(panels[1].normal_l, [0.0, 1.0, 0.0], atol=1e-12)

    def counted(pose, **kw):
        return len(panel_pixels(K, 0.0, MOUNT_X, MOUNT_Z, pose, panels, **kw))

    turned_towards = [2.0, -0.3, 0.5]  # left panel ~60 deg from the line of sight
    assert counted(turned_towards) == 2
    assert _win(turned_towards, panels)[2] > _win(turned_towards, panels[:1])[2]
    edge_on = [2.0, -0.15, 0.0]  # left panel 92 deg: just past edge-on
    assert counted(edge_on) == 2 and counted(edge_on, max_incidence_deg=90.0) == 1
    turned_away = [2.0, 0.3, -0.6]  # left panel ~137 deg
    assert counted(turned_away) == 1


def test_perturbed_prediction_still_contains_true_panel():
    rng = np.random.default_rng(0)
    panel = [panel_from_mount(BACK, SIDE)]
    n = 0
    for _ in range(200):
        r, b = rng.uniform(1.5, 2.5), rng.uniform(-0.35, 0.35)
        truth = np.array([r * math.cos(b), r * math.sin(b), rng.uniform(-0.7, 0.7)])
        pan = b + rng.uniform(-0.2, 0.2)
        a = rng.uniform(-math.pi, math.pi)
        pred = truth + [0.05 * math.cos(a), 0.05 * math.sin(a), math.radians(3.0) *
                        rng.choice([-1.0, 1.0])]
        win = _win(pred, panel, pan=pan)
        if win is None:
            continue
        n += 1
        x0, y0, w, h = win
        uv = panel_pixels(K, pan, MOUNT_X, MOUNT_Z, truth, panel)[0]
        assert np.all(uv >= [x0 + 4, y0 + 4]) and np.all(uv <= [x0 + w - 5, y0 + h - 5])
    assert n >= 150


def test_window_projection_is_shifted_full_projection():
    full = cm.gl_projection_from_k(K, W, H, 0.05, 30.0)
    assert cm.gl_window_projection(K, (0, 0, W, H), 0.05, 30.0) == full
    win = (100, 37, 200, 150)
    P = cm.gl_window_projection(K, win, 0.05, 30.0)
    np.testing.assert_allclose(cm.k_from_gl_projection(P, 200, 150),
                               cm.window_intrinsics(K, win), atol=1e-9)
    np.testing.assert_allclose(cm.window_intrinsics(K, win)[:2, 2], K[:2, 2] - [100, 37])
    model = cm.CameraModel(W, H, 70.0)
    assert model.window_projection_matrix(win) == P
    assert cm.check_window(np.array(win), W, H) == win
    for bad in ((0, 0, W + 1, H), (-1, 0, 10, 10), (0, 0, 0, 1), (0.5, 0, 10, 10), (0, 0, 10)):
        with pytest.raises(VisionTransportError):
            cm.check_window(bad, W, H)


def _tag_image(tag_id: int = 0) -> tuple[np.ndarray, tuple[int, int]]:
    """A grey 320x240 image with a 64 px tag36h11 (plus quiet zone) at (150, 90)."""
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    marker = cv2.aruco.generateImageMarker(d, tag_id, 64, borderBits=1)
    img = np.full((240, 320), 200, np.uint8)
    img[74:170, 134:230] = 255
    img[90:154, 150:214] = marker
    return img, (150, 90)


def test_detect_on_padded_window_gives_full_frame_corners():
    img, _ = _tag_image()
    det = TagDetector()
    full = det.detect(img)
    assert [d.tag_id for d in full] == [0]
    assert det.detect(img, (0, 0), 0)[0].corners_px.tobytes() == full[0].corners_px.tobytes()
    rgb = np.dstack([img] * 3)
    for x0, y0, w, h in ((120, 60, 120, 124), (134, 74, 96, 96), (0, 0, 320, 240)):
        win = rgb[y0:y0 + h, x0:x0 + w]
        for pad in (0, 16):
            got = det.detect(win, offset_px=(x0, y0), pad_px=pad)
            assert [d.tag_id for d in got] == [0], (x0, y0, w, h, pad)
            np.testing.assert_allclose(got[0].corners_px, full[0].corners_px, rtol=0,
                                       atol=1e-6)
    with pytest.raises(ValueError):
        det.detect(img, pad_px=-1)


def test_belief_margin_px_known_answer():
    from vision_transport.perception.window import belief_margin_px

    K = np.array([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])
    # pan axis 2.0 m from the leader's centre, panels reaching 0.3 m: nearest range 1.7 m;
    # 1 cm and 0.02 rad at 0.3 m move a panel point 1.6 cm
    got = belief_margin_px(K, (2.05, 0.0, 0.4), 0.05, 0.01, 0.02, 0.3)
    assert got == pytest.approx(500.0 * 0.016 / 1.7, rel=1e-12)
    # no uncertainty, no margin; a leader closer than its reach is held at 0.1 m
    assert belief_margin_px(K, (1.0, 1.0, 0.0), 0.05, 0.0, 0.0, 0.3) == 0.0
    assert belief_margin_px(K, (0.2, 0.0, 0.0), 0.0, 0.01, 0.0, 0.3) == pytest.approx(50.0)


def test_panel_reach_is_the_farthest_panel_point():
    from vision_transport.perception.window import Panel, panel_reach_m

    pts = np.array([[-0.21, -0.1, 0.3], [-0.21, 0.1, 0.3], [0.0, 0.25, 0.3]])
    panel = Panel(points_l=pts, centre_l=pts[0], normal_l=np.array([-1.0, 0.0, 0.0]))
    assert panel_reach_m([panel]) == pytest.approx(0.25)
    assert panel_reach_m([]) == 0.0
