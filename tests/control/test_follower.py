"""Algorithm 2: the leader trajectory buffer, O_i^d and eq. (8)."""

import math

import numpy as np
import pytest

from vision_transport.control.follower import (
    append_sample,
    arc_rate_scale,
    empty_trajectory,
    follower_reference,
    leader_pose_at,
    point_behind,
    velocities_changed,
)
from vision_transport.control.geometry import (
    compose,
    inverse,
    inverse_transform_points,
    relative,
    transform_points,
    unicycle_integrate,
    wrap_angle,
)


def test_wrap_and_se2():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    arr = wrap_angle(np.array([-math.pi, 0.0, 7.0]))
    assert arr == pytest.approx([math.pi, 0.0, 7.0 - 2 * math.pi])
    a, b = np.array([1.0, 2.0, 0.7]), np.array([-0.3, 0.5, -2.0])
    assert compose(a, inverse(a)) == pytest.approx([0, 0, 0], abs=1e-12)
    assert compose(a, relative(a, b)) == pytest.approx(b)
    pts = np.array([[1.0, 0.0], [0.0, 2.0]])
    assert inverse_transform_points(a, transform_points(a, pts)) == pytest.approx(pts)
    assert transform_points(a, [[0.5, -0.2]])[0] == pytest.approx(compose(a, [0.5, -0.2, 0])[:2])


def test_unicycle_exact():
    x, y, th = unicycle_integrate(0, 0, 0, 1.0, 0.5, 2 * math.pi)  # half circle, radius 2
    assert (x, y) == pytest.approx((0.0, 4.0), abs=1e-12)
    assert th == pytest.approx(math.pi)
    x, y, th = unicycle_integrate(0, 0, 0, 1.0, 0.5, math.pi)  # quarter circle
    assert (x, y, th) == pytest.approx((2.0, 2.0, math.pi / 2))
    assert unicycle_integrate(1, 1, 0.3, 2.0, 0.0, 0.5)[:2] == pytest.approx(
        (1 + math.cos(0.3), 1 + math.sin(0.3)))


def test_straight_path_desired_pose():
    traj = append_sample(empty_trajectory(10), 0.0, (0.0, 0.0, 0.0), 0.5, 0.0)
    t = 10.0  # leader at x = 5
    pt = point_behind(traj, t, 2.0)
    assert pt.pose == pytest.approx([3.0, 0.0, 0.0])
    assert pt.t_a == pytest.approx(6.0) and not pt.extrapolated
    # Follower at the exact desired pose (3, 1): the leader is at (2, -1) in its frame.
    ref = follower_reference(traj, t, 2.0, 1.0, (2.0, -1.0, 0.0))
    assert (ref.x_e, ref.y_e, ref.theta_e) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert (ref.v_r, ref.omega_r) == (0.5, 0.0)
    # Follower 0.2 m behind its desired pose.
    ref = follower_reference(traj, t, 2.0, 1.0, (2.2, -1.0, 0.0))
    assert (ref.x_e, ref.y_e) == pytest.approx((0.2, 0.0), abs=1e-12)


def test_circular_path_desired_pose():
    v, w, R = 0.5, 0.25, 2.0  # circle about (0, 2)
    traj = empty_trajectory(50)
    traj = append_sample(traj, 0.0, (0.0, 0.0, 0.0), v, w)
    t, s, q = 8.0, 1.5, -0.5
    pt = point_behind(traj, t, s)
    phi = w * t - s / R  # angle travelled when the leader passed O_L^i
    assert pt.pose[:2] == pytest.approx([R * math.sin(phi), R - R * math.cos(phi)], abs=1e-12)
    assert pt.pose[2] == pytest.approx(phi)
    ref = follower_reference(traj, t, s, q, (0.0, 0.0, 0.0))
    r_d = R - q  # q left of the path is towards the centre
    assert ref.desired_world[:2] == pytest.approx(
        [r_d * math.sin(phi), R - r_d * math.cos(phi)], abs=1e-12)
    # eq. (8): v_r = v - w q is the speed of the offset circle.
    assert ref.v_r == pytest.approx(w * r_d) and ref.omega_r == w


def test_piecewise_samples_and_buffer():
    traj = empty_trajectory(3)
    assert velocities_changed(traj, 0.5, 0.0)
    traj = append_sample(traj, 0.0, (0, 0, 0), 1.0, 0.0)
    assert not velocities_changed(traj, 1.0, 0.0)
    pose1 = leader_pose_at(traj, 2.0)
    traj = append_sample(traj, 2.0, pose1, 1.0, math.pi / 2)  # quarter circle radius 2/pi
    pose2 = leader_pose_at(traj, 3.0)
    assert pose2 == pytest.approx([2 + 2 / math.pi, 2 / math.pi, math.pi / 2])
    traj = append_sample(traj, 3.0, pose2, 1.0, 0.0)
    # 1.5 m behind the pose at t = 3.5: 0.5 m of straight, the whole quarter, 0 m before.
    pt = point_behind(traj, 3.5, 1.5)
    assert pt.pose == pytest.approx([2.0, 0.0, 0.0], abs=1e-12)
    assert pt.t_a == pytest.approx(2.0)
    traj = append_sample(traj, 4.0, leader_pose_at(traj, 4.0), 1.0, 0.0)
    assert traj.size == 3  # the oldest sample was dropped
    # Beyond the buffer (oldest kept sample: t = 2 at (2, 0), heading 0): straight back.
    pt = point_behind(traj, 4.0, 2.5)
    assert pt.extrapolated
    assert pt.pose == pytest.approx([1.5, 0.0, 0.0], abs=1e-12)


def test_start_extrapolates_back():
    traj = append_sample(empty_trajectory(5), 0.0, (0, 0, 0), 0.5, 0.1)
    ref = follower_reference(traj, 0.0, 2.0, 0.0, (2.0, 0.0, 0.0))
    assert (ref.x_e, ref.y_e, ref.theta_e) == pytest.approx((0, 0, 0), abs=1e-12)
    assert ref.v_r == 0.5
    with pytest.raises(ValueError):
        append_sample(traj, 0.0, (0, 0, 0), 0.5, 0.1)


def test_reference_speed_follows_the_leaders_current_speed():
    """Eq. (8) at constant speed; scaled by |v_l(t)|/|v_l(t_a)| when the leader slows."""
    traj = empty_trajectory(50)
    traj = append_sample(traj, 0.0, (0.0, 0.0, 0.0), 0.5, 0.2)
    # constant velocities: both forms are eq. (8) as printed
    ref = follower_reference(traj, 5.0, 1.0, -1.0, np.array([1.0, 1.0, 0.0]))
    assert ref.v_r == pytest.approx(0.5 + 0.2 * 1.0) and ref.omega_r == pytest.approx(0.2)
    # the leader slows to 0.1 m/s at t = 5 s: O_L^i (1 m back) still lies where it drove 0.5
    traj = append_sample(traj, 5.0, (1.0, 1.0, 1.0), 0.1, 0.0)
    printed = follower_reference(traj, 5.5, 1.0, -1.0, np.zeros(3), scale_by_arc_rate=False)
    scaled = follower_reference(traj, 5.5, 1.0, -1.0, np.zeros(3))
    assert printed.v_r == pytest.approx(0.7) and printed.omega_r == pytest.approx(0.2)
    assert scaled.v_r == pytest.approx(0.7 * 0.1 / 0.5)
    assert scaled.omega_r == pytest.approx(0.2 * 0.1 / 0.5)
    # the leader stops: so does the desired pose
    traj = append_sample(traj, 6.0, (1.0, 1.0, 1.0), 0.0, 0.0)
    stopped = follower_reference(traj, 7.0, 1.0, -1.0, np.zeros(3))
    assert stopped.v_r == 0.0 and stopped.omega_r == 0.0
    assert arc_rate_scale(0.3, 0.0) == 0.0


def test_extrapolated_start_is_straight():
    """Before the buffered path the reference does not rotate, even if the leader turns."""
    traj = append_sample(empty_trajectory(10), 0.0, (0.0, 0.0, 0.0), 0.2, 0.3)
    ref = follower_reference(traj, 1.0, 1.4, -0.5, np.array([1.4, 0.5, 0.0]))
    assert ref.extrapolated
    assert ref.omega_r == 0.0 and ref.v_r == pytest.approx(0.2)


def test_a_leader_that_stood_at_its_first_sample_is_followed_at_its_speed_now():
    """The leader waited at the start (first sample v = 0), then drove on at 0.4 m/s: a
    follower 2 m behind, before the buffered path, tracks a point moving at 0.4 m/s on the
    straight line behind the start (not at 0, which held it back)."""
    traj = append_sample(empty_trajectory(5), 0.0, (0, 0, 0), 0.0, 0.0)
    traj = append_sample(traj, 0.5, (0, 0, 0), 0.4, 0.0)
    t = 1.5  # leader at x = 0.4, O_L^i 1.6 m behind the start
    pt = point_behind(traj, t, 2.0)
    assert pt.extrapolated and pt.pose == pytest.approx([-1.6, 0.0, 0.0], abs=1e-12)
    assert pt.v == pytest.approx(0.4)
    ref = follower_reference(traj, t, 2.0, 0.0, (2.0, 0.0, 0.0))
    assert (ref.v_r, ref.omega_r) == pytest.approx((0.4, 0.0))


def _crawl(traj, dt=0.05):
    """A leader that drives a quarter circle of radius 2 m at 0.5 m/s, then crawls on at
    0.02-0.03 m/s with v changing on every step (as it does near obstacles), appending a
    sample per step; returns the buffer, the time and every exact pose (N, 4): t x y th."""
    pose, t, exact = np.zeros(3), 0.0, []
    for k in range(400):
        v, w = (0.5, 0.25) if k < 126 else (0.025 + 0.005 * math.sin(0.3 * k), 0.0)
        traj = append_sample(traj, t, pose, v, w)
        exact.append((t, *pose))
        pose = np.array(unicycle_integrate(*pose, v, w, dt))
        t += dt
    return traj, t, np.array(exact)


def test_a_full_buffer_keeps_the_arc_its_followers_need():
    """50 samples are 2.5 s of a leader whose v changes every step, 6 cm while it crawls:
    dropping the oldest, the point 1.4 m behind falls before the buffer and is taken on a
    straight line back (here 0.28 m off the arc the leader drove); keeping 2.8 m of arc it
    stays on the path."""
    plain, t, exact = _crawl(empty_trajectory(50))
    kept, _, _ = _crawl(empty_trajectory(50, keep_arc_m=2.8))
    assert plain.size == kept.size == 50
    assert kept.data[6, -1] - kept.data[6, 0] >= 2.8
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(exact[:, 1:3], axis=0).T))))
    final = np.array(unicycle_integrate(*exact[-1, 1:], float(kept.data[4, -1]), 0.0,
                                        t - exact[-1, 0]))
    arc_now = arc[-1] + math.hypot(*(final[:2] - exact[-1, 1:3]))

    def off(traj):
        pt = point_behind(traj, t, 1.4)
        true_xy = [np.interp(arc_now - 1.4, arc, exact[:, i]) for i in (1, 2)]
        return pt.extrapolated, math.hypot(*(pt.pose[:2] - true_xy))

    extrapolated, err = off(plain)
    assert extrapolated and err > 0.2
    extrapolated, err = off(kept)
    assert not extrapolated and err < 0.02
    # Reference poses between the kept samples still integrate close to the true path.
    for s in (0.3, 0.9, 2.0):
        pt = point_behind(kept, t, s)
        true_xy = [np.interp(arc_now - s, arc, exact[:, i]) for i in (1, 2)]
        assert math.hypot(*(pt.pose[:2] - true_xy)) < 0.02
