"""Lidar (one rayTestBatch) against analytic distances to a cylinder and a rotated box."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pybullet as p
import pytest

from vision_transport.config import LidarConfig, ObstacleConfig
from vision_transport.eval.sensing.check import analytic_ranges
from vision_transport.sim.lidar import Lidar

OBS = (ObstacleConfig(shape="cylinder", x_m=2.0, y_m=0.5, radius_m=0.5),
       ObstacleConfig(shape="box", x_m=-1.5, y_m=-1.0, size_x_m=1.0, size_y_m=0.6, yaw_rad=0.5))


@pytest.fixture()
def client():
    cid = p.connect(p.DIRECT)
    for ob in OBS:
        if ob.shape == "cylinder":
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=ob.radius_m, height=ob.height_m,
                                         physicsClientId=cid)
            q = [0, 0, 0, 1]
        else:
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[ob.size_x_m / 2,
                                                                  ob.size_y_m / 2,
                                                                  ob.height_m / 2],
                                         physicsClientId=cid)
            q = [0, 0, math.sin(ob.yaw_rad / 2), math.cos(ob.yaw_rad / 2)]
        p.createMultiBody(0, col, -1, basePosition=[ob.x_m, ob.y_m, ob.height_m / 2],
                          baseOrientation=q, physicsClientId=cid)
    # the robot's own body: a cylinder of radius 0.2 around the scan origin
    col = p.createCollisionShape(p.GEOM_CYLINDER, radius=0.2, height=0.3, physicsClientId=cid)
    own = p.createMultiBody(0, col, -1, basePosition=[0.1, 0.0, 0.15], physicsClientId=cid)
    yield cid, own
    p.disconnect(physicsClientId=cid)


@pytest.mark.parametrize(("method", "tol_m"), [("bullet", 1e-3), ("planar", 1e-9)])
@pytest.mark.parametrize("start_radius", [0.0, 0.2])
def test_noise_free_matches_analytic(client, start_radius, method, tol_m):
    cid, own = client
    cfg = dataclasses.replace(LidarConfig(), noise_std_m=0.0, beams=720, method=method)
    lidar = Lidar(cid, cfg, rng=None, start_radius_m=start_radius)
    pose = (0.1, 0.0, 0.2)
    sc = lidar.scan(pose, t_s=1.0, exclude_body=own)
    assert sc.ranges.shape == (720,) and sc.t_s == 1.0
    truth = analytic_ranges(np.array(pose[:2]), sc.angles + pose[2], OBS)
    truth[truth > cfg.range_m] = np.inf
    np.testing.assert_array_equal(np.isfinite(truth), np.isfinite(sc.ranges))
    fin = np.isfinite(truth)
    assert fin.sum() > 80
    assert np.max(np.abs(sc.ranges[fin] - truth[fin])) <= tol_m


def test_noise_and_batch_split(client, monkeypatch):
    cid, own = client
    import vision_transport.sim.lidar as lidar_mod
    monkeypatch.setattr(lidar_mod, "MAX_BATCH", 100)  # forces several rayTestBatch calls
    cfg = dataclasses.replace(LidarConfig(), noise_std_m=0.01, beams=360, method="bullet")
    a = Lidar(cid, cfg, np.random.default_rng(5), 0.2).scan((0.1, 0.0, 0.0), exclude_body=own)
    b = Lidar(cid, cfg, np.random.default_rng(5), 0.2).scan((0.1, 0.0, 0.0), exclude_body=own)
    np.testing.assert_array_equal(a.ranges, b.ranges)
    clean = Lidar(cid, dataclasses.replace(cfg, noise_std_m=0.0), None, 0.2).scan(
        (0.1, 0.0, 0.0), exclude_body=own)
    fin = np.isfinite(clean.ranges) & np.isfinite(a.ranges)
    d = a.ranges[fin] - clean.ranges[fin]
    assert 0.005 < np.std(d) < 0.02
