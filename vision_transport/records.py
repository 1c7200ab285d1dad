"""Typed records passed from one stage of the pipeline to the next.

render -> :class:`Frame` -> detect -> :class:`TagDetection` -> PnP -> :class:`RelativePose`
-> estimator -> controller; lidar -> :class:`LaserScan` -> scan filter -> obstacle points.
A lost tag is ``None`` where a :class:`TagDetection` or :class:`RelativePose` would be.

numpy only, so every subpackage (``control`` excepted, which takes plain arrays) may
import it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
    """

    t_s: float
    follower: int
    index: int
    rgb: np.ndarray
    pan_rad: float
    render_ms: float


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
    """

    x_m: float
    y_m: float
    theta_rad: float
    delta_rad: float
    tag_id: int
    t_s: float
    pnp_ms: float
    reprojection_error_px: float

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
