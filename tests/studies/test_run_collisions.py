"""A run with a collision: collisions.csv, the summary's collisions block, success."""

from __future__ import annotations

import csv
import dataclasses
import json

import pytest

from vision_transport.config import FollowerConfig, ObstacleConfig, load_scenario
from vision_transport.studies.run import run_scenario

FAST = ["camera.width_px=160", "camera.height_px=120", 'sensing.mode="ideal"',
        "scenario.duration_s=1.0"]


@pytest.fixture(scope="module")
def crash(tmp_path_factory):
    """f1 starts on an obstacle, f3 is moved onto f1."""
    base = load_scenario("paper-sim", FAST)
    followers = (*base.followers[:2], FollowerConfig(s_m=2.0, q_m=0.0, dx0_m=0.9,
                                                     dy0_m=-0.75))
    sc = dataclasses.replace(base, followers=followers, obstacles=(
        *base.obstacles, ObstacleConfig(shape="cylinder", x_m=-1.0, y_m=-1.3, radius_m=0.2)))
    summary, run_dir = run_scenario(sc, tmp_path_factory.mktemp("crash"), plots=False,
                                    record_timing=False)
    return sc, summary, run_dir


def test_collisions_are_in_the_csv_and_the_summary(crash):
    sc, summary, run_dir = crash
    k = len(sc.obstacles) - 1
    with open(run_dir / "collisions.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["t_s"], r["robot"], r["other"]) for r in rows] == [
        ("0.000000", "f1", f"obstacle:{k}"), ("0.000000", "f1", "f3")]
    back = json.loads((run_dir / "summary.json").read_text())
    for s in (summary, back):
        c = s["collisions"]
        assert c["count"] == 2 and c["first_t_s"] == 0.0
        assert c["robots"] == {"leader": 0, "1": 2, "2": 0, "3": 1}
        assert [(e["robot"], e["other"]) for e in c["events"]] == [
            ("f1", f"obstacle:{k}"), ("f1", "f3")]
        assert all(-0.5 < e["distance_m"] <= 0.0 for e in c["events"])
        assert s["success"] is False


def test_a_clean_run_has_an_empty_collisions_file(tmp_path):
    sc = load_scenario("paper-sim", FAST)
    summary, run_dir = run_scenario(sc, tmp_path, plots=False, record_timing=False)
    assert (run_dir / "collisions.csv").read_text() == "t_s,robot,other,distance_m,by_person\n"
    assert summary["collisions"] == {"count": 0, "robots": {"leader": 0, "1": 0, "2": 0,
                                                             "3": 0},
                                     "first_t_s": None, "events": []}
    # a second: goal not reached
    assert summary["success"] is False and summary["goal_reached"] is False
