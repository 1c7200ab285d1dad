"""The paper's figures (Section V-A) for one run, drawn from ``log.csv``/``camera.csv``.

:func:`make_plots` writes, under ``run_dir/plots/``:

- ``trajectories.png``: robot paths in G with the obstacles (cylinders as circles, boxes
  as rotated rectangles), start, goal (with its tolerance circle) and formation-polygon
  snapshots (paper Fig. 3, left); with a drive plant, each robot's odometry path dashed
  beside its true one;
- ``tracking_errors.png``: the followers' logged x_e, y_e, theta_e (Figs. 4 right, 5),
  with the ground-truth errors (``true_*`` extension columns) dashed where logged;
- ``obstacle_link_distance.png``: true rho_io with d_o and true rho_il with d_l, the
  robots' own measured values dashed (Fig. 3, right);
- ``robot_distances.png``: rho_ir^min and rho_ir^max per follower with the bounds rho_c,
  c_max and r- min_j ||c_ij||, r+ max_j ||c_ij|| (Fig. 4, left);
- ``velocities.png``: v and omega of every robot against +-v_bar, +-omega_bar, with the
  follower's transition/preservation processes shaded (v_o/omega_o dashed) and the
  leader's formation wait shaded to the height 1 - w (``leader_wait``);
- ``constraint_velocities.png``: Algorithm 3's v_i^o and omega_i^o against +-k_v^o and
  +-k_omega^o (Fig. 5, left), from the log's extension columns ``v_o_mps``/
  ``omega_o_radps`` (a note says so when the log lacks them);
- ``camera_angles.png``: pan angles psi_i and the bearings delta_i with +-delta_c;
- ``tag_detections.png``: detected / lost frames over time per follower (event raster).
- ``belief.png``: each follower's 1-sigma uncertainty of its belief of the leader against
  ``estimator.trust_sigma_m``, shaded where the camera searched for a lost tag.
- ``loss_causes.png``: why each lost frame lost the tag (camera.csv's ``loss_cause``) over
  time, and where on the trajectories (:mod:`vision_transport.eval.views.loss_plots`).
- ``error_vs_outage.png``: each follower's true tracking error and belief error against
  the time since the last detection, with bin means (from ``belief.csv``;
  :mod:`vision_transport.eval.views.outage_plots`).
- ``odometry_error.png``, with a drive plant only (log.csv's odometry columns): each
  robot's odometry position and heading error against t, and the wheel-speed cut where
  there is one (:mod:`vision_transport.eval.views.odometry_plots`).

Every figure's suptitle names the run's sensing mode ("sensing: camera" or "sensing:
ideal", ``scenario.sensing.mode``). Labels follow the paper: L for the leader, Fi for
follower i. matplotlib is imported inside the function (Agg canvas, no pyplot, so no
global figure state), and each PNG is written atomically.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from vision_transport.config import Scenario
from vision_transport.control.preservation import PROCESS_PRESERVATION, PROCESS_TRANSITION
from vision_transport.eval.metrics.belief import belief_series
from vision_transport.eval.metrics.geometry import (
    curvilinear_positions,
    scale_bounds,
    truth_geometry,
)
from vision_transport.eval.rundir.read import read_camera, read_log
from vision_transport.eval.rundir.schema import (
    BELIEF_COLUMNS,
    CAMERA_NAME,
    CONSTRAINT_VELOCITY_COLUMNS,
    LEADER_WAIT_COLUMNS,
    LOG_NAME,
    TRACKING_ERROR_COLUMNS,
    TRUE_TRACKING_ERROR_COLUMNS,
)
from vision_transport.eval.views.figure import (
    draw_obstacles,
    new_figure,
    note,
    robot_colour,
    robot_label,
    save_figure,
)
from vision_transport.eval.views.loss_plots import plot_loss_causes
from vision_transport.eval.views.odometry import has_odometry, odometry_poses
from vision_transport.eval.views.odometry_plots import ODOMETRY_ERROR_PNG, plot_odometry_error
from vision_transport.eval.views.outage_plots import plot_error_vs_outage

_PROCESS_SHADE = {PROCESS_TRANSITION: ("#f2c14e", 0.25),
                  PROCESS_PRESERVATION: ("#d1495b", 0.22)}
_TRACKING_LABELS = ("$x_e$ (m)", "$y_e$ (m)", r"$\theta_e$ (rad)")


def _finite(a: np.ndarray) -> np.ndarray:
    """Non-finite values to NaN (matplotlib leaves gaps at NaN, not at inf)."""
    a = np.asarray(a, dtype=float)
    return np.where(np.isfinite(a), a, np.nan)


def _has_columns(log: Any, columns: tuple[str, ...]) -> bool:
    """Whether the log has every one of ``columns`` (extension columns may be absent)."""
    return all(c in log.columns for c in columns)


def _shade_processes(ax: Any, t: np.ndarray, process: np.ndarray) -> None:
    for name, (colour, alpha) in _PROCESS_SHADE.items():
        mask = process == name
        if mask.any():
            ax.fill_between(t, 0.0, 1.0, where=mask, step="mid", color=colour, alpha=alpha,
                            linewidth=0, transform=ax.get_xaxis_transform(), label=name)


def _shade_wait(ax: Any, t: np.ndarray, wait: np.ndarray) -> None:
    """The leader's formation wait: shaded where it scaled its velocities (w < 1), the
    darker the smaller w."""
    mask = wait < 1.0
    if mask.any():
        ax.fill_between(t, 0.0, 1.0 - np.where(mask, wait, 1.0), where=mask, step="mid",
                        color="#7a5195", alpha=0.25, linewidth=0,
                        transform=ax.get_xaxis_transform(), label="waiting (1 - w)")


# ---------------------------------------------------------------------------------------
# Individual figures


def _plot_trajectories(path: Path, log: Any, scenario: Scenario, edges: list,
                       sensing: str) -> Path:
    from matplotlib.patches import Circle

    fig, axes = new_figure(1, 1, 6.5, width=7.5, sharex=False)
    ax = axes[0, 0]
    draw_obstacles(ax, scenario)
    xy = log.xy
    T, R = xy.shape[0], xy.shape[1]
    # A few snapshots of the formation polygon show how it deforms around obstacles.
    if T and edges:
        for s in np.linspace(0, T - 1, num=min(T, 7)).astype(int):
            for i, j in edges:
                ax.plot(xy[s, [i, j], 0], xy[s, [i, j], 1], color="0.55", lw=0.7, zorder=1)
    for k in range(R):
        ax.plot(xy[:, k, 0], xy[:, k, 1], color=robot_colour(k), lw=1.3, label=robot_label(k),
                zorder=2)
        if T:
            ax.plot(xy[0, k, 0], xy[0, k, 1], "o", color=robot_colour(k), ms=5, zorder=3)
    if has_odometry(log):
        odom = odometry_poses(log)
        for k in range(R):
            ax.plot(odom[:, k, 0], odom[:, k, 1], color=robot_colour(k), lw=1.0, ls="--",
                    alpha=0.75, zorder=2, label="odometry (dashed)" if k == 0 else None)
    g = scenario.goal
    ax.add_patch(Circle((g.x_m, g.y_m), g.tolerance_m, fill=False, edgecolor="green", ls="--"))
    ax.plot(g.x_m, g.y_m, marker="*", color="green", ms=13, ls="none", label="goal")
    if T:
        ax.plot(xy[0, 0, 0], xy[0, 0, 1], marker="s", color="black", ms=7, ls="none",
                mfc="none", label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Robot trajectories (grey: formation polygon snapshots)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return save_figure(fig, path, sensing)


def _plot_tracking(path: Path, log: Any, sensing: str) -> Path:
    fig, axes = new_figure(3, 1, 2.2)
    t = log.t_s
    R = len(log.robots)
    has_true = _has_columns(log, TRUE_TRACKING_ERROR_COLUMNS)
    for ax, col, true_col, label in zip(axes[:, 0], TRACKING_ERROR_COLUMNS,
                                        TRUE_TRACKING_ERROR_COLUMNS, _TRACKING_LABELS,
                                        strict=True):
        for k in range(1, R):
            ax.plot(t, log[col][:, k], color=robot_colour(k), lw=1.0, label=robot_label(k))
            if has_true:
                ax.plot(t, log[true_col][:, k], color=robot_colour(k), lw=0.7, ls="--",
                        alpha=0.7)
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title("Follower tracking errors (solid: as each follower computed them"
                         + (", dashed: ground truth)" if has_true else ")"))
    axes[0, 0].legend(loc="upper right", fontsize=8, ncol=max(1, R - 1))
    axes[-1, 0].set_xlabel("t (s)")
    return save_figure(fig, path, sensing)


def _truth_and_measured(ax: Any, t: np.ndarray, truth: np.ndarray, measured: np.ndarray,
                        robots: range, bound: float, bound_label: str, ylabel: str,
                        scenario: Scenario) -> None:
    """One panel: each robot's true (solid) and measured (dashed) distance, and its bound."""
    for k in robots:
        ax.plot(t, _finite(truth[:, k]), color=robot_colour(k), lw=1.1, label=robot_label(k))
        ax.plot(t, _finite(measured[:, k]), color=robot_colour(k), lw=0.7, ls="--", alpha=0.6)
    ax.axhline(bound, color="red", ls=":", lw=1.2, label=bound_label)
    ax.set_ylabel(ylabel)
    if not scenario.obstacles:
        note(ax, "no obstacles")
    ax.legend(loc="upper right", fontsize=8, ncol=len(robots) + 1)
    ax.grid(alpha=0.3)


def _plot_obstacle_link(path: Path, log: Any, geo: Any, scenario: Scenario,
                        sensing: str) -> Path:
    fig, axes = new_figure(2, 1, 2.8)
    t = log.t_s
    R = len(log.robots)
    pres = scenario.preservation
    _truth_and_measured(axes[0, 0], t, geo.rho_o, log["rho_o_m"], range(R), pres.d_o_m,
                        "$d_o$", r"$\rho_{io}$ (m)", scenario)
    axes[0, 0].set_title(r"Obstacle distance $\rho_{io}$ and link distance $\rho_{il}$ "
                         "(solid: truth, dashed: measured)")
    _truth_and_measured(axes[1, 0], t, geo.rho_l, log["rho_l_m"], range(1, R), pres.d_l_m,
                        "$d_l$", r"$\rho_{il}$ (m)", scenario)
    axes[1, 0].set_xlabel("t (s)")
    return save_figure(fig, path, sensing)


def _plot_robot_distances(path: Path, log: Any, geo: Any, scenario: Scenario,
                          sensing: str) -> Path:
    fig, axes = new_figure(2, 1, 2.8)
    t = log.t_s
    R = len(log.robots)
    form = scenario.formation
    r_minus, r_plus = scale_bounds(scenario)
    c = curvilinear_positions(scenario)
    ax_min, ax_max = axes[0, 0], axes[1, 0]
    for k in range(1, R):
        others = geo.pair_dist[:, k, :]
        with np.errstate(all="ignore"):
            dmin = np.nanmin(np.where(np.isnan(others), np.inf, others), axis=1)
            dmax = np.nanmax(np.where(np.isnan(others), -np.inf, others), axis=1)
        ax_min.plot(t, _finite(dmin), color=robot_colour(k), lw=1.1, label=robot_label(k))
        ax_max.plot(t, _finite(dmax), color=robot_colour(k), lw=1.1, label=robot_label(k))
        cn = np.linalg.norm(np.delete(c, k, axis=0) - c[k], axis=1)
        cn = cn[cn > 1e-12]
        if cn.size:
            ax_min.axhline(r_minus * cn.min(), color=robot_colour(k), ls="--", lw=0.8)
            ax_max.axhline(r_plus * cn.max(), color=robot_colour(k), ls="--", lw=0.8)
    ax_min.axhline(form.rho_c_m, color="red", ls=":", lw=1.2, label=r"$\rho_c$")
    ax_max.axhline(form.c_max_m, color="red", ls=":", lw=1.2, label=r"$c_{\max}$")
    ax_min.set_ylabel(r"$\rho_{ir}^{\min}$ (m)")
    ax_max.set_ylabel(r"$\rho_{ir}^{\max}$ (m)")
    ax_min.set_title(r"Extreme inter-robot distances $\|{}^i p_j\|$ (dashed: "
                     r"$r_-\min_j\|c_{ij}\|$, $r_+\max_j\|c_{ij}\|$)")
    ax_max.set_xlabel("t (s)")
    for ax in (ax_min, ax_max):
        ax.legend(loc="upper right", fontsize=8, ncol=R)
        ax.grid(alpha=0.3)
    return save_figure(fig, path, sensing)


def _plot_velocities(path: Path, log: Any, scenario: Scenario, sensing: str) -> Path:
    R = len(log.robots)
    fig, axes = new_figure(R, 2, 1.8, width=10.0)
    t = log.t_s
    lim = scenario.limits
    has_o = _has_columns(log, CONSTRAINT_VELOCITY_COLUMNS)
    has_wait = _has_columns(log, LEADER_WAIT_COLUMNS)
    for k in range(R):
        ax_v, ax_w = axes[k, 0], axes[k, 1]
        ax_v.plot(t, log["v_mps"][:, k], color=robot_colour(k), lw=1.0, label="v")
        ax_w.plot(t, log["omega_radps"][:, k], color=robot_colour(k), lw=1.0, label=r"$\omega$")
        if has_o and k > 0:
            ax_v.plot(t, log["v_o_mps"][:, k], color="0.3", lw=0.8, ls="--", label="$v^o$")
            ax_w.plot(t, log["omega_o_radps"][:, k], color="0.3", lw=0.8, ls="--",
                      label=r"$\omega^o$")
        for ax, bound in ((ax_v, lim.v_bar_mps), (ax_w, lim.omega_bar_radps)):
            ax.axhline(bound, color="red", ls=":", lw=1.0)
            ax.axhline(-bound, color="red", ls=":", lw=1.0)
            if k > 0:
                _shade_processes(ax, t, log["process"][:, k])
            elif has_wait:
                _shade_wait(ax, t, log["leader_wait"][:, 0])
            ax.grid(alpha=0.3)
        ax_v.set_ylabel(f"{robot_label(k)}: v (m/s)")
        ax_w.set_ylabel(rf"{robot_label(k)}: $\omega$ (rad/s)")
    axes[0, 0].set_title(r"Linear velocity (dotted: $\pm\bar v$)")
    axes[0, 1].set_title(r"Angular velocity (dotted: $\pm\bar\omega$)")
    if R > 1:
        axes[1, 1].legend(loc="upper right", fontsize=7)
    if has_wait and np.any(log["leader_wait"][:, 0] < 1.0):
        axes[0, 0].legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    return save_figure(fig, path, sensing)


def _plot_constraint_velocities(path: Path, log: Any, scenario: Scenario,
                                sensing: str) -> Path:
    fig, axes = new_figure(2, 1, 2.6)
    ax_v, ax_w = axes[0, 0], axes[1, 0]
    R = len(log.robots)
    pres = scenario.preservation
    has_o = _has_columns(log, CONSTRAINT_VELOCITY_COLUMNS)
    if has_o:
        for k in range(1, R):
            ax_v.plot(log.t_s, log["v_o_mps"][:, k], color=robot_colour(k), lw=1.0,
                      label=robot_label(k))
            ax_w.plot(log.t_s, log["omega_o_radps"][:, k], color=robot_colour(k), lw=1.0,
                      label=robot_label(k))
    else:
        note(ax_v, "log.csv has no v_o_mps column")
        note(ax_w, "log.csv has no omega_o_radps column")
    # |v_o| <= k_v^o and |omega_o| <= k_omega^o by construction (Algorithm 3, Fig. 5).
    for ax, bound, name in ((ax_v, pres.k_v, r"$\pm k_v^o$"),
                            (ax_w, pres.k_omega, r"$\pm k_\omega^o$")):
        ax.axhline(bound, color="red", ls=":", lw=1.2, label=name)
        ax.axhline(-bound, color="red", ls=":", lw=1.2)
        ax.legend(loc="upper right", fontsize=8, ncol=R)
        ax.grid(alpha=0.3)
    ax_v.set_ylabel("$v_i^o$ (m/s)")
    ax_w.set_ylabel(r"$\omega_i^o$ (rad/s)")
    ax_w.set_xlabel("t (s)")
    ax_v.set_title(r"Constraint velocities $v_i^o$, $\omega_i^o$ (Algorithm 3)")
    return save_figure(fig, path, sensing)


def _plot_camera_angles(path: Path, log: Any, camera: dict | None, scenario: Scenario,
                        sensing: str) -> Path:
    fig, axes = new_figure(2, 1, 2.6)
    ax_p, ax_d = axes[0, 0], axes[1, 0]
    R = len(log.robots)
    for k in range(1, R):
        ax_p.plot(log.t_s, log["pan_rad"][:, k], color=robot_colour(k), lw=1.0,
                  label=robot_label(k))
        if camera is not None:
            sel = camera["follower"] == k
            ax_d.plot(camera["t_s"][sel], camera["delta_rad"][sel], color=robot_colour(k), lw=1.0,
                      label=robot_label(k))
    dc = scenario.camera.delta_c_rad
    ax_d.axhline(dc, color="red", ls=":", lw=1.2, label=r"$\pm\delta_c$")
    ax_d.axhline(-dc, color="red", ls=":", lw=1.2)
    if camera is None or not camera["t_s"].size:
        note(ax_d, "no camera frames")
    ax_p.set_ylabel(r"pan $\psi_i$ (rad)")
    ax_d.set_ylabel(r"bearing $\delta_i$ (rad)")
    ax_d.set_xlabel("t (s)")
    ax_p.set_title("Camera pan angles and leader bearing in the camera")
    for ax in (ax_p, ax_d):
        ax.legend(loc="upper right", fontsize=8, ncol=R)
        ax.grid(alpha=0.3)
    return save_figure(fig, path, sensing)


def _plot_detections(path: Path, camera: dict | None, scenario: Scenario,
                     sensing: str) -> Path:
    n = len(scenario.followers)
    fig, axes = new_figure(1, 1, max(2.0, 0.5 * n + 1.4), sharex=False)
    ax = axes[0, 0]
    if camera is None or not camera["t_s"].size:
        note(ax, "no camera frames")
    else:
        det = np.nan_to_num(camera["detected"], nan=0.0) > 0.5
        for k in range(1, n + 1):
            sel = camera["follower"] == k
            t = camera["t_s"][sel]
            ok = det[sel]
            ax.eventplot([t[ok]], lineoffsets=k, linelengths=0.7, colors="#2ca02c",
                         linewidths=0.8)
            ax.eventplot([t[~ok]], lineoffsets=k, linelengths=0.7, colors="#d62728",
                         linewidths=0.8)
            rate = 1.0 - ok.mean() if ok.size else math.nan
            ax.text(1.005, k, f"{100 * rate:.1f} % lost", transform=ax.get_yaxis_transform(),
                    va="center", fontsize=8)
        ax.plot([], [], color="#2ca02c", label="detected")
        ax.plot([], [], color="#d62728", label="lost")
        ax.legend(loc="upper left", fontsize=8, ncol=2)
    ax.set_yticks(range(1, n + 1), [f"F{k}" for k in range(1, n + 1)])
    ax.set_ylim(0.4, n + 0.6)
    ax.set_xlabel("t (s)")
    ax.set_title("Leader tag detections per camera frame")
    ax.grid(alpha=0.3, axis="x")
    return save_figure(fig, path, sensing)


# ---------------------------------------------------------------------------------------


def _plot_belief(path: Path, log: Any, scenario: Scenario, sensing: str) -> Path:
    fig, axes = new_figure(1, 1, 3.2)
    ax = axes[0, 0]
    R = len(log.robots)
    if _has_columns(log, BELIEF_COLUMNS):
        t = log.t_s
        top = scenario.estimator.trust_sigma_m
        for k in range(1, R):
            sigma = log["belief_sigma_m"][:, k]
            ax.plot(t, sigma, color=robot_colour(k), lw=1.0, label=robot_label(k))
            top = max(top, float(np.nanmax(sigma)) if np.isfinite(sigma).any() else top)
        for k in range(1, R):
            searching = np.nan_to_num(log["searching"][:, k]) > 0
            ax.fill_between(t, 0.0, top, where=searching, color=robot_colour(k), alpha=0.12,
                            step="post", lw=0)
        ax.axhline(scenario.estimator.trust_sigma_m, color="red", ls=":", lw=1.2,
                   label="trust_sigma_m")
        ax.legend(loc="upper right", fontsize=8, ncol=R)
    else:
        note(ax, "log.csv has no belief_sigma_m column")
    ax.set_ylabel(r"belief 1-$\sigma$ (m)")
    ax.set_xlabel("t (s)")
    ax.set_title("Belief of the leader: position uncertainty (shaded: camera searching)")
    ax.grid(alpha=0.3)
    return save_figure(fig, path, sensing)


def make_plots(run_dir: Path, scenario: Scenario) -> list[Path]:
    """Write the run's figures under ``run_dir/plots/`` (created) and return their paths.

    Needs ``run_dir/log.csv``; ``camera.csv`` is optional (camera figures then say "no
    camera frames"). The same eleven files are written every time, in the order listed in
    the module docstring, and with a drive plant ``odometry_error.png`` after them.
    """
    run_dir = Path(run_dir)
    plots = run_dir / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    log = read_log(run_dir / LOG_NAME, n_followers=len(scenario.followers))
    camera_path = run_dir / CAMERA_NAME
    camera = read_camera(camera_path) if camera_path.exists() else None
    geo = truth_geometry(log, scenario)
    sensing = scenario.sensing.mode
    paths = [
        _plot_trajectories(plots / "trajectories.png", log, scenario, geo.edges, sensing),
        _plot_tracking(plots / "tracking_errors.png", log, sensing),
        _plot_obstacle_link(plots / "obstacle_link_distance.png", log, geo, scenario, sensing),
        _plot_robot_distances(plots / "robot_distances.png", log, geo, scenario, sensing),
        _plot_velocities(plots / "velocities.png", log, scenario, sensing),
        _plot_constraint_velocities(plots / "constraint_velocities.png", log, scenario,
                                    sensing),
        _plot_camera_angles(plots / "camera_angles.png", log, camera, scenario, sensing),
        _plot_detections(plots / "tag_detections.png", camera, scenario, sensing),
        _plot_belief(plots / "belief.png", log, scenario, sensing),
        plot_loss_causes(plots / "loss_causes.png", log, camera, scenario, sensing),
        plot_error_vs_outage(plots / "error_vs_outage.png",
                             belief_series(run_dir, log, len(scenario.followers)), scenario,
                             sensing),
    ]
    if has_odometry(log):
        paths.append(plot_odometry_error(plots / ODOMETRY_ERROR_PNG, log, sensing))
    return paths


__all__ = ["draw_obstacles", "make_plots"]
