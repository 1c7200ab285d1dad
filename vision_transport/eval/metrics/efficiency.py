"""How long the transport took against the shortest it could have (issue 31, item 5).

The reference is the leader alone driving the shortest free path from its start to the
goal's tolerance disc at its speed bound ṽ: the path is searched on a grid of
:data:`GRID_M` (coarser for a goal hundreds of metres away, at most :data:`MAX_CELLS`
cells; 16-connected, so up to about 3 % longer than the true shortest path)
whose free cells keep the leader's body radius from every obstacle. The time ratio is
the run's time to goal over that path's length (less the tolerance) over ṽ: 1 is a
leader that never slowed, never detoured and never waited; the paper's leader law slows
near obstacles by design (eq. (5)), so a ratio above 1 is expected, and its share of
waiting for the formation is reported beside it (``leader.wait_fraction``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from vision_transport.config.passage import point_distance

#: The grid of the shortest-path search, m.
GRID_M = 0.1
#: At most this many grid cells (the grid coarsens beyond it), about 40 MB of graph.
MAX_CELLS = 400_000
#: How far the search reaches beyond the box of start, goal and obstacles, m.
PAD_M = 3.0
#: The 16 grid moves (the 8 neighbours and the knight's moves) and their lengths, in
#: cells: a path of them is at most about 3 % longer than the straight line.
MOVES = tuple((di, dj, math.hypot(di, dj)) for di in range(-2, 3) for dj in range(-2, 3)
              if (di or dj) and (abs(di) < 2 or abs(dj) < 2) and not (
                  abs(di) == 2 and dj == 0 or abs(dj) == 2 and di == 0))


def _free_grid(start: np.ndarray, goal: np.ndarray, obstacles: Any, radius_m: float
               ) -> tuple[np.ndarray, np.ndarray, float]:
    """(origin (2,), free (nx, ny) bool, cell m) of the search grid: :data:`GRID_M`, or
    coarser where the box would hold more than :data:`MAX_CELLS` cells (a goal hundreds
    of metres away)."""
    pts = [start, goal] + [np.array([ob.x_m, ob.y_m]) for ob in obstacles]
    reach = max([0.0] + [max(ob.radius_m, ob.size_x_m, ob.size_y_m) for ob in obstacles])
    lo = np.min(pts, axis=0) - PAD_M - reach
    hi = np.max(pts, axis=0) + PAD_M + reach
    cell = max(GRID_M, math.sqrt(float(np.prod(hi - lo)) / MAX_CELLS))
    nx, ny = (int(math.ceil(v)) + 1 for v in (hi - lo) / cell)
    xs, ys = lo[0] + cell * np.arange(nx), lo[1] + cell * np.arange(ny)
    cells = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    free = np.ones(len(cells), dtype=bool)
    for ob in obstacles:
        free &= point_distance(cells, ob) > radius_m
    return lo, free.reshape(nx, ny), cell


def shortest_free_path_m(start_xy: Any, goal_xy: Any, obstacles: Any, radius_m: float,
                         stop_within_m: float = 0.0) -> float:
    """Length of the shortest grid path (m) from ``start_xy`` to within ``stop_within_m``
    of ``goal_xy`` whose every cell is farther than ``radius_m`` from every obstacle
    (Dijkstra, 16-connected, on :func:`_free_grid`'s grid; scipy's csgraph); inf when
    none exists. The start cell counts as free (a robot starts where it is)."""
    start, goal = np.asarray(start_xy, dtype=float), np.asarray(goal_xy, dtype=float)
    lo, free, cell = _free_grid(start, goal, tuple(obstacles), radius_m)
    nx, ny = free.shape
    si, sj = (int(round(v)) for v in (start - lo) / cell)
    free[si, sj] = True
    index = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, lengths = [], [], []
    for di, dj, step in MOVES:
        a = free[max(0, -di):nx - max(0, di), max(0, -dj):ny - max(0, dj)]
        b = free[max(0, di):nx - max(0, -di) or None, max(0, dj):ny - max(0, -dj) or None]
        both = a & b
        rows.append(index[max(0, -di):nx - max(0, di), max(0, -dj):ny - max(0, dj)][both])
        cols.append(index[max(0, di):nx - max(0, -di) or None,
                          max(0, dj):ny - max(0, -dj) or None][both])
        lengths.append(np.full(int(both.sum()), step * cell))
    graph = csr_matrix((np.concatenate(lengths), (np.concatenate(rows),
                                                   np.concatenate(cols))),
                       shape=(nx * ny, nx * ny))
    dist = dijkstra(graph, indices=int(index[si, sj])).reshape(nx, ny)
    centres = lo + cell * np.stack(np.meshgrid(np.arange(nx), np.arange(ny),
                                                 indexing="ij"), axis=-1)
    target = np.hypot(*(centres - goal).transpose(2, 0, 1)) <= max(stop_within_m, cell)
    return float(np.min(dist[target & free])) if np.any(target & free) else math.inf


def efficiency(scenario: Any, time_to_goal_s: float) -> dict[str, float]:
    """``summary.json``'s ``efficiency``: the shortest free path from the leader's start
    to the goal's tolerance disc (m), the time the leader alone needs on it at ṽ (s), and
    the run's time to goal over that time (NaN without a goal reached or a path)."""
    goal = (scenario.goal.x_m, scenario.goal.y_m)
    path = shortest_free_path_m((0.0, 0.0), goal, scenario.obstacles,
                                scenario.leader.body_radius_m, scenario.goal.tolerance_m)
    ideal_s = path / scenario.leader.v_tilde_mps
    ratio = (time_to_goal_s / ideal_s
             if math.isfinite(time_to_goal_s) and math.isfinite(ideal_s) and ideal_s > 0.0
             else math.nan)
    return {"shortest_path_m": path, "shortest_path_time_s": ideal_s, "time_ratio": ratio}
