"""Normal tracking law of Section IV-A (after X.Y.2015) and its velocity-bound check.

Errors are in the follower's body frame: (x_e, y_e) is the position of the desired pose
^iO_i^d and theta_e = theta_i^d - theta_i its heading (wrapped to (-pi, pi]):

    v^n = v_r + c1 x_e / sqrt(1 + x_e^2 + y_e^2)
    w^n = w_r + c2 v_r (y_e cos(theta_e/2) - x_e sin(theta_e/2)) / sqrt(1 + x_e^2 + y_e^2)
              + c3 sin(theta_e/2)

The correction terms are bounded by c1 and c2 |v_r| + c3, so |v| <= |v_r| + c1 and
|w| <= |w_r| + c2 |v_r| + c3 (the paper's check uses v~ + w~|q| for |v_r|).
"""

from __future__ import annotations

import math


def normal_control(x_e: float, y_e: float, theta_e: float, v_r: float, omega_r: float,
                   c1: float, c2: float, c3: float) -> tuple[float, float]:
    """(v^n, omega^n) of the normal tracking process, m/s and rad/s.

    Paper: Section IV-A
    """
    root = math.sqrt(1.0 + x_e * x_e + y_e * y_e)
    half = 0.5 * theta_e
    sh, ch = math.sin(half), math.cos(half)
    v = v_r + c1 * x_e / root
    w = omega_r + c2 * v_r * (y_e * ch - x_e * sh) / root + c3 * sh
    return v, w


def step_bound_ok(v_r: float, omega_r: float, c1: float, c2: float, c3: float,
                  v_bar: float, omega_bar: float) -> bool:
    """Whether this step's reference keeps the law inside the velocity box whatever the
    errors are.

    |v_r| + c1 <= v_bar and |omega_r| + c2 |v_r| + c3 <= omega_bar.
    """
    av = abs(v_r)
    return av + c1 <= v_bar and abs(omega_r) + c2 * av + c3 <= omega_bar


def check_tracking_bounds(v_tilde: float, omega_tilde: float, q_max: float, c1: float,
                          c2: float, c3: float, v_bar: float, omega_bar: float) -> list[str]:
    """Section IV-A design check: v~ + w~|q| + c1 <= v_bar and w~ + c2 v~ + c3 <= w_bar.

    Paper: Section IV-A

    The second uses c2 (v~ + w~|q|), the true bound of |v_r|; the paper prints c2 v~.

    Args:
        q_max: the largest |q| of the followers, m.

    Returns:
        One message per failing inequality; empty if both hold.
    """
    msgs: list[str] = []
    vr = v_tilde + omega_tilde * abs(q_max)
    if vr + c1 > v_bar:
        msgs.append(f"v~ + omega~|q| + c1 = {vr + c1:.4g} m/s exceeds v_bar = {v_bar:.4g} m/s")
    wr = omega_tilde + c2 * vr + c3
    if wr > omega_bar:
        msgs.append(f"omega~ + c2 (v~ + omega~|q|) + c3 = {wr:.4g} rad/s exceeds "
                    f"omega_bar = {omega_bar:.4g} rad/s")
    return msgs
