"""Follower i's on-board software: Algorithms 2 and 3 and the camera law.

frame -> AprilTag -> IPPE PnP -> leader estimator -> neighbour positions (leader from the
estimate, the other followers from their shared positions) -> scan filter -> desired pose
and reference velocities (Algorithm 2) ->
:func:`~vision_transport.control.preservation.follower_step` (or the baseline that
``[controller] kind`` names) -> (v_i, omega_i); the camera law of Algorithm 2 turns the
pan motor. The agent never holds a reference to the
simulator or to ground truth.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vision_transport.config import Scenario
from vision_transport.config.control_params import (
    desired_relative_leader,
    follower_controller,
    follower_params,
    followers_sq,
)
from vision_transport.control.camera_pan import (
    bearing_rate,
    bounded_offset,
    pan_integrate,
    pan_rate,
    pan_rate_feedforward,
    search_bound,
    search_pan_rate,
)
from vision_transport.control.constraint_set import ScalableConstraint
from vision_transport.control.follower import (
    LeaderTrajectory,
    follower_reference,
    leader_pose_at,
)
from vision_transport.control.formation import formation_slots, neighbour_robots
from vision_transport.control.geometry import compose, inverse, inverse_transform_points
from vision_transport.control.preservation import (
    PROCESS_NORMAL,
    FollowerCommand,
    FollowerObservation,
)
from vision_transport.onboard.leader import ROBOT_POINT_MARGIN_M
from vision_transport.onboard.localisation import motion_noise
from vision_transport.onboard.messages import (
    PoseShare,
    TrajectoryMessage,
    belief_margin,
    share_margin,
    share_position,
)
from vision_transport.perception.estimator import EstimatorNoise, LeaderEstimator
from vision_transport.perception.pose import TagMount, estimate_leader_pose
from vision_transport.perception.scan import obstacle_points
from vision_transport.perception.tags import DETECT_PAD_PX, TagDetector
from vision_transport.perception.window import (
    Panel,
    belief_margin_px,
    panel_reach_m,
    predict_window,
)
from vision_transport.records import Frame, LaserScan, RelativePose


def estimator_noise(sc: Scenario) -> EstimatorNoise:
    """The belief's noise model for ``sc``: with the ideal plant the fixed terms (2 % of
    range, ``estimator.walk_xy`` and ``walk_theta``); with a drive plant the measured PnP
    term (``estimator.drive_meas_rel``), the ``drive_walk_*`` walks and ``[plant]``'s
    odometry error model for the leader's and the follower's own motion."""
    est = sc.estimator
    if sc.plant.ideal:
        return EstimatorNoise(walk_xy=est.walk_xy, walk_theta=est.walk_theta)
    return EstimatorNoise(meas_rel=est.drive_meas_rel, meas_theta_rad=est.drive_meas_theta_rad,
                          walk_xy=est.drive_walk_xy, walk_theta=est.drive_walk_theta,
                          motion=motion_noise(sc.plant))


def _quad_area_px(corners: np.ndarray) -> float:
    """Area of a detected tag's quadrilateral (shoelace), px^2; corners (4, 2)."""
    x, y = corners[:, 0], corners[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@dataclass(frozen=True)
class FollowerOutput:
    """What a follower did in one step (for logs and the camera law).

    Attributes:
        command: Algorithm 3's output.
        pan_rate_radps: omega_i^c of the camera law.
        delta_rad: the bearing the camera law used (measured, else predicted), or None.
        step_us: wall time of Algorithms 2 and 3, microseconds.
        searching: the camera was searching for the lost tag (not the tracking law).
        sigma_m: 1-sigma position uncertainty of the belief of the leader, m.
        trusted: the belief was trusted (sigma_m <= estimator.trust_sigma_m); when not,
            the command was changed as ``estimator.untrusted`` says.
    """

    command: FollowerCommand | None
    pan_rate_radps: float
    delta_rad: float | None
    step_us: float
    searching: bool = False
    sigma_m: float = 0.0
    trusted: bool = True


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
        panels: the outlines the window is cut around (the leader's tag panels with
            ``camera.window_quiet_modules`` of white border, as the simulation builds
            them); without them the camera always delivers full frames.
    """

    def __init__(self, sc: Scenario, number: int, K: np.ndarray, dist: np.ndarray | None,
                 tag_mounts: dict[int, TagMount], initial_pan_rad: float,
                 python_constraints: Sequence[ScalableConstraint] = (),
                 panels: Sequence[Panel] = ()) -> None:
        self.number = number
        fc = sc.followers[number - 1]
        self.s_m, self.q_m = fc.s_m, fc.q_m
        self._sq = followers_sq(sc)
        self._dt = sc.scenario.dt_s
        # Every robot's formation slot in the leader frame, as a pose (x, y, 0), (n+1, 3).
        self._slots = np.column_stack([formation_slots(self._sq), np.zeros(len(sc.followers) + 1)])
        self.camera = sc.camera
        self.tag = sc.tag
        self.K, self.dist = K, dist
        self.mounts = dict(tag_mounts)
        self.mount = self.mounts[sc.tag.id]
        self.detector = TagDetector(sc.tag.family, allowed_ids=list(self.mounts))
        self.estimator = LeaderEstimator(
            initial_pose=desired_relative_leader(fc.s_m, fc.q_m), noise=estimator_noise(sc))
        self._trust = sc.estimator
        # The search zig-zag's next turning point (reset to the first, 0, whenever the
        # camera is not searching) and its step: most of the field of view, so
        # consecutive sweeps overlap.
        self._search_k = 0
        self._search_step = 0.8 * math.radians(sc.camera.hfov_deg) / 2.0
        self.pan_rad = float(initial_pan_rad)
        self.trajectory: LeaderTrajectory | None = None
        self._shared: dict[int, PoseShare] = {}
        self._neighbours = neighbour_robots(len(sc.followers), number)
        self._isolated_gap = sc.lidar.isolated_gap_m
        # When the leader was last heard from (a T_l message's send time), and from how
        # long after that the belief counts its motion as unknown.
        self._heard_s = -math.inf
        # The leader's own position 1-sigma, from its newest broadcast, m (logged: it
        # does not enter the relative belief, where an error of the leader's frame
        # cancels, see docs/guide/plant.md).
        self.leader_sigma_m = 0.0
        self._stale_after_s = sc.comms.keepalive_s + sc.comms.latency_s + 2.0 * sc.scenario.dt_s
        self._stale_sigma = sc.estimator.stale_speed_sigma_mps
        self._stale_s = 0.0
        self._belief_sigmas = sc.lidar.belief_margin_sigmas
        self._latency = sc.camera.latency_s
        self._pending: list[RelativePose] = []
        self._radii = np.array([sc.leader.body_radius_m]
                               + [f.body_radius_m for f in sc.followers])
        self.params = follower_params(sc, number, python_constraints)
        # Algorithm 3, or the baseline ``[controller] kind`` names, on the same params.
        self._control = follower_controller(sc, self.params)
        self.panels = tuple(panels)
        self._panel_reach_m = panel_reach_m(self.panels)
        # Frames in a row whose full image showed no tag (a missed window alone does not
        # count: its full-frame fallback decides).
        self.lost_frames = 0
        self.v = 0.0
        self.omega = 0.0
        # Which of +-tau the preservation heading chose last (its hysteresis' memory).
        self._facing = 0
        # This follower's pose in G from the last step (leader broadcast and m_l), (3,).
        self._self_G: np.ndarray | None = None

    # -- perception ----------------------------------------------------------------------

    def window_request(self, t_s: float) -> tuple[int, int, int, int] | None:
        """Where the camera should look at ``t_s``: the image window (x0, y0, w, h) around
        the leader's tag panels predicted by this follower's own estimator
        (:func:`~vision_transport.perception.window.predict_window`), or None for the
        full frame (``camera.render_mode = "full"``, no belief, no panels, no panel in
        front of the camera, or the tag lost for ``camera.window_lost_frames`` frames:
        a window that is sure to miss only adds cost). The box grows by
        ``camera.window_margin_scale``, ``camera.window_margin_px`` and
        ``camera.window_sigmas`` times the belief's 1-sigma in pixels
        (:func:`~vision_transport.perception.window.belief_margin_px`). A box that
        reaches past the image edge is clipped to it (a near tag's panel runs off the
        bottom of the image; the replicated border makes a clipped window detect what the
        full frame does)."""
        cam = self.camera
        if cam.render_mode != "window" or not self.panels or (
                self.lost_frames >= cam.window_lost_frames):
            return None
        pose = self.estimator.predicted(t_s)
        if pose is None:
            return None
        margin_px = cam.window_margin_px
        if cam.window_sigmas > 0.0:
            est = self.estimator
            margin_px += cam.window_sigmas * belief_margin_px(
                self.K, pose, cam.mount_x_m, est.position_sigma_m, est.heading_sigma_rad,
                self._panel_reach_m)
        return predict_window(self.K, cam.width_px, cam.height_px, self.pan_rad,
                              cam.mount_x_m, cam.mount_z_m, pose, self.panels,
                              margin_scale=cam.window_margin_scale,
                              margin_px=margin_px, clip=True, dist=self.dist)

    def perceive(self, frame: Frame) -> tuple[RelativePose | None, float]:
        """Detect the leader's tag in ``frame`` (a full frame or a window of one) and
        solve PnP.

        Returns:
            (the leader pose from this frame alone or None, detection wall time in ms).
        """
        t0 = time.perf_counter()
        offset = frame.window_px[:2] if frame.window_px is not None else (0, 0)
        # an empty culled frame: the simulator knew no tag could be in the image
        detections = (self.detector.detect(frame.rgb, offset_px=offset, pad_px=DETECT_PAD_PX)
                      if frame.rgb.size else [])
        detect_ms = (time.perf_counter() - t0) * 1e3
        if detections:
            self.lost_frames = 0
        elif frame.window_px is None or frame.culled:
            self.lost_frames += 1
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
        """Take the leader's broadcast and the other followers' shared positions; a
        message older than the one held (latency jitter reorders them) is ignored."""
        for msg in messages:
            if isinstance(msg, TrajectoryMessage):
                if msg.sent_t_s >= self._heard_s:
                    self.leader_sigma_m = msg.sigma_m
                self._heard_s = max(self._heard_s, msg.sent_t_s)
                held = self.trajectory
                if held is None or not held.size or (
                        msg.samples.size and msg.samples.data[0, -1] >= held.data[0, -1]):
                    self.trajectory = msg.samples
            elif isinstance(msg, PoseShare) and msg.sender != self.number:
                held = self._shared.get(msg.sender)
                if held is None or msg.t_s >= held.t_s:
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
                step, or the tag was not found). With ``camera.latency_s`` > 0 it reaches
                the estimator that much later (:meth:`_delivered`).
            scan: this step's lidar scan.
            dt_s: control period, s (for the pan motor).
        """
        delayed = self._latency > 0.0
        if delayed:
            measurement = self._delivered(measurement, t_s)
        v_l, w_l = self._leader_velocities()
        self._doubt_stale_broadcast(t_s)
        # The velocities held over the coming interval are not known yet; the estimator
        # is propagated with those of the last one and re-armed below.
        self.estimator.update(measurement, t_s, v_l, w_l, self.v, self.omega, late=delayed)
        m_l = self.estimator.pose()
        t0 = time.perf_counter_ns()
        command = None
        self._self_G = None
        if m_l is not None and self.trajectory is not None and self.trajectory.size:
            leader_G = leader_pose_at(self.trajectory, t_s)
            # G <- body of this follower, from the leader's broadcast pose and m_l.
            self_G = self._self_G = compose(leader_G, inverse(m_l))
            nb = self.neighbour_positions(m_l, self_G, t_s)
            # Robots not heard from yet are filtered at their formation slot too; a late
            # share's robot with a wider margin (its position is less sure).
            widen = np.array([share_margin(self._shared[r], t_s, self._dt)
                              if r in self._shared else 0.0 for r in self._neighbours])
            if self._belief_sigmas > 0.0:
                widen += belief_margin(nb, m_l, self.estimator.position_sigma_m,
                                       self.estimator.heading_sigma_rad, self._belief_sigmas)
            points = obstacle_points(scan, nb, self._radii[self._neighbours] + widen,
                                     ROBOT_POINT_MARGIN_M, self._isolated_gap)
            reference = follower_reference(self.trajectory, t_s, self.s_m, self.q_m, m_l)
            obs = FollowerObservation(x_e=reference.x_e, y_e=reference.y_e,
                                      theta_e=reference.theta_e, v_r=reference.v_r,
                                      omega_r=reference.omega_r, neighbours_body=nb,
                                      obstacles_body=points, facing=self._facing)
            command = self._control(obs)
            self._facing = command.facing if command.process != PROCESS_NORMAL else 0
            self.v, self.omega = command.v, command.omega
        else:
            self.v, self.omega = 0.0, 0.0
        sigma = self.estimator.position_sigma_m
        trusted = sigma <= self._trust.trust_sigma_m
        if command is not None and not trusted and self._trust.untrusted != "continue":
            # The belief may be off by more than the formation's margins: acting on it at
            # full speed drives the follower out of formation (see the README).
            scale = 0.0 if self._trust.untrusted == "hold" else self._trust.untrusted_scale
            self.v, self.omega = scale * command.v, scale * command.omega
        step_us = (time.perf_counter_ns() - t0) / 1e3
        self.estimator.hold_velocities(v_l, w_l, self.v, self.omega)

        # A late measurement's bearing is of the pan angle at its exposure: the camera law
        # takes the belief's bearing now (the measurement carried forward and fused).
        delta = measurement.delta_rad if measurement is not None and not delayed else (
            self.estimator.bearing_in_camera(self.pan_rad, self.camera.mount_x_m,
                                             target_x_m=float(self.mount.t_lt[0])))
        cam = self.camera
        searching = (measurement is None and delta is not None
                     and self.estimator.lost_for_s > cam.search_after_s)
        if searching:
            rate = self._search_rate(delta, dt_s)
        else:
            self._search_k = 0
            if delta is None:
                rate = 0.0
            elif cam.law == "feedforward" and m_l is not None:
                br = bearing_rate(m_l, cam.mount_x_m, float(self.mount.t_lt[0]), v_l, w_l,
                                  self.v, self.omega)
                rate = pan_rate_feedforward(delta, cam.delta_c_rad, cam.k_c,
                                            cam.pan_rate_max_radps, br)
            else:
                rate = pan_rate(delta, cam.delta_c_rad, cam.k_c, cam.pan_rate_max_radps)
        return FollowerOutput(command, rate, delta, step_us, searching, sigma, trusted)

    def _doubt_stale_broadcast(self, t_s: float) -> None:
        """Grow the belief's position variance while the leader is unheard for longer
        than it can be silent (the keep-alive, latency and two periods): its velocities
        may have changed, so the prediction with the last broadcast ones is off by up to
        ``stale_speed_sigma_mps`` x the time since (1-sigma; variance (s tau)^2 reached
        step by step, reset when a message comes). In paper-sim harsh seed 0 F1 heard
        nothing for 3.8 s across the leader's stop at the goal: its belief ran on at
        0.22 m/s, 0.64 m off while its 1-sigma said 0.10 m."""
        if self._stale_sigma <= 0.0 or not math.isfinite(self._heard_s):
            return
        tau = max(0.0, t_s - self._heard_s - self._stale_after_s)
        if tau > self._stale_s:
            self.estimator.inflate_position(self._stale_sigma ** 2
                                            * (tau * tau - self._stale_s * self._stale_s))
        self._stale_s = tau

    def _delivered(self, measurement: RelativePose | None, t_s: float
                   ) -> RelativePose | None:
        """Queue this step's measurement and return the newest one whose exposure is
        ``camera.latency_s`` old by ``t_s`` (older ones it supersedes are dropped), or
        None."""
        if measurement is not None:
            self._pending.append(measurement)
        due = t_s - self._latency + 1e-9
        ready = [m for m in self._pending if m.t_s <= due]
        self._pending = [m for m in self._pending if m.t_s > due]
        return ready[-1] if ready else None

    def neighbour_positions(self, m_l: np.ndarray, self_G: np.ndarray, t_s: float
                            ) -> np.ndarray:
        """Where this follower believes its neighbours N_i are at ``t_s``, in its body
        frame, (|N_i|, 2), m: the leader at m_l, a follower by its last shared pose (in G,
        carried forward when it is late, :func:`share_position`, and mapped through
        ``self_G``, this follower's pose in G), and one not heard from yet at its
        formation slot relative to the leader, seen through m_l.

        (The slot's offset taken in this follower's own body frame ignores this follower's
        heading and position error: at a start with 0.2 rad of heading error it put a
        neighbour 0.2 m from where it stood, the neighbour's body stayed in the lidar points
        as an obstacle on the link to it, and the false (2d) sent the follower backwards
        into (2a); see the README's fault table.)
        """
        nb = np.zeros((len(self._neighbours), 2))
        for k, r in enumerate(self._neighbours):
            if r == 0:
                nb[k] = m_l[:2]
            elif r in self._shared:
                at = share_position(self._shared[r], t_s, self._dt)
                nb[k] = inverse_transform_points(self_G, at[None, :])[0]
            else:
                nb[k] = compose(m_l, self._slots[r])[:2]
        return nb

    def _belief_range_m(self) -> float:
        """Distance from the pan axis to the believed back tag, m (0 with no belief: the
        search is then unbounded, :func:`search_bound`)."""
        m = self.estimator.pose()
        if m is None:
            return 0.0
        tx = float(self.mount.t_lt[0])
        return math.hypot(m[0] + tx * math.cos(m[2]) - self.camera.mount_x_m,
                          m[1] + tx * math.sin(m[2]))

    def _search_rate(self, delta_rad: float, dt_s: float) -> float:
        """The pan rate of the search zig-zag around the predicted bearing ``delta_rad``
        (camera frame, rad): toward the current turning point, the next one once it is
        reached (or the pan limit stops it); the turning points stay within the bearings
        the belief allows (``camera.search_sigmas``, :func:`bounded_offset`)."""
        cam = self.camera
        centre = self.pan_rad + delta_rad
        limit = cam.pan_max_rad
        bound = search_bound(self.estimator.position_sigma_m, self._belief_range_m(),
                             cam.search_sigmas)
        target = min(limit, max(-limit, centre + bounded_offset(self._search_k,
                                                                self._search_step, bound)))
        rate_max = min(cam.search_rate_radps, cam.pan_rate_max_radps)
        if abs(target - self.pan_rad) <= rate_max * dt_s + 1e-9:
            self._search_k += 1
        return search_pan_rate(self.pan_rad, target, rate_max, dt_s)

    def share(self, t_s: float) -> PoseShare | None:
        """This follower's position in G as :meth:`step` found it at ``t_s``, for the
        others; None without a belief or a leader broadcast."""
        if self._self_G is None:
            return None
        heard = (float(self.trajectory.data[0, -1])
                 if self.trajectory is not None and self.trajectory.size else -math.inf)
        return PoseShare(self.number, t_s, float(self._self_G[0]), float(self._self_G[1]),
                         float(self._self_G[2]), float(self.v), float(self.omega),
                         float(self.estimator.position_sigma_m), heard)

    def odometry(self, v_mps: float, omega_radps: float) -> None:
        """What the wheel odometry measured over the coming step, when it differs from the
        command: every step with a drive plant (``[plant] model = "diff_drive"``: the
        encoders' and gyro's reading), and under faults (a stalled drive, a drifting
        odometry). The estimator predicts with it in place of the command. With the ideal
        plant and no faults the command is the odometry and this is never called."""
        self.estimator.hold_own_velocities(v_mps, omega_radps)

    def integrate(self, pan_rate_radps: float, dt_s: float) -> None:
        """Turn the pan motor over ``dt_s`` (rate- and angle-limited)."""
        self.pan_rad = pan_integrate(self.pan_rad, pan_rate_radps, dt_s, self.camera.pan_max_rad)
