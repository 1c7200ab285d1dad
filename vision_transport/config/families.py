"""Layout families (``layout.family``): generators of harder worlds than the mixed one, each
checked solvable before a run (pure geometry, numpy).

Every family draws the goal as :mod:`vision_transport.config.layout` does (distance and
bearing within the ``[layout]`` ranges; ``behind`` overrides the bearing) and builds its
obstacles in the route frame (station t along start -> goal, lateral y to its left; see
:class:`~vision_transport.config.passage.RouteFrame`). Lengths written ``W`` are in units
of W, the narrowest passage the mixed layouts may have (``PassageWidths.min_m``: the
formation plus its margins plus ``layout.min_gap_m``), so the same parameters suit a lab
team and a field team.

- ``wall``: one straight wall across the route at a station in its middle half, from
  ``corridor_m`` on one side to ``corridor_m`` on the other, with one opening W x (1 +
  U[wall_opening_min_w, wall_opening_max_w]) wide whose middle lies up to
  ``wall_offset_max_w`` W to either side of the route (less where the corridor leaves
  less room: a piece of wall at least ``wall_thickness_m`` long stays on either side).
- ``chicane``: N in [chicane_count_min, chicane_count_max] pieces of wall, evenly spaced
  along the route between the start and goal zones ``chicane_spacing_w`` W apart or more
  (the goal is moved out along its bearing where the drawn distance is too short for N
  pieces), alternately from the left and the right edge of the
  corridor, each reaching U[chicane_overlap_min_w, chicane_overlap_max_w] W past the
  start-goal line: the straight line is blocked and the team slaloms.
- ``clutter``: N in [clutter_count_min, clutter_count_max] small obstacles (the
  ``radius_*``/``box_side_*`` ranges times ``clutter_size_scale``) anywhere in the
  corridor, not overlapping, the route left to chance: the solvability check decides.
- ``narrow``: a passage of length U[narrow_length_min_w, narrow_length_max_w] W across the
  route's middle, its two sides walls out to the corridor's edge, its width drawn in
  [scaled_m + narrow_margin_m, nominal_m - narrow_margin_m]
  (:func:`~vision_transport.config.passage.passage_widths`): narrower than the nominal
  formation, wide enough for the formation shrunk to r-.
- ``behind``: the goal within ``behind_bearing_rad`` of straight behind the formation, two
  walls beside the start (parallel to the leader's start heading, from ahead of the
  leader to behind the last follower) U[behind_clearance_min_w, behind_clearance_max_w] W
  beyond the formation's hard width on each side, and ``obstacles_min``..``obstacles_max``
  obstacles scattered as in the mixed layouts (at least W/2 from the route): the team
  turns round in a tight space.

Every family's corridor (how far its walls reach from the start-goal line, where clutter
lies and where the solvability disc may pass) is the larger of ``corridor_m`` and
``family_corridor_w`` W (:func:`family_corridor`): the mixed layouts' corridor of a lab
team is too narrow for a wall with an opening off the route.

Except ``behind``'s walls beside the start, every obstacle keeps ``clear_start_m`` from the
start slots and ``clear_goal_m`` from the goal.

``crowd`` changes the team, not the world: layout L's ``[[followers]]`` become one of
:mod:`vision_transport.config.crowd`'s teams (a V of 4, a wedge of 5, two columns of 3,
the leader and 5 followers on a hexagon or 4 on a pentagon; ``crowd_formation``, by
default those that fit the scenario in turn) at unit spacing u, and the world is drawn
for that team by ``crowd_world`` (``mixed`` or ``wall``).

``crossing`` adds people to a ``mixed`` world: ``crossing_count_min``..``max`` walks across
the route (:func:`crossing_people`), each a person (:class:`~vision_transport.config.world.
PersonConfig`: a cylinder 0.25 m wide and 1.7 m tall) walking back and forth at 0.5-1.4 m/s
and stopping while a robot is within 0.5 m ahead of it. People are left out of the
solvability check (they move).

**Solvable** (:func:`solvable`): a disc of the formation's r--scaled width
(``PassageWidths.scaled_m``) slides from the start to the goal within the corridor
(:func:`~vision_transport.config.passage.passage_width`). A draw that is not solvable is
redrawn from the next seed of the layout's stream, at most ``layout.redraw_max`` times;
:attr:`FamilyLayout.redraws` says how many were. A family whose parameters cannot give a
world for these robots (an opening narrower than r- allows, a route too short for the
chicane's pieces) is a :class:`~vision_transport.errors.ConfigError` naming the key, found
before any draw.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from vision_transport.config.passage import (
    PassageWidths,
    RouteFrame,
    bounding_radius,
    passage_width,
    segment_distance,
)
from vision_transport.config.placement import ROUND_M, TRIES, Placer, scatter
from vision_transport.config.placement import round_to as _r
from vision_transport.config.schema import LayoutConfig, ObstacleConfig, PersonConfig, Scenario
from vision_transport.errors import ConfigError

__all__ = ["FAMILY_NAMES", "FamilyLayout", "check_family", "crossing_people",
           "draw_family", "family_corridor", "solvable"]

#: The families this module draws (``layout.family`` other than ``mixed``).
FAMILY_NAMES = ("wall", "chicane", "clutter", "narrow", "behind")
#: Room a chicane's route keeps for ``[variation]``'s start position error, m (its
#: ``position_m`` is at most 1 m).
VARIATION_ROOM_M = 1.0


@dataclass(frozen=True)
class FamilyLayout:
    """One family draw.

    Attributes:
        goal_xy: the goal in G, m. obstacles: the field.
        passage_m: the widest passage from start to goal inside the corridor
            (:func:`~vision_transport.config.passage.passage_width`), m.
        redraws: draws that were not solvable before this one.
        corridor_m: the family's corridor (:func:`family_corridor`), m.
        extra_path_m: how much longer than the straight route the family makes the way
            (the chicane's sideways excursions, the wall's offset opening), m; the
            scenario's duration allows for it.
    """

    goal_xy: tuple[float, float]
    obstacles: tuple[ObstacleConfig, ...]
    passage_m: float
    redraws: int
    extra_path_m: float
    corridor_m: float


def _box(frame: RouteFrame, t: float, y0: float, y1: float, along: float) -> ObstacleConfig:
    """A box across the route at station ``t`` spanning lateral [y0, y1], ``along`` thick
    (m), centre and size rounded to :data:`~vision_transport.config.placement.ROUND_M`
    (an opening may narrow by about 2 mm; the solvability check runs on the rounded
    boxes)."""
    x, y = frame.world(t, (y0 + y1) / 2)
    return ObstacleConfig(shape="box", x_m=_r(x), y_m=_r(y), size_x_m=_r(along),
                          size_y_m=_r(abs(y1 - y0)), yaw_rad=_r(frame.yaw, 1e-4))


def solvable(goal_xy: tuple[float, float], obstacles: tuple[ObstacleConfig, ...],
             corridor_m: float, widths: PassageWidths) -> tuple[bool, float]:
    """Whether a disc of ``widths.scaled_m`` slides from the start to the goal inside the
    corridor, and the widest passage there, m (module docstring)."""
    width = passage_width(goal_xy, obstacles, corridor_m)
    return width >= widths.scaled_m, width


# ---------------------------------------------------------------------------------------
# Seed-independent checks


def family_corridor(lay: LayoutConfig, widths: PassageWidths) -> float:
    """The corridor of a family other than mixed: the larger of ``layout.corridor_m`` and
    ``layout.family_corridor_w`` W, m."""
    return max(lay.corridor_m, lay.family_corridor_w * widths.min_m)


def _chicane_length(sc: Scenario, count: int, w: float) -> float:
    """The shortest route that holds ``count`` chicane pieces ``chicane_spacing_w`` W
    apart between the start and goal zones, whichever way the route leaves the formation,
    m."""
    lay = sc.layout
    reach = max([0.0] + [math.hypot(f.s_m - f.dx0_m, f.q_m + f.dy0_m) for f in sc.followers])
    return (reach + lay.clear_start_m + lay.clear_goal_m + lay.wall_thickness_m
            + VARIATION_ROOM_M + (count - 1) * lay.chicane_spacing_w * w)


def check_family(sc: Scenario, widths: PassageWidths, source: str) -> None:
    """ConfigError where ``sc.layout``'s family cannot give a world for these robots
    (module docstring), before any draw."""
    lay, w = sc.layout, widths.min_m
    if lay.family == "wall":
        if w * (1 + lay.wall_opening_max_w) < widths.scaled_m:
            raise ConfigError(source, "layout.wall_opening_max_w", (
                f"gives openings of at most {w * (1 + lay.wall_opening_max_w):.3f} m, "
                f"narrower than the formation shrunk to r-, {widths.scaled_m:.3f} m"))
        half = w * (1 + lay.wall_opening_max_w) / 2
        if lay.corridor_m < half + lay.wall_thickness_m:
            raise ConfigError(source, "layout.family_corridor_w", (
                f"gives a corridor of {lay.corridor_m:.3f} m, and a wall whose "
                f"opening is up to {2 * half:.2f} m wide (W = {w:.2f} m, "
                "layout.wall_opening_max_w) with a piece of wall beside it needs "
                f"{half + lay.wall_thickness_m:.3f} m"))
    elif lay.family == "chicane":
        need = w * (1 + lay.chicane_overlap_max_w)
        if lay.corridor_m < need:
            raise ConfigError(source, "layout.family_corridor_w", (
                f"gives a corridor of {lay.corridor_m:.3f} m; a chicane needs {need:.3f} m: "
                f"a piece reaches {lay.chicane_overlap_max_w:g} W past the route and W = "
                f"{w:.2f} m must stay free beside it"))
        free = lay.corridor_m - w * lay.chicane_overlap_max_w
        if free < widths.scaled_m:
            raise ConfigError(source, "layout.chicane_overlap_max_w", (
                f"leaves {free:.3f} m beside a piece (corridor {lay.corridor_m:.3f} m), "
                f"narrower than the formation shrunk to r-, {widths.scaled_m:.3f} m"))
    elif lay.family == "narrow":
        lo = widths.scaled_m + lay.narrow_margin_m
        hi = widths.nominal_m - lay.narrow_margin_m
        if lo > hi:
            raise ConfigError(source, "layout.narrow_margin_m", (
                f"no passage between the formation's r--scaled width {widths.scaled_m:.3f} m "
                f"(r- = {widths.r_minus:.3f}) and its nominal width {widths.nominal_m:.3f} m "
                f"is left with a margin of {lay.narrow_margin_m:g} m: these robots cannot "
                "scale to pass a narrow passage (the leader's d_o, or r- near 1)"))
        if lay.corridor_m < hi / 2 + lay.wall_thickness_m:
            raise ConfigError(source, "layout.family_corridor_w", (
                f"gives a corridor of {lay.corridor_m:.3f} m; the narrow passage's walls "
                f"need {hi / 2 + lay.wall_thickness_m:.3f} m"))


# ---------------------------------------------------------------------------------------
# The families (module docstring); each returns the obstacles and the extra path, m


def _wall(rng: np.random.Generator, sc: Scenario, placer: Placer, widths: PassageWidths,
          chicane_n: int) -> tuple[list[ObstacleConfig], float]:
    lay, w, frame = sc.layout, widths.min_m, placer.frame
    opening = w * (1.0 + float(rng.uniform(lay.wall_opening_min_w, lay.wall_opening_max_w)))
    room = max(lay.corridor_m - lay.wall_thickness_m - opening / 2, 0.0)
    offset = float(rng.uniform(-1.0, 1.0)) * min(lay.wall_offset_max_w * w, room)
    for _ in range(TRIES):
        t = float(rng.uniform(0.25, 0.75)) * frame.length
        pieces = [_box(frame, t, offset + opening / 2, lay.corridor_m, lay.wall_thickness_m),
                  _box(frame, t, -lay.corridor_m, offset - opening / 2, lay.wall_thickness_m)]
        if all(placer.clear_of_zones(ob) for ob in pieces):
            return pieces, 2.0 * abs(offset)
    return [], 0.0  # no station clear of the zones: redrawn


def _chicane(rng: np.random.Generator, sc: Scenario, placer: Placer,
             widths: PassageWidths, chicane_n: int) -> tuple[list[ObstacleConfig], float]:
    lay, w, frame = sc.layout, widths.min_m, placer.frame
    half = lay.wall_thickness_m / 2 + 2 * ROUND_M  # rounding must not reach into a zone
    # Beyond the start zone of every start slot (a route that turns back runs over the
    # followers): clear_start_m, widened by [variation]'s position error.
    t0 = float((placer.start_pts @ frame.u).max()) + placer.start_r + half
    t1 = frame.length - lay.clear_goal_m - half
    stations = np.linspace(t0, t1, chicane_n)
    side = 1.0 if rng.random() < 0.5 else -1.0
    pieces, extra = [], 0.0
    for t in stations:
        overlap = w * float(rng.uniform(lay.chicane_overlap_min_w, lay.chicane_overlap_max_w))
        ob = _box(frame, float(t), -side * overlap, side * lay.corridor_m, lay.wall_thickness_m)
        if placer.clear_of_zones(ob):
            pieces.append(ob)
            extra += 2.0 * (overlap + w / 2)
        side = -side
    return pieces, extra


def _clutter(rng: np.random.Generator, sc: Scenario, placer: Placer,
             widths: PassageWidths, chicane_n: int) -> tuple[list[ObstacleConfig], float]:
    lay, frame = sc.layout, placer.frame
    k = lay.clutter_size_scale
    count = int(rng.integers(lay.clutter_count_min, lay.clutter_count_max + 1))
    placed: list[ObstacleConfig] = []
    for _ in range(count):
        for _ in range(TRIES):
            t = float(rng.uniform(0.0, frame.length))
            y = float(rng.uniform(-1.0, 1.0)) * lay.corridor_m
            x, yy = frame.world(t, y)
            if rng.random() < lay.box_fraction:
                a, b = (k * float(rng.uniform(lay.box_side_min_m, lay.box_side_max_m))
                        for _ in range(2))
                ob = ObstacleConfig(shape="box", x_m=_r(x), y_m=_r(yy), size_x_m=_r(a),
                                    size_y_m=_r(b),
                                    yaw_rad=_r(float(rng.uniform(-math.pi, math.pi)), 1e-4))
            else:
                ob = ObstacleConfig(shape="cylinder", x_m=_r(x), y_m=_r(yy), radius_m=_r(
                    k * float(rng.uniform(lay.radius_min_m, lay.radius_max_m))))
            if placer.clear_of_zones(ob) and all(
                    math.hypot(ob.x_m - o.x_m, ob.y_m - o.y_m)
                    >= bounding_radius(ob) + bounding_radius(o) for o in placed):
                placed.append(ob)
                break
    return placed, 0.0


def _narrow(rng: np.random.Generator, sc: Scenario, placer: Placer,
            widths: PassageWidths, chicane_n: int) -> tuple[list[ObstacleConfig], float]:
    lay, w, frame = sc.layout, widths.min_m, placer.frame
    width = float(rng.uniform(widths.scaled_m + lay.narrow_margin_m,
                              widths.nominal_m - lay.narrow_margin_m))
    length = w * float(rng.uniform(lay.narrow_length_min_w, lay.narrow_length_max_w))
    for _ in range(TRIES):
        t = float(rng.uniform(0.3, 0.7)) * frame.length
        pieces = [_box(frame, t, width / 2, lay.corridor_m, length),
                  _box(frame, t, -lay.corridor_m, -width / 2, length)]
        if all(placer.clear_of_zones(ob) for ob in pieces):
            return pieces, 0.0
    return [], 0.0


def _behind(rng: np.random.Generator, sc: Scenario, placer: Placer,
            widths: PassageWidths, chicane_n: int) -> tuple[list[ObstacleConfig], float]:
    lay, w = sc.layout, widths.min_m
    s_max = max([0.0] + [f.s_m for f in sc.followers])
    x0, x1 = -s_max - w / 2, w / 2  # from behind the last follower to ahead of the leader
    # The start slots as [variation] may turn and move them (placer.start_pts), each
    # robot's body and its position error beside it.
    body = max([sc.leader.body_radius_m] + [f.body_radius_m for f in sc.followers])
    slack = body + (sc.variation.position_m if sc.variation.enabled else 0.0)
    pieces = []
    for side, need in ((1.0, widths.left_m), (-1.0, widths.right_m)):
        reach = max(need, float((side * placer.start_pts[:, 1]).max()) + slack)
        y = side * (reach + w * float(rng.uniform(lay.behind_clearance_min_w,
                                                  lay.behind_clearance_max_w))
                    + lay.wall_thickness_m / 2)
        pieces.append(ObstacleConfig(shape="box", x_m=_r((x0 + x1) / 2), y_m=_r(y),
                                     size_x_m=_r(x1 - x0), size_y_m=_r(lay.wall_thickness_m),
                                     yaw_rad=0.0))
    placer.placed.extend(pieces)
    scatter(rng, sc, placer, int(rng.integers(lay.obstacles_min, lay.obstacles_max + 1)))
    return list(placer.placed), 0.0


#: The builders: (rng, scenario, placer, widths, the chicane's piece count (0 for the
#: others)) -> (obstacles, extra path in m).
_FAMILIES = {"wall": _wall, "chicane": _chicane, "clutter": _clutter, "narrow": _narrow,
             "behind": _behind}


def _goal(rng: np.random.Generator, lay: LayoutConfig, min_distance_m: float = 0.0
          ) -> np.ndarray:
    """The goal in G, m: distance and bearing within the ``[layout]`` ranges (``behind``:
    the bearing within ``behind_bearing_rad`` of pi), at least ``min_distance_m`` away."""
    distance = max(float(rng.uniform(lay.goal_distance_min_m, lay.goal_distance_max_m)),
                   min_distance_m)
    if lay.family == "behind":
        bearing = math.pi + float(rng.uniform(-lay.behind_bearing_rad, lay.behind_bearing_rad))
    else:
        bearing = float(rng.uniform(lay.goal_bearing_min_rad, lay.goal_bearing_max_rad))
    return np.array([_r(distance * math.cos(bearing)), _r(distance * math.sin(bearing))])


def draw_family(sc: Scenario, widths: PassageWidths, seed: int, source: str) -> FamilyLayout:
    """Draw ``sc.layout.family`` from generator seed ``seed``: draw k uses the stream
    ``SeedSequence([seed, k])``, k = 0, 1, ... until a solvable world comes (module
    docstring).

    Raises:
        ConfigError: the family cannot be generated for these robots
            (:func:`check_family`), or no draw of ``layout.redraw_max`` was solvable
            (``layout.redraw_max``).
    """
    lay = sc.layout
    corridor = family_corridor(lay, widths)
    sc = dataclasses.replace(sc, layout=dataclasses.replace(lay, corridor_m=corridor))
    lay = sc.layout
    check_family(sc, widths, source)
    build = _FAMILIES[lay.family]
    for k in range(lay.redraw_max):
        rng = np.random.default_rng(np.random.SeedSequence([seed, k]))
        # The chicane's count first: the goal moves out until its pieces fit.
        n = (int(rng.integers(lay.chicane_count_min, lay.chicane_count_max + 1))
             if lay.family == "chicane" else 0)
        goal = _goal(rng, lay, _chicane_length(sc, n, widths.min_m) if n else 0.0)
        placer = Placer(sc, RouteFrame(goal), goal, widths.min_m)
        obstacles, extra = build(rng, sc, placer, widths, n)
        goal_xy = (float(goal[0]), float(goal[1]))
        ok, width = solvable(goal_xy, tuple(obstacles), lay.corridor_m, widths)
        if ok and obstacles:
            return FamilyLayout(goal_xy=goal_xy, obstacles=tuple(obstacles), passage_m=width,
                                redraws=k, extra_path_m=extra, corridor_m=corridor)
    raise ConfigError(source, "layout.redraw_max", (
        f"layout seed {lay.seed}: none of {lay.redraw_max} {lay.family} draws lets a disc "
        f"of the r--scaled formation width {widths.scaled_m:.2f} m pass from start to goal; "
        "loosen the family's parameters or widen layout.corridor_m"))


# ---------------------------------------------------------------------------------------
# crossing: people walking across the route (module docstring)

#: The people's walks keep this far from the start slots (surface to centre), m: a person
#: must not stand on a robot at the start.
PERSON_START_CLEAR_M = 1.0


def crossing_people(sc: Scenario, goal_xy: tuple[float, float],
                    obstacles: tuple[ObstacleConfig, ...], widths: PassageWidths,
                    seed: int, source: str = "<layout>") -> tuple[PersonConfig, ...]:
    """The ``crossing`` family's people for a world (goal, obstacles) drawn for ``sc``:
    N in [crossing_count_min, crossing_count_max] walks, each across the route at a
    station in its middle 60 % (beyond the start zone), at right angles to it give or
    take ``crossing_angle_rad``, ``crossing_reach_w`` W to either side, clear of every
    obstacle (by the person's radius plus 5 cm) and of the start slots, walked back and
    forth at U[crossing_speed_min_mps, crossing_speed_max_mps], standing U[crossing_dwell_min_s,
    crossing_dwell_max_s] at each end, from a phase drawn over the walk's whole period
    (module docstring). Without the stands the first crossing runs' people, at 0.5-1.4 m/s
    over +-1.5 W, were on the route every few seconds, and paper-experiment's leader (0.2
    m/s, slowed by eq. (5) near them) crept 3 m in 270 s. The draws come from the stream
    ``SeedSequence([seed, 1 << 20])``, apart from the world's.

    Raises:
        ConfigError: fewer than ``crossing_count_min`` walks fit
            (``layout.crossing_count_min``).
    """
    lay = sc.layout
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1 << 20]))
    goal = np.asarray(goal_xy, dtype=float)
    frame = RouteFrame(goal)
    starts = np.array([(0.0, 0.0)] + [(-f.s_m, f.q_m) for f in sc.followers], dtype=float)
    reach = lay.crossing_reach_w * widths.min_m
    count = int(rng.integers(lay.crossing_count_min, lay.crossing_count_max + 1))
    template = PersonConfig()
    people: list[PersonConfig] = []
    for _ in range(count):
        for _ in range(TRIES):
            t = float(rng.uniform(0.2, 0.8)) * frame.length
            turn = float(rng.uniform(-lay.crossing_angle_rad, lay.crossing_angle_rad))
            side = 1.0 if rng.random() < 0.5 else -1.0
            c, s = math.cos(turn), math.sin(turn)
            across = side * (c * frame.n + s * frame.u)
            mid = t * frame.u
            a, b = mid - reach * across, mid + reach * across
            speed = float(rng.uniform(lay.crossing_speed_min_mps, lay.crossing_speed_max_mps))
            dwell = float(rng.uniform(lay.crossing_dwell_min_s, lay.crossing_dwell_max_s))
            phase = float(rng.uniform(0.0, 4.0 * reach / max(speed, 1e-6) + 2.0 * dwell))
            if _walk_is_clear(a, b, starts, obstacles, template.radius_m, sc):
                people.append(dataclasses.replace(
                    template, x0_m=_r(float(a[0])), y0_m=_r(float(a[1])), x1_m=_r(float(b[0])),
                    y1_m=_r(float(b[1])), speed_mps=_r(speed), phase_s=_r(phase),
                    dwell_s=_r(dwell)))
                break
    if len(people) < lay.crossing_count_min:
        raise ConfigError(source, "layout.crossing_count_min", (
            f"layout seed {lay.seed}: only {len(people)} walks across the route fit clear "
            "of the obstacles and the start; lower it or layout.crossing_reach_w"))
    return tuple(people)


def _walk_is_clear(a: np.ndarray, b: np.ndarray, starts: np.ndarray,
                   obstacles: tuple[ObstacleConfig, ...], radius_m: float, sc: Scenario
                   ) -> bool:
    """Whether the walk a -> b keeps clear of every obstacle and of the start slots."""
    d = b - a
    dd = float(d @ d)
    u = np.clip(((starts - a) @ d) / dd, 0.0, 1.0) if dd > 0 else np.zeros(len(starts))
    near = np.hypot(*(starts - (a + u[:, None] * d)).T)
    body = max([sc.leader.body_radius_m] + [f.body_radius_m for f in sc.followers])
    if float(near.min()) < radius_m + body + PERSON_START_CLEAR_M + sc.layout.clear_start_m / 2:
        return False
    return all(segment_distance(a, b, ob) >= radius_m + 0.05 for ob in obstacles)
