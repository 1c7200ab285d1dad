"""The planar lidar (``lidar.method = "planar"``): closed-form rays against the scan
plane's circles and rectangles, held to known answers, to the exact distance to each
shape, and to Bullet's scans (the reference) in random worlds."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vision_transport.config import CameraConfig, LidarConfig, ObstacleConfig
from vision_transport.config.passage import point_distance
from vision_transport.sim.lidar import Lidar, scan_all
from vision_transport.sim.planar_rays import PlanarShapes, first_hits
from vision_transport.sim.world import World

NO = np.zeros((0, 3)), np.zeros((0, 5))


def _hit(origin, angle, circles=NO[0], rects=NO[1], r0=0.0, range_m=10.0):
    d = np.array([[math.cos(angle), math.sin(angle)]])
    return float(first_hits(np.array([origin], float), d, r0, range_m,
                            np.asarray(circles, float).reshape(-1, 3),
                            np.asarray(rects, float).reshape(-1, 5))[0])


def test_known_answers():
    circle = [[2.0, 0.0, 0.5]]
    assert _hit((0, 0), 0.0, circle) == pytest.approx(1.5, abs=1e-12)
    assert _hit((0, 0), math.pi, circle) == math.inf  # behind
    assert _hit((2, 0), 0.0, circle) == math.inf  # starts inside: as Bullet, not met
    assert _hit((0, 0.5), 0.0, circle) == math.inf  # tangent: as Bullet, a miss
    assert _hit((0, 0.4999), 0.0, circle) == pytest.approx(2.0 - math.sqrt(0.5**2 - 0.4999**2))
    assert _hit((0, 0), 0.0, circle, r0=1.6) == math.inf  # starts past the entry
    assert _hit((0, 0), 0.0, circle, range_m=1.4) == math.inf  # out of range
    # a 2 x 1 box at (3, 0) turned by 90 deg shows its short half side (0.5 m) along x
    box = [[3.0, 0.0, 1.0, 0.5, math.pi / 2]]
    assert _hit((0, 0), 0.0, rects=box) == pytest.approx(2.5, abs=1e-12)
    assert _hit((3, -3), math.pi / 2, rects=box) == pytest.approx(2.0, abs=1e-12)
    assert _hit((0, 0.9), 0.0, rects=box) == pytest.approx(2.5, abs=1e-12)
    slant = _hit((0, 0), math.atan2(1.0, 3.5), rects=box)
    assert slant == pytest.approx(math.hypot(2.5, 2.5 / 3.5))
    assert _hit((0, 1.0), 0.0, rects=[[3.0, 0.0, 0.5, 1.0, 0.0]]) == math.inf  # along a side
    assert _hit((0, 0), 0.0, circle, box) == pytest.approx(1.5)  # the nearer of the two
    # a robot's own body is skipped, per ray
    d = np.array([[1.0, 0.0], [1.0, 0.0]])
    out = first_hits(np.zeros((2, 2)), d, 0.0, 10.0, np.array(circle, float), NO[1],
                     circle_skip=np.array([[True], [False]]))
    assert out[0] == math.inf and out[1] == pytest.approx(1.5)


def test_hits_lie_on_the_first_shape_boundary_along_the_ray():
    """Against the exact surface distance of each shape (``point_distance``): the hit is on
    a boundary, no sample before it is inside a shape, and a miss stays outside all."""
    rng = np.random.default_rng(7)
    obs = [ObstacleConfig(shape="cylinder", x_m=float(x), y_m=float(y), radius_m=float(r))
           for x, y, r in zip(rng.uniform(-4, 4, 6), rng.uniform(-4, 4, 6),
                              rng.uniform(0.1, 0.6, 6), strict=True)]
    obs += [ObstacleConfig(shape="box", x_m=float(x), y_m=float(y), size_x_m=float(a),
                           size_y_m=float(b), yaw_rad=float(t))
            for x, y, a, b, t in zip(rng.uniform(-4, 4, 6), rng.uniform(-4, 4, 6),
                                     rng.uniform(0.1, 2.0, 6), rng.uniform(0.1, 2.0, 6),
                                     rng.uniform(-3, 3, 6), strict=True)]
    circles = np.array([[o.x_m, o.y_m, o.radius_m] for o in obs if o.shape == "cylinder"])
    rects = np.array([[o.x_m, o.y_m, o.size_x_m / 2, o.size_y_m / 2, o.yaw_rad]
                      for o in obs if o.shape == "box"])
    n = 400
    origins = rng.uniform(-5, 5, (n, 2))
    keep = np.min([point_distance(origins, o) for o in obs], axis=0) > 0.05
    origins = origins[keep]
    ang = rng.uniform(-math.pi, math.pi, origins.shape[0])
    dirs = np.column_stack((np.cos(ang), np.sin(ang)))
    t = first_hits(origins, dirs, 0.0, 8.0, circles, rects)
    assert 0.2 * t.size < np.isfinite(t).sum() < 0.9 * t.size
    steps = np.linspace(0.0, 8.0, 8001)
    for o, d, tk in zip(origins, dirs, t, strict=True):
        pts = o + steps[:, None] * d
        dist = np.min([point_distance(pts, ob) for ob in obs], axis=0)
        if math.isfinite(tk):
            at = np.min([point_distance((o + tk * d)[None, :], ob) for ob in obs])
            assert at < 1e-9
            assert np.all(dist[steps < tk - 1e-3] > 0.0)
        else:
            assert np.all(dist > 0.0)


def _random_world(rng):
    obs = []
    for _ in range(12):
        x, y = (float(v) for v in rng.uniform(-4, 4, 2))
        if rng.random() < 0.5:
            obs.append(ObstacleConfig(shape="cylinder", x_m=x, y_m=y,
                                      radius_m=float(rng.uniform(0.1, 0.6))))
        else:
            obs.append(ObstacleConfig(shape="box", x_m=x, y_m=y,
                                      size_x_m=float(rng.uniform(0.1, 2.0)),
                                      size_y_m=float(rng.uniform(0.1, 2.0)),
                                      yaw_rad=float(rng.uniform(-3, 3))))
    while True:
        poses = rng.uniform(-3, 3, (3, 3))
        clear = min(float(np.min(point_distance(poses[:, :2], o))) for o in obs)
        apart = min(math.dist(poses[i, :2], poses[j, :2]) for i in range(3) for j in range(i))
        if clear > 0.35 and apart > 0.5:
            return obs, poses


@pytest.mark.parametrize("start_radius_m", [0.0, 0.2])
def test_planar_scans_equal_bullets_but_where_a_ray_grazes_a_shape(start_radius_m):
    """Bullet's ray tests meet a shape up to about a millimetre outside it when a ray
    grazes it (measured: every beam that differs passes within 1 mm of a shape), and its
    hit then lies up to centimetres before the tangent point; everywhere else the two
    methods' ranges agree to 1e-9 m."""
    rng = np.random.default_rng(11)
    beams = differ = 0
    for _ in range(6):
        obs, poses = _random_world(rng)
        cfg = LidarConfig(beams=360, range_m=5.0, noise_std_m=0.0, method="bullet")
        with World(camera=CameraConfig(width_px=32, height_px=24), followers=2,
                   obstacles=obs, lidar=cfg) as w:
            for name, pose in zip(("leader", "f1", "f2"), poses, strict=True):
                w.set_robot_pose(name, *pose)
            bodies = [w.body_id(n) for n in ("leader", "f1", "f2")]
            scans = {m: scan_all([Lidar(w, dataclasses.replace(cfg, method=m), None,
                                        start_radius_m) for _ in range(3)],
                                 poses, 0.0, bodies) for m in ("bullet", "planar")}
            shapes = list(obs) + [ObstacleConfig(shape="cylinder", x_m=float(x),
                                                 y_m=float(y), radius_m=0.2)
                                  for x, y, _ in poses]
            for k, (a, b) in enumerate(zip(scans["bullet"], scans["planar"], strict=True)):
                with np.errstate(invalid="ignore"):
                    same = (a.ranges == b.ranges) | (np.abs(a.ranges - b.ranges) <= 1e-9)
                beams += same.size
                differ += int(np.sum(~same))
                for j in np.flatnonzero(~same):
                    ang = a.angles[j] + poses[k, 2]
                    d = np.array([math.cos(ang), math.sin(ang)])
                    far = min(5.0, float(np.nanmin(np.where(np.isfinite(
                        [a.ranges[j], b.ranges[j]]), [a.ranges[j], b.ranges[j]], 5.0))))
                    pts = poses[k, :2] + np.linspace(0.0, far + 0.05, 4001)[:, None] * d
                    own = shapes[len(obs) + k]
                    graze = min(float(np.min(point_distance(pts, s))) for s in shapes
                                if s is not own)
                    assert graze < 1e-3
    assert differ <= 0.005 * beams


def test_other_shapes_go_through_bullet_and_the_level_ground_does_not():
    """A sphere and a box tilted about x are no circle or rectangle of the scan plane:
    the planar method casts the rays that may reach them through Bullet, and its scans
    equal Bullet's; a level ground plane below the scan plane needs no cast at all."""
    import pybullet as p

    cid = p.connect(p.DIRECT)
    try:
        p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid),
                          physicsClientId=cid)
        p.createMultiBody(0, p.createCollisionShape(p.GEOM_SPHERE, radius=0.3,
                                                    physicsClientId=cid),
                          basePosition=[2.0, 0.5, 0.25], physicsClientId=cid)
        p.createMultiBody(0, p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.3, 0.3, 0.3],
                                                    physicsClientId=cid),
                          basePosition=[-2.0, 0.0, 0.3],
                          baseOrientation=p.getQuaternionFromEuler([0.4, 0.0, 0.0]),
                          physicsClientId=cid)
        p.createMultiBody(0, p.createCollisionShape(p.GEOM_CYLINDER, radius=0.4, height=1.0,
                                                    physicsClientId=cid),
                          basePosition=[0.0, 2.5, 0.5], physicsClientId=cid)
        cfg = LidarConfig(beams=720, range_m=5.0, noise_std_m=0.0, method="bullet")
        pose = (0.1, -0.2, 0.3)
        ref = Lidar(cid, cfg).scan(pose)
        lid = Lidar(cid, dataclasses.replace(cfg, method="planar"))
        out = lid.scan(pose)
        np.testing.assert_array_equal(np.isfinite(ref.ranges), np.isfinite(out.ranges))
        fin = np.isfinite(ref.ranges)
        assert fin.sum() > 100
        np.testing.assert_allclose(out.ranges[fin], ref.ranges[fin], rtol=0, atol=1e-9)
        assert len(lid._shapes.section(cfg.height_m)[4]) == 2  # the sphere and the box
    finally:
        p.disconnect(physicsClientId=cid)
    with World(camera=CameraConfig(width_px=32, height_px=24), followers=1) as w:
        assert PlanarShapes(w.client).section(0.25)[4] == frozenset()  # ground only
