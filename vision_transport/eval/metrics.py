"""Metrics of a finished run, computed from GROUND TRUTH in ``log.csv``/``camera.csv``.

:func:`summarize` reads the logs of a run directory back (csv + numpy) and returns the
content of ``summary.json`` with exactly the keys of DESIGN.md ("A run directory"), plus
two documented extensions: ``constraint_margins`` (each constraint's worst value against
its bound, positive margin = satisfied) and per-follower ground-truth tracking errors.
The controller never sees ground truth; these metrics only ever do: every distance below
is recomputed from the logged truth poses and the scenario's obstacles, not taken from
the robots' own (measured) ``rho_o_m``/``rho_l_m`` columns.

How the constraints (2a)-(2g) of the paper are checked on the truth, per logged step:

- (2b) obstacle distance rho_io: robot centre to the nearest obstacle *surface*
  (cylinder: ``|c - p| - r``; box: point-to-rotated-rectangle distance; 0 inside), for
  every robot, leader included, against ``preservation.d_o_m`` (the paper's d_o; the
  leader's own ``leader.d_o_m`` is a guidance parameter, larger by construction).
- (2d) link distance rho_il: exact distance from each polygon edge L_ij (``j`` in Q_i,
  the two robots adjacent to follower ``i`` on the formation polygon of
  ``control.constraints.polygon_neighbours`` applied to the desired positions: leader
  (0, 0), follower k at (-s_k, q_k)) to the nearest obstacle surface, against
  ``preservation.d_l_m``. The paper's ``dist`` is the perpendicular distance for points
  in the strip D_ij; the exact segment distance used here equals it inside the strip and
  is the (larger than d_o) end-point distance outside it.
- (2c) robot distance: ``||p_i - p_j|| >= rho_c`` for every pair with a follower in it.
- (2a) formation scale: ``r- ||c_ij|| <= ||p_i - p_j|| <= r+ ||c_ij||`` for those pairs,
  with ``||c_ij||`` the desired curvilinear distance (leader c = (0, 0), follower c =
  (s_k, q_k)) and r+/r- from ``control.payload.payload_geometry``. Pairs with the same
  desired position (``||c_ij|| = 0``) are skipped: the bound is meaningless for them.
- (2f) sensor range: ``||p_i - p_j|| <= c_max`` for those pairs.
- (2e) velocity: ``|v| <= v_bar`` and ``|omega| <= omega_bar`` for every robot.
- (2g) scalable constraints: each ``[[constraints]]`` expression, evaluated with the
  follower's logged (truth) v and omega and the true distance to every other robot j
  (``control.constraints.parse_expression(...).evaluate``), against [lower, upper]
  intersected with any bound written into the expression text itself (``expr <= 8``).

A step violates a constraint when some robot or pair breaks it by more than
:data:`VIOLATION_TOL`; ``constraint_violations`` counts such steps.

Payload height (eq. 1) on the actual formation: the payload is taken as centred under
the centroid of all robot positions (for the paper's formation: the formation circle's
centre), and it hangs as low as its cables allow. Robot i at horizontal distance R_i from
that centre allows a depth ``sqrt(l^2 - (R_i - R_s)^2)`` below the attachment height; the
cable with the largest ``|R_i - R_s|`` (in practice the robot farthest from the centre)
is the taut one and sets the height, so eq. (1) is applied with R_f replaced by that
robot's R_i: ``h_p = d - h0 - sqrt(max(0, l^2 - max_i (R_i - R_s)^2))``. When
``|R_i - R_s| > l`` the cable would be stretched; the root is clamped at 0 and the stretch
shows up as a formation-scale (2a, r+) violation instead.

Tracking errors: ``tracking_error_rms_m`` and ``final_tracking_error_m`` are
``sqrt(xe^2 + ye^2)`` of the logged ``xe_m``/``ye_m``, i.e. the follower's *own* errors
as its controller computed them from its estimate of the leader; they are not ground
truth (the desired pose depends on the leader trajectory buffer the follower received).
Extension: each follower also gets ``true_tracking_error_rms_m`` and
``true_final_tracking_error_m`` from the log's ``true_xe_m``/``true_ye_m`` columns (the
runner's ground-truth errors), after the DESIGN keys; NaN/``null`` when those columns are
absent.

Undefined values (no camera frames, no detections, no obstacles -> ``inf`` distances) are
written as ``null`` in ``summary.json``.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vision_transport.config import ObstacleConfig, Scenario
from vision_transport.control.geometry import wrap_angle
from vision_transport.eval.rundir import (
    CAMERA_NAME,
    LOG_NAME,
    TIMING_NAME,
)

VIOLATION_TOL = 1e-9
"""A constraint counts as violated when broken by more than this (its own unit)."""

CONSTRAINT_KEYS: tuple[str, ...] = (
    "obstacle_distance", "link_distance", "robot_distance", "formation_scale",
    "sensor_range", "velocity", "scalable",
)
"""Keys of ``constraint_violations`` (DESIGN.md), in order."""

EXTRA_KEYS: frozenset[str] = frozenset({
    "wall_time_s", "sim_time_s", "controller_step_us", "leader_step_us",
    "follower_step_us", "perception_ms",
})
"""Keys :func:`summarize` accepts in ``extra`` (see its docstring)."""

_TEXT_COLUMNS = frozenset({"robot", "process", "follower"})


# ---------------------------------------------------------------------------------------
# Reading logs back


def read_csv_columns(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV file written by :class:`~vision_transport.eval.rundir.RunWriter`.

    Text columns (``robot``, ``process``, ``follower``) come back as ``str`` arrays, all
    others as float64 with NaN for empty cells (``inf`` parses as infinity).

    Returns:
        column name -> array of shape (rows,).
    """
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise ValueError(f"{path}: empty file (no header)")
        rows = [r for r in reader if r]
    out: dict[str, np.ndarray] = {}
    for k, name in enumerate(header):
        cells = [r[k] if k < len(r) else "" for r in rows]
        if name in _TEXT_COLUMNS:
            out[name] = np.array(cells, dtype=str)
        else:
            out[name] = np.array([float(c) if c else math.nan for c in cells], dtype=float)
    return out


def _follower_number(text: str) -> int:
    """``"f2"`` or ``"2"`` -> 2."""
    return int(text[1:]) if text[:1] in ("f", "F") else int(float(text))


@dataclass(frozen=True)
class RunLog:
    """``log.csv`` arranged per step and robot.

    Robot index 0 is the leader, index k the follower ``fk``. Every array has shape
    (T, n + 1) (T logged steps); cells a robot did not log are NaN (``""`` for process).

    Attributes:
        t_s: step times, s, shape (T,), in log order.
        robots: robot names, ``("leader", "f1", ...)``.
        columns: column name -> (T, n + 1) array (float, or str for ``process``).
    """

    t_s: np.ndarray
    robots: tuple[str, ...]
    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def xy(self) -> np.ndarray:
        """Truth positions, m, shape (T, n + 1, 2)."""
        return np.stack((self.columns["x_m"], self.columns["y_m"]), axis=-1)


def read_log(path: Path, n_followers: int | None = None) -> RunLog:
    """Read ``log.csv`` into a :class:`RunLog` (rows grouped by their ``t_s`` text).

    Args:
        path: the ``log.csv`` file.
        n_followers: followers to expect; default: the highest ``fk`` in the file.
    """
    cols = read_csv_columns(path)
    robot = cols["robot"]
    numbers = np.array([0 if r == "leader" else _follower_number(r) for r in robot], dtype=int)
    n = int(numbers.max(initial=0)) if n_followers is None else int(n_followers)
    # Group by time value; the writer formats t_s with fixed digits, so equal times are
    # equal floats after parsing.
    t_all = cols["t_s"]
    times, step = np.unique(t_all, return_inverse=True)
    T, R = times.shape[0], n + 1
    keep = numbers <= n
    out: dict[str, np.ndarray] = {}
    for name, values in cols.items():
        if name in ("t_s", "robot"):
            continue
        if name == "process":
            arr = np.full((T, R), "", dtype=values.dtype if values.size else "<U12")
        else:
            arr = np.full((T, R), math.nan)
        arr[step[keep], numbers[keep]] = values[keep]
        out[name] = arr
    names = ("leader",) + tuple(f"f{k}" for k in range(1, n + 1))
    return RunLog(t_s=times, robots=names, columns=out)


def read_camera(path: Path) -> dict[str, np.ndarray]:
    """Read ``camera.csv``; ``follower`` becomes an int array (1-based), others float."""
    cols = read_csv_columns(path)
    cols["follower"] = np.array([_follower_number(f) for f in cols["follower"]], dtype=int)
    return cols


# ---------------------------------------------------------------------------------------
# Truth geometry (vectorised over N query points / segments)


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
# Formation helpers


def desired_positions(scenario: Scenario) -> np.ndarray:
    """Desired positions in the leader frame, (n + 1, 2): leader (0, 0), follower (-s, q)."""
    rows = [(0.0, 0.0)] + [(-f.s_m, f.q_m) for f in scenario.followers]
    return np.array(rows, dtype=float)


def curvilinear_positions(scenario: Scenario) -> np.ndarray:
    """Curvilinear displacements c, (n + 1, 2): leader (0, 0), follower (s_k, q_k)."""
    rows = [(0.0, 0.0)] + [(f.s_m, f.q_m) for f in scenario.followers]
    return np.array(rows, dtype=float)


def polygon_edges(scenario: Scenario) -> list[tuple[int, int]]:
    """Edges (i, j), i < j, of the formation polygon (robot indices, 0 = leader), sorted.

    ``control.constraints.polygon_neighbours`` gives every robot its (previous, next)
    robot on the polygon of the desired positions; the edges are the distinct pairs
    (one edge for a leader and one follower).
    """
    from vision_transport.control.constraints import polygon_neighbours

    edges = set()
    for k, pair in enumerate(polygon_neighbours(desired_positions(scenario))):
        for j in pair:
            if int(j) != k:
                edges.add((min(k, int(j)), max(k, int(j))))
    return sorted(edges)


def scale_bounds(scenario: Scenario) -> tuple[float, float]:
    """(r_minus, r_plus) of eq. (2) for the scenario's formation geometry."""
    from vision_transport.control.payload import payload_geometry

    f = scenario.formation
    res = payload_geometry(f.cable_length_m, f.attach_height_m, f.payload_height_m,
                           f.h_min_m, f.suspension_radius_m, f.formation_radius_m)
    return float(res.r_minus), float(res.r_plus)


def payload_height(xy: np.ndarray, scenario: Scenario) -> np.ndarray:
    """Payload clearance h_p, m, (T,), from eq. (1) on the actual formation.

    Args:
        xy: truth positions of all robots, (T, n + 1, 2).

    See the module docstring for the choice of centre and radius.
    """
    f = scenario.formation
    centre = np.nanmean(xy, axis=1, keepdims=True)
    radius = np.linalg.norm(xy - centre, axis=-1)
    lean = np.nanmax(np.abs(radius - f.suspension_radius_m), axis=1)
    under = f.cable_length_m ** 2 - lean ** 2
    return f.attach_height_m - f.payload_height_m - np.sqrt(np.maximum(under, 0.0))


def _evaluate_expression(expr: Any, v: np.ndarray, omega: np.ndarray, dist: np.ndarray,
                         v_bar: float, omega_bar: float) -> np.ndarray:
    """Evaluate a parsed scalable-constraint expression element-wise, (N,)."""
    try:
        out = np.asarray(expr.evaluate(v, omega, dist, v_bar, omega_bar), dtype=float)
        if out.shape == v.shape:
            return out
        if out.ndim == 0:
            return np.full(v.shape, float(out))
    except (TypeError, ValueError):
        pass  # the expression only takes scalars: evaluate one by one below
    return np.array([float(expr.evaluate(float(a), float(b), float(c), v_bar, omega_bar))
                     for a, b, c in zip(v, omega, dist, strict=True)], dtype=float)


# ---------------------------------------------------------------------------------------
# Statistics helpers


def _finite_min(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=float)
    a = a[~np.isnan(a)]
    return float(a.min()) if a.size else math.nan


def _finite_max(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=float)
    a = a[~np.isnan(a)]
    return float(a.max()) if a.size else math.nan


def _rms(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=float)
    a = a[~np.isnan(a)]
    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


def _mean_std(samples: Any) -> tuple[float, float]:
    a = np.asarray(samples if samples is not None else [], dtype=float).ravel()
    a = a[~np.isnan(a)]
    if not a.size:
        return math.nan, math.nan
    return float(a.mean()), float(a.std())


def longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of True in a 1-D bool array."""
    best = cur = 0
    for m in np.asarray(mask, dtype=bool):
        cur = cur + 1 if m else 0
        best = max(best, cur)
    return best


def _margin(worst: float, bound: float, lower_is_bad: bool) -> dict[str, float]:
    margin = worst - bound if lower_is_bad else bound - worst
    return {"worst_m": worst, "bound_m": bound, "margin_m": margin}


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


# ---------------------------------------------------------------------------------------
# The summary


def _controller_timing(extra: Mapping[str, Any]) -> dict[str, float]:
    given = extra.get("controller_step_us")
    if given is not None:
        out = {k: float(given[k]) if given.get(k) is not None else math.nan
               for k in ("leader_mean", "leader_std", "follower_mean", "follower_std")}
        return out
    lm, ls = _mean_std(extra.get("leader_step_us"))
    fm, fs = _mean_std(extra.get("follower_step_us"))
    return {"leader_mean": lm, "leader_std": ls, "follower_mean": fm, "follower_std": fs}


def _perception_timing(run_dir: Path, camera: dict[str, np.ndarray] | None,
                       extra: Mapping[str, Any]) -> dict[str, float]:
    given = extra.get("perception_ms")
    if given is not None:
        return {"render_mean": float(given.get("render_mean", math.nan)),
                "detect_mean": float(given.get("detect_mean", math.nan))}
    source: dict[str, np.ndarray] | None = None
    timing_path = run_dir / TIMING_NAME
    if timing_path.exists():
        source = read_csv_columns(timing_path)
    elif camera is not None:
        source = camera
    if source is None or "render_ms" not in source:
        return {"render_mean": math.nan, "detect_mean": math.nan}
    return {"render_mean": _mean_std(source["render_ms"])[0],
            "detect_mean": _mean_std(source["detect_ms"])[0]}


def summarize(run_dir: Path, scenario: Scenario, extra: Mapping[str, Any] | None = None
              ) -> dict[str, Any]:
    """The ``summary.json`` content of a finished run, from its logs and ground truth.

    Reads ``run_dir/log.csv`` (required), ``run_dir/camera.csv`` and ``run_dir/timing.csv``
    (optional: missing means no camera frames / no timings).

    Args:
        run_dir: the run directory (after :meth:`RunWriter.finish`).
        scenario: the scenario that was run.
        extra: what the logs cannot tell, all optional (missing -> ``null``):
            ``wall_time_s`` (float, s) -- wall time of the run;
            ``leader_step_us`` / ``follower_step_us`` (sequences, us) -- per-step
            controller times (mean and population std are computed), or
            ``controller_step_us`` (mapping with leader_mean, leader_std, follower_mean,
            follower_std, us) given directly;
            ``perception_ms`` (mapping render_mean, detect_mean, ms) -- overrides the
            means from timing.csv/camera.csv;
            ``sim_time_s`` (float, s) -- overrides the default, the last logged t_s.

    Returns:
        dict with the DESIGN keys in DESIGN order plus ``constraint_margins`` (and, per
        follower, ``true_tracking_error_rms_m``, ``true_final_tracking_error_m``); floats that
        are undefined are NaN/inf here and become ``null`` in ``summary.json``.

    Raises:
        ValueError: an unknown key in ``extra``.
        FileNotFoundError: no ``log.csv``.
    """
    extra = dict(extra or {})
    unknown = set(extra) - EXTRA_KEYS
    if unknown:
        raise ValueError(f"summarize: unknown extra key(s) {sorted(unknown)}; "
                         f"valid: {sorted(EXTRA_KEYS)}")
    run_dir = Path(run_dir)
    n = len(scenario.followers)
    log = read_log(run_dir / LOG_NAME, n_followers=n)
    camera_path = run_dir / CAMERA_NAME
    camera = read_camera(camera_path) if camera_path.exists() else None
    geo = truth_geometry(log, scenario)
    T, R = log.xy.shape[0], n + 1
    t = log.t_s

    v, omega = log["v_mps"], log["omega_radps"]
    pres, lim, form = scenario.preservation, scenario.limits, scenario.formation

    # --- goal ------------------------------------------------------------------------------
    goal = np.array([scenario.goal.x_m, scenario.goal.y_m])
    goal_dist = np.linalg.norm(log.xy[:, 0] - goal, axis=-1)
    at_goal = np.flatnonzero(goal_dist <= scenario.goal.tolerance_m)
    goal_reached = bool(at_goal.size)
    time_to_goal = float(t[at_goal[0]]) if goal_reached else math.nan
    sim_time = float(extra["sim_time_s"]) if "sim_time_s" in extra else (
        float(t[-1]) if T else 0.0)
    wall = float(extra["wall_time_s"]) if extra.get("wall_time_s") is not None else math.nan
    rtf = sim_time / wall if wall > 0 else math.nan

    # --- constraints per step -----------------------------------------------------------
    tol = VIOLATION_TOL
    pair = geo.pair_dist
    # Pairs with a follower: every pair (there is one leader); use the upper triangle.
    iu, ju = np.triu_indices(R, k=1)
    pd = pair[:, iu, ju] if iu.size else np.zeros((T, 0))
    c = curvilinear_positions(scenario)
    c_norm = np.linalg.norm(c[iu] - c[ju], axis=-1) if iu.size else np.zeros(0)
    r_minus, r_plus = scale_bounds(scenario)

    with np.errstate(invalid="ignore"):
        obst_bad = np.any(geo.rho_o < pres.d_o_m - tol, axis=1)
        link_bad = np.any(geo.rho_l < pres.d_l_m - tol, axis=1)
        robot_bad = np.any(pd < form.rho_c_m - tol, axis=1)
        sensor_bad = np.any(pd > form.c_max_m + tol, axis=1)
        valid_c = c_norm > 1e-12
        lo_b, hi_b = r_minus * c_norm[valid_c], r_plus * c_norm[valid_c]
        pdv = pd[:, valid_c]
        scale_bad = np.any((pdv < lo_b - tol) | (pdv > hi_b + tol), axis=1)
        vel_bad = np.any((np.abs(v) > lim.v_bar_mps + tol)
                         | (np.abs(omega) > lim.omega_bar_radps + tol), axis=1)

    scalable_bad = np.zeros(T, dtype=bool)
    scalable_margins: dict[str, dict[str, float]] = {}
    if scenario.constraints and n:
        from vision_transport.control.constraints import parse_expression

        for k, cons in enumerate(scenario.constraints):
            expr = parse_expression(cons.expr)
            # The text may carry its own comparison ("expr <= 8"): both bounds apply.
            lower = max(cons.lower, float(getattr(expr, "lower", -math.inf)))
            upper = min(cons.upper, float(getattr(expr, "upper", math.inf)))
            values = np.full((T, R, R), math.nan)
            for i in range(1, R):
                for j in range(R):
                    if j == i:
                        continue
                    values[:, i, j] = _evaluate_expression(
                        expr, v[:, i], omega[:, i], pair[:, i, j], lim.v_bar_mps,
                        lim.omega_bar_radps)
            with np.errstate(invalid="ignore"):
                bad = (values < lower - tol) | (values > upper + tol)
            scalable_bad |= np.any(bad.reshape(T, -1), axis=1)
            vmin, vmax = _finite_min(values), _finite_max(values)
            sides = []
            if math.isfinite(lower):
                sides.append(vmin - lower)
            if math.isfinite(upper):
                sides.append(upper - vmax)
            label = cons.name if cons.name not in scalable_margins else f"{cons.name} [{k}]"
            scalable_margins[label] = {
                "min_value": vmin, "max_value": vmax, "lower": lower, "upper": upper,
                "margin": min(sides) if sides else math.inf}

    violations = {
        "obstacle_distance": int(obst_bad.sum()), "link_distance": int(link_bad.sum()),
        "robot_distance": int(robot_bad.sum()), "formation_scale": int(scale_bad.sum()),
        "sensor_range": int(sensor_bad.sum()), "velocity": int(vel_bad.sum()),
        "scalable": int(scalable_bad.sum()),
    }

    # --- payload -------------------------------------------------------------------------
    h_p = payload_height(log.xy, scenario) if T else np.zeros(0)
    min_h = _finite_min(h_p)

    # --- camera ----------------------------------------------------------------------------
    frames = 0 if camera is None else int(camera["t_s"].shape[0])
    detected = (np.zeros(0, dtype=bool) if camera is None
                else np.nan_to_num(camera["detected"], nan=0.0) > 0.5)
    tag_loss = float(1.0 - detected.mean()) if frames else math.nan
    frame_period = 1.0 / scenario.camera.rate_hz

    # --- per follower ----------------------------------------------------------------------
    followers: dict[str, dict[str, Any]] = {}
    for i in range(1, R):
        info: dict[str, Any] = {}
        if camera is not None:
            sel = camera["follower"] == i
            order = np.argsort(camera["frame"][sel], kind="stable")
            det = detected[sel][order]
            info["tag_loss_rate"] = float(1.0 - det.mean()) if det.size else math.nan
            info["longest_tag_loss_s"] = (longest_run(~det) * frame_period if det.size
                                          else math.nan)
            ds = sel & detected
            ex = camera["est_x_m"][ds] - camera["true_x_m"][ds]
            ey = camera["est_y_m"][ds] - camera["true_y_m"][ds]
            eth = wrap_angle(camera["est_theta_rad"][ds] - camera["true_theta_rad"][ds])
            info["pose_error_rms_m"] = _rms(np.hypot(ex, ey))
            info["heading_error_rms_rad"] = _rms(eth)
        else:
            info.update(tag_loss_rate=math.nan, longest_tag_loss_s=math.nan,
                        pose_error_rms_m=math.nan, heading_error_rms_rad=math.nan)
        others = pair[:, i, :]
        info["min_obstacle_distance_m"] = _finite_min(geo.rho_o[:, i])
        info["min_link_distance_m"] = _finite_min(geo.rho_l[:, i])
        info["min_robot_distance_m"] = _finite_min(others)
        info["max_robot_distance_m"] = _finite_max(others)
        info["max_abs_v_mps"] = _finite_max(np.abs(v[:, i]))
        info["max_abs_omega_radps"] = _finite_max(np.abs(omega[:, i]))
        err = np.hypot(log["xe_m"][:, i], log["ye_m"][:, i])
        info["tracking_error_rms_m"] = _rms(err)
        finite_err = err[~np.isnan(err)]
        info["final_tracking_error_m"] = float(finite_err[-1]) if finite_err.size else math.nan
        # Extension: the same from the ground-truth errors the runner logs beside them.
        if "true_xe_m" in log.columns and "true_ye_m" in log.columns:
            true_err = np.hypot(log["true_xe_m"][:, i], log["true_ye_m"][:, i])
        else:
            true_err = np.full(T, math.nan)
        info["true_tracking_error_rms_m"] = _rms(true_err)
        finite_true = true_err[~np.isnan(true_err)]
        info["true_final_tracking_error_m"] = (float(finite_true[-1]) if finite_true.size
                                               else math.nan)
        proc = log["process"][:, i]
        logged = proc != ""
        total = int(logged.sum())
        info["process_fraction"] = {
            p: (float(np.sum(proc == p)) / total if total else math.nan)
            for p in ("normal", "transition", "preservation")}
        # DESIGN keys first, in DESIGN order; the extension keys after them.
        for key in ("true_tracking_error_rms_m", "true_final_tracking_error_m"):
            info[key] = info.pop(key)
        followers[str(i)] = info

    # --- margins (extension) -------------------------------------------------------------
    worst_ratio_lo = _finite_min(pdv / c_norm[valid_c]) if pdv.size else math.nan
    worst_ratio_hi = _finite_max(pdv / c_norm[valid_c]) if pdv.size else math.nan
    max_v = _finite_max(np.abs(v))
    max_w = _finite_max(np.abs(omega))
    margins: dict[str, Any] = {
        "obstacle_distance": _margin(_finite_min(geo.rho_o), pres.d_o_m, True),
        "link_distance": _margin(_finite_min(geo.rho_l), pres.d_l_m, True),
        "robot_distance": _margin(_finite_min(pd), form.rho_c_m, True),
        "formation_scale": {
            "min_ratio": worst_ratio_lo, "max_ratio": worst_ratio_hi, "r_minus": r_minus,
            "r_plus": r_plus,
            "margin": min(worst_ratio_lo - r_minus, r_plus - worst_ratio_hi)},
        "sensor_range": _margin(_finite_max(pd), form.c_max_m, False),
        "velocity": {
            "max_abs_v_mps": max_v, "v_bar_mps": lim.v_bar_mps,
            "margin_v_mps": lim.v_bar_mps - max_v,
            "max_abs_omega_radps": max_w, "omega_bar_radps": lim.omega_bar_radps,
            "margin_omega_radps": lim.omega_bar_radps - max_w},
        "scalable": scalable_margins,
        "payload_height": _margin(min_h, form.h_min_m, True),
    }

    return {
        "scenario": scenario.scenario.name,
        "seed": int(scenario.scenario.seed),
        "goal_reached": goal_reached,
        "time_to_goal_s": time_to_goal,
        "sim_time_s": sim_time,
        "wall_time_s": wall,
        "real_time_factor": rtf,
        "steps": int(T),
        "camera_frames": frames,
        "tag_loss_rate": tag_loss,
        "min_payload_height_m": min_h,
        "constraint_violations": violations,
        "controller_step_us": _controller_timing(extra),
        "perception_ms": _perception_timing(run_dir, camera, extra),
        "leader": {
            "min_obstacle_distance_m": _finite_min(geo.rho_o[:, 0]),
            "max_abs_v_mps": _finite_max(np.abs(v[:, 0])),
            "max_abs_omega_radps": _finite_max(np.abs(omega[:, 0])),
        },
        "followers": followers,
        "constraint_margins": margins,
    }


# ---------------------------------------------------------------------------------------
# Human summary


def _num(x: Any, fmt: str = ".3f", unit: str = "") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:{fmt}}{unit}"


def _pct(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{100.0 * x:.1f} %"


def format_summary_lines(summary: Mapping[str, Any]) -> list[str]:
    """A short human summary of a run (for ``make demo``), one string per line.

    Works on the dict of :func:`summarize` or on ``summary.json`` read back (``null``s).
    """
    s = summary
    lines: list[str] = []
    if s.get("goal_reached"):
        goal = f"goal reached at t = {_num(s.get('time_to_goal_s'), '.2f', ' s')}"
    else:
        goal = "goal NOT reached"
    lines.append(f"{s.get('scenario')} (seed {s.get('seed')}): {goal}; simulated "
                 f"{_num(s.get('sim_time_s'), '.2f', ' s')} in {s.get('steps')} steps")
    lines.append(f"wall time {_num(s.get('wall_time_s'), '.2f', ' s')}, real-time factor "
                 f"{_num(s.get('real_time_factor'), '.2f', 'x')}")
    per = ", ".join(
        f"F{k} {_pct(f.get('tag_loss_rate'))} "
        f"(longest {_num(f.get('longest_tag_loss_s'), '.2f', ' s')})"
        for k, f in s.get("followers", {}).items())
    lines.append(f"tag loss {_pct(s.get('tag_loss_rate'))} of {s.get('camera_frames')} "
                 f"frames; {per}")
    viol = s.get("constraint_violations", {})
    m = s.get("constraint_margins", {})
    lines.append("constraints (worst vs bound, margin > 0 = satisfied; violated steps):")

    def dist_line(key: str, label: str, bound_name: str, worst_name: str) -> str:
        e = m.get(key, {})
        return (f"  {label}: {worst_name} {_num(e.get('worst_m'), '.3f', ' m')} vs "
                f"{bound_name} {_num(e.get('bound_m'), '.3f', ' m')}, margin "
                f"{_num(e.get('margin_m'), '+.3f', ' m')}; {viol.get(key, 0)} steps")

    lines.append(dist_line("obstacle_distance", "(2b) obstacle distance", "d_o", "min"))
    lines.append(dist_line("link_distance", "(2d) link distance", "d_l", "min"))
    lines.append(dist_line("robot_distance", "(2c) robot distance", "rho_c", "min"))
    fs = m.get("formation_scale", {})
    lines.append(f"  (2a) formation scale: ratio {_num(fs.get('min_ratio'))}.."
                 f"{_num(fs.get('max_ratio'))} vs [{_num(fs.get('r_minus'))}, "
                 f"{_num(fs.get('r_plus'))}], margin {_num(fs.get('margin'), '+.3f')}; "
                 f"{viol.get('formation_scale', 0)} steps")
    lines.append(dist_line("sensor_range", "(2f) sensor range", "c_max", "max"))
    ve = m.get("velocity", {})
    lines.append(f"  (2e) velocity: |v| {_num(ve.get('max_abs_v_mps'), '.3f', ' m/s')} vs "
                 f"{_num(ve.get('v_bar_mps'), '.2f')}, |omega| "
                 f"{_num(ve.get('max_abs_omega_radps'), '.3f', ' rad/s')} vs "
                 f"{_num(ve.get('omega_bar_radps'), '.2f')}; {viol.get('velocity', 0)} steps")
    for name, e in m.get("scalable", {}).items():
        lines.append(f"  (2g) {name}: {_num(e.get('min_value'))}..{_num(e.get('max_value'))}"
                     f", margin {_num(e.get('margin'), '+.3f')}")
    if m.get("scalable"):
        lines.append(f"  (2g) scalable constraints violated on {viol.get('scalable', 0)} steps")
    ph = m.get("payload_height", {})
    lines.append(f"  payload height: min {_num(ph.get('worst_m'), '.3f', ' m')} vs h_min "
                 f"{_num(ph.get('bound_m'), '.3f', ' m')}, margin "
                 f"{_num(ph.get('margin_m'), '+.3f', ' m')}")
    return lines


__all__ = [
    "CONSTRAINT_KEYS", "EXTRA_KEYS", "VIOLATION_TOL", "RunLog", "TruthGeometry",
    "curvilinear_positions", "desired_positions", "format_summary_lines",
    "link_obstacle_distance", "longest_run", "obstacle_distance", "payload_height",
    "point_obstacle_distance", "point_segment_distance", "polygon_edges", "read_camera",
    "read_csv_columns", "read_log", "scale_bounds", "segment_obstacle_distance",
    "summarize", "truth_geometry",
]
