"""The leader's speed scaling: eq. (5)'s phi, and the range it is taken of.

Used by Algorithm 1 (:func:`vision_transport.control.leader.leader_step`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["speed_range", "speed_scale"]


def speed_scale(rho_lo: float, d_o: float, d_t: float) -> float:
    """phi(rho_lo) of eq. (5): 1 at or beyond d_t, 0 below d_o, linear in between.

    Paper: eq. (5)
    """
    if rho_lo >= d_t:
        return 1.0
    if rho_lo < d_o:
        return 0.0
    return (rho_lo - d_o) / (d_t - d_o)


def speed_range(px, py, d2, rho_lo: float, d_o: float, cone_rad: float) -> float:
    """The range eq. (5) scales the leader's speed by, m: rho_lo itself (the paper) with
    ``cone_rad = pi`` (``leader.speed_cone_rad``) or while rho_lo < d_o; else the nearest
    point within ``cone_rad`` of dead ahead (inf if none).

    Paper: eq. (5) (an option beside it)

    In a passage of half-width h the printed law runs at phi(h) along its whole length,
    however clear the way ahead: a passage the formation must shrink for (the ``narrow``
    family) is one with h a few centimetres over d_o, where phi is 0.03-0.07. Counting
    only what is ahead, the walls of a straight passage are at h / sin(cone) or more;
    within d_o of anything the leader still stops as printed.

    Args:
        px, py, d2: the scan's points in the leader body frame and their squared ranges,
            (M,) each, m and m^2 (None for an empty scan).
        rho_lo: the nearest point's range, m. d_o: (2b)'s distance, m.
        cone_rad: the half-angle of the cone, rad.
    """
    if cone_rad >= math.pi or rho_lo < d_o or px is None:
        return rho_lo
    ahead = np.abs(np.arctan2(py, px)) <= cone_rad
    return math.sqrt(float(np.min(d2[ahead]))) if np.any(ahead) else math.inf
