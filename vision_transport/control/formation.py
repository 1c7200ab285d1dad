"""Formation bookkeeping: slots, neighbour sets N_i and Q_i, polygon edges, desired distances.

Robots are numbered 0 (the leader), 1..n_f (the followers). Follower k's desired
curvilinear displacement behind the leader is (s_k, q_k) (s along the path, q to the left,
metres); on a straight path it stands at (-s_k, q_k) in the leader's frame. That array of
slots is built in exactly one place, :func:`formation_slots`; everything else here (and
the agents and the evaluation) derives from it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["desired_distances", "desired_offset", "desired_pair_distances", "follower_links",
           "formation_slots", "neighbour_robots", "polygon_edges", "polygon_neighbours"]


def formation_slots(sq) -> np.ndarray:
    """Every robot's slot in the leader frame on a straight path, (n_f + 1, 2), m.

    Paper: Section III-B

    Row 0 is the leader at (0, 0); row k is follower k at (-s_k, q_k), i.e. its desired
    curvilinear displacement c^d = (s, q) read as a position (the paper's c equals p when
    the robots move forward without rotation).

    Args:
        sq: (n_f, 2) desired curvilinear displacements (s_k, q_k) of the followers, m.
    """
    sq = np.asarray(sq, dtype=float).reshape(-1, 2)
    return np.vstack([[0.0, 0.0], np.column_stack([-sq[:, 0], sq[:, 1]])])


def neighbour_robots(n_followers: int, i: int) -> list[int]:
    """Robot indices of N_i = R minus {i} in the order neighbour arrays use: leader 0,
    then the other followers by index.

    Paper: Section II-A

    Args:
        n_followers: n_f.
        i: the follower, 1-based.
    """
    return [r for r in range(n_followers + 1) if r != i]


def desired_pair_distances(sq) -> np.ndarray:
    """||c_i^d - c_j^d|| for every robot pair, (n_f + 1, n_f + 1), m, robot 0 the leader:
    the desired distances that scale (2a)'s bounds, between the slots of
    :func:`formation_slots` (0 on the diagonal).

    Args:
        sq: (n_f, 2) desired curvilinear displacements (s_k, q_k), m.
    """
    c = formation_slots(sq)
    return np.linalg.norm(c[:, None, :] - c[None, :, :], axis=-1)


def desired_offset(sq, i: int, r: int) -> np.ndarray:
    """Robot r's desired position seen from follower i on a straight path, (2,), m.

    The slot of r minus the slot of i (:func:`formation_slots`), in the leader frame, which
    on a straight path is also follower i's body frame; robot 0 is the leader.

    Args:
        sq: (n_f, 2) desired curvilinear displacements (s_k, q_k), m.
        i: the follower, 1-based. r: any robot index (0 = leader).
    """
    c = formation_slots(sq)
    return c[r] - c[i]


def desired_distances(sq, i: int) -> np.ndarray:
    """||^i c_j^d|| for j in N_i (leader first), (n_f,), m: the desired distances that
    scale the formation bounds (:func:`~.constraint_set.formation_scale_2a`).

    Args:
        sq: (n_f, 2) desired curvilinear displacements (s_k, q_k) of the followers behind
            the leader (see :func:`formation_slots`), m.
        i: the follower, 1-based.
    """
    c = formation_slots(sq)
    nb = neighbour_robots(c.shape[0] - 1, i)
    return np.hypot(*(c[nb] - c[i]).T)


def polygon_neighbours(desired_xy) -> list[tuple[int, int]]:
    """Q_j of every robot: its two neighbours on the formation polygon.

    Paper: Section II-B

    Args:
        desired_xy: (n, 2) desired positions, index 0 the leader, m
            (e.g. :func:`formation_slots`).

    Returns:
        For every robot index k, (previous, next) robot indices on the polygon ordered by
        angle about the centroid of the desired positions (counter-clockwise).
    """
    p = np.asarray(desired_xy, dtype=float).reshape(-1, 2)
    n = p.shape[0]
    if n < 2:
        return [(0, 0)] * n
    rel = p - p.mean(axis=0)
    order = list(np.argsort(np.arctan2(rel[:, 1], rel[:, 0]), kind="stable"))
    pos = {int(r): k for k, r in enumerate(order)}
    return [(int(order[(pos[k] - 1) % n]), int(order[(pos[k] + 1) % n])) for k in range(n)]


def polygon_edges(sq) -> list[tuple[int, int]]:
    """The edges L_ij of the formation polygon as robot-index pairs (a, b), a < b, sorted
    and unique (one edge for a leader and a single follower).

    The edges whose distance to obstacles the link constraint keeps above d_l
    (:func:`~.constraint_set.link_distance_2d`); evaluation code checks it on truth.

    Args:
        sq: (n_f, 2) desired curvilinear displacements (s_k, q_k), m.
    """
    edges = set()
    for k, pair in enumerate(polygon_neighbours(formation_slots(sq))):
        for j in pair:
            if int(j) != k:
                edges.add((min(k, int(j)), max(k, int(j))))
    return sorted(edges)


def follower_links(sq, i: int) -> tuple[int, ...]:
    """Q_i of follower i as sorted indices into its neighbour array (leader first).

    Args:
        sq: (n_f, 2) desired curvilinear displacements (s_k, q_k), m.
        i: the follower, 1-based.
    """
    c = formation_slots(sq)
    a, b = polygon_neighbours(c)[i]
    nb = neighbour_robots(c.shape[0] - 1, i)
    return tuple(sorted({nb.index(a), nb.index(b)}))
