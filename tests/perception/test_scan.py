"""Scan -> obstacle points, robots removed by their estimated positions."""

from __future__ import annotations

import math

import numpy as np

from vision_transport.perception.scan import obstacle_points, remove_robot_points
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
