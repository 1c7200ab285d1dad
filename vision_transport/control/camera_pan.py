"""Active camera tracking of the leader (Algorithm 2, line 1-2).

omega_c = k_c (delta - delta_c sgn(delta)) when |delta| > delta_c, else 0, where delta is
the leader's bearing from the optical axis (rad, positive = leader left). The paper prints
``sgn(delta_i - delta_c)``; that is a typo (it would not be odd in delta), DESIGN.md uses
``sgn(delta_i)``. The pan motor has a rate limit and a pan-angle limit.
"""

from __future__ import annotations

import math


def pan_rate(delta: float, delta_c: float, k_c: float, rate_max: float) -> float:
    """Pan rate command omega_c, rad/s, clipped to [-rate_max, rate_max].

    Paper: Section III-B

    Args:
        delta: bearing of the leader in the camera frame, rad (positive left).
        delta_c: dead zone, rad (>= 0). k_c: gain, 1/s. rate_max: motor rate limit, rad/s.
    """
    if abs(delta) <= delta_c:
        return 0.0
    rate = k_c * (delta - math.copysign(delta_c, delta))
    return min(max(rate, -rate_max), rate_max)


def pan_integrate(pan: float, rate: float, dt: float, pan_max: float) -> float:
    """Pan angle after dt seconds at ``rate`` (rad/s), clamped to [-pan_max, pan_max] rad."""
    return min(max(pan + rate * dt, -pan_max), pan_max)
