"""The leader's on-board software: the start handshake and the formation wait
(onboard/leader.py, control/leader.py's formation_wait)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vision_transport.config import load_scenario
from vision_transport.config.control_params import followers_sq
from vision_transport.control.follower import append_sample
from vision_transport.control.formation_wait import scale_band_use
from vision_transport.onboard.leader import LeaderAgent
from vision_transport.onboard.messages import PoseShare, TrajectoryMessage
from vision_transport.records import LaserScan

DT = 0.05


@pytest.fixture(scope="module")
def paper_sim():
    return load_scenario("paper-sim", ["scenario.seed=0"])


def _empty_scan(t_s: float) -> LaserScan:
    n = 360
    return LaserScan(t_s, -math.pi, math.pi - 2 * math.pi / n, 2 * math.pi / n, 0.1, 8.0,
                     np.full(n, math.inf))


def _shares_at_slots(agent: LeaderAgent, sc, t_s: float, behind_m=None,
                     deaf=()) -> list[PoseShare]:
    """Every follower at its slot about the leader's odometry pose, heading the leader's
    and moving with it; follower k in ``behind_m`` that far further back. Each holds T_l's
    newest sample (acknowledges it) unless it is in ``deaf``."""
    x, y, th = agent.odom
    tr = agent.trajectory
    newest = float(tr.data[0, -1]) if tr.size else -math.inf
    out = []
    for k, (s, q) in enumerate(followers_sq(sc), start=1):
        s = s + (behind_m or {}).get(k, 0.0)
        px = x - s * math.cos(th) - q * math.sin(th)
        py = y - s * math.sin(th) + q * math.cos(th)
        out.append(PoseShare(k, t_s - DT, px, py, th, 0.0, 0.0,
                             heard_t_s=-math.inf if k in deaf else newest))
    return out


def test_the_leader_stands_and_broadcasts_every_step_until_every_follower_reported(paper_sim):
    agent = LeaderAgent(paper_sim)
    shares = _shares_at_slots(agent, paper_sim, 0.0)
    for k in range(5):
        t = k * DT
        if k == 3:  # f1 and f2 have reported, f3 not
            agent.receive(shares[:2])
        cmd, msg = agent.step(t, _empty_scan(t))
        agent.integrate(DT)
        assert cmd.v_mps == 0.0 and cmd.omega_radps == 0.0 and cmd.wait == 0.0
        assert isinstance(msg, TrajectoryMessage)  # not only at the 1 s keep-alive
    agent.receive(_shares_at_slots(agent, paper_sim, 5 * DT))
    cmd, _ = agent.step(5 * DT, _empty_scan(5 * DT))
    assert cmd.wait == 1.0 and cmd.v_mps == pytest.approx(paper_sim.leader.v_tilde_mps)


def test_the_leader_slows_then_stands_for_a_follower_that_falls_behind(paper_sim):
    """f3 (2 m straight behind) stands still from 0.5 s while the leader and the others
    drive on: the leader's speed falls to 0 once the worst pair (f3 with f1 or f2, which
    keep their slots) uses wait_stop of (2a)'s upper band, before any pair reaches r+."""
    agent = LeaderAgent(paper_sim)
    f3 = None
    speeds, uses = [], []
    for k in range(200):
        t = k * DT
        shares = _shares_at_slots(agent, paper_sim, t)
        if k == 10:
            f3 = shares[2]
        if f3 is not None:
            shares[2] = PoseShare(3, t - DT, f3.x_m, f3.y_m, f3.theta_rad, 0.0, 0.0)
        agent.receive(shares)
        cmd, _ = agent.step(t, _empty_scan(t))
        agent.integrate(DT)
        speeds.append(cmd.v_mps)
        pos = np.vstack([agent.odom[:2]] + [[s.x_m, s.y_m] for s in shares])
        uses.append(scale_band_use(pos, agent._desired_dist, agent._r_plus))
    ld = paper_sim.leader
    assert speeds[5] == pytest.approx(ld.v_tilde_mps)
    assert speeds[-1] == pytest.approx(0.0, abs=1e-6)
    assert ld.wait_start < max(uses) <= ld.wait_stop + 0.01 < 1.0


def test_wait_off_drives_on(paper_sim):
    sc = load_scenario("paper-sim", ["leader.wait_stop=0"])
    agent = LeaderAgent(sc)
    cmd, msg = agent.step(0.0, _empty_scan(0.0))  # nobody heard from: no handshake
    assert cmd.wait == 1.0 and cmd.v_mps > 0.0


def _broadcast_times(sc, n_steps: int, stop_at: int, deaf_until: int = 0) -> list[float]:
    """When the leader sends T_l while it drives (every follower at its slot) and, from
    step ``stop_at``, stands (its goal put where it is); f2 hears nothing (acknowledges
    nothing new) before step ``deaf_until``."""
    agent = LeaderAgent(sc)
    sent = []
    for k in range(n_steps):
        t = k * DT
        if k == stop_at:
            agent.goal = agent.odom[:2].copy()
        deaf = (2,) if k < deaf_until else ()
        agent.receive(_shares_at_slots(agent, sc, t, deaf=deaf))
        _, msg = agent.step(t, _empty_scan(t))
        agent.integrate(DT)
        if msg is not None:
            sent.append(round(t, 6))
    return sent


def test_after_a_stop_the_leader_repeats_t_l_for_repeat_s_then_keeps_alive(paper_sim):
    """comms.repeat_s: a stop's last sample goes out every step for repeat_s (a burst of
    losses cannot hide it), then at the keep-alive; repeat_s = 0 sends only the change
    and the keep-alive."""
    stop = 100
    every = _broadcast_times(paper_sim, 200, stop)
    changes = [t for t in every if t < stop * DT]
    assert len(changes) > 10
    after = [t for t in every if t >= stop * DT]
    last_change = after[0]
    assert [t for t in after if t < last_change + 1.0 - 1e-9] == pytest.approx(
        [last_change + k * DT for k in range(20)])
    quiet = [t for t in after if t >= last_change + 1.0 - 1e-9]
    assert np.diff(quiet) == pytest.approx(np.full(len(quiet) - 1, 1.0))

    off = load_scenario("paper-sim", ["scenario.seed=0", "comms.repeat_s=0",
                                      "comms.keepalive_s=0.5"])
    after = [t for t in _broadcast_times(off, 200, stop) if t >= stop * DT]
    assert np.diff(after[1:]) == pytest.approx(np.full(len(after) - 2, 0.5))


def test_the_leader_resends_t_l_until_every_follower_acknowledges_its_newest_sample(
        paper_sim):
    """comms.acknowledge: f2's shares hold an old sample until step 160 (a long burst of
    losses): T_l goes out every step until then, well past the stop's repeats, and only
    at the keep-alive after; without acknowledgements the keep-alive alone."""
    stop = 100
    sc = load_scenario("paper-sim", ["scenario.seed=0", "comms.repeat_s=0"])
    after = [t for t in _broadcast_times(sc, 220, stop, deaf_until=160) if t >= stop * DT]
    assert after[:60] == pytest.approx([(stop + k) * DT for k in range(60)])
    assert np.all(np.diff(after[61:]) > 0.9)
    off = load_scenario("paper-sim", ["scenario.seed=0", "comms.repeat_s=0",
                                      "comms.acknowledge=false"])
    after = [t for t in _broadcast_times(off, 220, stop, deaf_until=160) if t >= stop * DT]
    assert np.all(np.diff(after[1:]) > 0.9)


def test_the_leader_slows_with_a_follower_unsure_of_it(paper_sim):
    """leader.slow_with_followers: a share whose 1-sigma is beyond
    estimator.trust_sigma_m (the follower slows, estimator.untrusted = "slow") slows the
    leader by untrusted_scale too; off, or with the follower sure again, full speed."""
    import dataclasses

    def speed(sc, sigma):
        agent = LeaderAgent(sc)
        for k in range(3):
            t = k * DT
            shares = [dataclasses.replace(s, sigma_m=sigma if s.sender == 2 else 0.02)
                      for s in _shares_at_slots(agent, sc, t)]
            agent.receive(shares)
            cmd, _ = agent.step(t, _empty_scan(t))
            agent.integrate(DT)
        return cmd.v_mps, cmd.wait

    v_tilde, scale = paper_sim.leader.v_tilde_mps, paper_sim.estimator.untrusted_scale
    assert speed(paper_sim, 0.3) == pytest.approx((scale * v_tilde, scale))
    assert speed(paper_sim, 0.2) == pytest.approx((v_tilde, 1.0))
    off = load_scenario("paper-sim", ["scenario.seed=0", "leader.slow_with_followers=false"])
    assert speed(off, 0.3) == pytest.approx((v_tilde, 1.0))


def test_goal_stop_radius_shrinks_with_the_leaders_own_sigma(paper_sim):
    agent = LeaderAgent(paper_sim)
    tol = paper_sim.goal.tolerance_m
    assert agent._goal_params() is agent.params  # no drive plant yet: 1-sigma 0
    agent.fusion.var_xy = 0.05 ** 2
    assert agent._goal_params().goal_tolerance_m == pytest.approx(
        tol - paper_sim.leader.goal_margin_sigmas * 0.05)
    agent.fusion.var_xy = 1.0  # a hopeless belief: the radius stops at half
    assert agent._goal_params().goal_tolerance_m == pytest.approx(0.5 * tol)


def test_the_broadcast_carries_the_leaders_own_sigma(paper_sim):
    agent = LeaderAgent(paper_sim)
    agent.fusion.var_xy, agent.fusion.var_theta = 0.04 ** 2, 0.01 ** 2
    _, msg = agent.step(0.0, _empty_scan(0.0))
    assert msg is not None
    assert msg.sigma_m == pytest.approx(0.04) and msg.sigma_rad == pytest.approx(0.01)


def _scan_of_disc(t_s: float, centre, radius: float) -> LaserScan:
    """A 360-ray scan in the leader's body frame that sees one disc and nothing else."""
    n = 360
    angles = -math.pi + 2 * math.pi / n * np.arange(n)
    u = np.stack((np.cos(angles), np.sin(angles)), axis=1)
    c = np.asarray(centre, dtype=float)
    along = u @ c
    miss = along**2 - (c @ c - radius**2)
    ranges = np.where((miss >= 0) & (along > 0), along - np.sqrt(np.maximum(miss, 0.0)),
                      np.inf)
    return LaserScan(t_s, -math.pi, math.pi - 2 * math.pi / n, 2 * math.pi / n, 0.1, 8.0,
                     ranges)


@pytest.mark.parametrize("sigmas", [0.0, 2.0])
def test_the_leaders_robot_filter_widens_with_a_shares_sigma(paper_sim, sigmas):
    """Follower 1 is 0.3 m nearer the leader than it shares, with a shared 1-sigma of
    0.15 m: its body (1.1 m away, inside the leader's d_o = 1.3 m) stays in the scan at
    the body radius alone, and eq. (5) stands the leader; widened by two sigmas, the
    filter removes it and the leader drives at v~."""
    sc = dataclasses.replace(paper_sim, lidar=dataclasses.replace(
        paper_sim.lidar, belief_margin_sigmas=sigmas))
    agent = LeaderAgent(sc)
    shares = _shares_at_slots(agent, sc, 0.0)
    s1 = shares[0]
    direction = np.array([s1.x_m, s1.y_m]) / math.hypot(s1.x_m, s1.y_m)
    shares[0] = dataclasses.replace(s1, sigma_m=0.15)
    agent.receive(shares)
    true_centre = np.array([s1.x_m, s1.y_m]) - 0.3 * direction
    scan = _scan_of_disc(0.0, true_centre, sc.followers[0].body_radius_m)
    assert np.isfinite(scan.ranges).any() and np.nanmin(scan.ranges) < sc.leader.d_o_m
    cmd, _ = agent.step(0.0, scan)
    if sigmas == 0.0:
        assert cmd.v_mps == pytest.approx(0.0, abs=1e-9)
    else:
        assert cmd.v_mps == pytest.approx(sc.leader.v_tilde_mps)


def _after_a_turn(agent: LeaderAgent, radius_m: float, v: float = 0.5) -> float:
    """Give ``agent`` a T_l of 4 m straight, a 90 deg left turn of ``radius_m`` and 0.2 m
    straight (its odometry at the end), and return the time then, s."""
    t, pose, tr = 0.0, np.zeros(3), agent.trajectory
    for w, length in ((0.0, 4.0), (v / radius_m, math.pi / 2 * radius_m), (0.0, 0.2)):
        tr = append_sample(tr, t, pose.copy(), v, w)
        for _ in range(int(round(length / v / DT))):
            th = pose[2]
            if w:
                pose = pose + np.array([v / w * (math.sin(th + w * DT) - math.sin(th)),
                                        -v / w * (math.cos(th + w * DT) - math.cos(th)),
                                        w * DT])
            else:
                pose = pose + np.array([v * DT * math.cos(th), v * DT * math.sin(th), 0.0])
            t += DT
    agent.trajectory, agent.odom = tr, pose
    return t


@pytest.mark.parametrize("floor", [0.0, 0.25])
def test_a_bent_path_alone_slows_the_leader_but_never_stands_it(paper_sim, floor):
    """After a 90 deg turn of 1 m radius, paper-sim's slots alone use 0.95 of (2a)'s
    upper band (wait_stop 0.85). With every follower on its slot, the wait on the whole
    stretch stands the leader, and standing keeps the bent path and the slots stretched
    for good; with ``wait_bend_floor`` the leader moves on at that share of its speed.
    A follower that lags behind its slot still stands it."""
    sc = dataclasses.replace(paper_sim, leader=dataclasses.replace(
        paper_sim.leader, wait_bend_floor=floor))
    agent = LeaderAgent(sc)
    t = _after_a_turn(agent, 1.0)
    slots = agent._slots_now(t)
    assert scale_band_use(slots, agent._desired_dist, agent._r_plus) > sc.leader.wait_stop
    agent.receive([PoseShare(k, t - DT, x, y, 0.0, 0.0, 0.0)
                   for k, (x, y) in enumerate(slots[1:], start=1)])
    cmd, _ = agent.step(t, _empty_scan(t))
    assert cmd.wait == pytest.approx(floor)
    if floor:
        # F3 1 m behind its slot: its lag alone uses more than wait_stop.
        back = slots[3] - 1.0 * (slots[0] - slots[3]) / np.linalg.norm(slots[0] - slots[3])
        agent.receive([PoseShare(3, t, float(back[0]), float(back[1]), 0.0, 0.0, 0.0)])
        cmd, _ = agent.step(t + DT, _empty_scan(t + DT))
        assert cmd.wait == 0.0
