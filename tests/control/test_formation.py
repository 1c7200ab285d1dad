"""Formation bookkeeping: slots, offsets, polygon edges."""

from __future__ import annotations

import numpy as np

from vision_transport.control.formation import (
    desired_distances,
    desired_offset,
    follower_links,
    formation_slots,
    neighbour_robots,
    polygon_edges,
    polygon_neighbours,
)

SQ = [[1, -1], [1, 1], [2, 0]]


def test_formation_slots():
    c = formation_slots(SQ)
    np.testing.assert_array_equal(c, [[0, 0], [-1, -1], [-1, 1], [-2, 0]])
    assert c.dtype == float and formation_slots(np.zeros((0, 2))).shape == (1, 2)


def test_desired_offset_is_slot_difference():
    c = formation_slots(SQ)
    for i in (1, 2, 3):
        for r in range(4):
            off = desired_offset(SQ, i, r)
            assert off.shape == (2,)
            np.testing.assert_array_equal(off, c[r] - c[i])
    np.testing.assert_array_equal(desired_offset(SQ, 1, 0), [1.0, 1.0])  # the leader
    # desired_distances are the norms of the offsets to N_i
    for i in (1, 2, 3):
        d = [np.hypot(*desired_offset(SQ, i, r)) for r in neighbour_robots(3, i)]
        np.testing.assert_allclose(desired_distances(SQ, i), d)


def test_polygon_edges():
    assert polygon_edges(SQ) == [(0, 1), (0, 2), (1, 3), (2, 3)]
    assert polygon_edges([[1.0, 0.0]]) == [(0, 1)]
    # consistent with every follower's Q_i
    edges = set(polygon_edges(SQ))
    for i in (1, 2, 3):
        nb = neighbour_robots(3, i)
        for k in follower_links(SQ, i):
            assert (min(i, nb[k]), max(i, nb[k])) in edges
    nbs = polygon_neighbours(formation_slots(SQ))
    assert {tuple(sorted((k, j))) for k, p in enumerate(nbs) for j in p} == edges
