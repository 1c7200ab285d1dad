"""The camera's search for a lost tag stays within the bearings the belief allows
(issue 31): the zig-zag grows out from the predicted bearing, then sweeps between the
edges of asin(n sigma / range), never round to where the leader cannot be."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vision_transport.config import load_scenario
from vision_transport.control.camera_pan import bounded_offset, search_bound, search_offset
from vision_transport.sim.simulation import Simulation


def test_bound_known_answers():
    assert search_bound(0.1, 2.0, 3.0) == pytest.approx(math.asin(0.15))
    assert search_bound(1.0, 2.0, 3.0) == math.inf  # reaches the axis: anywhere round it
    assert search_bound(0.1, 0.0, 3.0) == math.inf  # no belief
    assert search_bound(0.1, 2.0, math.inf) == math.inf
    # Unbounded, the zig-zag is the old one.
    assert [bounded_offset(k, 0.5, math.inf) for k in range(4)] == [
        search_offset(k, 0.5) for k in range(4)]
    # Bounded: out to the edge, then between the edges.
    assert [bounded_offset(k, 0.5, 1.2) for k in range(5)] == [0.5, -1.0, 1.2, -1.2, 1.2]
    # A sharp belief still sweeps one step to either side.
    assert [bounded_offset(k, 0.5, 0.01) for k in range(3)] == [0.5, -0.5, 0.5]


@given(k=st.integers(0, 200), step=st.floats(0.01, 1.5), bound=st.floats(0.0, 3.0))
def test_turning_points_never_leave_the_bound(k, step, bound):
    assert abs(bounded_offset(k, step, bound)) <= max(bound, step) + 1e-12


def _sweep(search_sigmas: float, sigma_m: float, steps: int = 600) -> tuple[float, float]:
    """The largest |pan - believed bearing| over ``steps`` steps of a search, and the
    bound the belief allows, for paper-sim's F2 with a belief 2 m ahead, rad."""
    sc = load_scenario("paper-sim", ["camera.width_px=160", "camera.height_px=120",
                                     f"camera.search_sigmas={search_sigmas}",
                                     "camera.pan_max_rad=3.1"])
    with Simulation(sc) as sim:
        agent = sim._followers[1]
        est = agent.estimator
        est._m = np.array([2.0, 0.0, 0.0])
        est._P = np.diag([sigma_m ** 2, sigma_m ** 2, 0.01])
        agent.pan_rad = 0.0
        dt = sc.scenario.dt_s
        worst = 0.0
        for _ in range(steps):
            delta = est.bearing_in_camera(agent.pan_rad, agent.camera.mount_x_m,
                                          target_x_m=float(agent.mount.t_lt[0]))
            rate = agent._search_rate(delta, dt)
            agent.pan_rad += rate * dt
            worst = max(worst, abs(delta))  # the pan's distance from the believed bearing
        bound = search_bound(est.position_sigma_m, agent._belief_range_m(), search_sigmas)
        return worst, max(bound, agent._search_step)


def test_search_stays_within_the_belief():
    worst, allowed = _sweep(3.0, sigma_m=0.2)
    assert worst <= allowed + 0.06  # one step of the sweep's rate past a turning point
    # The old, unbounded sweep swung far beyond it (the hexagon's 2.3-3.0 rad).
    old, _ = _sweep(math.inf, sigma_m=0.2)
    assert old > 2.0 * allowed
