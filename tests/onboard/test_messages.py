"""Shares that arrive late (latency, lost messages) are carried forward and filtered
more widely; a share one control period old is taken as it is (the zero-latency
exchange, unchanged)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.onboard.messages import (
    BELIEF_MARGIN_MAX_M,
    SHARE_MARGIN_MAX_M,
    PoseShare,
    belief_margin,
    share_margin,
    share_position,
)

DT = 0.05


def test_a_share_one_period_old_is_taken_as_it_is():
    share = PoseShare(2, 1.0, 3.0, 4.0, 0.5, 1.0, 0.2)
    np.testing.assert_array_equal(share_position(share, 1.0 + DT, DT), [3.0, 4.0])
    assert share_margin(share, 1.0 + DT, DT) == 0.0


def test_a_late_share_is_carried_forward_along_its_heading():
    share = PoseShare(2, 1.0, 0.0, 0.0, math.pi / 2, 1.0, 0.0)
    # 0.45 s old: 0.4 s beyond the period, 1 m/s north.
    np.testing.assert_allclose(share_position(share, 1.45, DT), [0.0, 0.4], atol=1e-12)
    assert share_margin(share, 1.45, DT) == pytest.approx(0.2)
    assert share_margin(share, 5.0, DT) == SHARE_MARGIN_MAX_M
    # Turning: the exact unicycle arc.
    arc = PoseShare(2, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0)
    x, y = share_position(arc, math.pi / 2 + DT, DT)
    assert (x, y) == pytest.approx((1.0, 1.0))


def test_a_share_without_heading_is_not_extrapolated():
    share = PoseShare(1, 0.0, 1.0, 2.0)
    np.testing.assert_array_equal(share_position(share, 3.0, DT), [1.0, 2.0])


def test_the_belief_margin_grows_with_the_beliefs_position_and_heading_sigma():
    m_l = np.array([1.5, 0.0, 0.0])
    nb = np.array([[1.5, 0.0], [0.5, 1.0], [1.5, -2.0]])  # the leader, 1.41 m, 2 m from it
    np.testing.assert_allclose(belief_margin(nb, m_l, 0.05, 0.05, 2.0),
                               2.0 * (0.05 + 0.05 * np.array([0.0, math.sqrt(2.0), 2.0])))
    assert np.all(belief_margin(nb, m_l, 0.05, 0.05, 0.0) == 0.0)
    assert np.all(belief_margin(nb, m_l, 0.5, 0.5, 2.0) == BELIEF_MARGIN_MAX_M)


def test_a_teammate_misplaced_by_a_lost_belief_is_filtered_out_with_the_belief_margin():
    """The body of a teammate 0.4 m from where a follower believes it (its belief of the
    leader 0.2 m, 1-sigma, off after the tag was lost): without the margin its returns
    stay in the points as an obstacle, with it they go; a real obstacle 1 m away stays."""
    from vision_transport.perception.scan import obstacle_points
    from vision_transport.records import LaserScan

    n = 720
    angles = -math.pi + np.arange(n) * 2 * math.pi / n
    bodies = [(np.array([1.3, 0.3]), 0.2), (np.array([0.0, -1.0]), 0.15)]
    ranges = np.full(n, math.inf)
    for c, r in bodies:  # ray-circle intersections
        u = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        b = u @ c
        disc = b * b - (c @ c - r * r)
        hit = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0)), math.inf)
        ranges = np.minimum(ranges, np.where(hit > 0, hit, math.inf))
    scan = LaserScan(0.0, -math.pi, angles[-1], 2 * math.pi / n, 0.05, 8.0, ranges)
    believed = np.array([[0.9, 0.3]])  # 0.4 m short of the teammate's body centre
    m_l = np.array([2.5, 0.0, 0.0])
    plain = obstacle_points(scan, believed, 0.2, 0.15)
    widened = obstacle_points(scan, believed,
                              0.2 + belief_margin(believed, m_l, 0.2, 0.05, 2.0), 0.15)

    def near(pts, k):
        return int(np.sum(np.linalg.norm(pts - bodies[k][0], axis=1) < 0.3))

    assert near(plain, 0) > 0 and near(widened, 0) == 0
    assert near(widened, 1) == near(plain, 1) > 0


def test_an_unheard_leader_makes_the_belief_doubt_its_motion():
    """estimator.stale_speed_sigma_mps: once the leader is silent for longer than the
    keep-alive + latency + 2 dt, the belief's position variance reaches (s tau)^2, step
    by step; a message from the leader resets the count; a heard leader changes nothing."""
    from vision_transport.config import load_scenario
    from vision_transport.onboard.messages import TrajectoryMessage
    from vision_transport.sim.simulation import Simulation

    sc = load_scenario("paper-experiment", ["camera.width_px=160", "camera.height_px=120",
                                            "scenario.duration_s=0.5"])
    with Simulation(sc) as sim:
        while not sim.done:
            sim.step()
        agent = sim._followers[0]
        est = agent.estimator
        t = 10.0
        silent_for = sc.comms.keepalive_s + sc.comms.latency_s + 2 * sc.scenario.dt_s
        agent.receive([TrajectoryMessage(agent.trajectory, t - silent_for)])
        p0 = est.covariance[0, 0]
        agent._doubt_stale_broadcast(t)               # just within: nothing
        assert est.covariance[0, 0] == p0
        agent._doubt_stale_broadcast(t + 1.0)
        agent._doubt_stale_broadcast(t + 2.0)         # tau = 2 s: + (0.25 * 2)^2
        assert est.covariance[0, 0] - p0 == pytest.approx((0.25 * 2.0) ** 2)
        agent.receive([TrajectoryMessage(agent.trajectory, t + 2.0)])
        p1 = est.covariance[0, 0]
        agent._doubt_stale_broadcast(t + 2.5)
        assert est.covariance[0, 0] == p1
