"""Where generated obstacles may go: the placement helpers the mixed layouts
(:mod:`vision_transport.config.layout`) and the layout families
(:mod:`vision_transport.config.families`) share (pure geometry, numpy).

Frames as in :mod:`vision_transport.config.layout`: G, and the route frame (station t along
start -> goal, lateral y to its left).
"""

from __future__ import annotations

import math

import numpy as np

from vision_transport.config.passage import (
    RouteFrame,
    bounding_radius,
    point_distance,
    segment_distance,
)
from vision_transport.config.schema import LayoutConfig, ObstacleConfig, Scenario

__all__ = ["ROUND_M", "TRIES", "Placer", "draw_shape", "half_range", "round_to",
           "route_obstacle", "scatter", "start_points"]

#: Coordinates and sizes are rounded to this, m (rad for yaw: 1e-4).
ROUND_M = 1e-3
#: Placement attempts per scattered obstacle and per gate station.
TRIES = 300


def round_to(x: float, step: float = ROUND_M) -> float:
    """``x`` rounded to a multiple of ``step`` (and to 6 decimals, so it prints short)."""
    return round(round(x / step) * step, 6)


def start_points(sc: Scenario) -> tuple[np.ndarray, float]:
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


class Placer:
    """Checks of one layout's obstacles: the route tube, the clear zones, the corridor."""

    def __init__(self, sc: Scenario, frame: RouteFrame, goal: np.ndarray, gap: float) -> None:
        lay = sc.layout
        self.frame, self.goal, self.half_gap = frame, goal, gap / 2
        self.start_pts, self.start_r = start_points(sc)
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


def draw_shape(rng: np.random.Generator, lay: LayoutConfig) -> str:
    return "box" if rng.random() < lay.box_fraction else "cylinder"


def route_obstacle(frame: RouteFrame, shape: str, t: float, y: float, along: float, lateral: float,
              yaw: float | None = None) -> ObstacleConfig:
    """An obstacle centred at (t, y) of the route frame; ``along``/``lateral`` are the
    half-extents of a box along and across the route (a cylinder: lateral = radius)."""
    x, yy = frame.world(t, y)
    if shape == "cylinder":
        return ObstacleConfig(shape="cylinder", x_m=round_to(x), y_m=round_to(yy),
                              radius_m=round_to(lateral))
    return ObstacleConfig(shape="box", x_m=round_to(x), y_m=round_to(yy),
                          size_x_m=round_to(2 * along), size_y_m=round_to(2 * lateral),
                          yaw_rad=round_to(frame.yaw if yaw is None else yaw, 1e-4))


def half_range(lay: LayoutConfig, shape: str) -> tuple[float, float]:
    if shape == "cylinder":
        return lay.radius_min_m, lay.radius_max_m
    return lay.box_side_min_m / 2, lay.box_side_max_m / 2


def scatter(rng: np.random.Generator, sc: Scenario, placer: Placer, count: int) -> None:
    """Step 3 of the module docstring: ``count`` obstacles anywhere allowed (fewer if
    they do not fit in :data:`TRIES` attempts each)."""
    lay, frame = sc.layout, placer.frame
    for _ in range(count):
        for _ in range(TRIES):
            shape = draw_shape(rng, lay)
            h = round_to(float(rng.uniform(*half_range(lay, shape))))
            al = round_to(float(rng.uniform(*half_range(lay, "box"))))
            t = float(rng.uniform(0.0, frame.length))
            y = float(rng.uniform(-1.0, 1.0)) * placer.corridor
            yaw = frame.yaw + float(rng.uniform(-math.pi / 2, math.pi / 2))
            ob = route_obstacle(frame, shape, t, y, al, h, yaw)
            if (placer.clear_of_route(ob) and placer.clear_of_zones(ob)
                    and placer.clear_of_others(ob)):
                placer.placed.append(ob)
                break


