"""Follower trajectory generation: Algorithm 2, the buffer T_l(t) and eq. (8).

The leader broadcasts samples g_l = (p_l, theta_l, v_l, omega_l) in its odometry frame
(= G) only when its velocities change; between samples its velocities are constant, so
the follower reconstructs every intermediate pose exactly by integrating the unicycle
kinematics, eq. (1).

:class:`LeaderTrajectory` is an immutable buffer of the last k samples; it also stores the
cumulative arc length at every sample so that finding O_L^i, the point ``s`` behind the
leader's current position along its path, is one binary search plus one arc integration.
Because the reconstruction is exact, t_a = argmin_t dist(O_L^i, p_l(t)) of the paper is
the time at which the leader passed O_L^i, and the path tangent there is the leader's
heading theta_l(t_a).

Start-up and short buffers: where the path is shorter than ``s`` (the leader has not yet
travelled s, or old samples were dropped), the path is extrapolated straight back along
the heading of the oldest sample, with that sample's speed and no rotation (the followers
start in formation, so this is where they stand).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision_transport.control.geometry import compose, relative, unicycle_integrate, wrap_angle

# Rows of LeaderTrajectory.data.
_T, _X, _Y, _TH, _V, _W, _S = range(7)


@dataclass(frozen=True)
class LeaderTrajectory:
    """Buffer T_l(t) of at most ``capacity`` leader samples, oldest first.

    Attributes:
        data: read-only array (7, n): rows t (s), x (m), y (m), theta (rad), v (m/s),
            omega (rad/s), cumulative arc length S (m) since the first sample ever.
        capacity: buffer length k (>= 2).
        keep_arc_m: arc length the buffer keeps covering when it is full (0: none; see
            :func:`append_sample`), m.
    """

    data: np.ndarray
    capacity: int
    keep_arc_m: float = 0.0

    @property
    def size(self) -> int:
        """Number of samples held."""
        return int(self.data.shape[1])


def empty_trajectory(capacity: int, keep_arc_m: float = 0.0) -> LeaderTrajectory:
    """An empty buffer of length ``capacity`` (>= 3 with ``keep_arc_m`` > 0) that keeps
    covering ``keep_arc_m`` of path, m (:func:`append_sample`)."""
    if capacity < (3 if keep_arc_m > 0.0 else 2):
        raise ValueError("buffer length must be >= 2 (>= 3 with an arc to keep)")
    data = np.zeros((7, 0))
    data.flags.writeable = False
    return LeaderTrajectory(data, int(capacity), float(keep_arc_m))


def append_sample(traj: LeaderTrajectory, t: float, pose, v: float,
                  omega: float) -> LeaderTrajectory:
    """A new buffer with sample g_l(t) = (pose (3,) in G, v m/s, omega rad/s) appended.

    Paper: Section III-B

    The oldest sample is dropped when the buffer is full, unless the samples after it
    would cover less than ``traj.keep_arc_m`` of arc (Section III-B leaves k open: "as
    small as possible"). Then the interior sample whose neighbours are the least arc
    apart goes instead: its segment is integrated from the sample before with that
    sample's velocities, exact again from the next sample's pose. The leader sends a
    sample whenever v or omega changes, which with the boundary layers is every step
    while it slows near obstacles: 400 samples were 20 s, 0.6 m of a leader crawling at
    0.03 m/s through a generated gate, and the followers' points s = 1.4 m behind fell
    before the buffer and were extrapolated straight back (F1's reference 0.4 m off for
    17 s, the run timed out). Samples must come in increasing time. The arc length grows
    by |v_prev| (t - t_prev) (exact for constant velocities).
    """
    n = traj.size
    if n:
        last = traj.data[:, -1]
        if t <= last[_T]:
            raise ValueError(f"sample time {t} is not after the last one {last[_T]}")
        s = float(last[_S]) + abs(float(last[_V])) * (t - float(last[_T]))
    else:
        s = 0.0
    col = np.array([[t], [pose[0]], [pose[1]], [pose[2]], [v], [omega], [s]], dtype=float)
    data = np.concatenate((traj.data, col), axis=1)
    if data.shape[1] > traj.capacity:
        arc = data[_S]
        if traj.keep_arc_m > 0.0 and arc[-1] - arc[1] < traj.keep_arc_m:
            drop = 1 + int(np.argmin(arc[2:] - arc[:-2]))
            data = np.delete(data, drop, axis=1)
        else:
            data = data[:, data.shape[1] - traj.capacity:]
    data.flags.writeable = False
    return LeaderTrajectory(data, traj.capacity, traj.keep_arc_m)


def velocities_changed(traj: LeaderTrajectory, v: float, omega: float,
                       tol: float = 1e-9) -> bool:
    """Whether the leader must send a sample: empty buffer or (v, omega) differ by > tol
    (the leader transmits only when its velocities change).

    Paper: Section III-B
    """
    if traj.size == 0:
        return True
    last = traj.data[:, -1]
    return abs(float(last[_V]) - v) > tol or abs(float(last[_W]) - omega) > tol


def leader_pose_at(traj: LeaderTrajectory, t: float) -> np.ndarray:
    """Leader pose (3,) in G at time t >= the last sample, by exact integration."""
    last = traj.data[:, -1]
    x, y, th = unicycle_integrate(float(last[_X]), float(last[_Y]), float(last[_TH]),
                                  float(last[_V]), float(last[_W]), t - float(last[_T]))
    return np.array([x, y, th])


@dataclass(frozen=True)
class PathPoint:
    """The point O_L^i on the leader's path, ``s`` behind its current position.

    Attributes:
        pose: (x, y, heading) of O_L^i in G, (3,); heading is the path tangent, rad.
        t_a: time the leader passed there, s.
        v: leader velocity v_l(t_a), m/s. omega: omega_l(t_a), rad/s.
        leader_pose: leader pose at the query time, (3,) in G.
        extrapolated: the point lies before the buffered path (straight extrapolation).
    """

    pose: np.ndarray
    t_a: float
    v: float
    omega: float
    leader_pose: np.ndarray
    extrapolated: bool


def point_behind(traj: LeaderTrajectory, t: float, s: float) -> PathPoint:
    """O_L^i: the point ``s`` metres behind the leader along its path at time t, and t_a,
    the time the leader passed it (Algorithm 2, line 4).

    Paper: Section III-B
    """
    if traj.size == 0:
        raise ValueError("the leader trajectory buffer is empty")
    d = traj.data
    last = d[:, -1]
    tl = float(last[_T])
    leader = leader_pose_at(traj, t)
    s_now = float(last[_S]) + abs(float(last[_V])) * (t - tl)
    target = s_now - s
    s0 = float(d[_S, 0])
    if target < s0:
        # Before the buffered path: straight back along the oldest heading.
        back = s0 - target
        th0 = float(d[_TH, 0])
        v0 = float(d[_V, 0])
        if abs(v0) <= 1e-12:
            # The leader stood at its oldest sample (it waits for its followers at the
            # start): the straight path behind it is passed at the speed it has now, not
            # at 0, which gave v_r = 0 and left the followers 0.35 m behind for 20 s.
            v0 = float(last[_V])
        pose = np.array([float(d[_X, 0]) - back * math.cos(th0),
                         float(d[_Y, 0]) - back * math.sin(th0), th0])
        dt_back = back / abs(v0) if abs(v0) > 1e-12 else 0.0
        # The extrapolated path is straight: no rotation there, whatever the leader did
        # at its first sample (typically turning towards the goal at t = 0).
        return PathPoint(pose, float(d[_T, 0]) - dt_back, v0, 0.0, leader, True)
    # Last sample whose arc length is <= target: the segment the point lies on. With
    # side="right", zero-length segments (v = 0) resolve to the latest sample.
    k = int(np.searchsorted(d[_S], target, side="right")) - 1
    col = d[:, k]
    vk, wk = float(col[_V]), float(col[_W])
    tau = (target - float(col[_S])) / abs(vk) if abs(vk) > 1e-12 else 0.0
    x, y, th = unicycle_integrate(float(col[_X]), float(col[_Y]), float(col[_TH]), vk, wk, tau)
    return PathPoint(np.array([x, y, th]), float(col[_T]) + tau, vk, wk, leader, False)


@dataclass(frozen=True)
class FollowerReference:
    """Output of Algorithm 2 for follower i.

    Attributes:
        x_e, y_e: position of ^iO_i^d in the follower body frame (tracking errors), m.
        theta_e: heading of ^iO_i^d in the follower body frame, wrapped, rad.
        v_r, omega_r: reference velocities of eq. (8), m/s and rad/s.
        t_a: time the leader passed O_L^i, s.
        desired_world: O_i^d in G (leader odometry frame), (3,).
        extrapolated: O_L^i lay before the buffered path.
    """

    x_e: float
    y_e: float
    theta_e: float
    v_r: float
    omega_r: float
    t_a: float
    desired_world: np.ndarray
    extrapolated: bool


def desired_pose_world(point: PathPoint, q: float) -> np.ndarray:
    """O_i^d in G: ``q`` to the left of O_L^i, heading along the path tangent; (3,)."""
    x, y, th = point.pose
    return np.array([x - q * math.sin(th), y + q * math.cos(th), th])


def reference_velocities(v_l: float, omega_l: float, q: float) -> tuple[float, float]:
    """Eq. (8): v_r = v_l(t_a) - omega_l(t_a) q, omega_r = omega_l(t_a).

    Paper: eq. (8)
    """
    return v_l - omega_l * q, omega_l


def arc_rate_scale(v_now: float, v_at: float, eps: float = 1e-9) -> float:
    """|v_l(t)| / |v_l(t_a)|: how fast O_L^i moves along the path relative to eq. (8).

    O_L^i sits a fixed arc length s behind the leader, so it advances along the path at
    the leader's *current* speed |v_l(t)|, while its curvature is the path's at t_a,
    omega_l(t_a)/v_l(t_a). The velocity of O_i^d is therefore eq. (8) scaled by this
    ratio; at constant leader speed the ratio is 1 and eq. (8) holds as printed. Where
    the leader did not move at t_a (a turn on the spot), O_L^i does not move either: 0.
    """
    return abs(v_now) / abs(v_at) if abs(v_at) > eps else 0.0


def follower_reference(traj: LeaderTrajectory, t: float, s: float, q: float,
                       leader_rel, scale_by_arc_rate: bool = True) -> FollowerReference:
    """Algorithm 2 lines 3-6 for a follower with desired displacement (s, q); the
    reference velocities come from eq. (8) (:func:`reference_velocities`).

    Paper: Algorithm 2

    Args:
        traj: the leader trajectory buffer received so far.
        t: current time, s (>= the last sample's time).
        s: arc length behind the leader, m. q: lateral offset, left positive, m.
        leader_rel: ^i m_l = (x, y, theta), the leader pose measured (or estimated) in
            the follower body frame, (3,).
        scale_by_arc_rate: scale eq. (8) by :func:`arc_rate_scale` (the exact velocity of
            O_i^d when the leader's speed changes, e.g. slowing near obstacles or
            stopping at the goal, where eq. (8) as printed keeps the followers driving at
            the speed the leader had at t_a, into the leader). False: eq. (8) as printed.

    Returns:
        :class:`FollowerReference`; the desired pose in the follower frame is
        ``^i m_l ∘ (leader_pose^-1 ∘ O_i^d)``.
    """
    pt = point_behind(traj, t, s)
    des_G = desired_pose_world(pt, q)
    des_i = compose(leader_rel, relative(pt.leader_pose, des_G))
    v_r, w_r = reference_velocities(pt.v, pt.omega, q)
    if scale_by_arc_rate:
        k = arc_rate_scale(float(traj.data[_V, -1]), pt.v)
        v_r, w_r = k * v_r, k * w_r
    return FollowerReference(float(des_i[0]), float(des_i[1]), wrap_angle(float(des_i[2])),
                             v_r, w_r, pt.t_a, des_G, pt.extrapolated)
