"""The shortest free path and the time ratio of ``summary.json``'s ``efficiency``."""

from __future__ import annotations

import math

import pytest

from vision_transport.config import ObstacleConfig, load_scenario
from vision_transport.eval.metrics.efficiency import efficiency, shortest_free_path_m


def _wall(x: float, y: float, sx: float, sy: float) -> ObstacleConfig:
    return ObstacleConfig(shape="box", x_m=x, y_m=y, size_x_m=sx, size_y_m=sy)


def test_in_the_open_the_path_is_the_straight_line_within_3_percent():
    for goal in ((10.0, 0.0), (7.0, 7.0), (8.0, 3.0), (-4.0, 9.0)):
        straight = math.hypot(*goal)
        path = shortest_free_path_m((0.0, 0.0), goal, (), 0.2)
        assert straight - 0.15 <= path <= 1.03 * straight, goal


def test_a_wall_is_gone_round_and_a_closed_one_has_no_path():
    # a wall across the route from y = -3 to 3 at x = 5: round its end, about
    # 2 hypot(5, 3.3) instead of 10
    wall = _wall(5.0, 0.0, 0.2, 6.0)
    path = shortest_free_path_m((0.0, 0.0), (10.0, 0.0), (wall,), 0.2)
    assert 2 * math.hypot(5.0, 3.3) - 0.2 <= path <= 1.03 * 2 * math.hypot(5.0, 3.4)
    # a long wall is gone round too (the search reaches past every obstacle)
    long = shortest_free_path_m((0.0, 0.0), (10.0, 0.0), (_wall(5.0, 0.0, 0.2, 40.0),), 0.2)
    assert 2 * math.hypot(5.0, 20.0) <= long <= 1.03 * 2 * math.hypot(5.0, 20.5)
    # a goal walled in all round has none
    ring = (_wall(10.0, 2.0, 4.0, 0.2), _wall(10.0, -2.0, 4.0, 0.2),
            _wall(8.0, 0.0, 0.2, 4.0), _wall(12.0, 0.0, 0.2, 4.0))
    assert math.isinf(shortest_free_path_m((0.0, 0.0), (10.0, 0.0), ring, 0.2))


def test_the_stop_radius_shortens_the_path():
    full = shortest_free_path_m((0.0, 0.0), (10.0, 0.0), (), 0.2)
    assert shortest_free_path_m((0.0, 0.0), (10.0, 0.0), (), 0.2, 1.0) == pytest.approx(
        full - 1.0, abs=0.15)


def test_the_time_ratio_is_the_time_to_goal_over_the_path_at_v_tilde():
    sc = load_scenario("paper-experiment")
    e = efficiency(sc, 60.0)
    assert e["shortest_path_time_s"] == pytest.approx(e["shortest_path_m"]
                                                      / sc.leader.v_tilde_mps)
    assert e["time_ratio"] == pytest.approx(60.0 / e["shortest_path_time_s"])
    straight = math.hypot(sc.goal.x_m, sc.goal.y_m) - sc.goal.tolerance_m
    assert straight - 0.15 <= e["shortest_path_m"] <= 1.1 * straight
    assert math.isnan(efficiency(sc, math.nan)["time_ratio"])


def test_a_far_goal_coarsens_the_grid_instead_of_filling_memory():
    # 10 km each way at 0.1 m would be 2e10 cells
    path = shortest_free_path_m((0.0, 0.0), (1e4, 1e4), (), 0.2, 0.3)
    assert math.hypot(1e4, 1e4) * 0.99 <= path <= 1.03 * math.hypot(1e4, 1e4)
