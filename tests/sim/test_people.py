"""People (``[[people]]``, the ``crossing`` family): they walk back and forth, stop for a
robot ahead of them, hide tags from the cameras, show in the lidar and in log.csv, and a
contact is the robot's collision only when the robot drove into the person."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from vision_transport.cli import main
from vision_transport.config import PersonConfig, load_scenario
from vision_transport.eval.rundir import read_log
from vision_transport.sim.collision import CollisionChecker, ContactMonitor
from vision_transport.sim.people import People
from vision_transport.sim.world import World

WALK = PersonConfig(x0_m=0.0, y0_m=0.0, x1_m=4.0, y1_m=0.0, speed_mps=1.0)


def test_people_walk_back_and_forth_from_their_phase():
    people = People([WALK, PersonConfig(x0_m=0.0, y0_m=0.0, x1_m=4.0, y1_m=0.0,
                                        speed_mps=1.0, phase_s=5.0)])
    far = np.array([[100.0, 100.0]])
    assert people.positions[:, 0].tolist() == [0.0, 3.0]  # 5 s in: out 4 m, back 1 m
    for _ in range(20):
        people.advance(0.1, far, np.array([0.2]))
    assert people.positions[:, 0] == pytest.approx([2.0, 1.0])
    assert np.cos(people.headings) == pytest.approx([1.0, -1.0])  # the second walks back
    assert np.hypot(*people.velocities.T) == pytest.approx([1.0, 1.0])


def test_a_person_stops_for_a_robot_ahead_and_not_for_one_behind():
    people = People([WALK])
    radius = np.array([0.2])
    ahead = np.array([[0.125 + 0.2 + 0.4, 0.0]])  # 0.4 m surface to surface, ahead
    behind = np.array([[-0.6, 0.0]])
    people.advance(0.1, ahead, radius)
    assert not people.walking[0] and people.positions[0, 0] == 0.0
    people.advance(0.1, behind, radius)
    assert people.walking[0] and people.positions[0, 0] == pytest.approx(0.1)
    people.advance(0.1, np.array([[2.0, 0.0]]), radius)  # ahead but 1.5 m away
    assert people.walking[0]


@pytest.mark.parametrize(("robot_velocity", "person_velocity", "by_person", "stopped"), [
    ((0.0, 0.0), (-0.5, 0.0), True, set()),   # the person walked into a standing robot
    ((0.5, 0.0), (0.0, 0.0), False, {1}),     # the robot drove into a standing person
    ((0.0, 0.0), (0.0, 0.0), False, {1}),     # nobody moved (a start inside): the robot's
    ((0.5, 0.0), (-0.5, 0.0), False, {1}),    # both closed: the robot's
])
def test_contact_is_the_persons_only_when_the_person_closed_and_the_robot_did_not(
        robot_velocity, person_velocity, by_person, stopped):
    person = PersonConfig(x0_m=0.5, y0_m=0.0, x1_m=0.5, y1_m=0.0, speed_mps=0.0)
    with World(followers=1, people=[person], with_payload=False) as world:
        world.set_robot_pose("leader", 10.0, 10.0, 0.0)
        world.set_robot_pose("f1", 0.2, 0.0, 0.0)  # its body reaches x = 0.4 > 0.375
        checker = CollisionChecker(world, ("leader", "f1"), [])
        monitor = ContactMonitor(checker, stop=True)
        poses = np.array([[10.0, 10.0, 0.0], [0.2, 0.0, 0.0]])
        people_xy = np.array([[0.5, 0.0]])
        events = monitor.update(0.0, poses, people_xy, np.array([[0.0, 0.0], robot_velocity]),
                                np.array([person_velocity]))
        assert [(e.robot, e.other, e.by_person) for e in events] == [
            ("f1", "person1", by_person)]
        assert monitor.stopped == stopped
        if by_person:
            # Still touching, the robot now drives on into the person: its collision.
            later = monitor.update(0.05, poses, people_xy, np.array([[0.0, 0.0], [0.3, 0.0]]),
                                   np.array([[0.0, 0.0]]))
            assert [(e.t_s, e.by_person) for e in later] == [(0.05, False)]
            assert monitor.stopped == {1}


@pytest.fixture(scope="module")
def occluded_run(tmp_path_factory):
    """paper-experiment for 1 s with a person standing between F1's camera and the back
    tag."""
    out = tmp_path_factory.mktemp("people") / "run"
    code = main(["run", "paper-experiment", "--duration", "1", "--no-plots", "--set",
                 "camera.width_px=320", "--set", "camera.height_px=240", "--set",
                 "people=[{x0_m=-0.8, y0_m=-0.27, x1_m=-0.8, y1_m=-0.27, speed_mps=0.0}]",
                 "--out", str(out)])
    assert code == 0
    return out


def test_a_person_hides_the_tag_and_the_lidar_sees_it(occluded_run):
    with open(occluded_run / "camera.csv") as fh:
        rows = list(csv.DictReader(fh))
    f1 = [r for r in rows if r["follower"] == "1"]
    f2 = [r for r in rows if r["follower"] == "2"]
    assert f1 and all(r["detected"] == "0" and r["loss_cause"] == "occluded" for r in f1[:3])
    assert any(r["detected"] == "1" for r in f2)  # the other side is clear
    scans = json.loads((occluded_run / "summary.json").read_text())
    assert scans["collisions"]["count"] == 0 and scans["collisions"]["person_contacts"] == 0


def test_people_are_rows_of_log_csv(occluded_run):
    log = read_log(occluded_run / "log.csv")
    assert log.robots == ("leader", "f1", "f2")  # the person is not a robot
    assert log.people.shape == (log.t_s.shape[0], 1, 4)
    assert log.people[0, 0, :2] == pytest.approx([-0.8, -0.27])
    assert np.all(log.people[:, 0, 3] == 0.0)  # standing


def test_lidar_hits_a_person():
    from vision_transport.config import LidarConfig
    from vision_transport.sim.lidar import Lidar

    person = PersonConfig(x0_m=2.0, y0_m=0.0, x1_m=2.0, y1_m=0.0, speed_mps=0.0)
    with World(followers=1, people=[person], with_payload=False) as world:
        world.place_people(np.array([[2.0, 0.0]]))
        lidar = Lidar(world, LidarConfig(beams=360, noise_std_m=0.0), None, 0.25)
        scan = lidar.scan(np.array([0.0, 0.0, 0.0]))
    ahead = scan.ranges[np.argmin(np.abs(scan.angles))]
    assert ahead == pytest.approx(2.0 - 0.125, abs=0.01)


def test_crossing_family_puts_people_on_the_route():
    sc = load_scenario("paper-experiment", ["layout.kind=random", "layout.family=crossing",
                                            "layout.seed=2"])
    assert sc.scenario.name == "paper-experiment-crossing-layout2"
    assert sc.layout.crossing_count_min <= len(sc.people) <= sc.layout.crossing_count_max
    mixed = load_scenario("paper-experiment", ["layout.kind=random", "layout.seed=2"])
    assert sc.obstacles == mixed.obstacles and not mixed.people  # the same world, plus people
    for person in sc.people:
        assert 0.5 <= person.speed_mps <= 1.4
        assert 5.0 <= person.dwell_s <= 20.0


def test_a_blocked_person_turns_back_after_its_patience():
    people = People([PersonConfig(x0_m=0.0, y0_m=0.0, x1_m=4.0, y1_m=0.0, speed_mps=1.0,
                                  phase_s=1.0, patience_s=1.0)])
    robot, radius = np.array([[1.7, 0.0]]), np.array([0.2])  # 0.375 m ahead of x = 1
    for _ in range(19):
        people.advance(0.05, robot, radius)
    assert not people.walking[0] and people.positions[0, 0] == pytest.approx(1.0)
    people.advance(0.05, robot, radius)  # 1 s stood: turns back and walks away
    assert people.walking[0] and np.cos(people.headings[0]) == pytest.approx(-1.0)
    assert people.positions[0, 0] == pytest.approx(0.95)
    # With patience inf it would stand there for ever, and a robot that keeps d_o from it
    # too: the deadlock of the first crossing runs.
    stubborn = People([PersonConfig(x0_m=0.0, y0_m=0.0, x1_m=4.0, y1_m=0.0, speed_mps=1.0,
                                    phase_s=1.0, patience_s=float("inf"))])
    for _ in range(200):
        stubborn.advance(0.05, robot, radius)
    assert stubborn.positions[0, 0] == pytest.approx(1.0)


def test_a_person_stands_dwell_s_at_each_end_and_is_not_blocked_there():
    # 4 m at 1 m/s, 2 s at each end: out 0-4 s, at x = 4 until 6 s, back until 10 s, at
    # x = 0 until 12 s.
    people = People([PersonConfig(x0_m=0.0, y0_m=0.0, x1_m=4.0, y1_m=0.0, speed_mps=1.0,
                                  dwell_s=2.0)])
    far, radius = np.array([[100.0, 100.0]]), np.array([0.2])
    seen = {}
    for k in range(1, 261):
        people.advance(0.05, far, radius)
        seen[round(k * 0.05, 2)] = (float(people.positions[0, 0]), bool(people.dwelling[0]),
                                    float(np.hypot(*people.velocities[0])))
    assert seen[3.0] == (pytest.approx(3.0), False, pytest.approx(1.0))
    assert seen[5.0] == (pytest.approx(4.0), True, 0.0)
    assert seen[7.0] == (pytest.approx(3.0), False, pytest.approx(1.0))
    assert seen[11.0] == (pytest.approx(0.0), True, 0.0)
    assert seen[12.5][0] == pytest.approx(0.5)
    # A robot "ahead" of a person standing at an end does not hold it there.
    at_end = People([PersonConfig(x0_m=0.0, y0_m=0.0, x1_m=4.0, y1_m=0.0, speed_mps=1.0,
                                  dwell_s=2.0, phase_s=4.5)])
    assert at_end.dwelling[0]
    robot = np.array([[4.5, 0.0]])
    for _ in range(40):  # 2 s: 1.5 s of stand left, then it walks back, away from the robot
        at_end.advance(0.05, robot, radius)
    assert at_end.positions[0, 0] == pytest.approx(3.5)


def test_a_person_turned_back_during_a_walk_with_stands_keeps_its_point():
    people = People([PersonConfig(x0_m=0.0, y0_m=0.0, x1_m=4.0, y1_m=0.0, speed_mps=1.0,
                                  phase_s=1.0, patience_s=1.0, dwell_s=3.0)])
    robot, radius = np.array([[1.7, 0.0]]), np.array([0.2])
    for _ in range(20):
        people.advance(0.05, robot, radius)
    assert people.walking[0] and np.cos(people.headings[0]) == pytest.approx(-1.0)
    assert people.positions[0, 0] == pytest.approx(0.95)
