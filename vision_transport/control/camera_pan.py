"""Active camera tracking of the leader (Algorithm 2, line 1-2).

omega_c = k_c (delta - delta_c sgn(delta)) when |delta| > delta_c, else 0, where delta is
the leader's bearing from the optical axis (rad, positive = leader left). The paper prints
``sgn(delta_i - delta_c)``; that is a typo (it would not be odd in delta), DESIGN.md uses
``sgn(delta_i)``. The pan motor has a rate limit and a pan-angle limit.

Law variants (``camera.law``): ``"paper"`` is the law above; ``"feedforward"`` adds the
rate of the leader's bearing in the follower's body frame predicted from the relative
pose, the leader's broadcast velocities and the follower's own (:func:`bearing_rate`),
so that the bearing does not drift while it sits inside the dead zone and the feedback
only corrects what the prediction misses (:func:`pan_rate_feedforward`). The paper's law
lets the bearing drift to delta_c before it reacts, and with delta_c close to the half
field of view a turn carries the tag out of the image first.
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


def search_bound(sigma_m: float, range_m: float, n_sigma: float) -> float:
    """Half-width of the bearings where the leader can be, rad: the bearing of a point
    ``n_sigma`` x ``sigma_m`` (the belief's 1-sigma position radius) off the believed one
    at ``range_m`` from the pan axis, asin(n sigma / range); unbounded (inf) once that
    reaches the axis (the leader may then be anywhere round it), for a range of 0 or
    less (no belief) and for n_sigma = inf.

    The search zig-zag (:func:`search_offset`) is clipped to it (:func:`bounded_offset`):
    a camera that sweeps where the leader cannot be loses the time it needs to find it.
    """
    if not math.isfinite(n_sigma) or range_m <= 0.0:
        return math.inf
    ratio = n_sigma * max(sigma_m, 0.0) / range_m
    return math.inf if ratio >= 1.0 else math.asin(ratio)


def bounded_offset(k: int, step_rad: float, bound_rad: float) -> float:
    """The k-th turning point of the search zig-zag (:func:`search_offset`) clipped to
    +-max(bound, step), rad: the sweep grows out from the predicted bearing until it
    spans the bearings the belief allows, then sweeps between their edges. The floor of
    one step keeps a sweep that covers the field of view's width when the belief is
    sharp (the tag is then hidden, not misplaced)."""
    b = max(bound_rad, step_rad)
    return min(b, max(-b, search_offset(k, step_rad)))


def search_pan_rate(pan: float, target: float, rate_max: float, dt: float) -> float:
    """Pan rate toward ``target`` (rad) at ``rate_max`` (rad/s), landing on it within one
    step of ``dt`` s instead of overshooting."""
    if dt <= 0.0:
        return 0.0
    return min(max((target - pan) / dt, -rate_max), rate_max)


#: ``camera.law`` values.
CAMERA_LAWS = ("paper", "feedforward")


def bearing_rate(rel_pose, mount_x: float, target_x: float, v_l: float, omega_l: float,
                 v_f: float, omega_f: float) -> float:
    """d/dt of the bearing phi = atan2(y_p, x_p - mount_x) of a leader point p in the
    follower's body frame, rad/s, for unicycle motion of both robots.

    Paper: Section III-B (the camera-tracking law's bearing delta = phi - psi)

    Args:
        rel_pose: the leader's pose (x, y, theta) in the follower body frame, (3,), m, rad.
        mount_x: the pan axis ahead of the follower's centre, m.
        target_x: the point aimed at along the leader's x axis (``-panel offset`` for the
            back tag), m.
        v_l, omega_l: the leader's velocities, m/s and rad/s.
        v_f, omega_f: the follower's own, m/s and rad/s.

    Returns:
        (x' y_dot - y x_dot) / (x'^2 + y^2) with x' = x_p - mount_x and
        p_dot = R(theta)(v_l + omega_l x target) - (v_f, 0) - omega_f x p (the follower
        frame rotates at omega_f); 0 at the pan axis itself.
    """
    x, y, th = float(rel_pose[0]), float(rel_pose[1]), float(rel_pose[2])
    c, s = math.cos(th), math.sin(th)
    px, py = x + target_x * c, y + target_x * s
    # Velocity of p in G rotated into the follower frame (leader's translation and the
    # target offset's rotation), then the follower frame's own motion.
    vx = v_l * c - omega_l * target_x * s - v_f + omega_f * py
    vy = v_l * s + omega_l * target_x * c - omega_f * px
    xp = px - mount_x
    d2 = xp * xp + py * py
    if d2 < 1e-12:
        return 0.0
    return (xp * vy - py * vx) / d2


def pan_rate_feedforward(delta: float, delta_c: float, k_c: float, rate_max: float,
                         bearing_rate_radps: float) -> float:
    """The ``feedforward`` law: ``bearing_rate_radps`` plus the paper's law
    (:func:`pan_rate` without its clip), clipped to [-rate_max, rate_max], rad/s.

    Paper: Section III-B (extended; module docstring)
    """
    rate = bearing_rate_radps + pan_rate(delta, delta_c, k_c, math.inf)
    return min(max(rate, -rate_max), rate_max)
