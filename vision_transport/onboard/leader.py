"""The leader's on-board software: Algorithm 1 and the T_l(t) broadcast.

scan -> robot points removed at the followers' shared positions ->
:func:`~vision_transport.control.leader.leader_step` -> the formation wait from the same
positions (:func:`~vision_transport.control.formation_wait.formation_wait`) -> (v_l, omega_l); a
sample is appended to T_l(t) when the velocities change, and the buffer is broadcast.

A follower not heard from yet stands at its start, its formation slot about the leader's
initial pose: the followers start in formation and move only once T_l reaches them. With
the formation wait on, the leader also does not move until it has heard from every
follower (the start handshake: a follower shares its position only once it holds T_l and
a belief of the leader, so its first share says it can follow). Without it, bursts of
lost messages at the start left a follower standing while the leader and the others drove
off, and (2a) broke between two followers before the leader's wait could help (paper-sim,
harsh preset, seeds 10 and 14).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from vision_transport.config import Scenario
from vision_transport.config.control_params import followers_sq, formation_geometry, leader_params
from vision_transport.control.follower import (
    LeaderTrajectory,
    append_sample,
    desired_pose_world,
    empty_trajectory,
    point_behind,
    velocities_changed,
)
from vision_transport.control.formation import desired_pair_distances, formation_slots
from vision_transport.control.formation_wait import (
    WaitHold,
    formation_wait,
    lag_band_use,
    release_wait,
    scale_band_use,
    wait_command,
)
from vision_transport.control.geometry import (
    inverse_transform_points,
    transform_points,
    unicycle_integrate,
)
from vision_transport.control.leader import LeaderCommand, LeaderParams, leader_step
from vision_transport.onboard.localisation import PoseFusion
from vision_transport.onboard.messages import (
    BELIEF_MARGIN_MAX_M,
    PoseShare,
    TrajectoryMessage,
    share_margin,
    share_position,
)
from vision_transport.perception.scan import obstacle_points
from vision_transport.records import LaserScan

#: Extra radius around an estimated robot position inside which lidar points are taken
#: to belong to that robot, m (covers estimate error and the body's outline).
ROBOT_POINT_MARGIN_M = 0.15


class LeaderAgent:
    """The leader's on-board software (Algorithm 1 and the T_l broadcast).

    Args:
        sc: the scenario.
        initial_heading_rad: the leader's initial heading in G, rad (0 unless
            ``[variation]`` drew one: then the leader knows it, as from a compass).

    Attributes:
        odom: the leader's own pose estimate in G, (3,): its dead reckoning (of its
            commands with the ideal plant, of its wheel odometry with a drive plant, fused
            with absolute fixes where ``plant.leader_fix`` says); it starts at the origin
            of G, heading ``initial_heading_rad``.
        fusion: the estimate's variance and fix update (drive plant only).
        trajectory: T_l(t), the last ``leader.buffer_length`` samples, thinned where they
            would cover less than twice the farthest follower's s of path.
        last_command: the command of the last :meth:`step`, or None before the first.
        step_us: wall time of the last Algorithm 1 step, microseconds.
    """

    def __init__(self, sc: Scenario, initial_heading_rad: float = 0.0) -> None:
        self.params = leader_params(sc)
        self.goal = np.array([sc.goal.x_m, sc.goal.y_m])
        self._goal_sigmas = sc.leader.goal_margin_sigmas
        self.odom = np.array([0.0, 0.0, float(initial_heading_rad)])
        self._dt = sc.scenario.dt_s
        # Twice the farthest follower's s of path stays in T_l however often v changes
        # (control.follower.append_sample).
        keep = 2.0 * max((f.s_m for f in sc.followers), default=0.0)
        self.trajectory: LeaderTrajectory = empty_trajectory(sc.leader.buffer_length, keep)
        self._radii = np.array([f.body_radius_m for f in sc.followers])
        # Follower k's formation slot in the leader frame on a straight path, (n_f, 2),
        # and in G at the start.
        self._slots = formation_slots(followers_sq(sc))[1:]
        self._start_slots = transform_points(self.odom, self._slots)
        self._sq = followers_sq(sc)
        self._desired_dist = desired_pair_distances(self._sq)
        self._r_plus = formation_geometry(sc).r_plus
        self._isolated_gap = sc.lidar.isolated_gap_m
        self._belief_sigmas = sc.lidar.belief_margin_sigmas
        self._shared: dict[int, PoseShare] = {}
        self._hold = WaitHold()
        self._keepalive_s = sc.comms.keepalive_s
        self._repeat_s = sc.comms.repeat_s
        self._acknowledge = sc.comms.acknowledge
        est = sc.estimator
        self._slow_scale = (est.untrusted_scale
                            if sc.leader.slow_with_followers and est.untrusted == "slow"
                            else 1.0)
        self._trust_sigma = est.trust_sigma_m
        self._last_change_s = -math.inf
        self._last_sent_s = -math.inf
        self.last_command: LeaderCommand | None = None
        self.step_us = 0.0
        self.fusion = PoseFusion(sc.plant)

    def receive(self, messages: list) -> None:
        """Take the followers' shared positions (in G)."""
        for msg in messages:
            if isinstance(msg, PoseShare):
                held = self._shared.get(msg.sender)
                # Latency jitter reorders messages: keep the newest.
                if held is None or msg.t_s >= held.t_s:
                    self._shared[msg.sender] = msg

    def step(self, t_s: float, scan: LaserScan) -> tuple[LeaderCommand, TrajectoryMessage | None]:
        """One control step at ``t_s``: returns the command and the broadcast (or None)."""
        t0 = time.perf_counter_ns()
        robots = np.empty((len(self._slots) + 1, 2))  # in G, row 0 the leader
        robots[0] = self.odom[:2]
        late = np.zeros(len(self._slots))
        sigma = np.zeros(len(self._slots) + 1)
        for k in range(len(self._slots)):
            share = self._shared.get(k + 1)
            if share is None:
                robots[k + 1] = self._start_slots[k]
            else:
                # A late share is carried forward, and its robot filtered more widely.
                robots[k + 1] = share_position(share, t_s, self._dt)
                late[k] = share_margin(share, t_s, self._dt)
                sigma[k + 1] = share.sigma_m
        robots_body = inverse_transform_points(self.odom, robots[1:])
        # A share is off by about its sender's 1-sigma: with the filter at the body
        # radius, paper-sim's side follower, 0.86 m away and unsure by 0.1 m, stayed in
        # the scan inside d_o and eq. (5) stood the leader 298 s. The followers' filter
        # widens the same way (belief_margin). The leader's own pose error cancels: a
        # share is in G through T_l, the leader's own estimate, and comes back through it.
        unsure = np.minimum(self._belief_sigmas * sigma[1:], BELIEF_MARGIN_MAX_M)
        points = obstacle_points(scan, robots_body, self._radii + late + unsure,
                                 ROBOT_POINT_MARGIN_M, self._isolated_gap)
        last = self.last_command
        cmd = leader_step(points, self.odom, self.goal, self._goal_params(),
                          last.turn if last is not None else 0,
                          last.gap if last is not None else False,
                          last.gap_aim_rad if last is not None else None)
        handshake = self.params.wait_stop > 0.0 and len(self._shared) < len(self._slots)
        if handshake:
            cmd = wait_command(cmd, 0.0)  # the start handshake (module docstring)
        else:
            unc = self.params.wait_sigma * sigma if self.params.wait_sigma > 0.0 else None
            use = scale_band_use(robots, self._desired_dist, self._r_plus, unc)
            w = formation_wait(use, self.params.wait_start, self.params.wait_stop)
            floor = self.params.wait_bend_floor
            if w < floor:
                lag = lag_band_use(robots, self._slots_now(t_s), self._desired_dist,
                                   self._r_plus, unc)
                w = max(w, min(floor, formation_wait(lag, self.params.wait_start,
                                                     self.params.wait_stop)))
            w, self._hold = release_wait(w, use, self._hold, t_s, self.params.wait_patience_s,
                                         self.params.wait_release, self.params.wait_start)
            if self._slow_scale < 1.0 and np.any(sigma[1:] > self._trust_sigma):
                # A follower unsure of the leader slows (estimator.untrusted = "slow"):
                # driving on at full speed, the leader left it behind past (2a)
                # (paper-sim harsh seed 14, see the README).
                w *= self._slow_scale
            cmd = wait_command(cmd, w)
        self.step_us = (time.perf_counter_ns() - t0) / 1e3
        message = None
        changed = velocities_changed(self.trajectory, cmd.v_mps, cmd.omega_radps)
        if changed:
            self.trajectory = append_sample(self.trajectory, t_s, self.odom, cmd.v_mps,
                                            cmd.omega_radps)
            self._last_change_s = t_s
        # While a follower has not reported in, T_l goes out every step: at the keep-alive
        # period a burst of lost messages (counted in messages) held a follower without
        # T_l, and the leader in its handshake, for 18 s. For comms.repeat_s after a
        # change too: a lost stop sample left followers extrapolating the leader at
        # 0.15 m/s for 2 s, their positions in G (and the shares) 0.35 m off, teammates'
        # bodies taken for obstacles (paper-sim harsh seed 19, see the README).
        repeat = t_s - self._last_change_s < self._repeat_s - 1e-9
        if (changed or handshake or repeat or self._unacknowledged()
                or t_s - self._last_sent_s >= self._keepalive_s - 1e-9):
            message = TrajectoryMessage(self.trajectory, float(t_s), self.fusion.sigma_m,
                                        self.fusion.sigma_rad)
            self._last_sent_s = t_s
        self.last_command = cmd
        return cmd, message

    def _slots_now(self, t_s: float) -> np.ndarray:
        """Where each robot's slot is at ``t_s`` in G, (n_f + 1, 2), m: row 0 the leader,
        row k follower k's O_k^d from T_l (Algorithm 2); the start slots before T_l has
        a sample."""
        out = np.empty((len(self._slots) + 1, 2))
        out[0] = self.odom[:2]
        if self.trajectory.size == 0:
            out[1:] = self._start_slots
            return out
        for k, (s, q) in enumerate(self._sq, start=1):
            out[k] = desired_pose_world(point_behind(self.trajectory, t_s, s), q)[:2]
        return out

    def _goal_params(self) -> LeaderParams:
        """Algorithm 1's parameters with the goal's stop radius drawn in by
        ``leader.goal_margin_sigmas`` of the leader's own position 1-sigma (at most to
        half the tolerance): a leader that stops where its belief says "within the
        tolerance" stops outside it on truth as often as not. With the ideal plant the
        1-sigma is 0 and the parameters are the configured ones."""
        sigma = self.fusion.sigma_m
        if sigma <= 0.0 or self._goal_sigmas <= 0.0:
            return self.params
        tol = self.params.goal_tolerance_m
        return replace(self.params, goal_tolerance_m=max(0.5 * tol, tol - self._goal_sigmas
                                                         * sigma))

    def _unacknowledged(self) -> bool:
        """With ``comms.acknowledge``: some follower's latest share does not hold T_l's
        newest sample (or it has not shared yet), so T_l goes out again this step. A
        burst of losses can outlast the repeats after a change (36 messages in a row to
        F1 in paper-sim harsh seed 0, the stop sample and the next keep-alive among
        them): then the sample goes through with the first message after the burst
        rather than at the keep-alive after that."""
        if not self._acknowledge or not self.trajectory.size:
            return False
        newest = float(self.trajectory.data[0, -1])
        return any(self._shared.get(k + 1) is None
                   or self._shared[k + 1].heard_t_s < newest - 1e-9
                   for k in range(len(self._slots)))

    def integrate(self, dt_s: float) -> None:
        """Dead-reckon the commanded velocities over ``dt_s`` (exact unicycle step): the
        ideal plant's odometry, which is the command."""
        cmd = self.last_command
        if cmd is not None:
            self.odom = np.array(unicycle_integrate(*self.odom, cmd.v_mps, cmd.omega_radps,
                                                    dt_s))

    def integrate_odometry(self, v_mps: float, omega_radps: float, dt_s: float) -> None:
        """Dead-reckon what the wheel odometry measured over ``dt_s`` (exact unicycle
        step; a drive plant, ``[plant] model = "diff_drive"``), and grow the pose's
        variance (:class:`~vision_transport.onboard.localisation.PoseFusion`)."""
        self.odom = np.array(unicycle_integrate(*self.odom, v_mps, omega_radps, dt_s))
        self.fusion.predict(v_mps * dt_s, omega_radps * dt_s)

    def absolute_fix(self, fix: np.ndarray) -> None:
        """Fuse an absolute pose fix (x, y, theta) in G (``plant.leader_fix =
        "absolute"``) into the dead-reckoned pose."""
        self.odom = self.fusion.correct(self.odom, fix)
