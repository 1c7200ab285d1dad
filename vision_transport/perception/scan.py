"""Lidar ranges -> obstacle points, without the points that belong to robots.

Robots are removed with their ESTIMATED positions (the leader from the tag estimator,
other followers from the shared pose estimates), a disc of radius ``body_radius +
margin`` around each; never with simulator body ids (the controller never reads ground
truth).
"""

from __future__ import annotations

import numpy as np

from vision_transport.records import LaserScan


def remove_robot_points(points: np.ndarray, robot_xy: np.ndarray,
                        body_radius_m: float | np.ndarray, margin_m: float = 0.1
                        ) -> np.ndarray:
    """Drop points within ``body_radius + margin`` of any robot position.

    Args:
        points: obstacle candidates in the body frame, shape (M, 2), m.
        robot_xy: estimated robot centres in the same frame, shape (K, 2), m (K may be 0).
        body_radius_m: one radius for all, or shape (K,), m.
        margin_m: allowance for the estimate's error, m.

    Returns:
        The remaining points, shape (M', 2).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    rob = np.asarray(robot_xy, dtype=float).reshape(-1, 2)
    if rob.shape[0] == 0 or pts.shape[0] == 0:
        return pts
    radius = np.broadcast_to(np.asarray(body_radius_m, dtype=float), (rob.shape[0],))
    d2 = ((pts[:, None, :] - rob[None, :, :]) ** 2).sum(axis=2)  # (M, K)
    keep = np.all(d2 > (radius + margin_m)[None, :] ** 2, axis=1)
    return pts[keep]


def obstacle_points(scan: LaserScan, robot_xy: np.ndarray | None = None,
                    body_radius_m: float | np.ndarray = 0.2, margin_m: float = 0.1
                    ) -> np.ndarray:
    """Obstacle points of a scan in the body frame, robots removed, shape (M, 2), m.

    Args:
        scan: the robot's own scan.
        robot_xy: estimated positions of the other robots in this robot's body frame,
            shape (K, 2), m, or None.
        body_radius_m, margin_m: see :func:`remove_robot_points`.
    """
    pts = scan.points()
    if robot_xy is None:
        return pts
    return remove_robot_points(pts, robot_xy, body_radius_m, margin_m)
