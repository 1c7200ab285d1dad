"""eq. (5)'s range with ``leader.speed_cone_rad`` (:mod:`vision_transport.control.leader_speed`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vision_transport.control.leader import LeaderParams, leader_step
from vision_transport.control.leader_speed import speed_range, speed_scale


def _corridor(h: float) -> np.ndarray:
    """Two walls at y = +-h from x = -3 to 3 m, a point every millimetre, (M, 2)."""
    x = np.arange(-3.0, 3.0, 0.001)
    return np.vstack([np.column_stack([x, np.full_like(x, h)]),
                      np.column_stack([x, np.full_like(x, -h)])])


def _args(pts):
    d2 = pts[:, 0] ** 2 + pts[:, 1] ** 2
    return pts[:, 0], pts[:, 1], d2, math.sqrt(float(d2.min()))


def test_the_paper_law_takes_the_nearest_point():
    px, py, d2, rho = _args(_corridor(0.8))
    assert speed_range(px, py, d2, rho, 0.7, math.pi) == rho == pytest.approx(0.8)


def test_in_a_straight_passage_the_cone_sees_the_walls_at_h_over_sin_cone():
    px, py, d2, rho = _args(_corridor(0.8))
    assert speed_range(px, py, d2, rho, 0.7, math.radians(30.0)) == pytest.approx(1.6,
                                                                                 abs=2e-3)


def test_within_d_o_the_leader_stops_as_printed():
    px, py, d2, rho = _args(_corridor(0.6))
    assert speed_range(px, py, d2, rho, 0.7, math.radians(30.0)) == pytest.approx(0.6)


def test_nothing_ahead_is_no_slowing():
    pts = np.array([[-1.0, 0.9], [0.0, -1.0]])
    px, py, d2, rho = _args(pts)
    assert speed_range(px, py, d2, rho, 0.7, math.radians(30.0)) == math.inf
    assert speed_range(None, None, None, math.inf, 0.7, 0.5) == math.inf


@given(h=st.floats(0.71, 3.0), cone=st.floats(0.05, math.pi))
@settings(max_examples=40, deadline=None)
def test_the_cone_never_slows_the_leader_more_than_the_paper(h, cone):
    px, py, d2, rho = _args(_corridor(h))
    assert speed_scale(speed_range(px, py, d2, rho, 0.7, cone), 0.7, 2.2) >= \
        speed_scale(rho, 0.7, 2.2)


def test_the_leader_drives_through_a_narrow_passage_and_still_stops_at_a_wall_ahead():
    paper = LeaderParams(v_tilde=0.2, omega_tilde=0.3, d_o=0.7, d_t=2.2)
    cone = LeaderParams(v_tilde=0.2, omega_tilde=0.3, d_o=0.7, d_t=2.2,
                        speed_cone_rad=math.radians(30.0))
    pts = _corridor(0.75)
    goal = np.array([10.0, 0.0])
    slow = leader_step(pts, np.zeros(3), goal, paper).v_mps
    fast = leader_step(pts, np.zeros(3), goal, cone).v_mps
    assert slow == pytest.approx(0.2 * 0.05 / 1.5)
    assert fast > 10.0 * slow
    wall = np.vstack([pts, [[0.65, 0.0]]])  # a point dead ahead inside d_o
    assert leader_step(wall, np.zeros(3), goal, cone).v_mps == 0.0
