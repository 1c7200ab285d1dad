"""Scenario tables of the run and its world: ``[scenario]``, ``[goal]``,
``[[obstacles]]``, ``[world]``, ``[layout]`` and ``[variation]``."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vision_transport.config.fields import spec as _f


@dataclass(frozen=True)
class ScenarioMeta:
    """``[scenario]``: what the run is and how long it lasts."""

    name: str = _f("unnamed", "", "scenario name")
    description: str = _f("", "", "one line shown by `vision-transport scenarios`")
    duration_s: float = _f(120.0, "s", "simulated time limit", lo=0.0, hi=1e5,
                            lo_open=True)
    dt_s: float = _f(0.05, "s", "control period", lo=1e-3, hi=1.0)
    seed: int = _f(0, "", "seed of the run's numpy Generator", lo=0, hi=2**63 - 1)
    settle_s: float = _f(8.0, "s", "simulated time after the leader reaches the goal, so the "
                         "followers settle", lo=0.0, hi=1e5)
    presets: tuple[str, ...] = _f((), "", "built-in presets laid under this file's own keys, "
                                  "in order (a later one wins over an earlier; the file's "
                                  "keys, then --preset and --set, over all)")


@dataclass(frozen=True)
class GoalConfig:
    """``[goal]``: p_g in the world frame G."""

    x_m: float = _f(25.0, "m", "goal x", lo=-1e4, hi=1e4)
    y_m: float = _f(25.0, "m", "goal y", lo=-1e4, hi=1e4)
    tolerance_m: float = _f(0.3, "m", "the leader has arrived within this distance", lo=0.0,
                            hi=100.0, lo_open=True)


@dataclass(frozen=True)
class ObstacleConfig:
    """``[[obstacles]]``: a convex static obstacle.

    ``shape = "cylinder"`` uses radius_m; ``shape = "box"`` uses size_x_m, size_y_m, yaw_rad.
    """

    shape: str = _f("cylinder", "", "cylinder or box", choices=("cylinder", "box"))
    x_m: float = _f(0.0, "m", "centre x in G", lo=-1e4, hi=1e4)
    y_m: float = _f(0.0, "m", "centre y in G", lo=-1e4, hi=1e4)
    radius_m: float = _f(0.5, "m", "cylinder radius", lo=0.0, hi=1e3, lo_open=True)
    size_x_m: float = _f(1.0, "m", "box extent along its x", lo=0.0, hi=1e3, lo_open=True)
    size_y_m: float = _f(1.0, "m", "box extent along its y", lo=0.0, hi=1e3, lo_open=True)
    yaw_rad: float = _f(0.0, "rad", "box yaw", lo=-2 * math.pi, hi=2 * math.pi)
    height_m: float = _f(1.2, "m", "height", lo=0.0, hi=1e3, lo_open=True)


@dataclass(frozen=True)
class PersonConfig:
    """``[[people]]``: a person walking back and forth between two points in G at a constant speed
    (standing ``dwell_s`` at each end), a vertical cylinder the lidar sees and the cameras
    render (so it hides tags), who stops while a robot is within ``stop_distance_m`` ahead
    (surface to surface, in the half plane the person walks toward) and walks on when none
    is, or turns back after ``patience_s`` (:mod:`vision_transport.sim.people`)."""

    x0_m: float = _f(0.0, "m", "one end of the walk, x in G", lo=-1e4, hi=1e4)
    y0_m: float = _f(-3.0, "m", "one end of the walk, y in G", lo=-1e4, hi=1e4)
    x1_m: float = _f(0.0, "m", "the other end, x in G", lo=-1e4, hi=1e4)
    y1_m: float = _f(3.0, "m", "the other end, y in G", lo=-1e4, hi=1e4)
    speed_mps: float = _f(1.0, "m/s", "walking speed (people walk at 0.5-1.4 m/s)",
                          lo=0.0, hi=5.0)
    phase_s: float = _f(0.0, "s", "at t = 0 the person has walked this long from the "
                        "first end", lo=0.0, hi=1e5)
    radius_m: float = _f(0.125, "m", "cylinder radius (0.25 m wide)", lo=0.05, hi=1.0)
    height_m: float = _f(1.7, "m", "cylinder height", lo=0.1, hi=3.0)
    stop_distance_m: float = _f(0.5, "m", "stops while a robot's body is this close ahead",
                                lo=0.0, hi=10.0)
    dwell_s: float = _f(0.0, "s", "stands this long at each end of the walk before it "
                        "walks back", lo=0.0, hi=1e5)
    patience_s: float = _f(3.0, "s", "a person stopped this long turns back (a robot that "
                           "keeps its distance from people stops too, and neither would "
                           "move again; inf: waits for ever)", lo=0.0, hi=1e5,
                           allow_inf=True)


#: ``world.collision`` values.
COLLISION_MODES = ("stop", "pass")


@dataclass(frozen=True)
class WorldConfig:
    """``[world]``: how the simulated world treats contact."""

    collision: str = _f("stop", "", "a robot whose body touches an obstacle or another robot "
                        "'stop's for the rest of the run, or 'pass'es through (logged either "
                        "way)", choices=COLLISION_MODES)
    collision_margin_m: float = _f(0.0, "m", "bodies closer than this count as touching",
                                   lo=0.0, hi=0.5)


#: ``layout.kind`` values: the scenario's own obstacles and goal, or a generated field.
LAYOUT_KINDS = ("file", "random")
#: ``layout.family`` values: the generators of :mod:`vision_transport.config.families`
#: (``mixed``: :mod:`vision_transport.config.layout`'s own).
LAYOUT_FAMILIES = ("mixed", "wall", "chicane", "clutter", "narrow", "behind", "crowd",
                   "crossing")
#: ``layout.crowd_formation`` values: ``cycle`` takes layout L's formation from the
#: others that fit the scenario's constraints at their slots, in turn (L mod their
#: number; :func:`vision_transport.config.crowd.formation_misfit`).
CROWD_FORMATIONS = ("cycle", "v4", "wedge5", "columns6", "hexagon5", "pentagon4")
#: ``layout.split`` values: the layouts developed on, and the ones held out from it.
LAYOUT_SPLITS = ("dev", "test")


@dataclass(frozen=True)
class LayoutConfig:
    """``[layout]``: a seeded obstacle field and goal, drawn when the scenario is loaded
    (``kind = "random"``), replacing ``[goal]``'s position and ``[[obstacles]]``. The
    resolved scenario holds what was drawn with ``kind = "file"``, so it reruns without
    the generator. The goal is drawn at a distance and a bearing (from the leader's start
    heading, +x of G; pi is straight behind the formation) within the ranges; the
    obstacles are cylinders and boxes between start and goal, placed so that a free
    passage at least the formation's width plus ``min_gap_m`` wide joins start and goal."""

    kind: str = _f("file", "", "'file': the scenario's obstacles and goal; 'random': drawn "
                   "from layout.seed", choices=LAYOUT_KINDS)
    seed: int = _f(0, "", "seed of the layout (independent of scenario.seed)", lo=0,
                   hi=2**31 - 1)
    split: str = _f("dev", "", "'dev': the layouts the controller is developed and tuned on "
                    "(layout L is drawn from seed L); 'test': held out from development, "
                    "layout L drawn from seed L + 2^31 by the same rules. Tune and fix on "
                    "dev only; run test once, when a piece of work is finished",
                    choices=LAYOUT_SPLITS)
    goal_distance_min_m: float = _f(15.0, "m", "goal distance from the start, low end",
                                    lo=1.0, hi=500.0)
    goal_distance_max_m: float = _f(30.0, "m", "goal distance from the start, high end",
                                    lo=1.0, hi=500.0)
    goal_bearing_min_rad: float = _f(-math.pi, "rad", "goal bearing in G, low end",
                                     lo=-math.pi, hi=math.pi)
    goal_bearing_max_rad: float = _f(math.pi, "rad", "goal bearing in G, high end",
                                     lo=-math.pi, hi=math.pi)
    obstacles_min: int = _f(3, "", "number of obstacles, low end (the gate's walls beyond "
                            "its two obstacles come on top)", lo=0, hi=200)
    obstacles_max: int = _f(8, "", "number of obstacles, high end (the gate's walls beyond "
                            "its two obstacles come on top)", lo=0, hi=200)
    box_fraction: float = _f(0.4, "", "share of obstacles that are boxes", lo=0.0, hi=1.0)
    radius_min_m: float = _f(0.4, "m", "cylinder radius, low end", lo=0.05, hi=20.0)
    radius_max_m: float = _f(1.2, "m", "cylinder radius, high end", lo=0.05, hi=20.0)
    box_side_min_m: float = _f(0.6, "m", "box side, low end", lo=0.05, hi=40.0)
    box_side_max_m: float = _f(2.4, "m", "box side, high end", lo=0.05, hi=40.0)
    min_gap_m: float = _f(0.5, "m", "free width beyond the formation's own width plus its "
                          "obstacle margins, on the narrowest passage", lo=0.0, hi=20.0)
    corridor_m: float = _f(4.0, "m", "obstacles are placed within this distance of the "
                           "start-goal segment", lo=0.0, hi=100.0)
    clear_start_m: float = _f(3.0, "m", "no obstacle within this distance of the start",
                              lo=0.0, hi=100.0)
    clear_goal_m: float = _f(2.0, "m", "no obstacle within this distance of the goal",
                             lo=0.0, hi=100.0)
    family: str = _f("mixed", "", "which generator draws the world: 'mixed' (a gate and "
                     "scattered obstacles), 'wall', 'chicane', 'clutter', 'narrow', 'behind', "
                     "'crowd' (4-6 followers, crowd_*), or 'crossing' (people walking across "
                     "a mixed world, crossing_*) (docs/guide/layouts.md); W below "
                     "is the narrowest passage the mixed layouts may have, the formation "
                     "plus its margins plus min_gap_m",
                     choices=LAYOUT_FAMILIES)
    wall_opening_min_w: float = _f(0.05, "W", "wall: the opening is W wider by this share "
                                   "of W, low end", lo=0.0, hi=5.0)
    wall_opening_max_w: float = _f(0.3, "W", "wall: the same, high end", lo=0.0, hi=5.0)
    wall_offset_max_w: float = _f(0.5, "W", "wall: the opening's middle lies at most this "
                                  "share of W to either side of the start-goal line",
                                  lo=0.0, hi=20.0)
    wall_thickness_m: float = _f(0.3, "m", "wall, chicane, narrow, behind: thickness of a "
                                 "wall piece", lo=0.05, hi=10.0)
    chicane_count_min: int = _f(3, "", "chicane: number of alternating pieces, low end",
                                lo=2, hi=40)
    chicane_count_max: int = _f(6, "", "chicane: the same, high end (fewer where the route "
                                "is too short for chicane_spacing_w)", lo=2, hi=40)
    chicane_spacing_w: float = _f(2.0, "W", "chicane: pieces at least this many W apart "
                                  "along the route", lo=1.0, hi=20.0)
    chicane_overlap_min_w: float = _f(0.1, "W", "chicane: a piece reaches this share of W "
                                      "past the start-goal line, low end", lo=0.0, hi=5.0)
    chicane_overlap_max_w: float = _f(0.4, "W", "chicane: the same, high end", lo=0.0,
                                      hi=5.0)
    clutter_count_min: int = _f(12, "", "clutter: number of obstacles, low end", lo=1,
                                hi=30)
    clutter_count_max: int = _f(24, "", "clutter: the same, high end", lo=1, hi=30)
    clutter_size_scale: float = _f(0.5, "", "clutter: obstacle sizes are the radius_* and "
                                   "box_side_* ranges times this", lo=0.05, hi=0.5)
    narrow_length_min_w: float = _f(0.5, "W", "narrow: length of the passage, low end",
                                    lo=0.05, hi=20.0)
    narrow_length_max_w: float = _f(1.5, "W", "narrow: the same, high end", lo=0.05,
                                    hi=20.0)
    narrow_margin_m: float = _f(0.02, "m", "narrow: the passage is drawn between the "
                                "formation's r--scaled width plus this and its nominal width "
                                "minus this", lo=0.0, hi=5.0)
    behind_bearing_rad: float = _f(0.5, "rad", "behind: the goal's bearing is within this "
                                   "of straight behind the formation", lo=0.0, hi=math.pi / 2)
    behind_clearance_min_w: float = _f(0.1, "W", "behind: the walls beside the start stand "
                                       "this share of W beyond the formation's hard width, "
                                       "low end", lo=0.0, hi=5.0)
    behind_clearance_max_w: float = _f(0.5, "W", "behind: the same, high end", lo=0.0,
                                       hi=5.0)
    crowd_world: str = _f("mixed", "", "crowd: the world the larger team crosses, 'mixed' "
                          "or 'wall'", choices=("mixed", "wall"))
    crowd_formation: str = _f("cycle", "", "crowd: the team, replacing [[followers]]: "
                              "'v4' (a V of 4), 'wedge5' (the V and one behind the "
                              "leader), 'columns6' (two columns of 3), 'hexagon5' (the "
                              "leader and 5 followers on a hexagon), 'pentagon4' (the "
                              "leader and 4 followers on a pentagon), or 'cycle' (layout L "
                              "takes the (L mod n)-th of the n of these that fit the "
                              "constraints at their slots)", choices=CROWD_FORMATIONS)
    crowd_spacing_m: float = _f(0.0, "m", "crowd: the formations' unit spacing u (0: the "
                                "scenario's first follower's distance from the leader over "
                                "sqrt 2, grown in 5 % steps until the formation fits)",
                                lo=0.0, hi=100.0)
    crossing_count_min: int = _f(2, "", "crossing: people walking across the route, low "
                                 "end", lo=1, hi=20)
    crossing_count_max: int = _f(4, "", "crossing: the same, high end", lo=1, hi=20)
    crossing_speed_min_mps: float = _f(0.5, "m/s", "crossing: walking speed, low end",
                                       lo=0.1, hi=3.0)
    crossing_speed_max_mps: float = _f(1.4, "m/s", "crossing: walking speed, high end",
                                       lo=0.1, hi=3.0)
    crossing_dwell_min_s: float = _f(5.0, "s", "crossing: a person stands at each end of "
                                     "its walk for U[min, max] (dwell_s), low end",
                                     lo=0.0, hi=1e4)
    crossing_dwell_max_s: float = _f(20.0, "s", "crossing: the same, high end", lo=0.0,
                                     hi=1e4)
    crossing_angle_rad: float = _f(0.4, "rad", "crossing: a walk crosses the route at right "
                                   "angles give or take this", lo=0.0, hi=1.2)
    crossing_reach_w: float = _f(1.5, "W", "crossing: a walk runs this far to either side "
                                 "of the route", lo=0.5, hi=20.0)
    family_corridor_w: float = _f(2.0, "W", "families other than mixed: their corridor "
                                  "(how far walls reach from the start-goal line, where "
                                  "clutter lies and the solvability disc may pass) is the "
                                  "larger of corridor_m and this many W", lo=0.5, hi=50.0)
    redraw_max: int = _f(50, "", "families other than mixed: draws tried for a solvable "
                         "world before the layout is an error", lo=1, hi=10_000)


@dataclass(frozen=True)
class VariationConfig:
    """``[variation]``: random initial conditions drawn from the run's seed (off unless
    ``enabled``; sweeps and tunes turn it on with these ranges). Each follower's position
    error is uniform in a disc of radius ``position_m`` (or a box of half side
    ``position_m``) in the leader's start frame, added to ``dx0_m``/``dy0_m``; heading
    and pan errors are uniform in [-r, r]; the leader starts at heading uniform in
    [-leader_heading_rad, leader_heading_rad] in G (goal and obstacles stay put), its
    odometry knowing it, the formation rotated with it."""

    enabled: bool = _f(False, "", "draw the initial conditions below from the run's seed")
    position_m: float = _f(0.1, "m", "follower initial position error, radius", lo=0.0,
                           hi=1.0)
    position_shape: str = _f("disc", "", "position error region", choices=("disc", "box"))
    heading_rad: float = _f(0.1, "rad", "follower initial heading error, half range", lo=0.0,
                            hi=math.pi)
    pan_rad: float = _f(0.1, "rad", "initial pan error, half range", lo=0.0, hi=math.pi)
    leader_heading_rad: float = _f(0.3, "rad", "leader initial heading in G, half range",
                                   lo=0.0, hi=math.pi)
