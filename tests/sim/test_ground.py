"""The ground painted in closed form equals TinyRenderer's ground mesh."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.config import CameraConfig, ObstacleConfig, TagConfig
from vision_transport.errors import VisionTransportError
from vision_transport.sim.camera import Lighting, PanCamera
from vision_transport.sim.ground import UNDRAWN_DEPTH, ground_mask
from vision_transport.sim.world import World

CAM = CameraConfig(width_px=320, height_px=240, pixel_noise_std=0.0)
OBSTACLES = (ObstacleConfig(x_m=2.5, y_m=0.6, radius_m=0.3, height_m=1.0),
             ObstacleConfig(x_m=-1.5, y_m=-2.0, radius_m=0.5, height_m=0.4))
K = np.array([[200.0, 0.0, 79.5], [0.0, 200.0, 59.5], [0.0, 0.0, 1.0]])
LEVEL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # optical z = world x


@pytest.fixture(scope="module")
def scene():
    with World(camera=CAM, tag=TagConfig(), followers=2, obstacles=OBSTACLES) as w:
        yield w


def test_a_world_paints_its_ground_and_a_world_without_ground_does_not(scene):
    assert scene.ground_painted
    light = {"lightDirection": [0.0, 0.0, 1.0], "lightAmbientCoeff": 0.5,
             "lightDiffuseCoeff": 0.5, "lightSpecularCoeff": 0.0}
    colour = scene.ground_colour(light)
    assert colour.dtype == np.uint8 and colour.shape == (3,)
    assert 0 < int(colour[0]) < 255 and len(set(colour.tolist())) == 1  # the ground's grey
    assert scene.ground_painted  # the probe showed the mesh for itself only
    with World(camera=CAM, followers=1, with_ground=False) as bare:
        assert not bare.ground_painted
        with pytest.raises(VisionTransportError):
            bare.set_ground_mesh(True)


def test_painted_frames_and_windows_equal_the_ground_mesh(scene):
    """Random placements, pans and lights (tilted lights included): every pixel of the
    painted image equals the mesh's, in full frames and in windows (the contact lines
    of the robots and obstacles with the ground, the far-plane edge of the ground)."""
    rng = np.random.default_rng(3)
    n_px = n_ground = 0
    for k in range(12):
        scene.set_robot_pose("leader", *rng.uniform(-1.0, 1.0, 2), rng.uniform(-3, 3))
        scene.set_robot_pose("f1", *rng.uniform(-2.0, 0.0, 2), rng.uniform(-3, 3))
        scene.set_robot_pose("f2", *rng.uniform(0.0, 2.0, 2), rng.uniform(-3, 3))
        scene.set_pan("f1", rng.uniform(-math.pi, math.pi))
        light = Lighting(ambient=rng.uniform(0.3, 0.9), diffuse=rng.uniform(0.1, 0.8),
                         azimuth_rad=rng.uniform(-1, 1) * (k % 2),
                         elevation_rad=rng.uniform(-0.5, 0.5) * (k % 2))
        cam = PanCamera(scene, 1, lighting=light)
        w, h = int(rng.integers(16, 200)), int(rng.integers(16, 160))
        window = (int(rng.integers(0, 320 - w + 1)), int(rng.integers(0, 240 - h + 1)), w, h)
        painted = [cam.render_rgb()[0], cam.render_window(window)[0]]
        scene.set_ground_mesh(True)
        try:
            mesh = [cam.render_rgb()[0], cam.render_window(window)[0]]
        finally:
            scene.set_ground_mesh(False)
        for a, b in zip(painted, mesh, strict=True):
            assert np.array_equal(a, b)
        # the bottom row's commonest colour: the ground's, seen in most of the frame
        colours, counts = np.unique(mesh[0][-1], axis=0, return_counts=True)
        n_ground += int(np.all(mesh[0] == colours[np.argmax(counts)], axis=2).sum())
        n_px += mesh[0].shape[0] * mesh[0].shape[1]
    assert n_ground > 0.2 * n_px


def test_ground_mask_known_answers():
    depth = np.full((120, 160), UNDRAWN_DEPTH, dtype=np.float32)
    down = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # looks down
    assert ground_mask(K, 160, 120, down, np.array([0.0, 0.0, 1.0]), depth, 0.05, 30.0,
                       100.0).all()
    # below the ground, or looking down from below the near plane: nothing
    assert not ground_mask(K, 160, 120, down, np.array([0.0, 0.0, -1.0]), depth, 0.05,
                           30.0, 100.0).any()
    assert not ground_mask(K, 160, 120, down, np.array([0.0, 0.0, 0.04]), depth, 0.05,
                           30.0, 100.0).any()
    # level camera 0.5 m up: the rows below the horizon out to the far plane
    mask = ground_mask(K, 160, 120, LEVEL, np.array([0.0, 0.0, 0.5]), depth, 0.05, 30.0,
                       100.0)
    rows = np.flatnonzero(mask.all(axis=1))
    far_row = 59.5 + 200.0 * 0.5 / 30.0
    assert rows.min() == math.ceil(far_row) and rows.max() == 119
    assert not mask[: math.ceil(far_row)].any()
    # the square's edge: row 119 meets the ground 1.7 m ahead, row 70 9.5 m ahead
    edge = ground_mask(K, 160, 120, LEVEL, np.array([98.0, 0.0, 0.5]), depth, 0.05, 30.0,
                       100.0)
    assert edge[119].all() and not edge[70].any()


def test_something_drawn_nearer_than_the_ground_hides_it():
    far, near = 30.0, 0.05
    depth = np.full((120, 160), UNDRAWN_DEPTH, dtype=np.float32)
    # a wall 1.5 m ahead over the left half; the ground row 119 meets z = 0 at 0.83 m
    wall = far * (1.0 - near / 1.5) / (far - near)
    depth[:, :80] = wall
    mask = ground_mask(K, 160, 120, LEVEL, np.array([0.0, 0.0, 0.5]), depth, near, far,
                       100.0)
    t = 0.5 * 200.0 / (np.arange(120) - 59.5)
    rows_nearer = np.flatnonzero((np.arange(120) > 59.5) & (t < 1.5) & (t >= near))
    assert mask[rows_nearer, :80].all()
    assert not mask[np.flatnonzero(t > 1.5), :80].any()
    assert mask[np.flatnonzero((t > 1.5) & (t <= far)), 80:].all()
