"""Scan -> obstacle points, robots removed by their estimated positions."""

from __future__ import annotations

import math

import numpy as np

from vision_transport.perception.scan import (
    isolated_returns,
    obstacle_points,
    remove_robot_points,
)
from vision_transport.records import LaserScan


def _scan(ranges):
    n = len(ranges)
    return LaserScan(0.0, -math.pi, -math.pi + 2 * math.pi * (n - 1) / n, 2 * math.pi / n, 0.2,
                     6.0, np.asarray(ranges, dtype=float))


def test_points_and_inf_dropped():
    sc = _scan([1.0, np.inf, 2.0, np.inf])  # beams at -pi, -pi/2, 0, pi/2
    pts = obstacle_points(sc)
    assert pts.shape == (2, 2)
    np.testing.assert_allclose(pts, [[-1.0, 0.0], [2.0, 0.0]], atol=1e-12)


def test_robot_discs_removed():
    pts = np.array([[1.0, 0.0], [1.25, 0.05], [3.0, 0.0], [0.0, -2.0], [0.0, -2.45]])
    robots = np.array([[1.1, 0.0], [0.0, -2.2]])
    kept = remove_robot_points(pts, robots, body_radius_m=0.2, margin_m=0.1)
    np.testing.assert_allclose(kept, [[3.0, 0.0]])
    kept = remove_robot_points(pts, robots, body_radius_m=np.array([0.2, 0.1]), margin_m=0.05)
    assert [0.0, -2.45] in kept.tolist() and [3.0, 0.0] in kept.tolist()
    assert remove_robot_points(pts, np.empty((0, 2)), 0.2).shape == (5, 2)


def _wall_and_cylinder(n=360):
    """A 360-beam scan (1 deg): a wall 3 m ahead across +-30 deg and a cylinder of radius
    0.2 m at 2 m on the left, exact ranges."""
    ang = -math.pi + 2 * math.pi * np.arange(n) / n
    r = np.full(n, np.inf)
    ahead = np.abs(ang) <= math.radians(30)
    r[ahead] = 3.0 / np.cos(ang[ahead])
    c, rad = np.array([0.0, 2.0]), 0.2
    d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    b = d @ c
    disc = b * b - (c @ c - rad * rad)
    hit = disc >= 0
    r[hit] = np.minimum(r[hit], b[hit] - np.sqrt(disc[hit]))
    return ang, r


def test_isolated_returns_are_the_spurious_ones():
    ang, r = _wall_and_cylinder()
    clean = _scan(r)
    assert not isolated_returns(clean, 0.15).any()  # every real surface keeps its points
    rng = np.random.default_rng(3)
    # 12 beams at least 5 apart (two spurious returns within 2 beams of each other can
    # hide the farther one: a limitation the filter accepts), in the open and on the wall
    candidates = np.flatnonzero(np.isinf(r) | (np.abs(ang) < 0.4))
    spurious = rng.choice(candidates[::5], 12, replace=False)
    noisy = r.copy()
    noisy[spurious] = rng.uniform(0.3, np.minimum(noisy[spurious], 6.0) - 0.5)
    lone = isolated_returns(_scan(noisy), 0.15)
    assert set(np.flatnonzero(lone)) == set(spurious)
    pts = obstacle_points(_scan(noisy), isolated_gap_m=0.15)
    holed = r.copy()
    holed[spurious] = np.inf  # the wall's beams that returned short lose their point
    np.testing.assert_allclose(pts, obstacle_points(_scan(holed)), atol=1e-12)
    assert obstacle_points(_scan(noisy)).shape[0] == pts.shape[0] + 12  # 0: off


def test_a_surface_survives_a_dropped_beam_and_a_sliver_behind_a_nearer_body():
    ang, r = _wall_and_cylinder()
    holed = r.copy()
    holed[np.flatnonzero(np.isfinite(r))[::2]] = np.inf  # every other return dropped
    assert not isolated_returns(_scan(holed), 0.15).any()
    # one beam of a far obstacle peeking past a nearer body: kept
    sliver = np.full(360, np.inf)
    sliver[100:105] = 1.3
    sliver[105] = 4.1
    assert not isolated_returns(_scan(sliver), 0.15).any()
    alone = np.full(360, np.inf)
    alone[200] = 1.0
    assert isolated_returns(_scan(alone), 0.15)[200]


def _isolated_reference(scan: LaserScan, gap_m: float, window: int = 2) -> np.ndarray:
    """The plain whole-scan form of :func:`isolated_returns` (every beam against its rolled
    neighbours), the reference the fast form is held to."""
    r = np.asarray(scan.ranges, dtype=float)
    n = r.shape[0]
    ok = np.isfinite(r) & (r >= scan.range_min)
    full = abs(n * scan.angle_increment - 2.0 * math.pi) < 1e-6
    near = np.zeros(n, dtype=bool)
    for j in range(1, min(window, n - 1) + 1):
        dth = j * scan.angle_increment
        for shift in (j, -j):
            other, other_ok = np.roll(r, shift), np.roll(ok, shift).copy()
            if not full:
                if shift > 0:
                    other_ok[:shift] = False
                else:
                    other_ok[shift:] = False
            with np.errstate(invalid="ignore"):
                d2 = r * r + other * other - 2.0 * r * other * math.cos(dth)
                near |= other_ok & ((d2 <= (gap_m + 2.0 * r * dth) ** 2) | (other < r))
    return ok & ~near


def test_isolated_returns_equal_the_whole_scan_reference():
    rng = np.random.default_rng(7)
    for trial in range(300):
        n = int(rng.integers(3, 400))
        r = rng.uniform(0.1, 6.0, n)
        r[rng.random(n) < rng.uniform(0.0, 1.0)] = np.inf
        if trial % 3 == 0:  # clustered surfaces: runs of nearby ranges
            r = np.where(np.isfinite(r), np.round(r, 1), r)
        cover = 2 * math.pi if trial % 2 else math.radians(float(rng.uniform(30, 300)))
        scan = LaserScan(0.0, -cover / 2, cover / 2, cover / n, 0.2, 6.0, r)
        for window in (1, 2, 3):
            gap = float(rng.uniform(0.05, 0.5))
            np.testing.assert_array_equal(isolated_returns(scan, gap, window),
                                          _isolated_reference(scan, gap, window))

