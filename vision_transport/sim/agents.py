"""The robots' on-board software: what runs on the leader and on each follower.

An agent sees only its own sensor records (:class:`~vision_transport.records.LaserScan`,
:class:`~vision_transport.records.Frame`), the messages it received and its own
odometry and pan encoder. It never holds a reference to the simulator or to ground
truth; :mod:`vision_transport.sim.runner` hands it records and applies its commands.
No pybullet here.

Leader (Algorithm 1): scan -> robot points removed with the followers' shared positions
-> :func:`~vision_transport.control.leader.leader_step` -> (v_l, omega_l); it appends a
sample to T_l(t) when its velocities change and broadcasts the buffer.

Follower (Algorithms 2 and 3): frame -> AprilTag -> IPPE PnP -> leader estimator ->
neighbour positions (leader from the estimate, the other followers from their shared
positions) -> scan filter -> desired pose and reference velocities (Algorithm 2) ->
:func:`~vision_transport.control.preservation.follower_step` -> (v_i, omega_i); the camera
law of Algorithm 2 turns the pan motor.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vision_transport.config import Scenario
from vision_transport.control.camera_pan import pan_integrate, pan_rate
from vision_transport.control.constraints import (
    ScalableConstraint,
    expression_constraint,
    neighbour_robots,
)
from vision_transport.control.follower import (
    FollowerReference,
    LeaderTrajectory,
    append_sample,
    empty_trajectory,
    follower_reference,
    leader_pose_at,
    velocities_changed,
)
from vision_transport.control.geometry import (
    compose,
    inverse,
    inverse_transform_points,
    unicycle_integrate,
)
from vision_transport.control.leader import (
    LeaderCommand,
    LeaderParams,
    check_leader_params,
    leader_step,
)
from vision_transport.control.payload import PayloadGeometry, payload_geometry
from vision_transport.control.preservation import (
    FollowerCommand,
    FollowerObservation,
    follower_step,
    make_follower_params,
)
from vision_transport.control.tracking import check_tracking_bounds
from vision_transport.perception.estimator import LeaderEstimator
from vision_transport.perception.pose import TagMount, estimate_leader_pose
from vision_transport.perception.scan import obstacle_points
from vision_transport.perception.tags import TagDetector
from vision_transport.records import Frame, LaserScan, RelativePose
from vision_transport.sim.comms import PoseShare, TrajectoryMessage

#: Extra radius around an estimated robot position inside which lidar points are taken
#: to belong to that robot, m (covers estimate error and the body's outline).
ROBOT_POINT_MARGIN_M = 0.15

#: The leader re-broadcasts T_l at least this often even when its velocities do not
#: change, so a dropped message heals, s.
KEEPALIVE_S = 1.0


def formation_geometry(sc: Scenario) -> PayloadGeometry:
    """Eq. (1)-(2) for the scenario's cable geometry."""
    f = sc.formation
    return payload_geometry(f.cable_length_m, f.attach_height_m, f.payload_height_m,
                            f.h_min_m, f.suspension_radius_m, f.formation_radius_m)


def scenario_warnings(sc: Scenario) -> list[str]:
    """Parameter conditions of the paper that the scenario breaks (empty if none).

    Section III-A's v~/w~ < d_o < d_t - 2 v~/w~ < d_r - 2 v~/w~ for the leader, and
    Section IV-A's velocity bounds of the normal tracking law. Reported, not enforced: a
    user may study what happens when they fail.
    """
    ld, lim, tr = sc.leader, sc.limits, sc.tracking
    out = check_leader_params(ld.v_tilde_mps, ld.omega_tilde_radps, ld.d_o_m, ld.d_t_m,
                              sc.lidar.range_m, lim.v_bar_mps, lim.omega_bar_radps)
    q_max = max(abs(f.q_m) for f in sc.followers)
    out += check_tracking_bounds(ld.v_tilde_mps, ld.omega_tilde_radps, q_max, tr.c1, tr.c2,
                                 tr.c3, lim.v_bar_mps, lim.omega_bar_radps)
    geom = formation_geometry(sc)
    if not geom.feasible:
        out.append(f"payload geometry infeasible (R_f outside [R_min, l + R_s]): {geom}")
    return out


def followers_sq(sc: Scenario) -> np.ndarray:
    """Desired curvilinear displacements (s_k, q_k) of the followers, shape (n_f, 2), m."""
    return np.array([[f.s_m, f.q_m] for f in sc.followers], dtype=float).reshape(-1, 2)


def desired_relative_leader(s_m: float, q_m: float) -> np.ndarray:
    """The leader's pose in follower i's body frame in the desired formation on a straight
    path, (3,): (s, -q, 0). The followers start in formation, so this is their prior."""
    return np.array([s_m, -q_m, 0.0])


def _quad_area_px(corners: np.ndarray) -> float:
    """Area of a detected tag's quadrilateral (shoelace), px^2; corners (4, 2)."""
    x, y = corners[:, 0], corners[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


class LeaderAgent:
    """The leader's on-board software (Algorithm 1 and the T_l broadcast).

    Args:
        sc: the scenario.

    Attributes:
        odom: the leader's own dead-reckoned pose in G, (3,); G is defined by the leader's
            start, so it starts at the origin.
        trajectory: T_l(t), the last ``leader.buffer_length`` samples.
    """

    def __init__(self, sc: Scenario) -> None:
        ld = sc.leader
        self.params = LeaderParams(
            v_tilde=ld.v_tilde_mps, omega_tilde=ld.omega_tilde_radps, d_o=ld.d_o_m,
            d_t=ld.d_t_m, predict_s=ld.predict_s, goal_deadband_rad=ld.goal_deadband_rad,
            goal_tolerance_m=sc.goal.tolerance_m)
        self.goal = np.array([sc.goal.x_m, sc.goal.y_m])
        self.odom = np.zeros(3)
        self.trajectory: LeaderTrajectory = empty_trajectory(ld.buffer_length)
        self._radii = np.array([f.body_radius_m for f in sc.followers])
        # Follower k's formation slot in the leader frame on a straight path, (n_f, 2).
        self._slots = np.array([[-f.s_m, f.q_m] for f in sc.followers]).reshape(-1, 2)
        self._shared: dict[int, PoseShare] = {}
        self._last_sent_s = -math.inf
        self.last_command: LeaderCommand | None = None
        self.step_us = 0.0

    def receive(self, messages: list) -> None:
        """Take the followers' shared positions (in G)."""
        for msg in messages:
            if isinstance(msg, PoseShare):
                self._shared[msg.sender] = msg

    def step(self, t_s: float, scan: LaserScan) -> tuple[LeaderCommand, TrajectoryMessage | None]:
        """One control step at ``t_s``: returns the command and the broadcast (or None)."""
        t0 = time.perf_counter_ns()
        robots_body = np.empty((len(self._slots), 2))
        for k, slot in enumerate(self._slots):
            share = self._shared.get(k + 1)
            if share is None:
                # Not heard from yet: it stands at its formation slot (the start).
                robots_body[k] = slot
            else:
                robots_body[k] = inverse_transform_points(
                    self.odom, np.array([[share.x_m, share.y_m]]))[0]
        points = obstacle_points(scan, robots_body, self._radii, ROBOT_POINT_MARGIN_M)
        cmd = leader_step(points, self.odom, self.goal, self.params)
        self.step_us = (time.perf_counter_ns() - t0) / 1e3
        message = None
        changed = velocities_changed(self.trajectory, cmd.v_mps, cmd.omega_radps)
        if changed:
            self.trajectory = append_sample(self.trajectory, t_s, self.odom, cmd.v_mps,
                                            cmd.omega_radps)
        if changed or t_s - self._last_sent_s >= KEEPALIVE_S - 1e-9:
            message = TrajectoryMessage(self.trajectory)
            self._last_sent_s = t_s
        self.last_command = cmd
        return cmd, message

    def integrate(self, dt_s: float) -> None:
        """Dead-reckon the commanded velocities over ``dt_s`` (exact unicycle, eq. 1)."""
        cmd = self.last_command
        if cmd is not None:
            self.odom = np.array(unicycle_integrate(*self.odom, cmd.v_mps, cmd.omega_radps,
                                                    dt_s))


@dataclass(frozen=True)
class FollowerOutput:
    """What a follower did in one step (for logs and the camera law).

    Attributes:
        command: Algorithm 3's output.
        reference: Algorithm 2's output, or None before the first leader broadcast.
        pan_rate_radps: omega_i^c of the camera law.
        delta_rad: the bearing the camera law used (measured, else predicted), or None.
        step_us: wall time of Algorithms 2 and 3, microseconds.
    """

    command: FollowerCommand | None
    reference: FollowerReference | None
    pan_rate_radps: float
    delta_rad: float | None
    step_us: float


class FollowerAgent:
    """Follower i's on-board software.

    Args:
        sc: the scenario.
        number: follower number, 1-based.
        K: camera matrix, (3, 3). dist: distortion coefficients (or None).
        tag_mounts: where each of the leader's tags sits on it, by tag id (the back tag
            first); from the asset geometry, a calibration known before the run.
        initial_pan_rad: pan angle at start, rad.
        python_constraints: scalable constraints given from Python (2g), beside the
            scenario's ``[[constraints]]``.
    """

    def __init__(self, sc: Scenario, number: int, K: np.ndarray, dist: np.ndarray | None,
                 tag_mounts: dict[int, TagMount], initial_pan_rad: float,
                 python_constraints: Sequence[ScalableConstraint] = ()) -> None:
        self.number = number
        fc = sc.followers[number - 1]
        self.s_m, self.q_m = fc.s_m, fc.q_m
        self._sq = followers_sq(sc)
        self.camera = sc.camera
        self.tag = sc.tag
        self.K, self.dist = K, dist
        self.mounts = dict(tag_mounts)
        self.mount = self.mounts[sc.tag.id]
        self.detector = TagDetector(sc.tag.family, allowed_ids=list(self.mounts))
        self.estimator = LeaderEstimator(initial_pose=desired_relative_leader(fc.s_m, fc.q_m))
        self.pan_rad = float(initial_pan_rad)
        self.trajectory: LeaderTrajectory | None = None
        self._shared: dict[int, PoseShare] = {}
        self._neighbours = neighbour_robots(len(sc.followers), number)
        self._radii = np.array([sc.leader.body_radius_m]
                               + [f.body_radius_m for f in sc.followers])
        geom = formation_geometry(sc)
        pv, lim, tr = sc.preservation, sc.limits, sc.tracking
        expressions = tuple(expression_constraint(c.expr, c.lower, c.upper, c.gamma, c.name)
                            for c in sc.constraints)
        self.params = make_follower_params(
            followers_sq=followers_sq(sc), index=number, v_bar=lim.v_bar_mps,
            omega_bar=lim.omega_bar_radps, c1=tr.c1, c2=tr.c2, c3=tr.c3, k_v=pv.k_v,
            k_omega=pv.k_omega, beta_t=pv.beta_t, r_minus=geom.r_minus,
            r_plus=geom.r_plus, rho_c=sc.formation.rho_c_m, c_max=sc.formation.c_max_m,
            d_o=pv.d_o_m, d_l=pv.d_l_m, gamma_scale=pv.gamma_scale_m,
            gamma_robot=pv.gamma_robot_m, gamma_obstacle=pv.gamma_obstacle_m,
            gamma_link=pv.gamma_link_m, expressions=expressions,
            python=tuple(python_constraints), heading_mode=pv.heading_mode)
        self.v = 0.0
        self.omega = 0.0
        self.last_measurement: RelativePose | None = None
        # This follower's pose in G from the last step (leader broadcast and m_l), (3,).
        self._self_G: np.ndarray | None = None

    # -- perception ----------------------------------------------------------------------

    def perceive(self, frame: Frame) -> tuple[RelativePose | None, float]:
        """Detect the leader's tag in ``frame`` and solve PnP.

        Returns:
            (the leader pose from this frame alone or None, detection wall time in ms).
        """
        t0 = time.perf_counter()
        detections = self.detector.detect(frame.rgb)
        detect_ms = (time.perf_counter() - t0) * 1e3
        if not detections:
            return None, detect_ms
        # With several of the leader's tags in view, the one covering the most pixels
        # gives the best-conditioned PnP.
        best = max(detections, key=lambda d: _quad_area_px(d.corners_px))
        measurement = estimate_leader_pose(
            best, self.K, self.dist, self.tag.size_m, frame.pan_rad, self.camera.mount_x_m,
            self.camera.mount_z_m, self.mounts[best.tag_id], t_s=frame.t_s,
            prediction=self.estimator.pose())
        return measurement, detect_ms

    # -- messages --------------------------------------------------------------------------

    def receive(self, messages: list) -> None:
        """Take the leader's broadcast and the other followers' shared positions."""
        for msg in messages:
            if isinstance(msg, TrajectoryMessage):
                self.trajectory = msg.samples
            elif isinstance(msg, PoseShare) and msg.sender != self.number:
                self._shared[msg.sender] = msg

    # -- control ---------------------------------------------------------------------------

    def _leader_velocities(self) -> tuple[float, float]:
        if self.trajectory is None or self.trajectory.size == 0:
            return 0.0, 0.0
        last = self.trajectory.data[:, -1]
        return float(last[4]), float(last[5])

    def step(self, t_s: float, measurement: RelativePose | None, scan: LaserScan,
             dt_s: float) -> FollowerOutput:
        """One control step: estimator, Algorithms 2 and 3, camera law.

        Args:
            t_s: time, s.
            measurement: the leader pose from this step's frame, or None (no frame this
                step, or the tag was not found).
            scan: this step's lidar scan.
            dt_s: control period, s (for the pan motor).
        """
        v_l, w_l = self._leader_velocities()
        if measurement is not None:
            self.last_measurement = measurement
        # The velocities held over the coming interval are not known yet; the estimator
        # is propagated with those of the last one and re-armed below.
        self.estimator.update(measurement, t_s, v_l, w_l, self.v, self.omega)
        m_l = self.estimator.pose()
        t0 = time.perf_counter_ns()
        command = reference = None
        self._self_G = None
        if m_l is not None and self.trajectory is not None and self.trajectory.size:
            leader_G = leader_pose_at(self.trajectory, t_s)
            # G <- body of this follower, from the leader's broadcast pose and m_l.
            self_G = self._self_G = compose(leader_G, inverse(m_l))
            nb = np.zeros((len(self._neighbours), 2))
            for k, r in enumerate(self._neighbours):
                if r == 0:
                    nb[k] = m_l[:2]
                elif r in self._shared:
                    share = self._shared[r]
                    nb[k] = inverse_transform_points(self_G, np.array([[share.x_m,
                                                                          share.y_m]]))[0]
                else:
                    # Not heard from yet: assume it holds its formation slot.
                    nb[k] = self._desired_neighbour(r)
            # Robots not heard from yet are filtered at their formation slot too.
            points = obstacle_points(scan, nb, self._radii[self._neighbours],
                                     ROBOT_POINT_MARGIN_M)
            reference = follower_reference(self.trajectory, t_s, self.s_m, self.q_m, m_l)
            obs = FollowerObservation(x_e=reference.x_e, y_e=reference.y_e,
                                      theta_e=reference.theta_e, v_r=reference.v_r,
                                      omega_r=reference.omega_r, neighbours_body=nb,
                                      obstacles_body=points)
            command = follower_step(obs, self.params)
            self.v, self.omega = command.v, command.omega
        else:
            self.v, self.omega = 0.0, 0.0
        step_us = (time.perf_counter_ns() - t0) / 1e3
        self.estimator.hold_velocities(v_l, w_l, self.v, self.omega)

        delta = measurement.delta_rad if measurement is not None else (
            self.estimator.bearing_in_camera(self.pan_rad, self.camera.mount_x_m,
                                             target_x_m=float(self.mount.t_lt[0])))
        rate = 0.0 if delta is None else pan_rate(delta, self.camera.delta_c_rad,
                                                  self.camera.k_c,
                                                  self.camera.pan_rate_max_radps)
        return FollowerOutput(command, reference, rate, delta, step_us)

    def share(self, t_s: float) -> PoseShare | None:
        """This follower's position in G as :meth:`step` found it at ``t_s``, for the
        others; None without a belief or a leader broadcast."""
        if self._self_G is None:
            return None
        return PoseShare(self.number, t_s, float(self._self_G[0]), float(self._self_G[1]))

    def integrate(self, pan_rate_radps: float, dt_s: float) -> None:
        """Turn the pan motor over ``dt_s`` (rate- and angle-limited)."""
        self.pan_rad = pan_integrate(self.pan_rad, pan_rate_radps, dt_s, self.camera.pan_max_rad)

    def _desired_neighbour(self, r: int) -> np.ndarray:
        """Robot r's desired position in this follower's frame on a straight path, (2,)."""
        own = np.array([-self.s_m, self.q_m])
        other = np.zeros(2) if r == 0 else np.array([-self._sq[r - 1, 0], self._sq[r - 1, 1]])
        return other - own
