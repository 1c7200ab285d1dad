"""[variation]: initial conditions drawn from the run's seed; off changes nothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.config import load_scenario
from vision_transport.sim.simulation import Simulation
from vision_transport.sim.truth import draw_initial_conditions, initial_poses

SHORT = ["camera.width_px=160", "camera.height_px=120", "scenario.duration_s=0.2"]
ON = ["variation.enabled=true", "variation.position_m=0.2", "variation.heading_rad=0.2",
      "variation.pan_rad=0.15", "variation.leader_heading_rad=0.5"]


def test_draws_stay_in_their_ranges_and_repeat_per_seed():
    sc = load_scenario("paper-sim", ON)
    draws = [draw_initial_conditions(sc, np.random.default_rng(s)) for s in range(200)]
    for ic in draws:
        assert np.all(np.hypot(ic.follower_errors[:, 0], ic.follower_errors[:, 1]) <= 0.2)
        assert np.all(np.abs(ic.follower_errors[:, 2]) <= 0.2)
        assert np.all(np.abs(ic.pan_errors_rad) <= 0.15)
        assert abs(ic.leader_heading_rad) <= 0.5
    again = draw_initial_conditions(sc, np.random.default_rng(7))
    assert again.leader_heading_rad == draws[7].leader_heading_rad
    np.testing.assert_array_equal(again.follower_errors, draws[7].follower_errors)
    box = load_scenario("paper-sim", [*ON, "variation.position_shape='box'"])
    ic = draw_initial_conditions(box, np.random.default_rng(1))
    assert np.all(np.abs(ic.follower_errors[:, :2]) <= 0.2)


def test_off_draws_nothing_and_keeps_the_configured_start():
    sc = load_scenario("paper-sim", ["variation.position_m=0.5"])  # ranges but not enabled
    ic = draw_initial_conditions(sc, np.random.default_rng(3))
    assert ic.leader_heading_rad == 0.0 and not ic.follower_errors.any()
    np.testing.assert_array_equal(initial_poses(sc, ic), initial_poses(sc))
    assert initial_poses(sc)[0].tolist() == [0.0, 0.0, 0.0]


def test_the_formation_turns_with_the_leader_heading():
    sc = load_scenario("paper-sim", ON)
    ic = draw_initial_conditions(sc, np.random.default_rng(5))
    poses = initial_poses(sc, ic)
    a = ic.leader_heading_rad
    assert poses[0, 2] == pytest.approx(a)
    # Follower 1 in the leader's start frame: its slot plus configured and drawn errors.
    f = sc.followers[0]
    c, s = math.cos(-a), math.sin(-a)
    local = (c * poses[1, 0] - s * poses[1, 1], s * poses[1, 0] + c * poses[1, 1])
    assert local[0] == pytest.approx(-f.s_m + f.dx0_m + ic.follower_errors[0, 0])
    assert local[1] == pytest.approx(f.q_m + f.dy0_m + ic.follower_errors[0, 1])


@pytest.fixture(scope="module")
def varied_sim():
    with Simulation(load_scenario("paper-sim", [*SHORT, *ON])) as sim:
        yield sim


def test_same_seed_same_start_other_seed_differs(varied_sim):
    sim = varied_sim
    sim.reset(4)
    first = sim.truth.poses
    pans = [a.pan_rad for a in sim._followers]
    odom = sim._leader.odom.copy()
    sim.reset(5)
    other = sim.truth.poses
    sim.reset(4)
    np.testing.assert_array_equal(sim.truth.poses, first)
    assert [a.pan_rad for a in sim._followers] == pans
    assert not np.allclose(other, first)
    # The leader's odometry knows its true initial heading.
    assert odom[2] == pytest.approx(first[0, 2]) and odom[:2].tolist() == [0.0, 0.0]
    record = sim.step()
    np.testing.assert_array_equal(record.truth.poses, first)
