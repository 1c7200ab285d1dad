"""Metrics of a finished run, computed from GROUND TRUTH in ``log.csv``/``camera.csv``.

:func:`summarize` reads the logs of a run directory back (:mod:`vision_transport.eval.rundir.read`)
and returns the content of ``summary.json`` with exactly the keys of DESIGN.md ("A run
directory"), plus two documented extensions: ``constraint_margins`` (each constraint's
worst value against its bound, positive margin = satisfied) and per-follower ground-truth
tracking errors. The controller never sees ground truth; these metrics only ever do: every
distance below is recomputed from the logged truth poses and the scenario's obstacles
(:mod:`vision_transport.eval.metrics.geometry`), not taken from the robots' own (measured)
``rho_o_m``/``rho_l_m`` columns.

How the constraints (2a)-(2g) of the paper are checked on the truth, per logged step:

- (2b) obstacle distance rho_io: robot centre to the nearest obstacle *surface*, for
  every robot, leader included, against ``preservation.d_o_m`` (the paper's d_o; the
  leader's own ``leader.d_o_m`` is a guidance parameter, larger by construction).
- (2d) link distance rho_il: exact distance from each polygon edge L_ij (``j`` in Q_i,
  the two robots adjacent to follower ``i`` on the formation polygon) to the nearest
  obstacle surface, against ``preservation.d_l_m``. The paper's ``dist`` is the
  perpendicular distance for points in the strip D_ij; the exact segment distance used
  here equals it inside the strip and is the (larger than d_o) end-point distance
  outside it.
- (2c) robot distance: ``||p_i - p_j|| >= rho_c`` for every pair with a follower in it.
- (2a) formation scale: ``r- ||c_ij|| <= ||p_i - p_j|| <= r+ ||c_ij||`` for those pairs,
  with ``||c_ij||`` the desired curvilinear distance (leader c = (0, 0), follower c =
  (s_k, q_k)) and r+/r- from Section II-B
  (:func:`~vision_transport.eval.metrics.geometry.scale_bounds`).
  Pairs with the same desired position (``||c_ij|| = 0``) are skipped: the bound is
  meaningless for them.
- (2f) sensor range: ``||p_i - p_j|| <= c_max`` for those pairs.
- (2e) velocity: ``|v| <= v_bar`` and ``|omega| <= omega_bar`` for every robot.
- (2g) scalable constraints: each ``[[constraints]]`` expression, evaluated with the
  follower's logged (truth) v and omega and the true distance to every other robot j
  (``control.expressions.parse_expression(...).evaluate``), against [lower, upper]
  intersected with any bound written into the expression text itself (``expr <= 8``).

A step violates a constraint when some robot or pair breaks it by more than
:data:`VIOLATION_TOL`; ``constraint_violations`` counts such steps. The payload height
(Section II-B on the actual formation) is
:func:`~vision_transport.eval.metrics.geometry.payload_height`.

Tracking errors: ``tracking_error_rms_m`` and ``final_tracking_error_m`` are
``sqrt(xe^2 + ye^2)`` of the logged ``xe_m``/``ye_m``, i.e. the follower's *own* errors
as its controller computed them from its estimate of the leader; they are not ground
truth (the desired pose depends on the leader trajectory buffer the follower received).
Extension: each follower also gets ``true_tracking_error_rms_m`` and
``true_final_tracking_error_m`` from the log's ``true_xe_m``/``true_ye_m`` columns (the
runner's ground-truth errors), after the DESIGN keys; NaN/``null`` when those columns are
absent.

Extension keys after ``constraint_margins``:

- ``sensing_mode`` (``scenario.sensing.mode``, "camera" or "ideal": with "ideal" the
  camera figures come from exact poses, so the tag loss is 0 and the pose errors are 0);
- ``success``: the goal was reached, no constraint was violated on any step (every
  ``constraint_violations`` count is 0) and no collision happened;
- ``collisions`` from ``collisions.csv`` (a run directory without one counts none):
  ``count`` the events (onsets of contact: a pair in contact over consecutive steps is
  one), ``robots`` per robot (``leader``, ``1``, ...) the events it took part in (a
  robot pair counts for both, so these may add up to more than ``count``), ``first_t_s``
  the first event's time (``null`` without one), ``events`` every event as ``{t_s,
  robot, other, distance_m, by_person}``. A contact a person made by walking into a
  robot that was not closing on it (``by_person``) is an event but not counted in
  ``count``, ``robots`` or ``first_t_s``; with ``[[people]]``, ``person_contacts`` counts
  those and ``people_hit`` the robots' own collisions with a person;
- per follower, after ``loss_causes``: ``belief_coverage_90``, ``belief_coverage_steps``,
  ``belief_singular_steps``, ``belief_error_rms_m`` and ``error_vs_outage`` from
  ``belief.csv`` (:mod:`vision_transport.eval.metrics.belief`; null without the file);
- ``leader.final_belief_error_m`` and ``plant`` (the drive plant's model and drawn
  calibration): :mod:`vision_transport.eval.metrics.plant`;
- ``smoothness``: per robot (``leader``, ``1``, ...) how smooth its logged commands v and
  omega are (:func:`~vision_transport.eval.metrics.smoothness.command_smoothness`: sign changes
  per second with a dead band, mean step-to-step change, period-2 oscillation).

Undefined values (no camera frames, no detections, no obstacles -> ``inf`` distances) are
written as ``null`` in ``summary.json``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from vision_transport.config import Scenario
from vision_transport.control.geometry import wrap_angle
from vision_transport.control.preservation import PROCESSES
from vision_transport.eval.metrics.belief import run_belief_metrics
from vision_transport.eval.metrics.efficiency import efficiency
from vision_transport.eval.metrics.fault_log import fault_summary
from vision_transport.eval.metrics.geometry import (
    payload_height,
)
from vision_transport.eval.metrics.loss_causes import cause_counts
from vision_transport.eval.metrics.plant import final_belief_error, plant_summary
from vision_transport.eval.metrics.report import format_summary_lines
from vision_transport.eval.metrics.run_data import (  # noqa: F401  (longest_run: re-exported)
    EXTRA_KEYS,
    RunData,
    finite_max,
    finite_min,
    longest_run,
    read_run,
    rms,
)
from vision_transport.eval.metrics.smoothness import run_command_smoothness
from vision_transport.eval.metrics.timing import controller_timing, perception_timing
from vision_transport.eval.metrics.violations import (  # noqa: F401  (re-exported)
    CONSTRAINT_KEYS,
    VIOLATION_TOL,
    constraint_margins,
    robot_pairs,
    scalable_violations,
    violated_steps,
)
from vision_transport.eval.rundir.read import read_csv_columns
from vision_transport.eval.rundir.schema import (
    COLLISIONS_NAME,
    LEADER_ROBOT,
    PERSON_ROBOT_PREFIX,
    follower_number,
)

# ---------------------------------------------------------------------------------------
# The summary, step by step


def _goal_and_time(run: RunData) -> dict[str, Any]:
    """``goal_reached`` .. ``real_time_factor``: the leader within tolerance of the goal."""
    goal_cfg, t, extra = run.scenario.goal, run.log.t_s, run.extra
    goal = np.array([goal_cfg.x_m, goal_cfg.y_m])
    goal_dist = np.linalg.norm(run.log.xy[:, 0] - goal, axis=-1)
    at_goal = np.flatnonzero(goal_dist <= goal_cfg.tolerance_m)
    goal_reached = bool(at_goal.size)
    sim_time = float(extra["sim_time_s"]) if "sim_time_s" in extra else (
        float(t[-1]) if run.steps else 0.0)
    wall = float(extra["wall_time_s"]) if extra.get("wall_time_s") is not None else math.nan
    return {
        "goal_reached": goal_reached,
        "time_to_goal_s": float(t[at_goal[0]]) if goal_reached else math.nan,
        "sim_time_s": sim_time,
        "wall_time_s": wall,
        "real_time_factor": sim_time / wall if wall > 0 else math.nan,
    }


def _detections(camera: dict[str, np.ndarray] | None) -> np.ndarray:
    """Whether each ``camera.csv`` frame detected the leader's tag, bool (frames,)."""
    if camera is None:
        return np.zeros(0, dtype=bool)
    return np.nan_to_num(camera["detected"], nan=0.0) > 0.5


def _follower_tag_loss(run: RunData, detected: np.ndarray, i: int) -> dict[str, float]:
    """Follower i's tag loss and single-frame pose errors, from ``camera.csv``."""
    camera = run.camera
    if camera is None:
        return dict(tag_loss_rate=math.nan, longest_tag_loss_s=math.nan,
                    pose_error_rms_m=math.nan, heading_error_rms_rad=math.nan)
    frame_period = 1.0 / run.scenario.camera.rate_hz
    sel = camera["follower"] == i
    order = np.argsort(camera["frame"][sel], kind="stable")
    det = detected[sel][order]
    ds = sel & detected
    ex = camera["est_x_m"][ds] - camera["true_x_m"][ds]
    ey = camera["est_y_m"][ds] - camera["true_y_m"][ds]
    eth = wrap_angle(camera["est_theta_rad"][ds] - camera["true_theta_rad"][ds])
    return {
        "tag_loss_rate": float(1.0 - det.mean()) if det.size else math.nan,
        "longest_tag_loss_s": longest_run(~det) * frame_period if det.size else math.nan,
        "pose_error_rms_m": rms(np.hypot(ex, ey)),
        "heading_error_rms_rad": rms(eth),
    }


def _follower_motion(run: RunData, i: int) -> dict[str, float]:
    """Follower i's true distances and velocities (DESIGN keys, in order)."""
    geo, log = run.geo, run.log
    others = geo.pair_dist[:, i, :]
    return {
        "min_obstacle_distance_m": finite_min(geo.rho_o[:, i]),
        "min_link_distance_m": finite_min(geo.rho_l[:, i]),
        "min_robot_distance_m": finite_min(others),
        "max_robot_distance_m": finite_max(others),
        "max_abs_v_mps": finite_max(np.abs(log["v_mps"][:, i])),
        "max_abs_omega_radps": finite_max(np.abs(log["omega_radps"][:, i])),
    }


def _tracking_errors(err: np.ndarray) -> tuple[float, float]:
    """(RMS, last logged value) of a tracking error series; NaN when none was logged."""
    finite = err[~np.isnan(err)]
    return rms(err), float(finite[-1]) if finite.size else math.nan


def _follower_tracking(run: RunData, i: int) -> dict[str, float]:
    """Follower i's own tracking errors, then (extension) the ground-truth ones."""
    log = run.log
    rms, final = _tracking_errors(np.hypot(log["xe_m"][:, i], log["ye_m"][:, i]))
    if "true_xe_m" in log.columns and "true_ye_m" in log.columns:
        true_err = np.hypot(log["true_xe_m"][:, i], log["true_ye_m"][:, i])
    else:
        true_err = np.full(run.steps, math.nan)
    true_rms, true_final = _tracking_errors(true_err)
    return {"tracking_error_rms_m": rms, "final_tracking_error_m": final,
            "true_tracking_error_rms_m": true_rms, "true_final_tracking_error_m": true_final}


def _process_fraction(run: RunData, i: int) -> dict[str, float]:
    """Fraction of follower i's logged steps in each process of Algorithm 3."""
    proc = run.log["process"][:, i]
    total = int(np.sum(proc != ""))
    return {p: (float(np.sum(proc == p)) / total if total else math.nan)
            for p in PROCESSES}


def _follower(run: RunData, detected: np.ndarray, i: int) -> dict[str, Any]:
    """Follower i's block: DESIGN keys in DESIGN order, the extension keys after them."""
    tracking = _follower_tracking(run, i)
    info: dict[str, Any] = {**_follower_tag_loss(run, detected, i), **_follower_motion(run, i)}
    info["tracking_error_rms_m"] = tracking.pop("tracking_error_rms_m")
    info["final_tracking_error_m"] = tracking.pop("final_tracking_error_m")
    info["process_fraction"] = _process_fraction(run, i)
    info.update(tracking)
    return info


def _leader(run: RunData) -> dict[str, float]:
    """The leader's block: its true obstacle distance and velocities (DESIGN), then the
    formation wait (extension, from ``leader_wait``; NaN where the log has none): the
    share of steps on which it slowed for its followers (w < 1), and its longest stand
    (w = 0, the start handshake included), s."""
    wait = run.log.columns.get("leader_wait")
    w = wait[:, 0] if wait is not None else np.full(run.steps, np.nan)
    known = np.isfinite(w)
    if known.any():
        dt = run.scenario.scenario.dt_s
        wait_fraction = float(np.mean(w[known] < 1.0))
        longest_stand = longest_run(known & (w <= 0.0)) * dt
    else:
        wait_fraction = longest_stand = math.nan
    return {
        "min_obstacle_distance_m": finite_min(run.geo.rho_o[:, 0]),
        "max_abs_v_mps": finite_max(np.abs(run.log["v_mps"][:, 0])),
        "max_abs_omega_radps": finite_max(np.abs(run.log["omega_radps"][:, 0])),
        "wait_fraction": wait_fraction,
        "longest_stand_s": float(longest_stand),
    }


def _robot_key(name: str) -> str:
    """``summary.json``'s key of a robot: ``leader``, or the follower number as text."""
    return LEADER_ROBOT if name == LEADER_ROBOT else str(follower_number(name))


def _collisions(run: RunData) -> dict[str, Any]:
    """``collisions`` (extension): the events of ``collisions.csv``, in file order."""
    path = run.run_dir / COLLISIONS_NAME
    cols = read_csv_columns(path) if path.exists() else None
    events: list[dict[str, Any]] = []
    if cols is not None:
        # A run directory from before people existed has no by_person column.
        by_person = cols.get("by_person", np.zeros(len(cols["t_s"])))
        for t, robot, other, d, bp in zip(cols["t_s"], cols["robot"], cols["other"],
                                          cols["distance_m"], by_person, strict=True):
            events.append({"t_s": float(t), "robot": str(robot), "other": str(other),
                           "distance_m": float(d), "by_person": bool(bp == 1)})
    robots = {_robot_key(name): 0 for name in run.log.robots}
    own = [ev for ev in events if not ev["by_person"]]
    for ev in own:
        for name in (ev["robot"], ev["other"]):
            if not name.startswith(("obstacle:", PERSON_ROBOT_PREFIX)):
                key = _robot_key(name)
                robots[key] = robots.get(key, 0) + 1
    out = {"count": len(own), "robots": robots,
           "first_t_s": own[0]["t_s"] if own else None, "events": events}
    if run.scenario.people:
        out["person_contacts"] = len(events) - len(own)
        out["people_hit"] = sum(ev["other"].startswith(PERSON_ROBOT_PREFIX) for ev in own)
    return out


def summarize(run_dir: Path, scenario: Scenario, extra: Mapping[str, Any] | None = None
              ) -> dict[str, Any]:
    """The ``summary.json`` content of a finished run, from its logs and ground truth.

    Reads ``run_dir/log.csv`` (required), ``run_dir/camera.csv``, ``run_dir/timing.csv``
    and ``run_dir/collisions.csv`` (optional: missing means no camera frames / no timings
    / no collisions).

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
        dict with the DESIGN keys in DESIGN order plus ``constraint_margins``,
        ``sensing_mode``, ``success``, ``collisions`` and ``smoothness`` (and, per
        follower, ``true_tracking_error_rms_m``, ``true_final_tracking_error_m``);
        floats that are undefined are NaN/inf here and become ``null`` in
        ``summary.json``.

    Raises:
        ValueError: an unknown key in ``extra``.
        FileNotFoundError: no ``log.csv``.
    """
    run = read_run(run_dir, scenario, extra)
    pairs = robot_pairs(run)
    violated = violated_steps(run, pairs)
    violated["scalable"], scalable_margins = scalable_violations(run)
    h_p = payload_height(run.log.xy, scenario) if run.steps else np.zeros(0)
    min_h = finite_min(h_p)
    detected = _detections(run.camera)
    frames = 0 if run.camera is None else int(run.camera["t_s"].shape[0])
    goal = _goal_and_time(run)
    violations = {k: int(violated[k].sum()) for k in CONSTRAINT_KEYS}
    collisions = _collisions(run)
    leader = _leader(run)
    leader["final_belief_error_m"] = final_belief_error(
        run.log, scenario, collisions["robots"].get(LEADER_ROBOT, 0) > 0)
    followers = {str(i): _follower(run, detected, i) for i in range(1, run.robots)}
    for i, entry in followers.items():
        entry["loss_causes"] = cause_counts(run.camera, int(i))
    for i, belief in run_belief_metrics(run.run_dir, run.log, run.robots - 1).items():
        followers[str(i)].update(belief)
    return {
        "scenario": scenario.scenario.name,
        "seed": int(scenario.scenario.seed),
        **goal,
        "steps": run.steps,
        "camera_frames": frames,
        "tag_loss_rate": float(1.0 - detected.mean()) if frames else math.nan,
        "min_payload_height_m": min_h,
        "constraint_violations": violations,
        "controller_step_us": controller_timing(run.extra),
        "perception_ms": perception_timing(run.run_dir, run.camera, run.extra),
        "leader": leader,
        "followers": followers,
        "constraint_margins": constraint_margins(run, pairs, scalable_margins, min_h),
        "sensing_mode": scenario.sensing.mode,
        "success": bool(goal["goal_reached"] and not any(violations.values())
                        and collisions["count"] == 0),
        "collisions": collisions,
        "smoothness": run_command_smoothness(run.log),
        "faults": fault_summary(run.run_dir, scenario.faults.active,
                                float(run.log.t_s[-1]) if run.steps else 0.0),
        "plant": plant_summary(scenario),
        "efficiency": efficiency(scenario, goal["time_to_goal_s"]),
    }


__all__ = [
    "CONSTRAINT_KEYS", "EXTRA_KEYS", "VIOLATION_TOL", "format_summary_lines", "longest_run",
    "summarize",
]
