"""Collisions: robot bodies against obstacles and each other (closest points), the
robot stopped by one, and the built-in scenarios free of them at the start."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vision_transport.config import FollowerConfig, ObstacleConfig, builtin_names, load_scenario
from vision_transport.sim._pybullet import p
from vision_transport.sim.collision import CollisionChecker, obstacle_name
from vision_transport.sim.simulation import Simulation
from vision_transport.sim.world import World

FAST = ["camera.width_px=160", "camera.height_px=120", 'sensing.mode="ideal"']
CYL = ObstacleConfig(shape="cylinder", x_m=2.0, y_m=0.0, radius_m=0.5)
BOX = ObstacleConfig(shape="box", x_m=-2.0, y_m=1.0, size_x_m=1.0, size_y_m=0.4, yaw_rad=0.5)


def _run(sc) -> list:
    with Simulation(sc) as sim:
        out = []
        while not sim.done:
            out.append(sim.step())
    return out


def _with(sc, **groups):
    return dataclasses.replace(sc, **groups)


def test_contacts_of_placed_bodies_and_the_margin():
    with World(followers=1, obstacles=(CYL, BOX)) as world:
        place = {"leader": (0.0, 0.0, 0.0), "f1": (-1.0, -1.0, 0.0)}

        def contacts(margin=0.0):
            checker = CollisionChecker(world, ("leader", "f1"), (CYL, BOX), margin)
            for n, pose in place.items():
                world.set_robot_pose(n, *pose)
            return checker.contacts(np.array(list(place.values())))

        assert contacts() == {}
        place["leader"] = (1.35, 0.0, 0.3)          # 0.05 m into the cylinder
        place["f1"] = (0.99, 0.0, 0.0)              # 0.36 m from the leader: 0.04 overlap
        got = contacts()
        assert list(got) == [("leader", obstacle_name(0)), ("leader", "f1")]
        assert got[("leader", "obstacle:0")] == pytest.approx(-0.05, abs=0.005)
        assert got[("leader", "f1")] == pytest.approx(-0.04, abs=0.005)
        place["leader"] = (1.25, 0.0, 0.0)          # 0.05 m clear of the cylinder
        place["f1"] = (-2.0, 1.0 - 0.2 - 0.1, 0.0)  # 0.1 m into the box's bounding area
        assert ("leader", "obstacle:0") not in contacts()
        assert ("leader", "obstacle:0") in contacts(margin=0.06)
        assert ("f1", "obstacle:1") in contacts()


def test_the_prefilter_drops_no_contact():
    """Random placements: the prefiltered contacts equal closest points on every pair."""
    obstacles = (CYL, BOX)
    rng = np.random.default_rng(5)
    names = ("leader", "f1", "f2")
    with World(followers=2, obstacles=obstacles) as world:
        checker = CollisionChecker(world, names, obstacles)
        cid, found = world.client, 0
        bodies = [world.body_id(n) for n in names]
        for _ in range(300):
            poses = np.column_stack((rng.uniform(-3, 3, (3, 2)), rng.uniform(-3, 3, 3)))
            for n, pose in zip(names, poses, strict=True):
                world.set_robot_pose(n, *pose)
            brute = set()
            for i, a in enumerate(bodies):
                for k, ob in enumerate(world.obstacle_body_ids):
                    if p.getClosestPoints(a, ob, 0.0, physicsClientId=cid):
                        brute.add((names[i], obstacle_name(k)))
                for j in range(i + 1, len(bodies)):
                    if p.getClosestPoints(a, bodies[j], 0.0, physicsClientId=cid):
                        brute.add((names[i], names[j]))
            got = set(checker.contacts(poses))
            assert got == brute
            found += len(got)
    assert found > 20   # the placements do collide


def test_builtin_scenarios_start_without_collisions():
    for name in builtin_names():
        sc = load_scenario(name, [*FAST, "scenario.duration_s=0.1"])
        records = _run(sc)
        assert all(r.collisions == () and r.stopped == () for r in records), name


def test_a_robot_that_hits_an_obstacle_on_its_path_stops():
    """The leader's avoidance switched off (d_t, d_o tiny; no formation wait, which held
    it back while the followers stopped short of the obstacle), an obstacle straight
    ahead on the way to the goal: it drives into it, and stops there for the rest of the
    run."""
    base = load_scenario("paper-sim", [*FAST, "scenario.duration_s=7.0", "goal.x_m=8.0",
                                       "goal.y_m=0.0", "leader.d_t_m=0.3",
                                       "leader.d_o_m=0.01", "leader.wait_stop=0"])
    sc = _with(base, obstacles=(ObstacleConfig(shape="cylinder", x_m=3.0, y_m=0.0,
                                               radius_m=0.3),))
    records = _run(sc)
    hits = [(r.index, ev) for r in records for ev in r.collisions]
    assert len(hits) == 1
    k, ev = hits[0]
    assert (ev.robot, ev.other) == ("leader", "obstacle:0")
    assert -0.05 < ev.distance_m <= 0.0 and ev.t_s == records[k].t_s > 1.0
    assert all(r.stopped == () for r in records[:k])
    assert all(r.stopped == ("leader",) for r in records[k:])
    after = np.array([r.truth.poses[0] for r in records[k:]])
    assert len(after) > 10 and np.all(after == after[0])      # not a hair moved
    # its software does not know: it keeps commanding motion
    assert any(r.leader.command.v_mps != 0.0 for r in records[k + 1:])
    # the followers go on
    assert not np.array_equal(records[k].truth.poses[1:], records[-1].truth.poses[1:])

    passing = _run(_with(sc, world=dataclasses.replace(sc.world, collision="pass")))
    assert passing[k].collisions == records[k].collisions
    assert all(r.stopped == () for r in passing)
    assert not np.array_equal(passing[k].truth.poses[0], passing[-1].truth.poses[0])


def test_a_follower_placed_on_an_obstacle_stops_at_once():
    base = load_scenario("paper-sim", [*FAST, "scenario.duration_s=1.0"])
    sc = _with(base, obstacles=(ObstacleConfig(shape="cylinder", x_m=-1.0, y_m=-1.3,
                                               radius_m=0.2),))
    records = _run(sc)
    assert [ev.robot for ev in records[0].collisions] == ["f1"]
    assert sum(len(r.collisions) for r in records) == 1   # one contact, one event
    f1 = np.array([r.truth.poses[1] for r in records])
    assert np.all(f1 == f1[0])
    assert not np.array_equal(records[0].truth.poses[2], records[-1].truth.poses[2])


def test_two_robots_in_contact_are_one_event_and_both_stop():
    base = load_scenario("paper-sim", [*FAST, "scenario.duration_s=0.5"])
    # f3's slot is (-2, 0); moved to (-1.1, -0.75), 0.27 m from f1 at (-1, -1)
    followers = (*base.followers[:2], FollowerConfig(s_m=2.0, q_m=0.0, dx0_m=0.9,
                                                     dy0_m=-0.75))
    records = _run(_with(base, followers=followers))
    events = [ev for r in records for ev in r.collisions]
    assert [(ev.robot, ev.other) for ev in events] == [("f1", "f3")]
    assert records[0].stopped == ("f1", "f3")
