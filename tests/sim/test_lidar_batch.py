"""scan_all (all robots' rays in one rayTestBatch) equals one Lidar.scan per robot, exactly
(``lidar.method = "bullet"``, the reference; the planar method is held to it in
``test_planar_rays.py``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import vision_transport.sim.lidar as lidar_mod
from vision_transport.config import CameraConfig, LidarConfig, ObstacleConfig
from vision_transport.errors import VisionTransportError
from vision_transport.sim.lidar import Lidar, scan_all
from vision_transport.sim.world import World

OBS = (ObstacleConfig(shape="cylinder", x_m=2.6, y_m=-0.9, radius_m=0.2),
       ObstacleConfig(shape="box", x_m=1.0, y_m=2.0, size_x_m=0.6, size_y_m=0.4, yaw_rad=0.3))
CFG = LidarConfig(beams=360, range_m=5.0, noise_std_m=0.005, method="bullet")
#: leader and two followers close enough to see each other (and the obstacles)
POSES = np.array([[1.4, 0.0, 0.1], [0.0, -0.5, 0.05], [0.0, 0.5, -0.05]])


@pytest.fixture(scope="module")
def world():
    with World(camera=CameraConfig(width_px=32, height_px=24), followers=2, obstacles=OBS,
               lidar=CFG) as w:
        for name, pose in zip(("leader", "f1", "f2"), POSES, strict=True):
            w.set_robot_pose(name, *pose)
        yield w


def _lidars(world, seeds, start_radius_m=0.0, cfg=CFG, shared=False):
    if shared:
        rng = np.random.default_rng(seeds[0])
        return [Lidar(world, cfg, rng, start_radius_m) for _ in seeds]
    return [Lidar(world, cfg, np.random.default_rng(s), start_radius_m) for s in seeds]


def _bodies(world):
    return [world.body_id(n) for n in ("leader", "f1", "f2")]


def _assert_same(a, b):
    assert len(a) == len(b)
    for sa, sb in zip(a, b, strict=True):
        assert sa.ranges.tobytes() == sb.ranges.tobytes()
        assert dataclasses.replace(sa, ranges=None) == dataclasses.replace(sb, ranges=None)


@pytest.mark.parametrize("start_radius_m", [0.0, 0.2])
@pytest.mark.parametrize("shared", [False, True])
def test_batched_equals_per_robot(world, start_radius_m, shared):
    seeds = (11, 12, 13)
    bodies = _bodies(world)
    for step in range(3):  # the Generators carry on in step across calls
        one = _lidars(world, seeds, start_radius_m, shared=shared)
        many = _lidars(world, seeds, start_radius_m, shared=shared)
        for _ in range(step + 1):
            ref = [lid.scan(pose, 0.5, exclude_body=b)
                   for lid, pose, b in zip(one, POSES, bodies, strict=True)]
            got = scan_all(many, POSES, 0.5, bodies)
            _assert_same(ref, got)
        assert all(a.rng.bit_generator.state == b.rng.bit_generator.state
                   for a, b in zip(one, many, strict=True))
    # the scans see the other robots and the obstacles, and the noise is on
    fin = [np.isfinite(s.ranges).sum() for s in ref]
    assert min(fin) > 30, fin
    assert ref[1].ranges[np.isfinite(ref[1].ranges)].min() < 1.5


def test_batched_splits_long_batches_and_optional_exclusion(world, monkeypatch):
    monkeypatch.setattr(lidar_mod, "MAX_BATCH", 100)  # several rayTestBatch calls per pass
    bodies = [world.body_id("leader"), None, world.body_id("f2")]
    one, many = _lidars(world, (1, 2, 3)), _lidars(world, (1, 2, 3))
    ref = [lid.scan(pose, 1.0, exclude_body=b)
           for lid, pose, b in zip(one, POSES, bodies, strict=True)]
    _assert_same(ref, scan_all(many, POSES, 1.0, bodies))
    noise_free = dataclasses.replace(CFG, noise_std_m=0.0)
    plain = [Lidar(world, noise_free).scan(pose) for pose in POSES]
    _assert_same(plain, scan_all([Lidar(world, noise_free) for _ in POSES], POSES))


def test_batched_recasts_like_per_robot(world, monkeypatch):
    """Rays start inside the own collision cylinder, which Bullet then never reports, so
    the recast path runs here with *another* robot's body as the excluded one."""
    monkeypatch.setattr(lidar_mod, "MAX_BATCH", 50)
    bodies = [world.body_id("f1"), world.body_id("leader"), world.body_id("leader")]
    one, many = _lidars(world, (4, 5, 6)), _lidars(world, (4, 5, 6))
    ref = [lid.scan(pose, 2.0, exclude_body=b)
           for lid, pose, b in zip(one, POSES, bodies, strict=True)]
    _assert_same(ref, scan_all(many, POSES, 2.0, bodies))
    threaded = _lidars(world, (4, 5, 6))  # numThreads=0: Bullet's threads, same rays
    _assert_same(ref, scan_all(threaded, POSES, 2.0, bodies, num_threads=0))
    noise_free = dataclasses.replace(CFG, noise_std_m=0.0)
    plain = scan_all([Lidar(world, noise_free) for _ in POSES], POSES)
    for k in range(3):  # the excluded robot is seen through: longer returns behind it
        fin = np.isfinite(plain[k].ranges)
        assert np.sum(ref[k].ranges[fin] > plain[k].ranges[fin] + 0.05) >= 5


def test_batched_checks_arguments(world):
    lids = _lidars(world, (1, 2))
    assert scan_all([], []) == []
    with pytest.raises(VisionTransportError):
        scan_all(lids, POSES)
    with pytest.raises(VisionTransportError):
        scan_all(lids, POSES[:2], exclude_bodies=[None])


def test_culled_casts_equal_casting_every_ray(world):
    """Rays culled against the shapes' bounding circles and the ground plane get what
    Bullet gives them: random segments at every height, some inside bodies, some along
    the ground, every body's own shapes counted."""
    lid = Lidar(world, CFG)
    rng = np.random.default_rng(3)
    n = 4000
    starts = np.column_stack([rng.uniform(-1.0, 4.0, (n, 2)), rng.uniform(-0.2, 1.5, n)])
    ends = starts + np.column_stack([rng.uniform(-4.0, 4.0, (n, 2)),
                                     np.where(rng.random(n) < 0.5, 0.0,
                                              rng.uniform(-0.5, 0.5, n))])
    ids_c, fr_c = lid._cast(starts, ends, cull=True)
    ids_a, fr_a = lid._cast(starts, ends, cull=False)
    np.testing.assert_array_equal(ids_c, ids_a)
    np.testing.assert_array_equal(fr_c, fr_a)
    assert 0.05 * n < np.count_nonzero(ids_a >= 0) < 0.95 * n  # hits and misses both
    assert np.count_nonzero(~lid._parts.reached(starts, ends)) > 0.1 * n  # culling works


def test_culled_scans_equal_uncut_scans_with_the_own_body_discarded(world, monkeypatch):
    """A robot's own body makes no ray worth casting (its returns are recast or dropped),
    so the scans with culling equal those casting every ray, array for array."""
    bodies = _bodies(world)
    scans = {}
    for cull in (True, False):
        orig = Lidar._cast
        monkeypatch.setattr(Lidar, "_cast", lambda self, s, e, num_threads=1, cull=True,
                            own=None, only=None, _c=cull, _o=orig:
                            _o(self, s, e, num_threads, _c, own, only))
        lidars = _lidars(world, [1, 2, 3], start_radius_m=0.15)
        scans[cull] = scan_all(lidars, POSES, 0.0, bodies)
        monkeypatch.setattr(Lidar, "_cast", orig)
    for a, b in zip(scans[True], scans[False], strict=True):
        np.testing.assert_array_equal(a.ranges, b.ranges)
    assert all(np.isfinite(s.ranges).sum() > 10 for s in scans[True])
