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


def search_offset(k: int, step_rad: float) -> float:
    """Offset of the k-th turning point (k = 0, 1, ...) of the search zig-zag from the
    predicted bearing: +step, -2 step, +3 step, ..., rad.

    The camera sweeps out from where the leader should be, to one side and then further to
    the other, so a belief that is a little off is corrected first and a belief that is far
    off is still swept in the end (bounded by the pan limit the caller clips to).
    """
    return (k + 1) * step_rad * (1.0 if k % 2 == 0 else -1.0)


def search_pan_rate(pan: float, target: float, rate_max: float, dt: float) -> float:
    """Pan rate toward ``target`` (rad) at ``rate_max`` (rad/s), landing on it within one
    step of ``dt`` s instead of overshooting."""
    if dt <= 0.0:
        return 0.0
    return min(max((target - pan) / dt, -rate_max), rate_max)
