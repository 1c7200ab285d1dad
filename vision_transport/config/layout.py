"""Seeded random layouts (``[layout] kind = "random"``): a goal and an obstacle field with a
free passage the formation fits through, guaranteed by construction and checked.

This module draws ``layout.family = "mixed"`` (the default: the layouts described below);
the other families (wall, chicane, clutter, narrow, behind) are drawn by
:mod:`vision_transport.config.families` and checked solvable there.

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
the goal anyway, so the slack only costs time where the leader is slow. For a family
other than ``mixed``, G is the narrower of that passage and the narrowest gap between two
obstacles in the family's corridor that the scaled formation fits (``scaled_m`` of
:func:`~vision_transport.config.passage.passage_widths`)
(:func:`~vision_transport.config.passage.narrowest_gap`): the leader takes the direct way,
not the widest, and a scattered obstacle beside a wall of ``behind`` made a 1.6 m gap in
which eq. (5) let it creep at 1-3 cm/s until the limit. A duration given
explicitly (``--set``/``--duration``) is kept, see :func:`resolve_layout`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from vision_transport.config.crowd import crowd_team
from vision_transport.config.families import (
    crossing_people,
    draw_family,
    family_corridor,
)
from vision_transport.config.passage import (
    BAND_MARGIN_M,
    GRID_M,
    GRID_MAX_CELLS,
    PassageWidths,
    RouteFrame,
    narrowest_gap,
    passage_width,
    passage_widths,
    point_distance,
    route_clearance,
    segment_distance,
)
from vision_transport.config.placement import (
    TRIES,
    Placer,
    draw_shape,
    half_range,
    round_to,
    route_obstacle,
    scatter,
)
from vision_transport.config.schema import (
    FollowerConfig,
    LayoutConfig,
    LeaderConfig,
    ObstacleConfig,
    PersonConfig,
    Scenario,
    TagConfig,
)
from vision_transport.control.leader import speed_scale
from vision_transport.errors import ConfigError, VisionTransportError

__all__ = [
    "BAND_MARGIN_M", "GRID_M", "GRID_MAX_CELLS", "Layout", "PassageWidths", "RouteFrame",
    "describe", "generate_layout", "layout_corridor", "layout_duration", "layout_name",
    "passage_width", "passage_widths", "point_distance", "resolve_layout", "route_clearance",
    "segment_distance",
]

#: Consecutive wall obstacles overlap by this much on the gate's cross line, m, so no gap
#: is left between them by rounding.
WALL_OVERLAP_M = 0.01
#: The gate's first obstacles stand this much beyond G/2, m: the written coordinates are
#: rounded to 1 mm (:data:`ROUND_M`) and must not eat into the passage.
GATE_SLACK_M = 0.002
#: Floor of eq. (5)'s speed scale in :func:`layout_duration`'s gate term (a passage
#: whose middle is within d_o of its sides would stop the leader for good).
GATE_PHI_MIN = 0.05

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
        family: ``layout.family``; redraws: how many of its draws were not solvable
            (always 0 for ``mixed``, solvable by construction). For a family other than
            ``mixed``, ``gap_m`` is the widest passage from start to goal
            (:func:`passage_width`; the straight route may be blocked), ``stratum`` whether
            it is narrower than ``widths.band_m``, and there is no gate.
        corridor_m: the corridor the layout was drawn in, m (``layout.corridor_m``, or a
            family's wider one).
        team, formation: ``crowd`` only: the followers that replace the scenario's, and
            the name of their formation (:data:`~vision_transport.config.crowd.CROWD_TEAMS`);
            the rest describes the world drawn for them. team_leader, team_tag: the
            leader and tag tables that go with the team
            (:func:`~vision_transport.config.crowd.crowd_team`).
        people: ``crossing`` only: the people walking across the route.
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
    family: str = "mixed"
    redraws: int = 0
    corridor_m: float = math.nan
    team: tuple[FollowerConfig, ...] | None = None
    formation: str = ""
    team_leader: LeaderConfig | None = None
    team_tag: TagConfig | None = None
    people: tuple[PersonConfig, ...] = ()

    @property
    def needs_band(self) -> bool:
        """The narrowest passage along the route is narrower than ``widths.band_m``."""
        return self.gap_m < self.widths.band_m


# ---------------------------------------------------------------------------------------
# Construction



def _gate_at(rng: np.random.Generator, lay: LayoutConfig, placer: Placer
             ) -> tuple[list[ObstacleConfig], bool] | None:
    """One try of step 2 at a drawn station: the gate's two obstacles and the walls out to
    the corridor's edge, all clear of the start and goal zones, and whether both walls
    reach it; None where the first two do not fit."""
    frame = placer.frame
    t = float(rng.uniform(0.25, 0.75)) * frame.length
    shapes = [draw_shape(rng, lay) for _ in range(2)]
    sizes = [round_to(float(rng.uniform(*half_range(lay, s)))) for s in shapes]
    alongs = [round_to(float(rng.uniform(*half_range(lay, "box")))) for _ in range(2)]
    near = placer.half_gap + GATE_SLACK_M
    obs, reach = [], {}
    for side, shape, h, al in zip((1.0, -1.0), shapes, sizes, alongs, strict=True):
        h = round_to(min(h, placer.corridor - near))  # centre within the corridor
        if h < half_range(lay, shape)[0] - 1e-12:
            return None
        obs.append(route_obstacle(frame, shape, t, side * (near + h), al, h))
        reach[side] = near + 2 * h
    if not all(placer.clear_of_zones(ob) for ob in obs):
        return None
    closed = True
    for side in (1.0, -1.0):
        while reach[side] < placer.corridor - 1e-9:
            near = reach[side] - WALL_OVERLAP_M
            shape = draw_shape(rng, lay)
            hmin, hmax = half_range(lay, shape)
            h = round_to(float(rng.uniform(hmin, hmax)))
            # The centre stays in the corridor: the last piece may overlap its neighbour
            # by more than the 1 cm.
            y = min(near + h, placer.corridor)
            ob = route_obstacle(frame, shape, t, side * y, round_to(float(rng.uniform(
                *half_range(lay, "box")))), h)
            if not placer.clear_of_zones(ob):
                closed = False  # this wall stops here; the other side goes on
                break
            obs.append(ob)
            reach[side] = y + h
    return obs, closed


def _build_gate(rng: np.random.Generator, sc: Scenario, placer: Placer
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


def _smallest_half(lay: LayoutConfig) -> float:
    """The smallest half-extent across the route an obstacle of an allowed shape has, m."""
    shapes = ([] if lay.box_fraction >= 1.0 else ["cylinder"]) + (
        [] if lay.box_fraction <= 0.0 else ["box"])
    return min(half_range(lay, s)[0] for s in shapes)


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
                    passage_m: float = math.inf, extra_path_m: float = 0.0) -> float:
    """``ceil(4 (D + E) / v~ + |b| / omega~ + 2 d_t / (phi(G / 2) v~) + 30)``, s (module
    docstring); G: ``passage_m``, the narrowest passage (inf: none, phi = 1); E:
    ``extra_path_m``, the detour a layout family adds to the straight route (0 for the
    mixed layouts)."""
    ld = sc.leader
    phi = 1.0 if math.isinf(passage_m) else speed_scale(passage_m / 2, ld.d_o_m, ld.d_t_m)
    gate = 2.0 * ld.d_t_m / (max(phi, GATE_PHI_MIN) * ld.v_tilde_mps)
    return float(math.ceil(4.0 * (distance_m + extra_path_m) / ld.v_tilde_mps
                           + abs(bearing_rad) / ld.omega_tilde_radps + gate + 30.0))


def _family_layout(sc: Scenario, widths: PassageWidths, source: str) -> Layout:
    """A ``layout.family`` other than ``mixed`` (:mod:`vision_transport.config.families`)."""
    lay = sc.layout
    got = draw_family(sc, widths, generator_seed(lay), source)
    goal = np.asarray(got.goal_xy)
    distance, bearing = float(np.hypot(*goal)), math.atan2(goal[1], goal[0])
    gate = min(got.passage_m, narrowest_gap(got.goal_xy, got.obstacles, got.corridor_m,
                                            widths.scaled_m))
    return Layout(seed=lay.seed, split=lay.split, family=lay.family, redraws=got.redraws,
                  goal_xy=got.goal_xy, distance_m=distance, bearing_rad=bearing,
                  obstacles=got.obstacles, gap_m=got.passage_m,
                  stratum="band" if got.passage_m < widths.band_m else "wide", gate=False,
                  gate_closed=False, walls=0, widths=widths, corridor_m=got.corridor_m,
                  duration_s=layout_duration(sc, distance, bearing, gate, got.extra_path_m))


def generate_layout(sc: Scenario, source: str = "<layout>") -> Layout:
    """Draw the layout of ``sc.layout`` for ``sc``'s robots (module docstring).

    Raises:
        ConfigError: the ranges do not fit the robots (``layout.corridor_m`` too narrow
            for any obstacle beside the passage) or fewer than ``layout.obstacles_min``
            obstacles fit (``layout.obstacles_min``).
        VisionTransportError: the passage check failed (a bug of the construction).
    """
    lay = sc.layout
    if lay.family == "crossing":
        world = dataclasses.replace(sc, layout=dataclasses.replace(lay, family="mixed"))
        drawn = generate_layout(world, source)
        people = crossing_people(sc, drawn.goal_xy, drawn.obstacles, drawn.widths,
                                 generator_seed(lay), source)
        return dataclasses.replace(drawn, family="crossing", people=people)
    if lay.family == "crowd":
        team, formation = crowd_team(sc, source)
        drawn = generate_layout(team, source)
        return dataclasses.replace(drawn, family="crowd", team=team.followers,
                                   formation=formation, team_leader=team.leader,
                                   team_tag=team.tag)
    widths = passage_widths(sc)
    if lay.family != "mixed":
        return _family_layout(sc, widths, source)
    _check_ranges(sc, widths, source)
    goal_rng, gap_rng, obs_rng = (np.random.default_rng(s) for s in
                                  np.random.SeedSequence(generator_seed(lay)).spawn(3))
    distance = float(goal_rng.uniform(lay.goal_distance_min_m, lay.goal_distance_max_m))
    bearing = float(goal_rng.uniform(lay.goal_bearing_min_rad, lay.goal_bearing_max_rad))
    count = int(goal_rng.integers(lay.obstacles_min, lay.obstacles_max + 1))
    goal = np.array([round_to(distance * math.cos(bearing)),
                     round_to(distance * math.sin(bearing))])
    distance, bearing = float(np.hypot(*goal)), math.atan2(goal[1], goal[0])
    cap = 2.0 * (lay.corridor_m - GATE_SLACK_M - _smallest_half(lay))
    gap, stratum = _draw_gap(gap_rng, lay.seed, widths, cap)
    frame = RouteFrame(goal)
    placer = Placer(sc, frame, goal, gap)
    gate, closed = _build_gate(obs_rng, sc, placer) if count >= 2 else (False, False)
    scatter(obs_rng, sc, placer, count - 2 if gate else count)  # the walls on top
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
                  walls=placer.walls, widths=widths, corridor_m=lay.corridor_m,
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
    family = "" if layout.family == "mixed" else f"{layout.family} "
    if layout.team is not None:
        family = f"crowd ({layout.formation}, {len(layout.team)} followers) "
    if layout.people:
        family = f"crossing ({len(layout.people)} people) "
    return (f"{family}layout {layout.seed}{split} for {robots}'s robots: goal "
            f"{layout.distance_m:.1f} m at "
            f"{math.degrees(layout.bearing_rad):.0f} deg, {len(layout.obstacles)} obstacles, "
            f"{gap} (W {w.min_m:.2f} m, (2b)/(2d) bands below {w.band_m:.2f} m)")


def layout_corridor(sc: Scenario) -> float:
    """The corridor ``sc``'s layout is drawn in, m: ``layout.corridor_m`` for ``mixed``
    and ``crossing``,
    a family's own (a crowd's too, in either world)
    (:func:`vision_transport.config.families.family_corridor`) else. ``sc``: the
    resolved scenario (a crowd's own followers)."""
    if sc.layout.family in ("mixed", "crossing"):  # crossing: a mixed world and people
        return sc.layout.corridor_m
    return family_corridor(sc.layout, passage_widths(sc))


def layout_name(robots: str, layout: Layout) -> str:
    """``<robots>-[test-][<family>-]layout<L>`` (the family left out for ``mixed``)."""
    split = "" if layout.split == "dev" else f"{layout.split}-"
    family = "" if layout.family == "mixed" else f"{layout.family}-"
    return f"{robots}-{split}{family}layout{layout.seed}"


def resolve_layout(sc: Scenario, source: str = "<layout>", keep_duration: bool = False
                   ) -> Scenario:
    """``sc`` with its random layout drawn: goal x/y and obstacles replaced (and, for the
    ``crowd`` family, the followers; the caller validates the result again), the name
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
        sc.scenario, name=layout_name(sc.scenario.name, lay),
        description=describe(lay, sc.scenario.name),
        duration_s=sc.scenario.duration_s if keep_duration else lay.duration_s)
    return dataclasses.replace(
        sc, scenario=meta, goal=dataclasses.replace(sc.goal, x_m=lay.goal_xy[0],
                                                    y_m=lay.goal_xy[1]),
        obstacles=lay.obstacles, layout=dataclasses.replace(sc.layout, kind="file"),
        followers=sc.followers if lay.team is None else lay.team,
        leader=lay.team_leader or sc.leader, tag=lay.team_tag or sc.tag,
        people=sc.people + lay.people)
