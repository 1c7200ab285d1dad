"""The true state of a simulation and what is computed from it, outside the control loop
itself: :class:`GroundTruth` (unreadable while the robots' software runs) and the step's
:func:`truth_record`, the start poses and ``[variation]``'s drawn initial conditions, the
exact measurement of ideal sensing (:func:`ideal_relative_pose`) and where the payload
hangs (:func:`payload_pose`). numpy only; :class:`~vision_transport.sim.simulation.Simulation`
composes them."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from vision_transport.config import Scenario
from vision_transport.config.control_params import formation_geometry
from vision_transport.control.geometry import relative, wrap_angle
from vision_transport.errors import TruthSealedError
from vision_transport.perception.camera_model import pan_camera_in_body
from vision_transport.perception.pose import TagMount, camera_bearing
from vision_transport.records import RelativePose, TruthRecord


def read_only(a: np.ndarray) -> np.ndarray:
    """A read-only copy of ``a``."""
    out = np.array(a, dtype=float)
    out.flags.writeable = False
    return out


def truth_record(poses: np.ndarray, people: np.ndarray | None = None) -> TruthRecord:
    """The step's truth: ``poses`` (n_robots, 3), row 0 the leader, the leader's true
    pose in each follower's body frame, (n_followers, 3), and the people's (x, y,
    heading, speed), (n_people, 4) (None: no people)."""
    rel = [relative(poses[k], poses[0]) for k in range(1, len(poses))]
    if people is None:
        return TruthRecord(poses, read_only(np.reshape(rel, (-1, 3))))
    return TruthRecord(poses, read_only(np.reshape(rel, (-1, 3))),
                       read_only(np.asarray(people, dtype=float)))


class GroundTruth:
    """The simulator's true state; unreadable while sealed.

    Attributes:
        poses: (n_robots, 3) true (x, y, theta) in G, row 0 the leader; reading gives a
            read-only copy, so nothing handed out can change (or outlive the seal as) the
            state itself.
    """

    def __init__(self, poses: np.ndarray) -> None:
        self._poses = np.array(poses, dtype=float)
        self._sealed = False

    @property
    def poses(self) -> np.ndarray:
        if self._sealed:
            raise TruthSealedError("ground truth read during the control phase")
        return read_only(self._poses)

    @poses.setter
    def poses(self, value: np.ndarray) -> None:
        if self._sealed:
            raise TruthSealedError("ground truth written during the control phase")
        self._poses = np.array(value, dtype=float)

    @contextlib.contextmanager
    def sealed(self) -> Iterator[None]:
        """Make the truth unreadable inside the ``with`` block."""
        self._sealed = True
        try:
            yield
        finally:
            self._sealed = False


@dataclass(frozen=True)
class InitialConditions:
    """The initial conditions ``[variation]`` drew for one run (all zero when it is off).

    Attributes:
        leader_heading_rad: the leader's initial heading in G, rad.
        follower_errors: (n_f, 3) each follower's extra (dx_m, dy_m, dtheta_rad) in the
            leader's start frame, on top of its configured ``dx0_m, dy0_m, dtheta0_rad``.
        pan_errors_rad: (n_f,) each follower's initial pan error, rad.
    """

    leader_heading_rad: float
    follower_errors: np.ndarray
    pan_errors_rad: np.ndarray

    def as_dict(self) -> dict:
        """Plain data for summary.json (``followers`` keyed "1", "2", ...)."""
        return {"leader_heading_rad": self.leader_heading_rad, "followers": {
            str(k + 1): {"dx_m": float(e[0]), "dy_m": float(e[1]), "dtheta_rad": float(e[2]),
                         "pan_error_rad": float(p)}
            for k, (e, p) in enumerate(zip(self.follower_errors, self.pan_errors_rad,
                                           strict=True))}}


def draw_initial_conditions(sc: Scenario, rng: np.random.Generator | None
                            ) -> InitialConditions:
    """Draw ``[variation]``'s initial conditions from ``rng`` (zeros, and no draw, when
    ``variation.enabled`` is false or ``rng`` is None).

    Per follower, in this order: the position error (uniform in the disc of radius
    ``position_m``, or the box of half side ``position_m``), the heading error and the
    pan error (uniform in [-r, r]); then the leader's heading (uniform in [-r, r]).
    """
    var, n_f = sc.variation, len(sc.followers)
    if not var.enabled or rng is None:
        return InitialConditions(0.0, np.zeros((n_f, 3)), np.zeros(n_f))
    errors, pans = np.zeros((n_f, 3)), np.zeros(n_f)
    for k in range(n_f):
        if var.position_shape == "disc":
            r = var.position_m * math.sqrt(rng.uniform())
            a = rng.uniform(-math.pi, math.pi)
            errors[k, :2] = r * math.cos(a), r * math.sin(a)
        else:
            errors[k, :2] = rng.uniform(-var.position_m, var.position_m, size=2)
        errors[k, 2] = rng.uniform(-var.heading_rad, var.heading_rad)
        pans[k] = rng.uniform(-var.pan_rad, var.pan_rad)
    heading = float(rng.uniform(-var.leader_heading_rad, var.leader_heading_rad))
    return InitialConditions(heading, errors, pans)


def initial_poses(sc: Scenario, ic: InitialConditions | None = None) -> np.ndarray:
    """True start poses (n_robots, 3): the leader at the origin of G heading +x, follower
    k at (-s_k, q_k) plus its configured initial error.

    With drawn initial conditions ``ic`` the leader heads ``ic.leader_heading_rad``
    instead and the whole formation (slots and errors, in the leader's start frame, plus
    ``ic.follower_errors``) is rotated with it about the origin of G.
    """
    rows = [[0.0, 0.0, 0.0]]
    for f in sc.followers:
        rows.append([-f.s_m + f.dx0_m, f.q_m + f.dy0_m, f.dtheta0_rad])
    poses = np.array(rows)
    if ic is None or not sc.variation.enabled:
        return poses
    poses[1:] += ic.follower_errors
    c, s = math.cos(ic.leader_heading_rad), math.sin(ic.leader_heading_rad)
    x, y = poses[:, 0].copy(), poses[:, 1].copy()
    poses[:, 0], poses[:, 1] = c * x - s * y, s * x + c * y
    poses[:, 2] = [wrap_angle(th + ic.leader_heading_rad) for th in poses[:, 2]]
    return poses


def ideal_relative_pose(follower_pose: np.ndarray, leader_pose: np.ndarray, pan_rad: float,
                        mount_x_m: float, mount_z_m: float, mount: TagMount, tag_id: int,
                        t_s: float) -> RelativePose:
    """The measurement a perfect camera and PnP would give (``sensing.mode = "ideal"``).

    The fields mean what they mean on the PnP path
    (:func:`~vision_transport.perception.pose.estimate_leader_pose`), computed exactly:
    ``x_m, y_m, theta_rad`` the leader's pose in the follower body frame, ``delta_rad``
    the bearing of the tag centre (``mount``, the leader's back tag) in the camera frame
    at pan ``pan_rad``, projected to the ground plane, left positive; ``pnp_ms`` and
    ``reprojection_error_px`` are 0 (no PnP ran).

    Args:
        follower_pose, leader_pose: true (x_m, y_m, theta_rad) in G, shape (3,) each.
        pan_rad: the follower's pan angle, rad.
        mount_x_m, mount_z_m: camera pan axis x and optical centre height, m.
        mount: the tag's placement on the leader. tag_id: its id.
        t_s: time of the (virtual) exposure, s.
    """
    x, y, th = (float(v) for v in relative(follower_pose, leader_pose))
    c, s = math.cos(th), math.sin(th)
    t_lt = np.asarray(mount.t_lt, dtype=float)
    t_bt = np.array([c * t_lt[0] - s * t_lt[1] + x, s * t_lt[0] + c * t_lt[1] + y, t_lt[2]])
    R_bc, t_bc = pan_camera_in_body(pan_rad, mount_x_m, mount_z_m)
    return RelativePose(x_m=x, y_m=y, theta_rad=wrap_angle(th),
                        delta_rad=camera_bearing(R_bc.T @ (t_bt - t_bc)), tag_id=int(tag_id),
                        t_s=float(t_s), pnp_ms=0.0, reprojection_error_px=0.0)


def payload_pose(sc: Scenario, poses: np.ndarray) -> tuple[float, float, float, float]:
    """Where to draw the payload: over the robots' centroid at the height h_p of Section II-B,
    (x_m, y_m, z_m, yaw_rad)."""
    geom = formation_geometry(sc)
    cx, cy = poses[:, :2].mean(axis=0)
    z = geom.h_p_m + 0.5 * sc.formation.payload_height_m
    return float(cx), float(cy), float(max(z, 0.05)), float(poses[0, 2])
