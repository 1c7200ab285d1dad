"""The closed loop: sense -> estimate -> control -> integrate -> log.

One step of ``dt_s`` at time t (Section II's kinematics, eq. 1, integrated exactly):

1. *Sense* (ground truth readable): the bodies are placed at their true poses; every
   robot's lidar scans; every follower whose camera is due renders a frame.
2. *Control* (ground truth sealed: reading it raises :class:`TruthSealedError`): messages
   due by t are delivered; the leader runs Algorithm 1 and broadcasts T_l(t); each
   follower detects the tag, solves PnP, updates its estimator and runs Algorithms 2
   and 3 and the camera law; each follower shares its position estimate. Agents get
   sensor records and messages only (:mod:`vision_transport.sim.agents`).
3. *Act and log* (truth readable again): one log row per robot, one camera row per
   frame; the robots and pan motors move by the commanded velocities over dt.

The run ends ``scenario.settle_s`` after the leader reaches the goal, or at
``scenario.duration_s``.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vision_transport.config import Scenario, dump_toml
from vision_transport.control.constraints import ScalableConstraint
from vision_transport.control.follower import (
    LeaderTrajectory,
    append_sample,
    empty_trajectory,
    follower_reference,
    velocities_changed,
)
from vision_transport.control.geometry import relative, unicycle_integrate
from vision_transport.errors import VisionTransportError
from vision_transport.eval.metrics import format_summary_lines, summarize
from vision_transport.eval.rundir import RunWriter
from vision_transport.perception.camera_model import rot_z, write_camera_yaml
from vision_transport.perception.pose import tag_mount_from_link_pose
from vision_transport.sim.agents import (
    FollowerAgent,
    LeaderAgent,
    formation_geometry,
    scenario_warnings,
)
from vision_transport.sim.camera import PanCamera
from vision_transport.sim.comms import Network
from vision_transport.sim.lidar import Lidar
from vision_transport.sim.world import World


class TruthSealedError(VisionTransportError):
    """Ground truth was read while the control path runs."""


class GroundTruth:
    """The simulator's true state; unreadable while sealed.

    Attributes (readable when not sealed):
        poses: (n_robots, 3) true (x, y, theta) in G, row 0 the leader.
    """

    def __init__(self, poses: np.ndarray) -> None:
        self._poses = np.asarray(poses, dtype=float).copy()
        self._sealed = False

    @property
    def poses(self) -> np.ndarray:
        if self._sealed:
            raise TruthSealedError("ground truth read during the control phase")
        return self._poses

    @poses.setter
    def poses(self, value: np.ndarray) -> None:
        if self._sealed:
            raise TruthSealedError("ground truth written during the control phase")
        self._poses = np.asarray(value, dtype=float)

    @contextlib.contextmanager
    def sealed(self) -> Iterator[None]:
        """Make the truth unreadable inside the ``with`` block."""
        self._sealed = True
        try:
            yield
        finally:
            self._sealed = False


def default_run_dir(sc: Scenario) -> Path:
    """``runs/<scenario name>-seed<seed>``."""
    return Path("runs") / f"{sc.scenario.name}-seed{sc.scenario.seed}"


def initial_poses(sc: Scenario) -> np.ndarray:
    """True start poses (n_robots, 3): the leader at the origin of G heading +x, follower
    k at (-s_k, q_k) plus its configured initial error."""
    rows = [[0.0, 0.0, 0.0]]
    for f in sc.followers:
        rows.append([-f.s_m + f.dx0_m, f.q_m + f.dy0_m, f.dtheta0_rad])
    return np.array(rows)


def initial_pan(sc: Scenario, number: int) -> float:
    """Pan angle pointing at the leader's slot in the desired formation, rad (setup
    knowledge, not truth: the camera is aimed once before the start)."""
    f = sc.followers[number - 1]
    psi = math.atan2(-f.q_m, f.s_m - sc.camera.mount_x_m)
    return max(-sc.camera.pan_max_rad, min(sc.camera.pan_max_rad, psi))


def _payload_pose(sc: Scenario, poses: np.ndarray) -> tuple[float, float, float, float]:
    """Where to draw the payload: over the robots' centroid at eq. (1)'s height."""
    geom = formation_geometry(sc)
    cx, cy = poses[:, :2].mean(axis=0)
    z = geom.h_p_m + 0.5 * sc.formation.payload_height_m
    return float(cx), float(cy), float(max(z, 0.05)), float(poses[0, 2])


def run_scenario(sc: Scenario, out_dir: Path | None = None, frames_every: int = 0,
                 plots: bool = True, progress: bool = False, record_timing: bool = True,
                 constraints: Sequence[ScalableConstraint] = ()) -> tuple[dict[str, Any], Path]:
    """Run one scenario headless and write its run directory.

    Args:
        sc: the resolved scenario.
        out_dir: run directory (default :func:`default_run_dir`).
        frames_every: save every N-th frame of every follower under ``frames/`` (0: none).
        plots: write ``plots/*.png``.
        progress: show a progress bar on stderr.
        record_timing: fill camera.csv's wall-clock columns (False makes camera.csv
            byte-identical across runs with the same seed; timing.csv has them anyway).
        constraints: extra scalable constraints (2g) from Python, for every follower
            (:class:`~vision_transport.control.constraints.ScalableConstraint`).

    Returns:
        (the summary dict, the run directory).
    """
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(sc)
    wall0 = time.perf_counter()
    dt = sc.scenario.dt_s
    n_f = len(sc.followers)
    names = ["leader"] + [f"f{k}" for k in range(1, n_f + 1)]
    # Independent streams per noise source: adding a sensor does not shift the others.
    seeds = np.random.SeedSequence(sc.scenario.seed).spawn(2 * n_f + 2)
    lidar_rng = [np.random.default_rng(s) for s in seeds[: n_f + 1]]
    camera_rng = [np.random.default_rng(s) for s in seeds[n_f + 1: 2 * n_f + 1]]
    net = Network(sc.comms.latency_s, sc.comms.drop_rate, np.random.default_rng(seeds[-1]))
    truth = GroundTruth(initial_poses(sc))
    # The truth trajectory of the leader, for the true tracking errors in the log only.
    truth_traj: LeaderTrajectory = empty_trajectory(100_000)
    leader_step_us: list[float] = []
    follower_step_us: list[float] = []

    side_ids = (sc.tag.left_id, sc.tag.right_id) if sc.tag.side_panels else None
    with World(camera=sc.camera, tag=sc.tag, followers=sc.followers, obstacles=sc.obstacles,
               leader=sc.leader, lidar=sc.lidar, formation=sc.formation,
               side_tag_ids=side_ids) as world, \
            RunWriter(run_dir, record_timing=record_timing) as writer:
        writer.write_scenario(dump_toml(sc))
        cams = [PanCamera(world, k) for k in range(1, n_f + 1)]
        K = cams[0].K
        dist = np.zeros(5)
        write_camera_yaml(run_dir / "camera.yaml", K, dist, sc.camera.width_px, sc.camera.height_px,
                          sc.tag.size_m)
        lidars = [Lidar(world, sc.lidar, lidar_rng[r]) for r in range(n_f + 1)]
        body_ids = [world.body_id(name) for name in names]

        # Tag placement on the leader, read once off the built robot (a calibration).
        world.set_robot_pose("leader", 0.0, 0.0, 0.0)
        panels = {sc.tag.id: "tag_back"}
        if side_ids is not None:
            panels.update({side_ids[0]: "tag_left", side_ids[1]: "tag_right"})
        mounts = {tag_id: tag_mount_from_link_pose(rot_z(0.0), np.zeros(3),
                                                   *world.link_pose("leader", link))
                  for tag_id, link in panels.items()}
        leader = LeaderAgent(sc)
        followers = [FollowerAgent(sc, k, K, dist, mounts, initial_pan(sc, k), constraints)
                     for k in range(1, n_f + 1)]

        n_steps = int(math.floor(sc.scenario.duration_s / dt + 1e-9))
        period = 1.0 / sc.camera.rate_hz
        frames_taken = 0
        goal_t: float | None = None
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n_steps, unit="step", desc=sc.scenario.name, leave=False)
        step = 0
        try:
            for step in range(n_steps + 1):
                t = step * dt
                poses = truth.poses
                # --- 1. sense --------------------------------------------------------
                for r, name in enumerate(names):
                    world.set_robot_pose(name, *poses[r])
                for agent in followers:
                    world.set_pan(f"f{agent.number}", agent.pan_rad)
                world.set_payload_pose(*_payload_pose(sc, poses))
                scans = [lidars[r].scan(poses[r], t, exclude_body=body_ids[r])
                         for r in range(n_f + 1)]
                frame_due = t + 1e-9 >= frames_taken * period
                frames = [cam.render(t, camera_rng[k]) for k, cam in enumerate(cams)] \
                    if frame_due else [None] * n_f
                if frame_due:
                    frames_taken += 1
                true_rel = [relative(poses[k], poses[0]) for k in range(1, n_f + 1)]

                # --- 2. control (truth sealed) -------------------------------------------
                with truth.sealed():
                    inbox = net.deliver(t)
                    leader.receive(inbox.pop("leader", []))
                    lcmd, broadcast = leader.step(t, scans[0])
                    leader_step_us.append(leader.step_us)
                    if broadcast is not None:
                        net.send(t, names[1:], broadcast)
                    # What the followers shared last step, then (zero latency) T_l(t).
                    for dst, msgs in net.deliver(t).items():
                        inbox.setdefault(dst, []).extend(msgs)
                    outputs = []
                    measurements = []
                    detect_ms = []
                    for k, agent in enumerate(followers):
                        agent.receive(inbox.get(f"f{agent.number}", []))
                        meas, dms = (agent.perceive(frames[k]) if frames[k] is not None
                                     else (None, math.nan))
                        measurements.append(meas)
                        detect_ms.append(dms)
                        out = agent.step(t, meas, scans[k + 1], dt)
                        outputs.append(out)
                        if out.command is not None:
                            follower_step_us.append(out.step_us)
                    for agent in followers:
                        share = agent.share(t)
                        if share is not None:
                            others = [n for n in names if n != f"f{agent.number}"]
                            net.send(t, others, share)

                # --- 3. log and act --------------------------------------------------------
                if velocities_changed(truth_traj, lcmd.v_mps, lcmd.omega_radps):
                    truth_traj = append_sample(truth_traj, t, poses[0], lcmd.v_mps,
                                               lcmd.omega_radps)
                writer.log_row(t_s=t, robot="leader", x_m=poses[0, 0], y_m=poses[0, 1],
                               theta_rad=poses[0, 2], v_mps=lcmd.v_mps,
                               omega_radps=lcmd.omega_radps, process="leader",
                               rho_o_m=lcmd.rho_lo_m)
                for k, (agent, out) in enumerate(zip(followers, outputs, strict=True)):
                    c = out.command
                    true_ref = follower_reference(truth_traj, t, agent.s_m, agent.q_m,
                                                  true_rel[k])
                    row: dict[str, Any] = dict(
                        t_s=t, robot=f"f{agent.number}", x_m=poses[k + 1, 0],
                        y_m=poses[k + 1, 1], theta_rad=poses[k + 1, 2], v_mps=agent.v,
                        omega_radps=agent.omega, pan_rad=agent.pan_rad,
                        true_xe_m=true_ref.x_e, true_ye_m=true_ref.y_e,
                        true_thetae_rad=true_ref.theta_e)
                    if c is not None:
                        row.update(process=c.process, beta=c.beta, rho_o_m=c.rho_o,
                                   rho_l_m=c.rho_l, xe_m=c.x_e, ye_m=c.y_e,
                                   thetae_rad=c.theta_e, v_o_mps=c.v_o,
                                   omega_o_radps=c.omega_o)
                    writer.log_row(**row)
                    frame = frames[k]
                    if frame is not None:
                        meas = measurements[k]
                        writer.camera_row(
                            t_s=t, follower=agent.number, frame=frame.index,
                            detected=meas is not None,
                            tag_id=meas.tag_id if meas is not None else None,
                            est_x_m=meas.x_m if meas else None,
                            est_y_m=meas.y_m if meas else None,
                            est_theta_rad=meas.theta_rad if meas else None,
                            true_x_m=true_rel[k][0], true_y_m=true_rel[k][1],
                            true_theta_rad=true_rel[k][2], pan_rad=frame.pan_rad,
                            delta_rad=out.delta_rad, omega_cam_radps=out.pan_rate_radps,
                            render_ms=frame.render_ms, detect_ms=detect_ms[k],
                            pnp_ms=meas.pnp_ms if meas else None)
                        if frames_every and frame.index % frames_every == 0:
                            writer.save_frame(agent.number, frame.index, frame.rgb)

                if goal_t is None and math.hypot(poses[0, 0] - sc.goal.x_m,
                                                 poses[0, 1] - sc.goal.y_m) \
                        <= sc.goal.tolerance_m:
                    goal_t = t
                if goal_t is not None and t >= goal_t + sc.scenario.settle_s - 1e-9:
                    break
                # Exact unicycle integration over dt of the commanded velocities.
                new = poses.copy()
                new[0] = unicycle_integrate(*poses[0], lcmd.v_mps, lcmd.omega_radps, dt)
                for k, agent in enumerate(followers):
                    new[k + 1] = unicycle_integrate(*poses[k + 1], agent.v, agent.omega, dt)
                    agent.integrate(outputs[k].pan_rate_radps, dt)
                leader.integrate(dt)
                truth.poses = new
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        writer.finish()
        extra = {"wall_time_s": time.perf_counter() - wall0,
                 "leader_step_us": leader_step_us, "follower_step_us": follower_step_us}
        summary = summarize(run_dir, sc, extra)
        if plots:
            from vision_transport.eval.plots import make_plots

            make_plots(run_dir, sc)
        summary["warnings"] = scenario_warnings(sc)
        summary["wall_time_s"] = time.perf_counter() - wall0
        sim_time = summary.get("sim_time_s") or 0.0
        summary["real_time_factor"] = sim_time / summary["wall_time_s"]
        writer.write_summary(summary)
    return summary, run_dir


def format_summary(summary: dict[str, Any]) -> list[str]:
    """A short human summary of a run (goal, time, tag loss, margins, wall time)."""
    return format_summary_lines(summary)
