"""Typed records passed from one stage of the pipeline to the next.

render -> :class:`Frame` -> detect -> :class:`TagDetection` -> PnP -> :class:`RelativePose`
-> estimator -> controller; lidar -> :class:`LaserScan` -> scan filter -> obstacle points.
A lost tag is ``None`` where a :class:`TagDetection` or :class:`RelativePose` would be.

One closed-loop step of :class:`~vision_transport.sim.simulation.Simulation` yields a
:class:`StepRecord`, which keeps apart what the robots sensed and did
(:class:`SensorRecords`, :class:`LeaderStep`, :class:`FollowerStep`) and what was true
(:class:`TruthRecord`), so a consumer (the run writer, loss causes, video) needs no
access to the simulator's internals.

numpy and :mod:`vision_transport.control` types only: the ground floor that every
layer above ``control`` may import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vision_transport.control.leader import LeaderCommand
from vision_transport.control.preservation import FollowerCommand


@dataclass(frozen=True)
class Frame:
    """One rendered image of a follower's pan camera.

    Attributes:
        t_s: simulation time of the exposure, s.
        follower: follower number, 1-based (``f1`` is 1).
        index: frame counter of this follower, 0-based.
        rgb: image, uint8, shape (H, W, 3), row 0 at the top, RGB order.
        pan_rad: pan angle psi_i at the exposure, rad (0 ahead, positive left).
        render_ms: wall time spent rendering, ms.
        window_px: the rendered window (x0, y0, w, h) in full-frame pixels (``rgb`` is
            ``full[y0:y0 + h, x0:x0 + w]``), or None for the full frame.
        noise_ms: wall time spent adding pixel noise, ms (0 without noise).
        dropped: the frame never arrived (camera drop fault): ``rgb`` is empty, (0, 0, 3).
        frozen: the camera repeated its previous frame (camera freeze fault): ``rgb`` and
            ``window_px`` are that frame's, ``t_s`` and ``index`` this exposure's.
        culled: a full-frame exposure of which the simulator rendered only
            ``window_px``, the part of the image where the leader's tags can appear
            (window mode, ``camera.cull_full_frames``): to the follower it is the full
            frame. ``window_px`` (0, 0, 0, 0) and an empty ``rgb``: no tag could be in
            the image, nothing was rendered.
    """

    t_s: float
    follower: int
    index: int
    rgb: np.ndarray
    pan_rad: float
    render_ms: float
    window_px: tuple[int, int, int, int] | None = None
    noise_ms: float = 0.0
    dropped: bool = False
    frozen: bool = False
    culled: bool = False


@dataclass(frozen=True)
class TagDetection:
    """One AprilTag found in a frame.

    Attributes:
        tag_id: decoded id in the tag family.
        corners_px: corner pixels, float64, shape (4, 2), (u, v) with u right and v down,
            in OpenCV's aruco order (top-left, top-right, bottom-right, bottom-left of the
            tag as printed), which is the order SOLVEPNP_IPPE_SQUARE expects.
        detect_ms: wall time of detection for the whole frame, ms.
    """

    tag_id: int
    corners_px: np.ndarray
    detect_ms: float


@dataclass(frozen=True)
class RelativePose:
    """The leader's pose measured by one follower from one frame.

    Attributes:
        x_m, y_m: leader position in the follower body frame (x forward, y left), m.
        theta_rad: leader heading relative to the follower heading, rad, in (-pi, pi].
        delta_rad: bearing of the leader in the camera frame projected to the ground
            plane, rad, positive = leader left of the optical axis.
        tag_id: id of the tag the pose came from.
        t_s: exposure time, s.
        pnp_ms: wall time of solvePnP and disambiguation, ms.
        reprojection_error_px: RMS reprojection error of the chosen solution, px.
        corners_px: the detected corners the pose came from, full-frame pixels, (4, 2),
            aruco order; None for a pose not measured from an image (ideal sensing).
            For display (video, MCAP); not compared by ``==``.
    """

    x_m: float
    y_m: float
    theta_rad: float
    delta_rad: float
    tag_id: int
    t_s: float
    pnp_ms: float
    reprojection_error_px: float
    corners_px: np.ndarray | None = field(default=None, compare=False, repr=False)

    def as_array(self) -> np.ndarray:
        """Return ``[x_m, y_m, theta_rad]``, shape (3,)."""
        return np.array([self.x_m, self.y_m, self.theta_rad], dtype=float)


@dataclass(frozen=True)
class LaserScan:
    """A planar lidar scan, with ROS ``sensor_msgs/LaserScan`` field names.

    Beam k points at ``angle_min + k * angle_increment`` in the body frame (0 ahead,
    counter-clockwise positive). A beam with no return holds ``inf``.

    Attributes:
        t_s: time of the scan, s.
        angle_min, angle_max, angle_increment: rad.
        range_min, range_max: m.
        ranges: measured ranges, float64, shape (N,), m; ``inf`` where nothing was hit.
    """

    t_s: float
    angle_min: float
    angle_max: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray

    @property
    def angles(self) -> np.ndarray:
        """Beam angles, rad, shape (N,)."""
        return self.angle_min + self.angle_increment * np.arange(self.ranges.shape[0])

    def points(self) -> np.ndarray:
        """Returns in the body frame, float64, shape (M, 2), m (beams with no return dropped)."""
        ok = np.isfinite(self.ranges) & (self.ranges >= self.range_min)
        r = self.ranges[ok]
        a = self.angles[ok]
        return np.column_stack((r * np.cos(a), r * np.sin(a)))


@dataclass(frozen=True)
class SensorRecords:
    """What the robots' sensors gave in one step.

    Attributes:
        scans: one :class:`LaserScan` per robot, the leader first, then f1, f2, ...
        frames: one entry per follower: its camera :class:`Frame` as first rendered (a
            window in window mode), or None when the camera was not due this step (and
            always None with ``sensing.mode = "ideal"``: nothing is rendered).
        lidar_ms: wall time of all the scans, ms.
        ideal_poses: None with ``sensing.mode = "camera"``. With ``"ideal"``: one entry
            per follower, the leader's exact :class:`RelativePose` (from the true poses
            and the follower's pan angle, no rendering, detection or PnP) on a step where
            a camera frame would be due, else None. The followers take it as their
            measurement in place of a detection.
    """

    scans: tuple[LaserScan, ...]
    frames: tuple[Frame | None, ...]
    lidar_ms: float = 0.0
    ideal_poses: tuple[RelativePose | None, ...] | None = None


@dataclass(frozen=True)
class LeaderStep:
    """What the leader's software did in one step.

    Attributes:
        command: Algorithm 1's output (v_l, omega_l, rho_lo, branch).
        broadcast: whether T_l(t) was sent this step.
        step_us: wall time of Algorithm 1, microseconds.
    """

    command: LeaderCommand
    broadcast: bool
    step_us: float


@dataclass(frozen=True)
class FollowerStep:
    """What follower i's software saw and did in one step (no ground truth).

    Attributes:
        number: follower number, 1-based.
        frame: the camera frame the measurement came from (the window, or the full frame
            rendered after a window missed), or None (camera not due).
        measurement: the leader pose from that frame alone, or None (no frame, or the tag
            was not found).
        detect_ms: wall time of the detection(s), ms (nan without a frame).
        command: Algorithm 3's output, or None (no belief or no leader broadcast yet;
            the follower then stands still).
        v_mps, omega_radps: the velocities applied over the coming step, m/s, rad/s.
        pan_rad: pan angle at this step, before the motor turns, rad.
        pan_rate_radps: the camera law's omega_i^c, rad/s.
        delta_rad: the bearing the camera law used (measured, else predicted), or None.
        step_us: wall time of Algorithms 2 and 3, microseconds.
        window_px: the window (x0, y0, w, h) rendered first this step, or None (a full
            frame, or no frame).
        fallback: the window missed and the same exposure was rendered in full.
        render_ms, noise_ms: wall time of rendering and pixel noise of this exposure, all
            renders together, ms (0 without a frame).
        rendered_px: the pixels those renders drew.
        display_frame: the full image of this exposure where the simulation was asked to
            keep one (``Simulation(full_frames_every=N)``), else None.
        searching: the camera searched for the lost tag instead of tracking.
        belief_sigma_m: 1-sigma position uncertainty of the belief of the leader, m.
        trusted: the belief was trusted (else the command was slowed or held).
        belief_xy_m: the belief's mean of the leader's position in this follower's body
            frame after this step's update, (x, y), m; None without a belief.
        belief_cov_m2: the position block of the belief's covariance
            (``LeaderEstimator.covariance``), (P_xx, P_xy, P_yy), m^2; None without a
            belief.
        lost_for_s: time since the estimator's last fused measurement, s (inf before the
            first one).
        leader_sigma_m: the leader's own position 1-sigma as its newest broadcast heard
            says, m (0 with the ideal plant).
    """

    number: int
    frame: Frame | None
    measurement: RelativePose | None
    detect_ms: float
    command: FollowerCommand | None
    v_mps: float
    omega_radps: float
    pan_rad: float
    pan_rate_radps: float
    delta_rad: float | None
    step_us: float
    window_px: tuple[int, int, int, int] | None = None
    fallback: bool = False
    render_ms: float = 0.0
    noise_ms: float = 0.0
    display_frame: Frame | None = None
    searching: bool = False
    belief_sigma_m: float = 0.0
    trusted: bool = True
    rendered_px: int = 0
    belief_xy_m: tuple[float, float] | None = None
    belief_cov_m2: tuple[float, float, float] | None = None
    lost_for_s: float = math.inf
    leader_sigma_m: float = 0.0


@dataclass(frozen=True)
class DriveRecord:
    """One robot's drive at a step, with a drive plant (``[plant] model = "diff_drive"``;
    :mod:`vision_transport.sim.drive`).

    Attributes:
        odom_pose: the robot's own pose estimate in G at the step's time, (x, y, theta):
            the leader's (its odometry, fused with the absolute fixes where
            ``plant.leader_fix`` says), a follower's wheel odometry dead-reckoned from its
            true start pose. m, m, rad.
        cut_v_mps, cut_omega_radps: how much of the step's command the wheels' speed
            limit cut, |commanded - achievable| (0 when it fits).
    """

    odom_pose: tuple[float, float, float]
    cut_v_mps: float = 0.0
    cut_omega_radps: float = 0.0


@dataclass(frozen=True)
class TruthRecord:
    """The true state at the step's time (read-only arrays).

    Attributes:
        poses: (n_robots, 3) true (x, y, theta) in G, row 0 the leader, m and rad.
        relative: (n_followers, 3) the leader's true pose in each follower's body frame.
        people: (n_people, 4) each person's (x, y, walking heading, speed) in G
            (``[[people]]``; (0, 4) without), m, rad and m/s (speed 0 while it stands).
    """

    poses: np.ndarray
    relative: np.ndarray
    people: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))


@dataclass(frozen=True)
class CollisionEvent:
    """The onset of a contact: a robot's body within ``world.collision_margin_m`` of an
    obstacle or of another robot's body at a step where it was not the step before (a
    pair in contact over consecutive steps is one event).

    Attributes:
        t_s: time of the step the contact began, s.
        robot: ``"leader"``, ``"f1"``, ...; of a robot pair, the lower index.
        other: ``"obstacle:<k>"`` (k indexes the scenario's obstacles), a robot name, or
            ``"person<k>"`` (1-based, the scenario's ``[[people]]``).
        distance_m: closest distance of the two bodies at the onset, m (<= the margin;
            negative: they overlap by that much).
        by_person: a person walked into the robot (the robot was not closing on the
            person at the onset); not the robot's collision, counted apart.
    """

    t_s: float
    robot: str
    other: str
    distance_m: float
    by_person: bool = False


@dataclass(frozen=True)
class FaultEvent:
    """Something a fault did at one step (``[faults]``; :mod:`vision_transport.sim.faults`).

    Attributes:
        t_s: time of the step, s.
        fault: ``lidar_dropout``, ``lidar_spurious``, ``lidar_outage``, ``camera_drop``,
            ``camera_freeze``, ``occlusion``, ``message_loss``, ``motor_stop`` or
            ``odometry_drift``.
        target: the robot it acted on (``"leader"``, ``"f1"``, ...), or for a message the
            link ``"<sender>-><receiver>"``.
        event: ``"start"`` / ``"end"`` of an interval fault, ``"event"`` otherwise.
        count: beams of a scan, frames or messages affected (1 for a start or an end).
    """

    t_s: float
    fault: str
    target: str
    event: str
    count: int = 1


@dataclass(frozen=True)
class StepRecord:
    """One closed-loop step of the simulation.

    Attributes:
        index: step number, 0-based. t_s: its time, s.
        sensors: what the sensors gave. leader, followers: what the software did.
        truth: what was true (never seen by the software).
        goal_reached: the leader is (or was, at an earlier step) within the goal tolerance.
        done: this is the last step of the run (settled at the goal, or the duration).
        collisions: the contacts that began at this step, on the true poses of ``t_s``.
        stopped: the robots halted by a collision (``world.collision = "stop"``), this
            step's onsets included: their commands (``leader``, ``followers``) are what
            their software asked for, but they are not applied from this step on.
        faults: what ``[faults]`` did at this step (empty with no faults).
        tag_views: truth, per follower: how its camera saw each of the leader's tags on a
            frame without a detection
            (:class:`~vision_transport.perception.visibility.TagView`, occlusion tested),
            () where it detected or had no frame (or the frame was dropped or frozen);
            empty when not computed. For the tag-loss causes.
        drive: one :class:`DriveRecord` per robot (leader first) with a drive plant;
            empty with the ideal plant.
    """

    index: int
    t_s: float
    sensors: SensorRecords
    leader: LeaderStep
    followers: tuple[FollowerStep, ...]
    truth: TruthRecord
    goal_reached: bool
    done: bool
    collisions: tuple[CollisionEvent, ...] = ()
    stopped: tuple[str, ...] = ()
    faults: tuple[FaultEvent, ...] = ()
    tag_views: tuple = ()
    drive: tuple[DriveRecord, ...] = ()
