"""Lidar ranges -> obstacle points, without isolated returns and the points that belong
to robots.

Robots are removed with their ESTIMATED positions (the leader from the tag estimator,
other followers from the shared pose estimates), a disc of radius ``body_radius +
margin`` around each; never with simulator body ids (the controller never reads ground
truth).

Isolated returns (:func:`isolated_returns`, ``lidar.isolated_gap_m``) are dropped first:
a return with no other return near it among the ``ISOLATED_WINDOW`` beams on either side.
Every obstacle and robot of a scenario spans several beams at the lidar's range (a 0.2 m
body at 6 m covers 3.8 deg, 3-4 beams of 1 deg), and its returns lie next to each other;
a spurious return (dust, a reflection, the ``lidar_spurious`` fault) lies alone, and one
such point inside d_o + gamma turned on the preservation process as a real obstacle
would (the fault table). A speckle filter in the sense of ROS ``laser_filters``.
"""

from __future__ import annotations

import math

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


#: Beams on either side of a return searched for a neighbouring return (2: a neighbour
#: survives one dropped beam between them).
ISOLATED_WINDOW = 2


def isolated_returns(scan: LaserScan, gap_m: float, window: int = ISOLATED_WINDOW
                     ) -> np.ndarray:
    """Which beams hold an isolated return, bool (N,).

    Beam k's return (finite, >= range_min) is isolated when no return among beams
    k +- 1..``window`` lies within ``gap_m + 2 r_k j dtheta`` of it (j beams apart,
    dtheta the beam spacing; the second term is twice the spacing of points on a surface
    facing the lidar at r_k, so a surface seen up to 60 deg off its normal keeps its
    points) and none of them is nearer than it: a lone return beside a nearer one may be
    the sliver of an obstacle that a nearer body hides (paper-experiment's cylinder behind
    the leader, seen by F2 at 4.1 m in one beam), while a spurious return is short, in
    front of what its neighbours see. Beams wrap around when the scan covers the full
    circle.

    Args:
        scan: the scan.
        gap_m: the distance allowance at zero range, m (> 0).
        window: beams searched on either side (>= 1).
    """
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    r = np.asarray(scan.ranges, dtype=float)
    n = r.shape[0]
    ok = np.isfinite(r) & (r >= scan.range_min)
    full = abs(n * scan.angle_increment - 2.0 * math.pi) < 1e-6
    # Only returns can be isolated, and most beams of a scan see nothing: test the
    # returns alone against their neighbours (the same arithmetic, element for element).
    idx = np.flatnonzero(ok)
    rk = r[idx]
    # every neighbour offset at once, one row per shift (j, -j for j = 1..window)
    js = np.repeat(np.arange(1, min(window, n - 1) + 1), 2)
    shifts = js * np.tile([1, -1], js.size // 2)
    dth = (js * scan.angle_increment)[:, None]
    cos_j = np.array([[math.cos(v)] for v in dth[:, 0]]).reshape(-1, 1)
    src = idx[None, :] - shifts[:, None]  # the beam np.roll(r, shift) puts at each return
    if full:
        src %= n
        valid = ok[src]
    else:  # no wrap: beams shifted in from past either end do not exist
        inside = (src >= 0) & (src < n)
        src = np.clip(src, 0, n - 1)
        valid = inside & ok[src]
    other = r[src]
    with np.errstate(invalid="ignore"):
        d2 = rk * rk + other * other - 2.0 * rk * other * cos_j
        near = np.any(valid & ((d2 <= (gap_m + 2.0 * rk * dth) ** 2) | (other < rk)),
                      axis=0)
    out = np.zeros(n, dtype=bool)
    out[idx] = ~near
    return out


def obstacle_points(scan: LaserScan, robot_xy: np.ndarray | None = None,
                    body_radius_m: float | np.ndarray = 0.2, margin_m: float = 0.1,
                    isolated_gap_m: float = 0.0) -> np.ndarray:
    """Obstacle points of a scan in the body frame, isolated returns and robots removed,
    shape (M, 2), m.

    Args:
        scan: the robot's own scan.
        robot_xy: estimated positions of the other robots in this robot's body frame,
            shape (K, 2), m, or None.
        body_radius_m, margin_m: see :func:`remove_robot_points`.
        isolated_gap_m: drop :func:`isolated_returns` with this allowance, m (0: keep
            every return).
    """
    if isolated_gap_m > 0.0:
        lone = isolated_returns(scan, isolated_gap_m)
        if lone.any():
            ranges = scan.ranges.copy()
            ranges[lone] = math.inf
            scan = LaserScan(scan.t_s, scan.angle_min, scan.angle_max, scan.angle_increment,
                             scan.range_min, scan.range_max, ranges)
    pts = scan.points()
    if robot_xy is None:
        return pts
    return remove_robot_points(pts, robot_xy, body_radius_m, margin_m)
