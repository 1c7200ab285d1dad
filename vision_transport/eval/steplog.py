"""Step records in, log rows out: what a run directory's ``log.csv``, ``camera.csv`` and
``belief.csv`` hold for each :class:`~vision_transport.records.StepRecord`.

The ground-truth tracking errors (``true_xe_m``, ``true_ye_m``, ``true_thetae_rad``)
are computed here, from the truth records and the leader's commands: the leader's true
path is sampled whenever its commanded velocities change, exactly as its own T_l(t) is,
and Algorithm 2's desired pose is taken on that path with the true relative pose.
"""

from __future__ import annotations

from typing import Any, Protocol

from vision_transport.config import Scenario
from vision_transport.control.follower import (
    FollowerReference,
    LeaderTrajectory,
    append_sample,
    empty_trajectory,
    follower_reference,
    velocities_changed,
)
from vision_transport.control.leader import PROCESS_LEADER
from vision_transport.eval.metrics.loss_causes import loss_cause
from vision_transport.eval.rundir.schema import PERSON_ROBOT_PREFIX, robot_name
from vision_transport.records import FollowerStep, StepRecord

#: Capacity of the leader's true-path buffer (samples); a run appends one per change of
#: the leader's velocities.
TRUE_PATH_CAPACITY = 100_000


class RowSink(Protocol):
    """Where rows go (:class:`~vision_transport.eval.rundir.writer.RunWriter` is one)."""

    def log_row(self, **values: Any) -> None: ...

    def camera_row(self, **values: Any) -> None: ...

    def save_frame(self, follower: int, frame: int, rgb: Any) -> Any: ...

    def collision_row(self, **values: Any) -> None: ...

    def fault_row(self, **values: Any) -> None: ...

    def belief_row(self, **values: Any) -> None: ...


class TrueTracking:
    """Algorithm 2's tracking errors on ground truth, step by step.

    Args:
        sc: the scenario (the followers' (s, q)).
    """

    def __init__(self, sc: Scenario) -> None:
        self._sq = [(f.s_m, f.q_m) for f in sc.followers]
        self._path: LeaderTrajectory = empty_trajectory(TRUE_PATH_CAPACITY)

    def update(self, record: StepRecord) -> list[FollowerReference]:
        """The true desired pose of every follower at ``record.t_s`` (one per follower)."""
        cmd = record.leader.command
        t, poses = record.t_s, record.truth.poses
        if velocities_changed(self._path, cmd.v_mps, cmd.omega_radps):
            self._path = append_sample(self._path, t, poses[0], cmd.v_mps, cmd.omega_radps)
        return [follower_reference(self._path, t, s, q, record.truth.relative[k])
                for k, (s, q) in enumerate(self._sq)]


class StepLogger:
    """Writes the rows of every step to a :class:`RowSink` and keeps the controller's
    wall times for the summary.

    Args:
        sc: the scenario.
        sink: where the rows go.
        frames_every: save every N-th frame of every follower (0: none; ideal sensing
            renders no frames, so none are saved).
    """

    def __init__(self, sc: Scenario, sink: RowSink, frames_every: int = 0) -> None:
        self._sink = sink
        self._pan_max = sc.camera.pan_max_rad
        self._frames_every = int(frames_every)
        self._true = TrueTracking(sc)
        # Frame counters of ideal sensing, which renders no Frame to carry an index.
        self._ideal_frames = [0] * len(sc.followers)
        self.leader_step_us: list[float] = []
        self.follower_step_us: list[float] = []

    def write(self, record: StepRecord) -> None:
        """Log one step: a row per robot, a camera row per frame (in ideal sensing, per
        follower on a step a frame would be due: :func:`ideal_camera_row`), frames as
        asked, a collision row per collision event."""
        self.leader_step_us.append(record.leader.step_us)
        lcmd, poses, t = record.leader.command, record.truth.poses, record.t_s
        self._sink.log_row(t_s=t, robot=robot_name(0), x_m=poses[0, 0], y_m=poses[0, 1],
                           theta_rad=poses[0, 2], v_mps=lcmd.v_mps,
                           omega_radps=lcmd.omega_radps, process=PROCESS_LEADER,
                           rho_o_m=lcmd.rho_lo_m, leader_wait=lcmd.wait,
                           **drive_columns(record, 0))
        refs = self._true.update(record)
        ideal = record.sensors.ideal_poses
        for k, fs in enumerate(record.followers):
            if fs.command is not None:
                self.follower_step_us.append(fs.step_us)
            self._sink.log_row(**follower_row(t, poses[k + 1], fs, refs[k]),
                               **drive_columns(record, k + 1))
            self._sink.belief_row(**belief_row(t, fs, record.truth.relative[k]))
            if fs.frame is not None:
                views = record.tag_views[k] if record.tag_views else ()
                cause = (None if fs.measurement is not None else
                         loss_cause(views, fs.frame.pan_rad, self._pan_max, fs.frame.dropped,
                                    fs.frame.frozen))
                self._sink.camera_row(**camera_row(t, fs, record.truth.relative[k], cause))
                if (self._frames_every and fs.frame.index % self._frames_every == 0
                        and not fs.frame.dropped):
                    shown = fs.display_frame or fs.frame
                    self._sink.save_frame(fs.number, shown.index, shown.rgb)
            elif ideal is not None and ideal[k] is not None:
                self._sink.camera_row(**ideal_camera_row(t, fs, record.truth.relative[k],
                                                         self._ideal_frames[k]))
                self._ideal_frames[k] += 1
        for k, (x, y, heading, speed) in enumerate(record.truth.people):
            self._sink.log_row(t_s=t, robot=f"{PERSON_ROBOT_PREFIX}{k + 1}", x_m=x, y_m=y,
                               theta_rad=heading, v_mps=speed)
        for ev in record.collisions:
            self._sink.collision_row(t_s=ev.t_s, robot=ev.robot, other=ev.other,
                                     distance_m=ev.distance_m, by_person=ev.by_person)
        for fe in record.faults:
            self._sink.fault_row(t_s=fe.t_s, fault=fe.fault, target=fe.target,
                                 event=fe.event, count=fe.count)

    def timing(self) -> dict[str, list[float]]:
        """The controller wall times, microseconds, as :func:`summarize` takes them."""
        return {"leader_step_us": self.leader_step_us,
                "follower_step_us": self.follower_step_us}


def drive_columns(record: StepRecord, robot: int) -> dict[str, Any]:
    """Robot ``robot``'s drive-plant columns of ``log.csv`` (its odometry pose and the cut
    of its command, :data:`~vision_transport.eval.rundir.schema.PLANT_LOG_COLUMNS`);
    empty with the ideal plant, whose log has no such columns."""
    if not record.drive:
        return {}
    d = record.drive[robot]
    return dict(odom_x_m=d.odom_pose[0], odom_y_m=d.odom_pose[1],
                odom_theta_rad=d.odom_pose[2], cut_v_mps=d.cut_v_mps,
                cut_omega_radps=d.cut_omega_radps)


def follower_row(t: float, pose: Any, fs: FollowerStep, true_ref: FollowerReference
                 ) -> dict[str, Any]:
    """One follower's ``log.csv`` row: truth pose, what it did, true tracking errors."""
    row: dict[str, Any] = dict(
        t_s=t, robot=robot_name(fs.number), x_m=pose[0], y_m=pose[1], theta_rad=pose[2],
        v_mps=fs.v_mps, omega_radps=fs.omega_radps, pan_rad=fs.pan_rad,
        true_xe_m=true_ref.x_e, true_ye_m=true_ref.y_e, true_thetae_rad=true_ref.theta_e,
        belief_sigma_m=fs.belief_sigma_m, searching=fs.searching, trusted=fs.trusted)
    c = fs.command
    if c is not None:
        row.update(process=c.process, beta=c.beta, rho_o_m=c.rho_o, rho_l_m=c.rho_l,
                   xe_m=c.x_e, ye_m=c.y_e, thetae_rad=c.theta_e, v_o_mps=c.v_o,
                   omega_o_radps=c.omega_o)
    return row


def belief_row(t: float, fs: FollowerStep, true_rel: Any) -> dict[str, Any]:
    """One follower's ``belief.csv`` row: its belief of the leader's position (mean and
    covariance, from the follower's record) beside the true relative position."""
    xy, cov = fs.belief_xy_m, fs.belief_cov_m2
    row: dict[str, Any] = dict(
        t_s=t, follower=fs.number, true_x_m=true_rel[0], true_y_m=true_rel[1],
        lost_for_s=fs.lost_for_s, trusted=fs.trusted, searching=fs.searching,
        leader_sigma_m=fs.leader_sigma_m)
    if xy is not None:
        row.update(belief_x_m=xy[0], belief_y_m=xy[1])
    if cov is not None:
        row.update(P_xx_m2=cov[0], P_xy_m2=cov[1], P_yy_m2=cov[2])
    return row


def camera_row(t: float, fs: FollowerStep, true_rel: Any, loss_cause: str | None = None
               ) -> dict[str, Any]:
    """One frame's ``camera.csv`` row (and its ``timing.csv`` wall times); ``loss_cause``
    (:mod:`vision_transport.eval.metrics.loss_causes`) where nothing was detected."""
    frame, meas = fs.frame, fs.measurement
    assert frame is not None
    return dict(
        t_s=t, follower=fs.number, frame=frame.index, detected=meas is not None,
        tag_id=meas.tag_id if meas is not None else None,
        est_x_m=meas.x_m if meas else None, est_y_m=meas.y_m if meas else None,
        est_theta_rad=meas.theta_rad if meas else None,
        true_x_m=true_rel[0], true_y_m=true_rel[1], true_theta_rad=true_rel[2],
        pan_rad=frame.pan_rad, delta_rad=fs.delta_rad, omega_cam_radps=fs.pan_rate_radps,
        render_ms=fs.render_ms, detect_ms=fs.detect_ms,
        window_px=fs.window_px[2] * fs.window_px[3] if fs.window_px else 0,
        fallback=fs.fallback, pnp_ms=meas.pnp_ms if meas else None, noise_ms=fs.noise_ms,
        loss_cause=loss_cause, rendered_px=fs.rendered_px)


def ideal_camera_row(t: float, fs: FollowerStep, true_rel: Any, index: int
                     ) -> dict[str, Any]:
    """One virtual frame's ``camera.csv`` row under ``sensing.mode = "ideal"``.

    There, a row is written on every step a camera frame would have been due, with the
    columns meaning: ``frame`` the count of such steps (as a camera's frame counter),
    ``detected`` 1 and ``tag_id`` the back tag (the exact pose is always given),
    ``est_*`` the exact relative pose the follower was handed (equal to ``true_*``),
    ``pan_rad`` the pan angle at the step, ``delta_rad`` the exact bearing its camera
    law used, ``render_ms`` 0 (nothing rendered), ``detect_ms`` and ``pnp_ms`` empty
    (nothing detected), ``window_px`` 0, ``fallback`` 0.
    """
    meas = fs.measurement
    assert meas is not None
    return dict(
        t_s=t, follower=fs.number, frame=index, detected=True, tag_id=meas.tag_id,
        est_x_m=meas.x_m, est_y_m=meas.y_m, est_theta_rad=meas.theta_rad,
        true_x_m=true_rel[0], true_y_m=true_rel[1], true_theta_rad=true_rel[2],
        pan_rad=fs.pan_rad, delta_rad=fs.delta_rad, omega_cam_radps=fs.pan_rate_radps,
        render_ms=0.0, detect_ms=None, window_px=0, fallback=False, pnp_ms=None,
        noise_ms=0.0, rendered_px=0)
