"""Truth geometry of a run: distances to obstacles, the formation polygon, payload height.

Everything here is computed from GROUND TRUTH (the logged truth poses and the scenario's
obstacles), vectorised over N query points / segments, and shared by the summary
(:mod:`vision_transport.eval.metrics.summary`) and the plots
(:mod:`vision_transport.eval.views.plots`).

- Obstacle distance: robot centre to the nearest obstacle *surface* (cylinder:
  ``|c - p| - r``; box: point-to-rotated-rectangle distance; 0 inside).
- Link distance: exact distance from a polygon edge L_ij to the nearest obstacle surface
  (0 when the segment meets the obstacle). The formation polygon is the control
  package's (``control.formation``) on the desired positions: leader (0, 0), follower k
  at (-s_k, q_k).
- Formation scale bounds r-/r+: Section II-B for the scenario's cable geometry, through the
  one Scenario -> payload geometry adapter ``formation_geometry``.

Payload height (Section II-B) on the actual formation: the payload is taken as centred under
the centroid of all robot positions (for the paper's formation: the formation circle's
centre), and it hangs as low as its cables allow. Robot i at horizontal distance R_i from
that centre allows a depth ``sqrt(l^2 - (R_i - R_s)^2)`` below the attachment height; the
cable with the largest ``|R_i - R_s|`` (in practice the robot farthest from the centre)
is the taut one and sets the height, so the height formula is applied with R_f replaced by that
robot's R_i: ``h_p = d - h0 - sqrt(max(0, l^2 - max_i (R_i - R_s)^2))``. When
``|R_i - R_s| > l`` the cable would be stretched; the root is clamped at 0 and the stretch
shows up as a formation-scale (2a, r+) violation instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vision_transport.config import ObstacleConfig, Scenario
from vision_transport.config.control_params import followers_sq, formation_geometry
from vision_transport.control import formation  # slots and polygon edges, defined once
from vision_transport.eval.rundir.read import RunLog

# ---------------------------------------------------------------------------------------
# Distances to obstacles

def _to_box_frame(points: np.ndarray, ob: ObstacleConfig) -> np.ndarray:
    c, s = math.cos(ob.yaw_rad), math.sin(ob.yaw_rad)
    d = points - np.array([ob.x_m, ob.y_m])
    return np.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]), axis=-1)


def _point_rect_distance(p: np.ndarray, hx: float, hy: float) -> np.ndarray:
    """Distance of points p (box frame, (..., 2)) to the axis-aligned rectangle; 0 inside."""
    dx = np.maximum(np.abs(p[..., 0]) - hx, 0.0)
    dy = np.maximum(np.abs(p[..., 1]) - hy, 0.0)
    return np.hypot(dx, dy)


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points p to segments [a, b]; all (..., 2) broadcastable; m."""
    ab = b - a
    denom = np.sum(ab * ab, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(denom > 0.0, np.sum((p - a) * ab, axis=-1) / denom, 0.0)
    u = np.clip(u, 0.0, 1.0)
    closest = a + u[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def _segment_hits_rect(a: np.ndarray, b: np.ndarray, hx: float, hy: float) -> np.ndarray:
    """Whether segments [a, b] (box frame, (N, 2)) meet the rectangle (Liang-Barsky)."""
    d = b - a
    lo = np.zeros(a.shape[0])
    hi = np.ones(a.shape[0])
    ok = np.ones(a.shape[0], dtype=bool)
    for axis, h in ((0, hx), (1, hy)):
        da, aa = d[:, axis], a[:, axis]
        parallel = np.abs(da) < 1e-15
        ok &= ~parallel | (np.abs(aa) <= h)
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-h - aa) / da
            t2 = (h - aa) / da
        tmin = np.where(parallel, -np.inf, np.minimum(t1, t2))
        tmax = np.where(parallel, np.inf, np.maximum(t1, t2))
        lo = np.maximum(lo, tmin)
        hi = np.minimum(hi, tmax)
    return ok & (lo <= hi)


def point_obstacle_distance(points: np.ndarray, ob: ObstacleConfig) -> np.ndarray:
    """Distance of points (N, 2) to one obstacle's surface, m, shape (N,); 0 inside."""
    points = np.asarray(points, dtype=float)
    if ob.shape == "cylinder":
        d = np.linalg.norm(points - np.array([ob.x_m, ob.y_m]), axis=-1) - ob.radius_m
        return np.maximum(d, 0.0)
    return _point_rect_distance(_to_box_frame(points, ob), ob.size_x_m / 2, ob.size_y_m / 2)


def segment_obstacle_distance(a: np.ndarray, b: np.ndarray, ob: ObstacleConfig) -> np.ndarray:
    """Exact distance of segments [a, b] (each (N, 2)) to one obstacle, m, (N,); 0 if hit."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if ob.shape == "cylinder":
        centre = np.array([ob.x_m, ob.y_m])
        return np.maximum(point_segment_distance(centre, a, b) - ob.radius_m, 0.0)
    hx, hy = ob.size_x_m / 2, ob.size_y_m / 2
    a_b, b_b = _to_box_frame(a, ob), _to_box_frame(b, ob)
    # Two disjoint convex sets are closest at a vertex of one of them: the segment's end
    # points against the rectangle, or the rectangle's corners against the segment.
    best = np.minimum(_point_rect_distance(a_b, hx, hy), _point_rect_distance(b_b, hx, hy))
    for cx, cy in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)):
        best = np.minimum(best, point_segment_distance(np.array([cx, cy]), a_b, b_b))
    return np.where(_segment_hits_rect(a_b, b_b, hx, hy), 0.0, best)


def obstacle_distance(points: np.ndarray, obstacles: Sequence[ObstacleConfig]) -> np.ndarray:
    """Distance of points (N, 2) to the nearest obstacle surface, m, (N,); inf if none."""
    points = np.asarray(points, dtype=float)
    out = np.full(points.shape[0], math.inf)
    for ob in obstacles:
        out = np.minimum(out, point_obstacle_distance(points, ob))
    return out


def link_obstacle_distance(a: np.ndarray, b: np.ndarray,
                           obstacles: Sequence[ObstacleConfig]) -> np.ndarray:
    """Distance of segments [a, b] ((N, 2) each) to the nearest obstacle, m, (N,)."""
    out = np.full(np.asarray(a).shape[0], math.inf)
    for ob in obstacles:
        out = np.minimum(out, segment_obstacle_distance(a, b, ob))
    return out


# ---------------------------------------------------------------------------------------
# Analytic ray distances (the truth a lidar scan is checked against)


def ray_distance_cylinder(origin: np.ndarray, dirs: np.ndarray, ob: ObstacleConfig
                          ) -> np.ndarray:
    """Distance along unit rays ``origin + s * dirs`` to a cylinder's circle, shape (N,), m.

    ``inf`` where the ray misses (or the origin is inside).
    """
    oc = np.asarray(origin, float) - np.array([ob.x_m, ob.y_m])
    b = dirs @ oc
    c = oc @ oc - ob.radius_m ** 2
    disc = b * b - c
    with np.errstate(invalid="ignore"):
        s = -b - np.sqrt(disc)
    return np.where((disc >= 0.0) & (s > 0.0), s, np.inf)


def ray_distance_box(origin: np.ndarray, dirs: np.ndarray, ob: ObstacleConfig) -> np.ndarray:
    """Distance along unit rays to a yawed box's rectangle (slab method), shape (N,), m."""
    c, s = math.cos(ob.yaw_rad), math.sin(ob.yaw_rad)
    R = np.array([[c, -s], [s, c]])
    o = R.T @ (np.asarray(origin, float) - np.array([ob.x_m, ob.y_m]))
    d = dirs @ R  # rows: R^T d
    half = np.array([ob.size_x_m / 2.0, ob.size_y_m / 2.0])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.where((t_near <= t_far) & (t_near > 0.0), t_near, np.inf)


def analytic_ranges(origin: np.ndarray, angles_world: np.ndarray,
                    obstacles: Sequence[ObstacleConfig]) -> np.ndarray:
    """Nearest obstacle along each ray from ``origin`` (2,), angles in G, shape (N,), m."""
    dirs = np.column_stack((np.cos(angles_world), np.sin(angles_world)))
    best = np.full(dirs.shape[0], np.inf)
    for ob in obstacles:
        f = ray_distance_cylinder if ob.shape == "cylinder" else ray_distance_box
        best = np.minimum(best, f(origin, dirs, ob))
    return best


# ---------------------------------------------------------------------------------------
# Formation


def desired_positions(scenario: Scenario) -> np.ndarray:
    """Desired positions in the leader frame, (n + 1, 2): leader (0, 0), follower (-s, q)."""
    return formation.formation_slots(followers_sq(scenario))


def curvilinear_positions(scenario: Scenario) -> np.ndarray:
    """Curvilinear displacements c, (n + 1, 2): leader (0, 0), follower (s_k, q_k)."""
    return np.vstack((np.zeros((1, 2)), followers_sq(scenario)))


def desired_pair_distances(scenario: Scenario) -> np.ndarray:
    """||c_i - c_j|| for every robot pair, (n + 1, n + 1), m: the control package's
    (:func:`vision_transport.control.formation.desired_pair_distances`), which the
    leader's formation wait uses too."""
    return formation.desired_pair_distances(followers_sq(scenario))


def polygon_edges(scenario: Scenario) -> list[tuple[int, int]]:
    """Edges (i, j), i < j, of the formation polygon (robot indices, 0 = leader), sorted.

    The control package's polygon of the desired positions
    (:func:`vision_transport.control.formation.polygon_edges`): one edge for a leader and
    one follower.
    """
    return formation.polygon_edges(followers_sq(scenario))


def scale_bounds(scenario: Scenario) -> tuple[float, float]:
    """(r_minus, r_plus) of Section II-B for the scenario's formation geometry."""
    geom = formation_geometry(scenario)
    return float(geom.r_minus), float(geom.r_plus)


_SQUARE_SAFE = 1e150
"""Below this magnitude a float's square is finite (the largest float is about 1.8e308)."""


def cable_depth(cable_length_m: float, lean_m: np.ndarray) -> np.ndarray:
    """``sqrt(max(0, l^2 - lean^2))``, m: how far below its attachment a taut cable of
    length l reaches when its ends are ``lean`` apart horizontally; same shape as lean.

    Never raises: for ordinary lengths it is the plain formula; for a length whose square
    overflows (``l >= 1e150``, ``inf``) it is the same root as
    ``sqrt(l - lean) * sqrt(l + lean)``, which stays finite where ``l^2`` would not (an
    infinite cable reaches infinitely deep); a NaN length or lean gives NaN.
    """
    l = float(cable_length_m)
    lean = np.asarray(lean_m, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        if abs(l) < _SQUARE_SAFE:
            return np.sqrt(np.maximum(l ** 2 - lean ** 2, 0.0))
        depth = np.sqrt(np.maximum(l - lean, 0.0)) * np.sqrt(l + lean)
    return np.where(lean >= l, 0.0, depth)


def payload_height(xy: np.ndarray, scenario: Scenario) -> np.ndarray:
    """Payload clearance h_p, m, (T,), from Section II-B on the actual formation.

    Args:
        xy: truth positions of all robots, (T, n + 1, 2).

    See the module docstring for the choice of centre and radius; :func:`cable_depth`
    for a cable too long to square (``-inf`` for an infinitely long one).
    """
    f = scenario.formation
    centre = np.nanmean(xy, axis=1, keepdims=True)
    radius = np.linalg.norm(xy - centre, axis=-1)
    lean = np.nanmax(np.abs(radius - f.suspension_radius_m), axis=1)
    return f.attach_height_m - f.payload_height_m - cable_depth(f.cable_length_m, lean)


# ---------------------------------------------------------------------------------------
# Truth evaluation shared by the summary and the plots

@dataclass(frozen=True)
class TruthGeometry:
    """Per-step truth distances of a run (see the module docstring for definitions).

    Attributes:
        rho_o: robot-to-obstacle distance, m, (T, n + 1).
        rho_l: follower link distance (min over its polygon edges), m, (T, n + 1); column
            0 (leader) is NaN.
        pair_dist: inter-robot distances, m, (T, n + 1, n + 1); diagonal NaN.
        edges: polygon edges (i, j).
        neighbours: Q_i for each robot index.
    """

    rho_o: np.ndarray
    rho_l: np.ndarray
    pair_dist: np.ndarray
    edges: list[tuple[int, int]]
    neighbours: list[list[int]]


def truth_geometry(log: RunLog, scenario: Scenario) -> TruthGeometry:
    """Recompute rho_io, rho_il and ||p_i - p_j|| from the logged truth poses."""
    xy = log.xy
    T, R = xy.shape[0], xy.shape[1]
    obstacles = scenario.obstacles
    rho_o = obstacle_distance(xy.reshape(-1, 2), obstacles).reshape(T, R)
    rho_o = np.where(np.isnan(xy[..., 0]), math.nan, rho_o)
    edges = polygon_edges(scenario) if R > 1 else []
    edge_dist = {}
    for i, j in edges:
        d = link_obstacle_distance(xy[:, i], xy[:, j], obstacles)
        edge_dist[(i, j)] = np.where(np.isnan(xy[:, i, 0] + xy[:, j, 0]), math.nan, d)
    neighbours: list[list[int]] = [[] for _ in range(R)]
    for i, j in edges:
        neighbours[i].append(j)
        neighbours[j].append(i)
    rho_l = np.full((T, R), math.nan)
    for i in range(1, R):
        own = [edge_dist[e] for e in edges if i in e]
        if own:
            rho_l[:, i] = np.min(np.stack(own), axis=0)
    diff = xy[:, :, None, :] - xy[:, None, :, :]
    pair = np.linalg.norm(diff, axis=-1)
    idx = np.arange(R)
    pair[:, idx, idx] = math.nan
    return TruthGeometry(rho_o=rho_o, rho_l=rho_l, pair_dist=pair, edges=edges,
                         neighbours=neighbours)



__all__ = [
    "TruthGeometry", "analytic_ranges", "cable_depth", "curvilinear_positions",
    "desired_pair_distances",
    "desired_positions", "link_obstacle_distance", "obstacle_distance", "payload_height",
    "point_obstacle_distance", "point_segment_distance", "polygon_edges",
    "ray_distance_box", "ray_distance_cylinder", "scale_bounds",
    "segment_obstacle_distance", "truth_geometry",
]
