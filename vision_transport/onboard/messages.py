"""What the robots send each other (DESIGN.md, "Things the paper leaves open").

* the leader's trajectory broadcast T_l(t) (Algorithm 2): the last k samples
  g_l = (t, x, y, theta, v, omega) in the leader's odometry frame, sent when the leader's
  velocities change (plus a keep-alive, so a dropped message heals);
* each follower's position estimate in the leader's odometry frame, which the others
  turn into ^i p_j with their own leader measurement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision_transport.control.follower import LeaderTrajectory
from vision_transport.control.geometry import unicycle_integrate

#: How fast the uncertainty of a stale share's position grows, m/s, and its cap, m: the
#: extra radius of the robot filter around it (:func:`share_margin`).
SHARE_MARGIN_RATE_MPS = 0.5
SHARE_MARGIN_MAX_M = 0.3
#: Cap of :func:`belief_margin`, m: wider, the filter would take real obstacles near a
#: teammate for the teammate.
BELIEF_MARGIN_MAX_M = 0.4


@dataclass(frozen=True)
class TrajectoryMessage:
    """The leader's broadcast T_l(t).

    Attributes:
        samples: the immutable buffer of the last k samples g_l = (t, x, y, theta, v,
            omega) in the leader's odometry frame, oldest first
            (:class:`~vision_transport.control.follower.LeaderTrajectory`).
        sent_t_s: when the leader sent it, s (a keep-alive repeats old samples: this
            says the leader was heard from; -inf: not stamped).
        sigma_m, sigma_rad: the leader's 1-sigma uncertainty of its own pose in its
            odometry frame when it sent it (position m, heading rad; its
            :class:`~vision_transport.onboard.localisation.PoseFusion`; 0 with the ideal
            plant, whose dead reckoning is exact).
    """

    samples: LeaderTrajectory
    sent_t_s: float = -math.inf
    sigma_m: float = 0.0
    sigma_rad: float = 0.0


@dataclass(frozen=True)
class PoseShare:
    """A follower's own pose estimate in the leader's odometry frame, and the velocities it
    applies from ``t_s`` on (so a receiver can carry a late share forward).

    Attributes:
        sender: follower number (1-based).
        t_s: time the estimate refers to, s.
        x_m, y_m: position, m.
        theta_rad: heading, rad (nan: not shared; the share is then not extrapolated).
        v_mps, omega_radps: its commanded velocities from ``t_s`` on, m/s and rad/s.
        sigma_m: the 1-sigma uncertainty of the position, m (the sender's belief of the
            leader, through which it knows where it is; 0: not shared).
        heard_t_s: the time of the newest T_l sample the sender holds, s: the leader's
            acknowledgement (``comms.acknowledge``; -inf: none).
    """

    sender: int
    t_s: float
    x_m: float
    y_m: float
    theta_rad: float = math.nan
    v_mps: float = 0.0
    omega_radps: float = 0.0
    sigma_m: float = 0.0
    heard_t_s: float = -math.inf


def share_position(share: PoseShare, t_s: float, dt_s: float) -> np.ndarray:
    """Where ``share``'s sender is at ``t_s``, (2,), m, in the frame of the share.

    A share one control period old (the zero-latency exchange: sent after the sender's
    step, used at the next) is taken as it is; an older one (latency, lost messages) is
    carried forward along its shared heading and velocities for the time beyond that
    period (the exact unicycle step). Without a shared heading it is taken as it is.
    """
    late = float(t_s) - share.t_s - dt_s
    if late <= 1e-9 or not math.isfinite(share.theta_rad):
        return np.array([share.x_m, share.y_m])
    x, y, _ = unicycle_integrate(share.x_m, share.y_m, share.theta_rad, share.v_mps,
                                 share.omega_radps, late)
    return np.array([x, y])


def share_margin(share: PoseShare, t_s: float, dt_s: float) -> float:
    """Extra radius of the robot filter around a share's position for its age beyond one
    control period, m: :data:`SHARE_MARGIN_RATE_MPS` per second, at most
    :data:`SHARE_MARGIN_MAX_M` (0 for a share one period old)."""
    late = float(t_s) - share.t_s - dt_s
    return 0.0 if late <= 1e-9 else min(SHARE_MARGIN_MAX_M, SHARE_MARGIN_RATE_MPS * late)


def belief_margin(neighbours_body: np.ndarray, m_l: np.ndarray, sigma_p_m: float,
                  sigma_theta_rad: float, n_sigma: float) -> np.ndarray:
    """Extra radius of a follower's robot filter around each neighbour for the follower's
    own belief of the leader, (K,), m.

    ``n_sigma (sigma_p + sigma_theta d_k)``, at most :data:`BELIEF_MARGIN_MAX_M`: sigma_p
    is the belief's 1-sigma position radius, sigma_theta its heading 1-sigma
    (``LeaderEstimator.position_sigma_m``, ``heading_sigma_rad``), d_k neighbour k's
    distance from the believed leader.
    Every neighbour's body-frame position comes through the belief m_l (a teammate at q
    in the leader's frame is at ``m_l * q``), so it is off by about the belief's error:
    with the tag lost for 8 s (sigma 0.2 m) a teammate's body stayed in the points as an
    obstacle on the link, and (2c)'s preservation turned the follower out of formation
    (paper-sim harsh seed 19, see the README's fault table).

    Args:
        neighbours_body: believed neighbour positions in the follower's body frame,
            (K, 2), m.
        m_l: the believed leader pose in the body frame, (3,), m and rad.
        sigma_p_m, sigma_theta_rad: the belief's 1-sigma in position (m) and heading (rad).
        n_sigma: how many sigmas (>= 0).
    """
    nb = np.asarray(neighbours_body, dtype=float).reshape(-1, 2)
    d = np.hypot(nb[:, 0] - m_l[0], nb[:, 1] - m_l[1])
    return np.minimum(n_sigma * (sigma_p_m + sigma_theta_rad * d), BELIEF_MARGIN_MAX_M)
