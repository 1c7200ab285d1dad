"""What the robots send each other (DESIGN.md, "Things the paper leaves open").

* the leader's trajectory broadcast T_l(t) (Algorithm 2): the last k samples
  g_l = (t, x, y, theta, v, omega) in the leader's odometry frame, sent when the leader's
  velocities change (plus a keep-alive, so a dropped message heals);
* each follower's position estimate in the leader's odometry frame, which the others
  turn into ^i p_j with their own leader measurement.
"""

from __future__ import annotations

from dataclasses import dataclass

from vision_transport.control.follower import LeaderTrajectory


@dataclass(frozen=True)
class TrajectoryMessage:
    """The leader's broadcast T_l(t).

    Attributes:
        samples: the immutable buffer of the last k samples g_l = (t, x, y, theta, v,
            omega) in the leader's odometry frame, oldest first
            (:class:`~vision_transport.control.follower.LeaderTrajectory`).
    """

    samples: LeaderTrajectory


@dataclass(frozen=True)
class PoseShare:
    """A follower's own position estimate in the leader's odometry frame.

    Attributes:
        sender: follower number (1-based).
        t_s: time the estimate refers to, s.
        x_m, y_m: position, m.
    """

    sender: int
    t_s: float
    x_m: float
    y_m: float
