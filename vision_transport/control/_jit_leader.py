"""The compiled leader step of ``[leader] method = "jit"`` (numba, the optional extra
``fast``).

Imported only through :mod:`.leader_compiled`, which turns a missing numba into a one-line
error. :func:`leader_step` is :func:`.leader.leader_step_python` (Algorithm 1 with the
settled extensions of :mod:`.leader`'s docstring: the goal's slow radius, eq. (5)'s speed
cone, the flag of eq. (6) and its soft minima, the boundary layers, the turn's
hysteresis, the side layer and gap steering of :mod:`.openings`) written as loops over
scalars, the same operations in the same order, so that a step is one call instead of
some forty numpy calls on a 360-point scan. Three shortcuts leave out work whose result
is known: points in order of bearing are not sorted, and not given an atan2 either, where
their cross products settle the order beyond atan2's rounding (:func:`_bearing_order`,
:func:`_opening_between`); the soft minima leave out terms below half an ulp of their
sum (:data:`SOFTMIN_CUT`). It is not bit for bit the Python step: numpy's arctan2 and exp
may differ from libm's in the last place, its sums are pairwise (these are sequential),
its small matrix products run on BLAS and Python's hypot is not libm's; the tests hold
the commands to 1e-9 and the discrete fields (branch, flag, turn, whether a gap was
steered at) to equality.

Conventions: points (M, 2) float64 in the leader's body frame (x forward, y left), m; the
constants ``c`` (:data:`N_CONSTANTS`,) float64 in the rows ``C_*``
(:func:`.leader_compiled.leader_constants` packs them); a bearing that is None in the
Python step is nan here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Rows of the constants array: LeaderParams' fields, then
#: hypot(d_t, gap_width_m) (gap steering's sight, computed by Python's hypot as the
#: Python step does), GAP_RELEASE, GAP_AIM_LAYER_RAD, GAP_FACING_COS2, GAP_HOLD_FACING_COS2.
(C_V, C_W, C_D_O, C_D_T, C_PREDICT, C_DEADBAND, C_TOLERANCE, C_SLOW, C_SGN, C_FLAG_LAYER,
 C_DIST_LAYER, C_GOAL_LAYER, C_HYSTERESIS, C_TURN_RADIUS, C_SIDE_LAYER, C_GAP_WIDTH,
 C_SOFTMIN, C_CONE, C_GAP_SIGHT, C_GAP_RELEASE, C_AIM_LAYER, C_FACING_COS2,
 C_HOLD_COS2) = range(23)
N_CONSTANTS = 23
#: Rows of the out array of :func:`leader_step` (the fields of
#: :class:`.leader.LeaderCommand` but ``wait``).
(O_V, O_W, O_BRANCH, O_RHO, O_ALPHA_LO, O_ALPHA_G, O_FLAG, O_DIST_G, O_TURN, O_WEIGHT,
 O_GAP) = range(11)
N_OUT = 11


@njit(cache=True, nogil=True)
def _wrap(a):
    """wrap_angle of :mod:`.geometry`: to (-pi, pi] (numba's float % is Python's)."""
    r = (math.pi - a) % (2.0 * math.pi)
    return -(r - math.pi)


@njit(cache=True, nogil=True)
def _sat01(x):
    return min(1.0, max(0.0, x))


@njit(cache=True, nogil=True)
def _out(v, w, branch, rho, alpha_lo, alpha_g, flag, dist_g, turn, weight, gap):
    """The command as one array (rows ``O_*``): every returned object costs a box."""
    out = np.empty(N_OUT)
    out[O_V], out[O_W], out[O_BRANCH], out[O_RHO] = v, w, branch, rho
    out[O_ALPHA_LO], out[O_ALPHA_G], out[O_FLAG], out[O_DIST_G] = alpha_lo, alpha_g, flag, dist_g
    out[O_TURN], out[O_WEIGHT], out[O_GAP] = turn, weight, gap
    return out


@njit(cache=True, nogil=True)
def _clear_sine(pts, d2, a, b):
    """The cross product a x b of points a and b (|a| |b| the sine of the turn from a's
    bearing to b's) where that sine is over 1e-9 in magnitude, else 0: beyond it no
    rounding of atan2 (1e-16 rad) nor of the product can reverse the two bearings' order."""
    cross = pts[a, 0] * pts[b, 1] - pts[a, 1] * pts[b, 0]
    return cross if cross * cross > 1e-18 * d2[a] * d2[b] else 0.0


@njit(cache=True, nogil=True)
def _bearing_order(pts, d2, idx):
    """np.argsort(atan2(y, x) of the points ``idx``, kind="stable"). Where each point is
    clearly (:func:`_clear_sine`) counterclockwise of the one before and no step passes
    bearing pi, as a scan's beams are, that is the identity, found without an atan2 (20 ns
    a point, most of a step); else the bearings are computed and sorted."""
    n = idx.shape[0]
    for k in range(n - 1):
        a, b = idx[k], idx[k + 1]
        # Counterclockwise from y > 0 to y < 0 crosses bearing pi; a point on the x axis
        # behind is at pi or -pi by the sign of its zero.
        wraps = pts[a, 1] > 0.0 and pts[b, 1] < 0.0
        behind = ((pts[a, 1] == 0.0 and pts[a, 0] <= 0.0)
                  or (pts[b, 1] == 0.0 and pts[b, 0] <= 0.0))
        if wraps or behind or not _clear_sine(pts, d2, a, b) > 0.0:
            keys = np.empty(n)
            for m in range(n):
                keys[m] = math.atan2(pts[idx[m], 1], pts[idx[m], 0])
            return np.argsort(keys, kind="mergesort")  # stable, as numpy's "stable"
    return np.arange(n)


@njit(cache=True, nogil=True)
def _speed_range(pts, d2, rho, d_o, cone):
    """:func:`.leader_speed.speed_range`: rho_lo, or the nearest point within ``cone`` of
    dead ahead (inf if none), m."""
    if cone >= math.pi or rho < d_o or pts.shape[0] == 0:
        return rho
    best = math.inf
    for m in range(pts.shape[0]):
        if abs(math.atan2(pts[m, 1], pts[m, 0])) <= cone and d2[m] < best:
            best = d2[m]
    return math.sqrt(best)


@njit(cache=True, nogil=True)
def _speed_scale(r, d_o, d_t):
    """:func:`.leader_speed.speed_scale`: phi of eq. (5)."""
    if r >= d_t:
        return 1.0
    if r < d_o:
        return 0.0
    return (r - d_o) / (d_t - d_o)


#: The soft minima leave out the points more than SOFTMIN_CUT temperatures beyond the
#: minimum: each such term of the sum is below e^-50 = 2e-22 of the minimum's own (1),
#: under half an ulp of the sum, so that adding it would change nothing (or a scan's
#: worth of them, less than the sum's rounding), and a step saves 5 us of exp and sqrt.
SOFTMIN_CUT = 50.0


@njit(cache=True, nogil=True)
def _softmin(q, aa, lo, tau):
    """:func:`.leader._softmin` of the ranges r = sqrt(max(q + aa, 0)) (q (M,), m^2;
    ``aa`` m^2), whose minimum is ``lo`` (sqrt is monotone: rho_lo, rho^), m."""
    bound = lo + SOFTMIN_CUT * tau
    bound2 = bound * bound * (1.0 + 1e-9)  # r <= bound is within, whatever the rounding
    total = 0.0
    for k in range(q.shape[0]):
        if q[k] + aa <= bound2:
            total += math.exp((lo - math.sqrt(max(q[k] + aa, 0.0))) / tau)
    return lo - tau * math.log(total)


@njit(cache=True, nogil=True)
def _avoid_weight(d2, pred, a, rho, rho_hat, c):
    """:func:`.leader._avoid_weight`: (1 - lambda) mu of the layered law."""
    lam = 0.0
    if a > 0.0:  # with v = 0 eq. (6) predicts no motion: avoidance in full
        tau = c[C_SOFTMIN]
        approach = rho_hat - rho
        if tau > 0.0:  # :func:`.leader._soft_approach`: r^ = sqrt(max(pred + a^2, 0))
            approach = _softmin(pred, a * a, rho_hat, tau) - _softmin(d2, 0.0, rho, tau)
        lam = _sat01(approach / (a * c[C_FLAG_LAYER]))
    mu = _sat01((c[C_D_T] - rho) / c[C_DIST_LAYER])
    return (1.0 - lam) * mu


@njit(cache=True, nogil=True)
def _opening_between(pts, d2, kl, kr, width):
    """:func:`.openings.opening_between`: an opening at least ``width`` wide between
    consecutive points (by bearing) of the sector from point ``kr`` (y < 0) to point
    ``kl`` (y > 0) through the front."""
    M = pts.shape[0]
    lo, hi = math.atan2(pts[kr, 1], pts[kr, 0]), math.atan2(pts[kl, 1], pts[kl, 0])
    sel = np.empty(M, dtype=np.int64)
    n = 0
    for m in range(M):
        # lo <= bearing <= hi: on kl's side not counterclockwise of kl, on kr's side not
        # clockwise of kr; atan2 only where the sine cannot tell.
        y = pts[m, 1]
        side = 0.0
        if y > 0.0:
            side = -_clear_sine(pts, d2, kl, m)
        elif y < 0.0:
            side = _clear_sine(pts, d2, kr, m)
        if side == 0.0:
            b = math.atan2(y, pts[m, 0])
            inside = b >= lo and b <= hi
        else:
            inside = side > 0.0
        if inside:
            sel[n] = m
            n += 1
    if n < 2:
        return False
    sel = sel[:n]
    order = _bearing_order(pts, d2, sel)
    top = -math.inf
    for k in range(n - 1):
        a, b = sel[order[k]], sel[order[k + 1]]
        gx, gy = pts[b, 0] - pts[a, 0], pts[b, 1] - pts[a, 1]
        top = max(top, gx * gx + gy * gy)
    return top >= width * width


@njit(cache=True, nogil=True)
def _side_blend(pts, d2, layer, min_gap):
    """:func:`.openings.side_blend`: (rho_L - rho_R) / layer between two obstacles with an
    opening of ``min_gap`` between them, else nan (the printed side rule)."""
    kl = kr = -1
    for m in range(pts.shape[0]):  # the first of the nearest, as numpy's argmin
        if pts[m, 1] > 0.0 and (kl < 0 or d2[m] < d2[kl]):
            kl = m
        elif pts[m, 1] < 0.0 and (kr < 0 or d2[m] < d2[kr]):
            kr = m
    if kl < 0 or kr < 0:
        return math.nan
    diff = math.sqrt(d2[kl]) - math.sqrt(d2[kr])
    if abs(diff) >= layer:
        return math.nan  # the printed turn, the blend's value there too
    if not _opening_between(pts, d2, kl, kr, min_gap):
        return math.nan
    return diff / layer


@njit(cache=True, nogil=True)
def _aim_through(sx, sy, i, j, ex, ey, mx, my, length2, d_t, depth):
    """:func:`.openings._aim_through`: the bearing of the point d_t beyond the opening's
    middle along its normal away from the leader, rad; nan where a point between the
    edges stands within ``depth`` of the chord or the aim point is not ahead."""
    length = math.sqrt(length2)
    nx, ny = ey / length, -ex / length
    if nx * mx + ny * my < 0.0:
        nx, ny = -nx, -ny
    if j > i + 1:
        lo = math.inf
        for k in range(i + 1, j):
            lo = min(lo, (sx[k] - sx[i]) * nx + (sy[k] - sy[i]) * ny)
        if lo <= depth:
            return math.nan  # something between the edges stands in the opening
    ax, ay = mx + d_t * nx, my + d_t * ny
    if ax <= 0.0:
        return math.nan
    return math.atan2(ay, ax)


@njit(cache=True, nogil=True)
def _near_in_bearing(pts, d2, sight):
    """(x (n,), y (n,)) of the points within ``sight`` in front (x > 0), in order of
    bearing (stable: ties keep the scan's order), as :func:`.openings.find_gap` takes
    them."""
    M = pts.shape[0]
    idx = np.empty(M, dtype=np.int64)
    n = 0
    s2 = sight * sight
    for m in range(M):
        if d2[m] <= s2 and pts[m, 0] > 0.0:
            idx[n] = m
            n += 1
    idx = idx[:n]
    order = _bearing_order(pts, d2, idx)
    sx, sy = np.empty(n), np.empty(n)
    for k in range(n):
        sx[k], sy[k] = pts[idx[order[k]], 0], pts[idx[order[k]], 1]
    return sx, sy


@njit(cache=True, nogil=True)
def _find_gap(pts, d2, d_t, width, alpha_g, sight, depth, prefer, facing_cos2):
    """:func:`.openings.find_gap`: the bearing of the aim point of the opening gap
    steering takes, rad (nan: none; ``prefer`` nan: choose by the goal's bearing)."""
    sx, sy = _near_in_bearing(pts, d2, sight)
    n = sx.shape[0]
    if n < 2:
        return math.nan
    finite = not math.isinf(depth)
    jump = np.empty(n - 1, dtype=np.bool_)  # :func:`.openings._edge_pairs`
    for k in range(n - 1):
        gx, gy = sx[k + 1] - sx[k], sy[k + 1] - sy[k]
        jump[k] = gx * gx + gy * gy > depth * depth
    w2 = width * width
    target = alpha_g if math.isnan(prefer) else prefer
    best, best_err, found = math.nan, math.inf, False
    # The pairs in numpy's order: right edges i ascending, then left edges j ascending.
    for i in range(n - 1):
        if finite and not jump[i]:
            continue
        for j in range(i + 1, n if finite else i + 2):
            if finite and not jump[j - 1]:
                continue
            ex, ey = sx[j] - sx[i], sy[j] - sy[i]
            length2 = ex * ex + ey * ey
            mx, my = 0.5 * (sx[i] + sx[j]), 0.5 * (sy[i] + sy[j])
            cross = ex * my - ey * mx
            mid2 = mx * mx + my * my
            if not (length2 > w2 and cross * cross >= facing_cos2 * length2 * mid2):
                continue
            aim = _aim_through(sx, sy, i, j, ex, ey, mx, my, length2, d_t, depth)
            if math.isnan(aim) or abs(_wrap(aim - alpha_g)) >= 0.5 * math.pi:
                continue
            err = abs(_wrap(aim - target))
            if not found or err < best_err:
                best, best_err, found = aim, err, True
    return best


@njit(cache=True, nogil=True)
def _avoid_turn(pts, d2, rho, turn, alpha_g, prev_gap, prev_aim, c):
    """:func:`.leader._avoid_turn`: (omega_avoid rad/s, the aim's bearing rad or nan)."""
    w_t, d_o, d_t = c[C_W], c[C_D_O], c[C_D_T]
    w_avoid = turn * w_t
    gap = math.nan
    if c[C_GAP_WIDTH] > 0.0:
        # Hysteresis on the width, the sight, the choice and the facing (:mod:`.leader`).
        hold = c[C_GAP_RELEASE] if prev_gap else 1.0
        gap = _find_gap(pts, d2, d_t, c[C_GAP_WIDTH] * hold, alpha_g,
                        c[C_GAP_SIGHT] / hold, d_o, prev_aim if prev_gap else math.nan,
                        c[C_HOLD_COS2] if prev_gap else c[C_FACING_COS2])
    steer = not math.isnan(gap)
    hand = 1.0
    if steer:  # handed back to the side rule from the guidance clearance down to d_o
        span = d_t - 2.0 * c[C_V] / w_t - d_o
        hand = _sat01((rho - d_o) / span) if span > 0.0 else (1.0 if rho > d_o else 0.0)
    if (not steer or hand < 1.0) and c[C_SIDE_LAYER] > 0.0:
        side = _side_blend(pts, d2, c[C_SIDE_LAYER], 2.0 * d_o)
        if not math.isnan(side):
            w_avoid = side * w_t
    if steer:
        w_gap = w_t * max(-1.0, min(1.0, gap / c[C_AIM_LAYER]))
        w_avoid += hand * (w_gap - w_avoid)
    return w_avoid, gap


@njit(cache=True, nogil=True)
def _goal_turn(v, alpha_g, dist_g, c):
    """:func:`.leader._goal_turn`: omega_goal of the layered law, rad/s."""
    w_max = c[C_W]
    radius = c[C_TURN_RADIUS]
    if radius > 0.0 and dist_g > 2.0 * radius:  # off near the goal, where v slows to 0
        w_max = min(w_max, v / radius)
    return w_max * max(-1.0, min(1.0, alpha_g / c[C_GOAL_LAYER]))


@njit(cache=True, nogil=True)
def _printed(v, turn, rho, alpha_lo, alpha_g, flag, dist_g, c):
    """:func:`.leader._printed_branches`: branches 1-4 as printed, with the dead band."""
    w_t = c[C_W]
    w_goal = 0.0 if abs(alpha_g) <= c[C_DEADBAND] else math.copysign(w_t, alpha_g)
    if rho > c[C_D_T]:
        return _out(v, w_goal, 1, rho, alpha_lo, alpha_g, flag, dist_g, 0, 0.0, math.nan)
    if flag > 0:
        return _out(v, w_goal, 2, rho, alpha_lo, alpha_g, flag, dist_g, turn, 0.0, math.nan)
    return _out(v, turn * w_t, 3 if turn > 0 else 4, rho, alpha_lo, alpha_g, flag, dist_g,
                turn, 1.0, math.nan)


@njit(cache=True, nogil=True)
def leader_step(pts, x, y, th, gx, gy, c, prev_turn, prev_gap, prev_aim):
    """:func:`.leader.leader_step_python` in one call: the speed scaling of eq. (5), the
    flag of eq. (6) and the four branches (blended across their switching surfaces
    unless ``c[C_SGN]``).

    Paper: Algorithm 1, eq. (6)

    Args:
        pts: obstacle points in the body frame, (M, 2) float64, m; M may be 0.
        x, y, th: the leader's odometry pose in G, m, m, rad. gx, gy: the goal in G, m.
        c: the constants, (N_CONSTANTS,) (rows ``C_*``).
        prev_turn: the previous command's turn. prev_gap: 1 if it steered through an
            opening, else 0. prev_aim: its aim's bearing, rad (nan: None).

    Returns:
        out (N_OUT,) float64 in the rows ``O_*``: branch, flag and turn as floats,
        rho_lo inf without points, the gap's aim nan without one.
    """
    dxg, dyg = gx - x, gy - y
    dist_g = math.hypot(dxg, dyg)
    alpha_g = _wrap(math.atan2(dyg, dxg) - th)  # Algorithm 1, line 3
    M = pts.shape[0]
    d2 = np.empty(M)
    k = 0
    for m in range(M):
        d2[m] = pts[m, 0] * pts[m, 0] + pts[m, 1] * pts[m, 1]
        if d2[m] < d2[k]:  # the first of the nearest, as numpy's argmin
            k = m
    rho, alpha_lo = math.inf, 0.0
    if M > 0:
        rho, alpha_lo = math.sqrt(d2[k]), math.atan2(pts[k, 1], pts[k, 0])
    d_o, d_t = c[C_D_O], c[C_D_T]
    v = _speed_scale(_speed_range(pts, d2, rho, d_o, c[C_CONE]), d_o, d_t) * c[C_V]
    a = c[C_PREDICT] * v
    # eq. (6) along the body x axis: ||p - p^||^2 - a^2 = d2 - 2 a x (empty scan: F = 1).
    pred = np.empty(M)
    rho_hat, flag = rho, 1
    if M > 0:
        lo = math.inf
        for m in range(M):
            pred[m] = d2[m] - (2.0 * a) * pts[m, 0]
            lo = min(lo, pred[m])
        rho_hat = math.sqrt(max(lo + a * a, 0.0))
        s = rho_hat - rho
        flag = (1 if s > 0.0 else 0) - (1 if s < 0.0 else 0)
    if dist_g <= c[C_TOLERANCE]:
        return _out(0.0, 0.0, 0, rho, alpha_lo, alpha_g, flag, dist_g, 0, 0.0, math.nan)
    if c[C_SLOW] > 0.0 and dist_g < c[C_SLOW]:
        v *= dist_g / c[C_SLOW]
    layer = c[C_SGN] == 0.0
    turn = 0
    if rho <= d_t:  # :func:`.leader._avoid_sign`
        turn = 1 if alpha_lo < 0.0 else -1
        if (layer and prev_turn != 0 and turn != prev_turn
                and abs(alpha_lo) < c[C_HYSTERESIS]):
            turn = prev_turn
    if not layer:
        return _printed(v, turn, rho, alpha_lo, alpha_g, flag, dist_g, c)
    w_goal = _goal_turn(v, alpha_g, dist_g, c)
    if rho > d_t or dist_g < rho:  # the disc of radius rho_lo is free and holds the goal
        return _out(v, w_goal, 1, rho, alpha_lo, alpha_g, flag, dist_g, 0, 0.0, math.nan)
    w_avoid, gap = _avoid_turn(pts, d2, rho, turn, alpha_g, prev_gap != 0, prev_aim, c)
    weight = _avoid_weight(d2, pred, a, rho, rho_hat, c)
    w = w_goal + weight * (w_avoid - w_goal)
    branch = 2 if weight < 0.5 else (3 if turn > 0 else 4)  # the one that dominates
    return _out(v, w, branch, rho, alpha_lo, alpha_g, flag, dist_g, turn, weight, gap)
