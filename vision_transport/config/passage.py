"""How wide a passage a formation needs, and distances to obstacles (pure geometry, numpy).

Used by the layout generator (:mod:`vision_transport.config.layout`, which re-exports
these names) and by the leader's parameters (the width gap steering asks for).

How wide a passage the formation needs (:func:`passage_widths`), per side of the leader's
path (the formation translated sideways, heading along the passage):

- the leader: ``leader.d_t_m - 2 v~/omega~`` (Algorithm 1's guidance keeps it that far
  from obstacles, DESIGN.md) and at least its body radius;
- each follower: its lateral offset ``q`` plus ``preservation.d_o_m`` ((2b): rho_io is
  measured from the robot's centre, so the body radius counts only where it exceeds d_o);
- the formation polygon's edges ((2d)): the robots' extreme offset plus
  ``preservation.d_l_m``.

The *hard* width ``formation_m`` is the sum of the two sides' largest needs; the *margins*
of "the formation plus its margins" are therefore the constraint distances d_o, d_l and the
leader's guidance clearance, not the Q bands (with the bands included the formation would
never need to enter them, which is what the benchmark is for). The minimum passage is
``W = formation_m + layout.min_gap_m``. ``band_m`` is the same sum with d_o + gamma_obstacle
and d_l + gamma_link for the followers: through a passage narrower than ``band_m`` no
sideways placement of the formation keeps (2b) and (2d) out of their Q bands.

Two more widths leave out the leader's guidance clearance and count the leader's own
``leader.d_o_m`` instead (eq. (5)'s speed scale is zero within it, so no passage narrower
than twice it can be driven): ``nominal_m``, the formation at its nominal slots, and
``scaled_m``, the formation shrunk to r- of Section II-B (every follower's offset ``q``
times r-). ``scaled_m`` is the width of the disc the layout families' solvability check
slides from start to goal (:mod:`vision_transport.config.families`); through a passage
between the two the team must scale to pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision_transport.config.schema import ObstacleConfig, Scenario
from vision_transport.control.payload import payload_geometry

#: The band stratum's passages stay this much below band_m, m: more than the gate's slack
#: and the rounding add to the drawn width.
BAND_MARGIN_M = 0.01
#: Grid resolution of :func:`passage_width`, m (coarser when the corridor is large).
GRID_M = 0.1
#: At most this many grid points in :func:`passage_width`.
GRID_MAX_CELLS = 120_000


@dataclass(frozen=True)
class PassageWidths:
    """How wide a passage the formation needs, m (module docstring).

    Attributes:
        leader_clearance_m: d_t - 2 v~/omega~ of the leader's guidance.
        left_m, right_m: the hard need left and right of the leader's path.
        formation_m: left_m + right_m (the formation plus its margins).
        min_gap_m: ``layout.min_gap_m``.
        min_m: W = formation_m + min_gap_m, the narrowest passage a layout may have.
        band_m: below this width (2b) or (2d) must enter its Q band.
        r_minus: r- of Section II-B, the smallest formation scale (dimensionless).
        nominal_m: the nominal formation with d_o, d_l and the leader's own d_o (module
            docstring), m.
        scaled_m: the same with every follower's q times r-: the solvability disc, m.
    """

    leader_clearance_m: float
    left_m: float
    right_m: float
    formation_m: float
    min_gap_m: float
    min_m: float
    band_m: float
    r_minus: float = 1.0
    nominal_m: float = 0.0
    scaled_m: float = 0.0

    @property
    def band_reachable(self) -> bool:
        """Whether a passage can be at least W wide and still narrower than band_m (by
        :data:`BAND_MARGIN_M`)."""
        return self.min_m < self.band_m - BAND_MARGIN_M


def passage_widths(sc: Scenario) -> PassageWidths:
    """The passage widths of ``sc``'s robots and gains (module docstring), m."""
    ld, pv, fm = sc.leader, sc.preservation, sc.formation
    lead = max(ld.d_t_m - 2.0 * ld.v_tilde_mps / ld.omega_tilde_radps, 0.0)

    def need(side: float, d_o: float, d_l: float, lead_m: float, scale: float = 1.0
             ) -> float:
        q = [0.0] + [scale * f.q_m for f in sc.followers]
        followers = [side * scale * f.q_m + max(d_o, f.body_radius_m) for f in sc.followers]
        return max([lead_m, ld.body_radius_m, max(side * v for v in q) + d_l, *followers])

    left, right = need(1.0, pv.d_o_m, pv.d_l_m, lead), need(-1.0, pv.d_o_m, pv.d_l_m, lead)
    band = (need(1.0, pv.d_o_m + pv.gamma_obstacle_m, pv.d_l_m + pv.gamma_link_m, lead)
            + need(-1.0, pv.d_o_m + pv.gamma_obstacle_m, pv.d_l_m + pv.gamma_link_m, lead))
    r_minus = min(payload_geometry(fm.cable_length_m, fm.attach_height_m, fm.payload_height_m,
                                   fm.h_min_m, fm.suspension_radius_m,
                                   fm.formation_radius_m).r_minus, 1.0)
    nominal = sum(need(side, pv.d_o_m, pv.d_l_m, ld.d_o_m) for side in (1.0, -1.0))
    scaled = sum(need(side, pv.d_o_m, pv.d_l_m, ld.d_o_m, r_minus) for side in (1.0, -1.0))
    gap = sc.layout.min_gap_m
    return PassageWidths(leader_clearance_m=lead, left_m=left, right_m=right,
                         formation_m=left + right, min_gap_m=gap, min_m=left + right + gap,
                         band_m=band, r_minus=r_minus, nominal_m=nominal, scaled_m=scaled)


class RouteFrame:
    """The route frame: station t along start -> goal, lateral y to its left (m).

    Attributes:
        length: the route's length, m. u, n: unit vectors along and to the left of it,
            (2,). yaw: the route's direction in G, rad.
    """

    def __init__(self, goal: np.ndarray) -> None:
        self.length = float(np.hypot(*goal))
        self.u = goal / self.length
        self.n = np.array([-self.u[1], self.u[0]])
        self.yaw = math.atan2(self.u[1], self.u[0])

    def world(self, t: float, y: float) -> tuple[float, float]:
        p = t * self.u + y * self.n
        return float(p[0]), float(p[1])


# ---------------------------------------------------------------------------------------
# Distances (surface distances, m; 0 inside)


def _to_box(points: np.ndarray, ob: ObstacleConfig) -> np.ndarray:
    c, s = math.cos(ob.yaw_rad), math.sin(ob.yaw_rad)
    d = np.asarray(points, dtype=float) - np.array([ob.x_m, ob.y_m])
    return np.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]), axis=-1)


def _rect(p: np.ndarray, hx: float, hy: float) -> np.ndarray:
    return np.hypot(np.maximum(np.abs(p[..., 0]) - hx, 0.0),
                    np.maximum(np.abs(p[..., 1]) - hy, 0.0))


def point_distance(points: np.ndarray, ob: ObstacleConfig) -> np.ndarray:
    """Distance of points (N, 2) to the surface of ``ob``, m, (N,); 0 inside."""
    points = np.asarray(points, dtype=float)
    if ob.shape == "cylinder":
        d = np.hypot(points[..., 0] - ob.x_m, points[..., 1] - ob.y_m) - ob.radius_m
        return np.maximum(d, 0.0)
    return _rect(_to_box(points, ob), ob.size_x_m / 2, ob.size_y_m / 2)


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    denom = float(ab @ ab)
    u = np.clip(((p - a) @ ab) / denom, 0.0, 1.0) if denom > 0 else np.zeros(len(p))
    return np.linalg.norm(p - (a + u[:, None] * ab), axis=-1)


def segment_distance(a: np.ndarray, b: np.ndarray, ob: ObstacleConfig) -> float:
    """Exact distance of the segment [a, b] (each (2,)) to the surface of ``ob``, m; 0 if
    they meet."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if ob.shape == "cylinder":
        return max(float(_point_segment(np.array([[ob.x_m, ob.y_m]]), a, b)[0])
                   - ob.radius_m, 0.0)
    hx, hy = ob.size_x_m / 2, ob.size_y_m / 2
    ab = _to_box(np.stack((a, b)), ob)
    # Liang-Barsky: does the segment enter the rectangle?
    d, lo, hi = ab[1] - ab[0], 0.0, 1.0
    for k, h in ((0, hx), (1, hy)):
        if abs(d[k]) < 1e-15:
            if abs(ab[0, k]) > h:
                lo, hi = 1.0, 0.0
        else:
            t1, t2 = (-h - ab[0, k]) / d[k], (h - ab[0, k]) / d[k]
            lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
    if lo <= hi:
        return 0.0
    # Disjoint convex sets are closest at a vertex of one of them.
    corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return float(min(_rect(ab, hx, hy).min(), _point_segment(corners, ab[0], ab[1]).min()))


def route_clearance(goal_xy: tuple[float, float], obstacles: tuple[ObstacleConfig, ...]
                    ) -> float:
    """Smallest distance from the start-goal segment to any obstacle surface, m (inf if
    there are none): a disc of twice this diameter slides from start to goal."""
    a, b = np.zeros(2), np.asarray(goal_xy, dtype=float)
    return min((segment_distance(a, b, ob) for ob in obstacles), default=math.inf)


def _corners(ob: ObstacleConfig) -> np.ndarray:
    """A box's four corners in G, (4, 2), m."""
    hx, hy = ob.size_x_m / 2, ob.size_y_m / 2
    c, s = math.cos(ob.yaw_rad), math.sin(ob.yaw_rad)
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([ob.x_m, ob.y_m])


def obstacle_gap(a: ObstacleConfig, b: ObstacleConfig) -> float:
    """Surface-to-surface distance of two obstacles, m (exact; 0 if they meet)."""
    if a.shape == "cylinder":
        return max(float(point_distance(np.array([[a.x_m, a.y_m]]), b)[0]) - a.radius_m,
                   0.0)
    if b.shape == "cylinder":
        return obstacle_gap(b, a)
    # Two disjoint rectangles are closest between an edge of one and the other.
    ca, cb = _corners(a), _corners(b)
    return min(min(segment_distance(ca[k], ca[(k + 1) % 4], b) for k in range(4)),
               min(segment_distance(cb[k], cb[(k + 1) % 4], a) for k in range(4)))


def narrowest_gap(goal_xy: tuple[float, float], obstacles: tuple[ObstacleConfig, ...],
                  corridor_m: float, floor_m: float) -> float:
    """The narrowest gap between two obstacles in the corridor that is at least
    ``floor_m`` wide, m (inf if there is none).

    The gaps a robot may drive through, whichever route it takes: the obstacles within
    ``corridor_m`` of the start-goal segment (for the families, which place every
    obstacle there, all of them), without the gaps narrower than ``floor_m`` (pieces of
    one wall, gaps the formation does not fit). Unlike :func:`passage_width` (the widest
    route's bottleneck) this bounds how slowly eq. (5) may let the leader go on the route
    it does take; it is conservative, since it counts gaps the leader never enters.
    """
    goal = np.asarray(goal_xy, dtype=float)
    near = [ob for ob in obstacles
            if segment_distance(np.zeros(2), goal, ob) <= corridor_m]
    gaps = [g for i, a in enumerate(near) for b in near[i + 1:]
            if (g := obstacle_gap(a, b)) >= floor_m]
    return min(gaps, default=math.inf)


def bounding_radius(ob: ObstacleConfig) -> float:
    """Radius of the smallest circle about ``ob``'s centre that holds it, m."""
    return ob.radius_m if ob.shape == "cylinder" else math.hypot(ob.size_x_m, ob.size_y_m) / 2


def passage_width(goal_xy: tuple[float, float], obstacles: tuple[ObstacleConfig, ...],
                  corridor_m: float, resolution_m: float = GRID_M) -> float:
    """Width of the widest passage from the start to the goal inside the corridor, m.

    Independent of how the layout was built: the clearance (distance to the nearest
    obstacle surface) on a grid of points within ``corridor_m`` of the start-goal segment
    (the corridor's edge is not an obstacle, only a limit on where the path runs), then
    the 4-connected path from the start's point to the goal's whose smallest clearance is
    largest (points added in order of falling clearance, union-find, until start and goal
    join); the width is twice that clearance. The grid's axes run along and across the
    route, with a row on the route itself, so the middle of a passage across it is
    sampled. The true widest passage is at most ``sqrt(2) x resolution`` wider (the
    clearance is 1-Lipschitz). inf without obstacles.

    Args:
        goal_xy: the goal in G, m. obstacles: the field. corridor_m: the corridor, m.
        resolution_m: grid spacing, m (coarsened to at most :data:`GRID_MAX_CELLS` points).
    """
    if not obstacles:
        return math.inf
    goal = np.asarray(goal_xy, dtype=float)
    frame = RouteFrame(goal)
    r = max(corridor_m, resolution_m)
    h = max(resolution_m, math.sqrt((frame.length + 2 * r) * 2 * r / GRID_MAX_CELLS))
    ts = np.arange(-r, frame.length + r + h / 2, h)
    k = int(math.floor(r / h))
    ys = h * np.arange(-k, k + 1)
    gt, gy = np.meshgrid(ts, ys)  # (ny, nt): rows across the route, row k on it
    pts = gt.ravel()[:, None] * frame.u + gy.ravel()[:, None] * frame.n
    inside = _point_segment(pts, np.zeros(2), goal) <= r + 1e-9
    clear = np.full(pts.shape[0], math.inf)
    for ob in obstacles:
        clear = np.minimum(clear, point_distance(pts, ob))
    clear[~inside] = -math.inf
    nt = ts.size
    start = int(np.argmin(np.hypot(*pts.T)))
    end = int(np.argmin(np.hypot(*(pts - goal).T)))
    parent = np.arange(pts.shape[0])
    active = np.zeros(pts.shape[0], dtype=bool)

    def find(i: int) -> int:
        root = i
        while parent[root] != root:
            root = parent[root]
        while parent[i] != root:
            parent[i], i = root, parent[i]
        return root

    order = np.argsort(-clear, kind="stable")
    for i in order[: int(inside.sum())]:
        i = int(i)
        active[i] = True
        row, col = divmod(i, nt)
        for j, ok in ((i - 1, col > 0), (i + 1, col < nt - 1), (i - nt, row > 0),
                      (i + nt, i + nt < pts.shape[0])):
            if ok and active[j]:
                ri, rj = find(i), find(j)
                if ri != rj:
                    parent[ri] = rj
        if active[start] and active[end] and find(start) == find(end):
            return 2.0 * float(clear[i])
    return 0.0
