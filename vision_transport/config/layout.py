"""Seeded random layouts (``[layout] kind = "random"``): a goal and an obstacle field with a
free passage the formation fits through, guaranteed by construction and checked.

Pure geometry (numpy); the widths a formation needs and the distances are in
:mod:`vision_transport.config.passage` (re-exported here). The loader draws a random
layout while a scenario is loaded (:func:`resolve_layout`).

Frames: the world frame G (start at the origin, the leader heading +x, follower k's start
slot at (-s_k, q_k)). The goal is drawn at distance D in [goal_distance_min_m,
goal_distance_max_m] and bearing b in [goal_bearing_min_rad, goal_bearing_max_rad] (b = pi
is straight behind the formation). The *route* is the segment from the start to the goal;
station t along it and lateral y (left positive) are the layout's own coordinates.

Construction (:func:`generate_layout`; W and band_m as in
:mod:`vision_transport.config.passage`), every draw from ``numpy.random.default_rng``
streams spawned from ``layout.seed`` (the goal's draws do not depend on the robots):

1. The narrowest passage G. Even layout seeds draw G uniform in [W, band_m - 1 cm] (when
   that is not empty), odd seeds uniform in [max(W, band_m), max(W, band_m) + max(1 m,
   W / 2)]; so of layout seeds 0..N-1, ceil(N/2) have a route narrower than band_m by
   construction (wherever the gate of step 2 could be built). G is capped so that an
   obstacle of the smallest size still fits beside the passage with its centre within
   ``corridor_m`` of the route.
2. A gate: at a station drawn in the middle half of the route, two obstacles whose nearest
   surfaces are G/2 to either side of the route, then walls of further obstacles on the
   same cross line, each overlapping the previous by 1 cm, out to ``corridor_m`` (centres
   within the corridor). The two count in the obstacle budget (count drawn in
   [obstacles_min, obstacles_max]); the walls come on top of it, so that a gate can
   close the corridor. A station is redrawn (up to :data:`TRIES` times) until the walls
   close the corridor clear of the start and goal zones; only where none does is the
   gate left open at its first fitting station. Within the corridor the formation can
   only pass a closed gate through its gap; outside it, round the walls' ends, so the
   corridor should be wide against the leader's d_t (paper-sim's ``[layout]`` has 8 m
   for its d_t of 4.5 m).
3. The rest of the obstacles anywhere in the corridor (centre within ``corridor_m`` of the
   route, its projection between start and goal), at least G/2 from the route, not
   overlapping another obstacle's bounding circle.
4. Every obstacle keeps ``clear_start_m`` from the start and from every follower's start
   slot (rotated over ``variation.leader_heading_rad`` and widened by
   ``variation.position_m`` when ``[variation]`` is on) and ``clear_goal_m`` from the goal
   (surface distances).

Since no obstacle comes closer than G/2 >= W/2 to the route, a disc of diameter W slides
from the start to the goal along it: the passage guarantee. :func:`generate_layout` checks
it with the exact segment distance (:func:`route_clearance`) and raises if it fails (a bug,
not bad input); :func:`passage_width` measures the widest route independently, on a grid
inside the corridor (bottleneck of the max-min clearance path).

Duration: ``scenario.duration_s`` becomes ``ceil(4 D / v~ + |b| / omega~ + 2 d_t /
(phi(G / 2) v~) + 30 s)``: the straight run at 25 % of the leader's speed bound (on
generated layouts the leader averages well below v~: it slows within d_t of obstacles
and detours), the turn to the goal's bearing at omega~, the 2 d_t either side of the
narrowest passage G at the speed eq. (5) gives in its middle (phi(rho) = (rho - d_o) /
(d_t - d_o), floored at :data:`GATE_PHI_MIN`), and 30 s. A run ends ``settle_s`` after
the goal anyway, so the slack only costs time where the leader is slow. A duration given
explicitly (``--set``/``--duration``) is kept, see :func:`resolve_layout`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from vision_transport.config.passage import (
    BAND_MARGIN_M,
    GRID_M,
    GRID_MAX_CELLS,
    PassageWidths,
    RouteFrame,
    bounding_radius,
    passage_width,
    passage_widths,
    point_distance,
    route_clearance,
    segment_distance,
)
from vision_transport.config.schema import LayoutConfig, ObstacleConfig, Scenario
from vision_transport.control.leader import speed_scale
from vision_transport.errors import ConfigError, VisionTransportError

__all__ = [
    "BAND_MARGIN_M", "GRID_M", "GRID_MAX_CELLS", "Layout", "PassageWidths", "RouteFrame",
    "describe", "generate_layout", "layout_duration", "passage_width", "passage_widths",
    "point_distance", "resolve_layout", "route_clearance", "segment_distance",
]

#: Consecutive wall obstacles overlap by this much on the gate's cross line, m, so no gap
#: is left between them by rounding.
WALL_OVERLAP_M = 0.01
#: The gate's first obstacles stand this much beyond G/2, m: the written coordinates are
#: rounded to 1 mm (:data:`ROUND_M`) and must not eat into the passage.
GATE_SLACK_M = 0.002
#: Coordinates and sizes are rounded to this, m (rad for yaw: 1e-4).
ROUND_M = 1e-3
#: Floor of eq. (5)'s speed scale in :func:`layout_duration`'s gate term (a passage
#: whose middle is within d_o of its sides would stop the leader for good).
GATE_PHI_MIN = 0.05
#: Placement attempts per scattered obstacle and per gate station.
TRIES = 300

@dataclass(frozen=True)
class Layout:
    """One generated layout.

    Attributes:
        seed: ``layout.seed``.
        goal_xy: the goal in G, m.
        distance_m, bearing_rad: the goal's distance and bearing from the start.
        obstacles: the obstacles (gate and walls first, then the scattered ones).
        gap_m: the narrowest passage along the route, 2 x :func:`route_clearance`
            (inf without obstacles), m.
        stratum: ``"band"`` (G drawn below band_m) or ``"wide"``.
        gate: whether a gate was built; gate_closed: whether its walls reach the corridor's
            edge on both sides.
        walls: how many of ``obstacles`` are the gate's walls (beyond its first two; not
            counted in ``layout.obstacles_min``/``obstacles_max``).
        widths: the formation's :class:`PassageWidths`.
        duration_s: the scenario duration for this goal (module docstring), s.
        split: ``layout.split`` (:func:`generator_seed`).
    """

    seed: int
    goal_xy: tuple[float, float]
    distance_m: float
    bearing_rad: float
    obstacles: tuple[ObstacleConfig, ...]
    gap_m: float
    stratum: str
    gate: bool
    gate_closed: bool
    walls: int
    widths: PassageWidths
    duration_s: float
    split: str = "dev"

    @property
    def needs_band(self) -> bool:
        """The narrowest passage along the route is narrower than ``widths.band_m``."""
        return self.gap_m < self.widths.band_m


# ---------------------------------------------------------------------------------------
# Construction


def _r(x: float, step: float = ROUND_M) -> float:
    return round(round(x / step) * step, 6)


def _start_points(sc: Scenario) -> tuple[np.ndarray, float]:
    """Start positions the obstacles keep ``clear_start_m`` from, (P, 2), and that
    distance (widened by the variation's position error when it is on), m."""
    slots = [(0.0, 0.0)] + [(-f.s_m + f.dx0_m, f.q_m + f.dy0_m) for f in sc.followers]
    var = sc.variation
    radius = sc.layout.clear_start_m
    angles = [0.0]
    if var.enabled:
        radius += var.position_m
        angles = list(np.linspace(-var.leader_heading_rad, var.leader_heading_rad, 9))
    pts = [(c * x - s * y, s * x + c * y) for a in angles
           for c, s in ((math.cos(a), math.sin(a)),) for x, y in slots]
    return np.array(pts, dtype=float), radius


class _Placer:
    """Checks of one layout's obstacles: the route tube, the clear zones, the corridor."""

    def __init__(self, sc: Scenario, frame: RouteFrame, goal: np.ndarray, gap: float) -> None:
        lay = sc.layout
        self.frame, self.goal, self.half_gap = frame, goal, gap / 2
        self.start_pts, self.start_r = _start_points(sc)
        self.goal_r = lay.clear_goal_m
        self.corridor = lay.corridor_m
        self.placed: list[ObstacleConfig] = []
        self.walls = 0

    def clear_of_zones(self, ob: ObstacleConfig) -> bool:
        return (float(point_distance(self.start_pts, ob).min()) >= self.start_r
                and float(point_distance(self.goal[None, :], ob)[0]) >= self.goal_r)

    def clear_of_route(self, ob: ObstacleConfig) -> bool:
        return segment_distance(np.zeros(2), self.goal, ob) >= self.half_gap

    def clear_of_others(self, ob: ObstacleConfig) -> bool:
        r = bounding_radius(ob)
        return all(math.hypot(ob.x_m - o.x_m, ob.y_m - o.y_m) >= r + bounding_radius(o)
                   for o in self.placed)


def _draw_shape(rng: np.random.Generator, lay: LayoutConfig) -> str:
    return "box" if rng.random() < lay.box_fraction else "cylinder"


def _obstacle(frame: RouteFrame, shape: str, t: float, y: float, along: float, lateral: float,
              yaw: float | None = None) -> ObstacleConfig:
    """An obstacle centred at (t, y) of the route frame; ``along``/``lateral`` are the
    half-extents of a box along and across the route (a cylinder: lateral = radius)."""
    x, yy = frame.world(t, y)
    if shape == "cylinder":
        return ObstacleConfig(shape="cylinder", x_m=_r(x), y_m=_r(yy), radius_m=_r(lateral))
    return ObstacleConfig(shape="box", x_m=_r(x), y_m=_r(yy), size_x_m=_r(2 * along),
                          size_y_m=_r(2 * lateral),
                          yaw_rad=_r(frame.yaw if yaw is None else yaw, 1e-4))


def _half_range(lay: LayoutConfig, shape: str) -> tuple[float, float]:
    if shape == "cylinder":
        return lay.radius_min_m, lay.radius_max_m
    return lay.box_side_min_m / 2, lay.box_side_max_m / 2


def _gate_at(rng: np.random.Generator, lay: LayoutConfig, placer: _Placer
             ) -> tuple[list[ObstacleConfig], bool] | None:
    """One try of step 2 at a drawn station: the gate's two obstacles and the walls out to
    the corridor's edge, all clear of the start and goal zones, and whether both walls
    reach it; None where the first two do not fit."""
    frame = placer.frame
    t = float(rng.uniform(0.25, 0.75)) * frame.length
    shapes = [_draw_shape(rng, lay) for _ in range(2)]
    sizes = [_r(float(rng.uniform(*_half_range(lay, s)))) for s in shapes]
    alongs = [_r(float(rng.uniform(*_half_range(lay, "box")))) for _ in range(2)]
    near = placer.half_gap + GATE_SLACK_M
    obs, reach = [], {}
    for side, shape, h, al in zip((1.0, -1.0), shapes, sizes, alongs, strict=True):
        h = _r(min(h, placer.corridor - near))  # centre within the corridor
        if h < _half_range(lay, shape)[0] - 1e-12:
            return None
        obs.append(_obstacle(frame, shape, t, side * (near + h), al, h))
        reach[side] = near + 2 * h
    if not all(placer.clear_of_zones(ob) for ob in obs):
        return None
    closed = True
    for side in (1.0, -1.0):
        while reach[side] < placer.corridor - 1e-9:
            near = reach[side] - WALL_OVERLAP_M
            shape = _draw_shape(rng, lay)
            hmin, hmax = _half_range(lay, shape)
            h = _r(float(rng.uniform(hmin, hmax)))
            # The centre stays in the corridor: the last piece may overlap its neighbour
            # by more than the 1 cm.
            y = min(near + h, placer.corridor)
            ob = _obstacle(frame, shape, t, side * y, _r(float(rng.uniform(
                *_half_range(lay, "box")))), h)
            if not placer.clear_of_zones(ob):
                closed = False  # this wall stops here; the other side goes on
                break
            obs.append(ob)
            reach[side] = y + h
    return obs, closed


def _build_gate(rng: np.random.Generator, sc: Scenario, placer: _Placer
                ) -> tuple[bool, bool]:
    """Gate and walls (module docstring, step 2): the first station of :data:`TRIES`
    whose gate closes the corridor, else the first whose two obstacles fit (its walls
    stop at the clear zones); returns (gate built, both walls reach the corridor's
    edge)."""
    fallback = None
    for _ in range(TRIES):
        got = _gate_at(rng, sc.layout, placer)
        if got is not None and got[1]:
            break
        if got is not None and fallback is None:
            fallback = got
    else:
        if fallback is None:
            return False, False
        got = fallback
    obs, closed = got
    placer.placed.extend(obs)
    placer.walls += len(obs) - 2
    return True, closed


def _scatter(rng: np.random.Generator, sc: Scenario, placer: _Placer, count: int) -> None:
    """Step 3 of the module docstring: ``count`` obstacles anywhere allowed (fewer if
    they do not fit in :data:`TRIES` attempts each)."""
    lay, frame = sc.layout, placer.frame
    for _ in range(count):
        for _ in range(TRIES):
            shape = _draw_shape(rng, lay)
            h = _r(float(rng.uniform(*_half_range(lay, shape))))
            al = _r(float(rng.uniform(*_half_range(lay, "box"))))
            t = float(rng.uniform(0.0, frame.length))
            y = float(rng.uniform(-1.0, 1.0)) * placer.corridor
            yaw = frame.yaw + float(rng.uniform(-math.pi / 2, math.pi / 2))
            ob = _obstacle(frame, shape, t, y, al, h, yaw)
            if (placer.clear_of_route(ob) and placer.clear_of_zones(ob)
                    and placer.clear_of_others(ob)):
                placer.placed.append(ob)
                break


def _smallest_half(lay: LayoutConfig) -> float:
    """The smallest half-extent across the route an obstacle of an allowed shape has, m."""
    shapes = ([] if lay.box_fraction >= 1.0 else ["cylinder"]) + (
        [] if lay.box_fraction <= 0.0 else ["box"])
    return min(_half_range(lay, s)[0] for s in shapes)


def _check_ranges(sc: Scenario, widths: PassageWidths, source: str) -> None:
    """Seed-independent checks of ``[layout]`` against the robots (ConfigError)."""
    lay = sc.layout
    if lay.obstacles_max == 0:
        return
    need = widths.min_m / 2 + GATE_SLACK_M + _smallest_half(lay)
    if lay.corridor_m < need:
        raise ConfigError(source, "layout.corridor_m", (
            f"must be at least {need:.3f} m for these robots: obstacle centres lie within "
            f"it, beside a passage of at least W = {widths.min_m:.3f} m (the formation "
            f"plus its margins {widths.formation_m:.3f} m + layout.min_gap_m)"))


def _draw_gap(rng: np.random.Generator, seed: int, widths: PassageWidths, cap: float
              ) -> tuple[float, str]:
    """The narrowest passage G and its stratum (module docstring, step 1), m."""
    w, band = widths.min_m, widths.band_m
    if seed % 2 == 0 and widths.band_reachable and w < cap:
        return float(rng.uniform(w, min(band - BAND_MARGIN_M, cap))), "band"
    lo = max(w, band)
    hi = max(lo, min(lo + max(1.0, w / 2), cap))
    return float(rng.uniform(lo, hi)), "wide"


def layout_duration(sc: Scenario, distance_m: float, bearing_rad: float,
                    passage_m: float = math.inf) -> float:
    """``ceil(4 D / v~ + |b| / omega~ + 2 d_t / (phi(G / 2) v~) + 30)``, s (module
    docstring); G: ``passage_m``, the narrowest passage (inf: none, phi = 1)."""
    ld = sc.leader
    phi = 1.0 if math.isinf(passage_m) else speed_scale(passage_m / 2, ld.d_o_m, ld.d_t_m)
    gate = 2.0 * ld.d_t_m / (max(phi, GATE_PHI_MIN) * ld.v_tilde_mps)
    return float(math.ceil(4.0 * distance_m / ld.v_tilde_mps
                           + abs(bearing_rad) / ld.omega_tilde_radps + gate + 30.0))


def generate_layout(sc: Scenario, source: str = "<layout>") -> Layout:
    """Draw the layout of ``sc.layout`` for ``sc``'s robots (module docstring).

    Raises:
        ConfigError: the ranges do not fit the robots (``layout.corridor_m`` too narrow
            for any obstacle beside the passage) or fewer than ``layout.obstacles_min``
            obstacles fit (``layout.obstacles_min``).
        VisionTransportError: the passage check failed (a bug of the construction).
    """
    lay = sc.layout
    widths = passage_widths(sc)
    _check_ranges(sc, widths, source)
    goal_rng, gap_rng, obs_rng = (np.random.default_rng(s) for s in
                                  np.random.SeedSequence(generator_seed(lay)).spawn(3))
    distance = float(goal_rng.uniform(lay.goal_distance_min_m, lay.goal_distance_max_m))
    bearing = float(goal_rng.uniform(lay.goal_bearing_min_rad, lay.goal_bearing_max_rad))
    count = int(goal_rng.integers(lay.obstacles_min, lay.obstacles_max + 1))
    goal = np.array([_r(distance * math.cos(bearing)), _r(distance * math.sin(bearing))])
    distance, bearing = float(np.hypot(*goal)), math.atan2(goal[1], goal[0])
    cap = 2.0 * (lay.corridor_m - GATE_SLACK_M - _smallest_half(lay))
    gap, stratum = _draw_gap(gap_rng, lay.seed, widths, cap)
    frame = RouteFrame(goal)
    placer = _Placer(sc, frame, goal, gap)
    gate, closed = _build_gate(obs_rng, sc, placer) if count >= 2 else (False, False)
    _scatter(obs_rng, sc, placer, count - 2 if gate else count)  # the walls on top
    obstacles = tuple(placer.placed)
    counted = len(obstacles) - placer.walls
    if counted < lay.obstacles_min:
        raise ConfigError(source, "layout.obstacles_min", (
            f"layout seed {lay.seed}: only {counted} obstacles fit between start and "
            f"goal (goal {distance:.2f} m away, clear_start_m {lay.clear_start_m:g}, "
            f"clear_goal_m {lay.clear_goal_m:g}, corridor_m {lay.corridor_m:g}); lower it, "
            "or widen the corridor or the goal distance"))
    clearance = route_clearance((float(goal[0]), float(goal[1])), obstacles)
    if clearance < widths.min_m / 2 - 1e-9:
        raise VisionTransportError(
            f"{source}: layout seed {lay.seed}: generated passage {2 * clearance:.3f} m is "
            f"narrower than W = {widths.min_m:.3f} m (generator bug)")
    return Layout(seed=lay.seed, split=lay.split, goal_xy=(float(goal[0]), float(goal[1])),
                  distance_m=distance, bearing_rad=bearing, obstacles=obstacles,
                  gap_m=2.0 * clearance, stratum=stratum, gate=gate, gate_closed=closed,
                  walls=placer.walls,
                  widths=widths,
                  duration_s=layout_duration(sc, distance, bearing, 2.0 * clearance))


#: What a test layout's generator seed adds to ``layout.seed`` (``layout.split = "test"``):
#: beyond every dev seed (``layout.seed`` < 2^31), so no test layout is a dev one.
TEST_SEED_OFFSET = 2**31


def generator_seed(lay: LayoutConfig) -> int:
    """The seed the generator draws layout ``lay.seed`` of ``lay.split`` from: the layout
    seed itself on dev (today's layouts exactly), plus :data:`TEST_SEED_OFFSET` on test.
    The passage's stratum (even: narrower than the bands) stays that of ``lay.seed``."""
    return lay.seed + (TEST_SEED_OFFSET if lay.split == "test" else 0)


def describe(layout: Layout, robots: str) -> str:
    """One line: what was drawn (the resolved scenario's description)."""
    w = layout.widths
    gap = "no obstacle" if math.isinf(layout.gap_m) else f"narrowest passage {layout.gap_m:.2f} m"
    split = "" if layout.split == "dev" else f" ({layout.split})"
    return (f"layout {layout.seed}{split} for {robots}'s robots: goal {layout.distance_m:.1f} m at "
            f"{math.degrees(layout.bearing_rad):.0f} deg, {len(layout.obstacles)} obstacles, "
            f"{gap} (W {w.min_m:.2f} m, (2b)/(2d) bands below {w.band_m:.2f} m)")


def resolve_layout(sc: Scenario, source: str = "<layout>", keep_duration: bool = False
                   ) -> Scenario:
    """``sc`` with its random layout drawn: goal x/y and obstacles replaced, the name
    ``<name>-layout<seed>``, the description from :func:`describe`, ``scenario.duration_s``
    from :func:`layout_duration` unless ``keep_duration``, and ``layout.kind = "file"``
    (the other layout keys kept, so the record says what was drawn from). A scenario with
    ``layout.kind = "file"`` comes back unchanged.

    Raises:
        ConfigError: see :func:`generate_layout`.
    """
    if sc.layout.kind != "random":
        return sc
    lay = generate_layout(sc, source)
    meta = dataclasses.replace(
        sc.scenario, name=f"{sc.scenario.name}-{'' if lay.split == 'dev' else 'test-'}"
                          f"layout{lay.seed}",
        description=describe(lay, sc.scenario.name),
        duration_s=sc.scenario.duration_s if keep_duration else lay.duration_s)
    return dataclasses.replace(
        sc, scenario=meta, goal=dataclasses.replace(sc.goal, x_m=lay.goal_xy[0],
                                                    y_m=lay.goal_xy[1]),
        obstacles=lay.obstacles, layout=dataclasses.replace(sc.layout, kind="file"))
