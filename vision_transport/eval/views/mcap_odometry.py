"""The odometry topics of a drive-plant run's MCAP export
(:mod:`vision_transport.eval.views.mcap_export`).

``/<robot>/odom``, ``foxglove.PoseInFrame``, frame ``world``: the robot's own pose
estimate of every control step (log.csv's ``odom_x_m``, ``odom_y_m``,
``odom_theta_rad``; z = 0, a yaw quaternion), time-stamped like ``/tf``, so that
Foxglove's 3D panel draws it as an arrow beside the robot's true frame. Only where the log
has the odometry columns (``[plant] model = "diff_drive"``): an ideal-plant export has no
such topic and keeps its bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from vision_transport.eval.views.mcap_encoding import t_ns, yaw_quaternion
from vision_transport.eval.views.odometry import has_odometry, odometry_poses

#: The schema of an odometry topic.
ODOM_SCHEMA = "foxglove.PoseInFrame"


def odometry_topic(robot: str) -> str:
    """The odometry topic of ``robot`` (``leader``, ``f1``, ...)."""
    return f"/{robot}/odom"


def odometry_robots(log: Any) -> list[str]:
    """The robots with an odometry topic: all of them in a drive-plant log, else none."""
    return list(log.robots) if has_odometry(log) else []


def odometry_events(log: Any, fx: Any, stamp: Callable[[int], Any], world: str
                    ) -> Iterator[tuple[int, str, bytes]]:
    """(log time ns, topic, serialised PoseInFrame) of every robot's odometry pose at
    every step (robots in log order within a step; a robot's step without a finite pose
    has no message).

    Args:
        log: the run's :class:`~vision_transport.eval.rundir.read.RunLog`.
        fx: :func:`~vision_transport.eval.views.mcap_export.require_mcap`'s namespace.
        stamp: ns -> a protobuf Timestamp.
        world: the frame the poses are in (G).
    """
    if not has_odometry(log):
        return
    odom = odometry_poses(log)
    for s, t_s in enumerate(log.t_s):
        t = t_ns(t_s)
        for r, robot in enumerate(log.robots):
            x, y, th = (float(v) for v in odom[s, r])
            if not np.all(np.isfinite((x, y, th))):
                continue
            q = yaw_quaternion(th)
            pose = fx.Pose(position=fx.Vector3(x=x, y=y, z=0.0),
                           orientation=fx.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
            msg = fx.PoseInFrame(timestamp=stamp(t), frame_id=world, pose=pose)
            yield t, odometry_topic(robot), msg.SerializeToString()


__all__ = ["ODOM_SCHEMA", "odometry_events", "odometry_robots", "odometry_topic"]
