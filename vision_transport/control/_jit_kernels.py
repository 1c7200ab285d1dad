"""The compiled kernels of ``method="jit"`` (numba, the optional extra ``fast``).

Imported only through :mod:`._jit_terms`, which turns a missing numba into a one-line
error. Each kernel is the same arithmetic as the fast path of :mod:`._fast_terms` (and
:func:`._psi_tau.psi_tau_floats`, :func:`.guard_merit.guard_merit`) written as loops over
scalars (the expression rows on the interval-program interpreter of
:mod:`._jit_intervals`), so that a follower step costs a few calls instead of about a
hundred numpy calls on arrays of 3 to 360 elements. It is not bit-for-bit the fast path:
numpy's matrix products run on BLAS, which fuses multiply-adds; these loops round every
product. Both agree with the reference implementation to rounding (the tests hold them to
1e-9).

Conventions: neighbours (n, 2) and obstacle points (M, 2) in the follower's body frame,
m; ``sign`` (K,) is +1 for a lower and -1 for an upper bound of the K = 4 + R
distance-type rows (scale lower/upper, robot distance, sensor range, expression rows),
``sbound`` (K, n) sign * bound; ``E`` (R, 3n) the expression rows' values at
[d, d - h, d + h] (main pass) or (R, n) at d (prediction).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vision_transport.control._jit_intervals import expression_rows, min_nan


@njit(cache=True, nogil=True)
def _obstacle_terms(obs, nb, link_idx, x, y, th):
    """(rho_o, g_o x, g_o y, rho_l, g_l x, g_l y): the nearest obstacle point and the
    link distance (2d) over the M points, with the points and the neighbours moved to the
    frame of (x, y, th) (0, 0, 0: as they are). Empty: inf and zero gradients."""
    M = obs.shape[0]
    L = link_idx.shape[0]
    if M == 0:
        return math.inf, 0.0, 0.0, math.inf, 0.0, 0.0
    c, s = math.cos(th), math.sin(th)
    # The frame as it is (the step's main pass): the transform below would give the same
    # finite numbers (dx * 1 + dy * 0 = dx) one copy later.
    moved = x != 0.0 or y != 0.0 or th != 0.0
    pts = np.empty((M, 2)) if moved else obs
    best2 = math.inf
    kb = 0
    for m in range(M):
        if moved:
            dx, dy = obs[m, 0] - x, obs[m, 1] - y
            pts[m, 0] = dx * c + dy * s
            pts[m, 1] = -dx * s + dy * c
        px, py = pts[m, 0], pts[m, 1]
        d2 = px * px + py * py
        if d2 < best2:
            best2 = d2
            kb = m
    bx, by = pts[kb, 0], pts[kb, 1]
    rho_o = math.hypot(bx, by)
    gox = goy = 0.0
    if rho_o > 0.0:
        gox, goy = -bx / rho_o, -by / rho_o
    rho_l = math.inf
    glx = gly = 0.0
    bax = bay = bpx = bpy = bsd = 0.0  # the nearest point's link end, the point, its side
    for li in range(L):  # link-major, as numpy's argmin over the (L, M) block
        dx, dy = nb[link_idx[li], 0] - x, nb[link_idx[li], 1] - y
        ax, ay = dx * c + dy * s, -dx * s + dy * c
        na2 = ax * ax + ay * ay
        if not na2 > 0.0:
            continue  # coincident robots: no link
        inv2 = 1.0 / na2
        inv = 1.0 / math.sqrt(na2)
        for m in range(M):
            px, py = pts[m, 0], pts[m, 1]
            t = (ax * inv2) * px + (ay * inv2) * py
            if t * (1.0 - t) > 0.0:  # the point is in D_ij
                sd = (-ay * inv) * px + (ax * inv) * py
                a = abs(sd)
                if a < rho_l:
                    rho_l = a
                    bax, bay, bpx, bpy, bsd = ax, ay, px, py, sd
    if rho_l < math.inf:
        na2 = bax * bax + bay * bay
        na = math.sqrt(na2)
        sg = 1.0 if bsd >= 0.0 else -1.0
        glx = sg * ((bay - bpy) / na + bsd * bax / na2)
        gly = sg * ((bpx - bax) / na + bsd * bay / na2)
    return rho_o, gox, goy, rho_l, glx, gly


@njit(cache=True, nogil=True)
def _distance_margins(margin, dist, E, sign, sbound):
    """Fill margin[:K n] with sign * value - sign * bound, value = d (rows 0-3) or the
    expression row's value at d (rows 4..)."""
    K, n = sbound.shape
    for r in range(K):
        for j in range(n):
            val = dist[j] if r < 4 else E[r - 4, j]
            margin[r * n + j] = sign[r] * val - sbound[r, j]


@njit(cache=True, nogil=True)
def _fill_margins(dist, E, sign, sbound, py_margin, obs, nb, link_idx, d_o, d_l, x, y, th):
    """Every term's margin (the distance-type rows from ``dist`` and ``E``, the Python
    terms', then obstacle and link distance with the robot at (x, y, th) of its body
    frame): (margin (n_terms,), rho_o, g_o x, g_o y, rho_l, g_l x, g_l y)."""
    K, n = sbound.shape
    Kd = K * n
    P = py_margin.shape[0]
    nt = Kd + P + 2
    margin = np.empty(nt)
    _distance_margins(margin, dist, E, sign, sbound)
    for k in range(P):
        margin[Kd + k] = py_margin[k]
    rho_o, gox, goy, rho_l, glx, gly = _obstacle_terms(obs, nb, link_idx, x, y, th)
    margin[nt - 2] = rho_o - d_o
    margin[nt - 1] = rho_l - d_l
    return margin, rho_o, gox, goy, rho_l, glx, gly


@njit(cache=True, nogil=True)
def merit(margin, gamma):
    """The descent guard's merit (:func:`.guard_merit.guard_merit`): sum over the terms
    of q(x) extended beyond the bound by -x / gamma (dimensionless)."""
    total = 0.0
    for k in range(margin.shape[0]):
        x, g = margin[k], gamma[k]
        if x >= g:
            continue
        xc = x if x > 0.0 else 0.0
        t = xc - g
        total += t * t / (xc + g * g)
        if x < 0.0:
            total += -x / g
    return total


# ---------------------------------------------------------------------------------------
# The follower step's two calls


@njit(cache=True, nogil=True)
def unpack(ints, floats):
    """The constants of :func:`._jit_terms.pack_constants`: (link_idx, sign, sbound,
    gamma, d_o, d_l, fd_step, ops, args, gstart, row_group, row_lo, depth, kind_starts),
    views."""
    L, nops, G1, R, depth, K, n = ints[0], ints[1], ints[2], ints[3], ints[4], ints[5], ints[6]
    o = 8
    link_idx = ints[o:o + L]
    o += L
    ops = ints[o:o + nops]
    o += nops
    gstart = ints[o:o + G1]
    o += G1
    row_group = ints[o:o + R]
    row_lo = ints[o + R:o + 2 * R]
    kind_starts = ints[o + 2 * R:o + 2 * R + ints[7]]
    sign = floats[:K]
    sbound = floats[K:K + K * n].reshape((K, n))
    f = K + K * n
    nt = floats.shape[0] - f - 3 - 2 * nops  # gamma's length: every term
    gamma = floats[f:f + nt]
    f += nt
    d_o, d_l, fd_step = floats[f], floats[f + 1], floats[f + 2]
    args = floats[f + 3:f + 3 + 2 * nops].reshape((nops, 2))
    return (link_idx, sign, sbound, gamma, d_o, d_l, fd_step, ops, args, gstart, row_group,
            row_lo, depth, kind_starts)


@njit(cache=True, nogil=True)
def _evaluate(nb, obs, py_margin, ints, floats):
    """The margins of every term now, and what their gradients are made of: (margin,
    dist (n,), E (R, 3n) at [d, d - h, d + h], inv2h (n,) = 0.5 / h, sign, gamma, rho_o,
    g_o x, g_o y, rho_l, g_l x, g_l y, kind_starts)."""
    (link_idx, sign, sbound, gamma, d_o, d_l, fd_step, ops, args, gstart, row_group, row_lo,
     depth, kind_starts) = unpack(ints, floats)
    n = sbound.shape[1]
    # Distances, and the points [d, d - h, d + h] of the expressions' central differences.
    dist = np.empty(n)
    stacked = np.empty(3 * n)
    inv2h = np.empty(n)
    for j in range(n):
        d = math.hypot(nb[j, 0], nb[j, 1])
        h = fd_step * (d if not d < 1.0 else 1.0)
        dist[j] = d
        stacked[j], stacked[n + j], stacked[2 * n + j] = d, d - h, d + h
        inv2h[j] = 0.5 / h
    E = np.empty((row_group.shape[0], 3 * n))
    expression_rows(ops, args, gstart, row_group, row_lo, depth, stacked, E)
    margin, rho_o, gox, goy, rho_l, glx, gly = _fill_margins(
        dist, E, sign, sbound, py_margin, obs, nb, link_idx, d_o, d_l, 0.0, 0.0, 0.0)
    return (margin, dist, E, inv2h, sign, gamma, rho_o, gox, goy, rho_l, glx, gly,
            kind_starts)


@njit(cache=True, nogil=True)
def _term_grad(k, nt, n, nb, dist, E, inv2h, sign, gox, goy, glx, gly, py_grad):
    """grad_{p_i} of term k's margin (the fast path's rows: -sign unit_j for rows 0-3,
    the central difference of the expression row times unit_j, the obstacle and link
    gradients, the Python terms' own)."""
    Kd = sign.shape[0] * n
    if k < Kd:
        r, j = k // n, k % n
        dj = dist[j] if not dist[j] < 1e-12 else 1e-12
        ux, uy = nb[j, 0] / dj, nb[j, 1] / dj
        if r < 4:
            return -sign[r] * ux, -sign[r] * uy
        cf = (E[r - 4, 2 * n + j] - E[r - 4, n + j]) * (-sign[r] * inv2h[j])
        return cf * ux, cf * uy
    if k == nt - 2:
        return gox, goy
    if k == nt - 1:
        return glx, gly
    return py_grad[k - Kd, 0], py_grad[k - Kd, 1]


@njit(cache=True, nogil=True)
def all_terms(nb, obs, py_margin, py_grad, ints, floats):
    """``evaluate_constraints``: (margin (n_terms,), grad (n_terms, 2), dist (n,), rho_o,
    rho_l), every term's gradient."""
    (margin, dist, E, inv2h, sign, _, rho_o, gox, goy, rho_l, glx, gly,
     _) = _evaluate(nb, obs, py_margin, ints, floats)
    nt, n = margin.shape[0], dist.shape[0]
    grad = np.empty((nt, 2))
    for k in range(nt):
        grad[k, 0], grad[k, 1] = _term_grad(k, nt, n, nb, dist, E, inv2h, sign, gox, goy,
                                            glx, gly, py_grad)
    return margin, grad, dist, rho_o, rho_l


@njit(cache=True, nogil=True)
def step_terms(nb, obs, py_margin, py_grad, ints, floats):
    """One step's constraint terms, Psi and the guard's merit (``follower_terms``).

    Returns (margin (n_terms,), psi, tau_x, tau_y, beta, rho_o, rho_l, merit, kind
    minima (n_kinds,)): margins in the term order of :class:`.constraint_set.
    ConstraintSet`; Psi = 1 - prod(1 - Q_k) and its gradient tau over the active terms
    (margin < gamma), by the product rule of :func:`._psi_tau.psi_tau_floats`; beta = max
    Q_k; :func:`merit` of the margins; each kind's minimum margin.
    """
    (margin, dist, E, inv2h, sign, gamma, rho_o, gox, goy, rho_l, glx, gly,
     kind_starts) = _evaluate(nb, obs, py_margin, ints, floats)
    nt, n = margin.shape[0], dist.shape[0]
    mer = merit(margin, gamma)
    nk = kind_starts.shape[0]
    kmins = np.empty(nk)
    for q in range(nk):  # np.minimum.reduceat: the minimum of each kind's terms
        stop = kind_starts[q + 1] if q + 1 < nk else nt
        best = margin[kind_starts[q]]
        for k in range(kind_starts[q] + 1, stop):
            best = min_nan(best, margin[k])
        kmins[q] = best
    m = 0
    for k in range(nt):
        if margin[k] < gamma[k]:
            m += 1
    if m == 0:
        return margin, 0.0, 0.0, 0.0, 0.0, rho_o, rho_l, mer, kmins
    work = np.empty((5, m + 1))  # Q, dQ, the gradients, the prefix products: one allocation
    Q, dQ, gx, gy, pre = work[0], work[1], work[2], work[3], work[4]
    on_bound = 0
    beta = 0.0
    i = 0
    for k in range(nt):
        x, g = margin[k], gamma[k]
        if not x < g:
            continue
        xc = x if x > 0.0 else 0.0
        t = xc - g
        den = xc + g * g
        Q[i] = t * t / den
        dQ[i] = t * (xc + g * (2.0 * g + 1.0)) / (den * den)
        if Q[i] >= 1.0:
            on_bound += 1
        beta = max(beta, Q[i])
        gx[i], gy[i] = _term_grad(k, nt, n, nb, dist, E, inv2h, sign, gox, goy, glx, gly,
                                  py_grad)
        i += 1
    prod = 1.0
    for i in range(m):
        prod *= 1.0 - Q[i]
    tx = ty = 0.0
    if on_bound >= 2:
        # every product-rule term holds a zero factor but the on-bound ones' own
        rest = 1.0
        for i in range(m):
            if Q[i] < 1.0:
                rest *= 1.0 - Q[i]
        for i in range(m):
            if Q[i] >= 1.0:
                tx += dQ[i] * rest * gx[i]
                ty += dQ[i] * rest * gy[i]
    else:
        pre[0] = 1.0
        for i in range(m):
            pre[i + 1] = pre[i] * (1.0 - Q[i])
        suf = 1.0
        for i in range(m - 1, -1, -1):
            w = dQ[i] * pre[i] * suf
            tx += w * gx[i]
            ty += w * gy[i]
            suf *= 1.0 - Q[i]
    return margin, 1.0 - prod, tx, ty, beta, rho_o, rho_l, mer, kmins


@njit(cache=True, nogil=True)
def _wrap(a):
    """wrap_angle of :mod:`.geometry`: to (-pi, pi]."""
    two_pi = 2.0 * math.pi
    r = (math.pi - a) % two_pi
    return -(r - math.pi)


@njit(cache=True, nogil=True)
def unicycle(v, omega, dt):
    """:func:`.geometry.unicycle_integrate` from the origin: (x, y, theta) after dt."""
    half = 0.5 * omega * dt
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-6 else math.sin(half) / half
    chord = v * dt * sinc
    return chord * math.cos(half), chord * math.sin(half), _wrap(omega * dt)


@njit(cache=True, nogil=True)
def predicted_merit(nb, obs, py_margin, ints, floats, x, y, th):
    """:func:`merit` of the margins after the robot moved to (x, y, th) of its current
    body frame, everything else where it is (``py_margin``: the Python terms' margins
    there, computed by the caller)."""
    (link_idx, sign, sbound, gamma, d_o, d_l, _, ops, args, gstart, row_group, row_lo,
     depth, _) = unpack(ints, floats)
    n = nb.shape[0]
    c, s = math.cos(th), math.sin(th)
    dist = np.empty(n)
    for j in range(n):
        dx, dy = nb[j, 0] - x, nb[j, 1] - y
        dist[j] = math.hypot(dx * c + dy * s, -dx * s + dy * c)
    E = np.empty((row_group.shape[0], n))
    expression_rows(ops, args, gstart, row_group, row_lo, depth, dist, E)
    margin = _fill_margins(dist, E, sign, sbound, py_margin, obs, nb, link_idx, d_o, d_l,
                           x, y, th)[0]
    return merit(margin, gamma)


@njit(cache=True, nogil=True)
def guard_speed(nb, obs, ints, floats, mer, v, omega, dt, halvings):
    """:func:`.preservation.descent_guard` for a set without Python terms: v, halved
    until a control period of it lowers the merit below ``mer``, at most ``halvings``
    times, then 0 (m/s)."""
    empty = np.empty(0)
    for _ in range(halvings + 1):
        if v == 0.0:
            return v
        x, y, th = unicycle(v, omega, dt)
        if predicted_merit(nb, obs, empty, ints, floats, x, y, th) < mer:
            return v
        v *= 0.5
    return 0.0


# ---------------------------------------------------------------------------------------
# The whole follower step in one call (:func:`.preservation.follower_step` with "jit")

#: Rows of the gains at the end of :func:`follower_step`'s constants
#: (:func:`._jit_terms.step_constants`).
(G_VBAR, G_WBAR, G_C1, G_C2, G_C3, G_KV, G_KW, G_BETA_T, G_GUARD_DT, G_HALVINGS,
 G_HYSTERESIS, G_NEAREST, G_FOLLOWS, G_BAND) = range(14)
N_GAINS = 14
#: Rows of the out array of :func:`follower_step`.
(O_V, O_W, O_PROCESS, O_BETA, O_VN, O_WN, O_VO, O_WO, O_RHO_O, O_RHO_L, O_PSI, O_TX,
 O_TY, O_BOUND_OK, O_FACING) = range(15)


@njit(cache=True, nogil=True)
def _heading_error(theta_minus_phi, nearest, facing, hysteresis):
    """:func:`.preservation.heading_error` (``nearest``: 1.0 for "nearest", else 0.0)."""
    e = _wrap(theta_minus_phi)
    if nearest == 0.0:
        return e
    if facing != 0:
        kept = e if facing > 0 else _wrap(e + math.pi)
        if abs(kept) <= 0.5 * math.pi + hysteresis:
            return kept
    if e > 0.5 * math.pi:
        return e - math.pi
    if e <= -0.5 * math.pi:
        return e + math.pi
    return e


@njit(cache=True, nogil=True)
def _preservation(tx, ty, gains, facing, hysteresis):
    """:func:`.preservation.preservation_control`: (v^o, omega^o, facing)."""
    norm = math.hypot(tx, ty)
    if norm == 0.0:
        return 0.0, 0.0, 0
    nearest = gains[G_NEAREST]
    v_bar, w_bar = gains[G_VBAR], gains[G_WBAR]
    e = _wrap(-math.atan2(ty, tx))
    v_hat = -gains[G_KV] * math.cos(e) * norm
    err = _heading_error(e, nearest, facing, hysteresis)
    turn = err
    if nearest != 0.0 and abs(err) > 0.5 * math.pi:  # turn_angle
        turn = 0.5 * math.pi * math.sin(err)
    w_hat = -gains[G_KW] * turn
    v_o = v_hat if v_bar - abs(v_hat) >= 0.0 else math.copysign(v_bar, v_hat)
    w_o = w_hat if w_bar - abs(w_hat) >= 0.0 else math.copysign(w_bar, w_hat)
    chosen = 1 if abs(_wrap(e - err)) < 0.5 * math.pi else -1  # facing_of
    return v_o, w_o, chosen


@njit(cache=True, nogil=True)
def _clip(x, bound):
    """x clipped to [-bound, bound] (the velocity box of (2e))."""
    return min(max(x, -bound), bound)


@njit(cache=True, nogil=True)
def follower_step(x_e, y_e, theta_e, v_r, omega_r, facing, nb, obs, ints, consts):
    """:func:`.preservation.follower_step` for a set without Python terms, in one call:
    the normal law (Section IV-A), the terms, Psi and tau (:func:`step_terms`), the
    preservation law with the heading choice (Section IV-B), the descent guard
    (:func:`guard_speed`) and the blend of the three processes (Section IV-C).

    Paper: Algorithm 3

    Args:
        x_e, y_e, theta_e: the desired pose in the body frame (tracking errors), m, m,
            rad. v_r, omega_r: eq. (8)'s reference velocities, m/s, rad/s.
        facing: the last command's facing (+1, -1, 0).
        nb: (n_nb, 2) neighbours, obs: (M, 2) obstacle points, body frame, m (M may be 0).
        ints: the constraint set's int constants (:func:`._jit_terms.pack_constants`).
        consts: its float constants, then the controller's :data:`N_GAINS` in the rows
            ``G_*`` (:func:`._jit_terms.step_constants`: one array, one argument less).

    Returns:
        out (15 + n_kinds,): the rows ``O_*`` (the process as its index in
        :data:`.preservation.PROCESSES`, bound_ok as 1.0 / 0.0), then each kind's minimum
        margin (one array: every returned object costs a box).
    """
    split = consts.shape[0] - N_GAINS
    floats, gains = consts[:split], consts[split:]
    v_bar, w_bar = gains[G_VBAR], gains[G_WBAR]
    c1, c2, c3 = gains[G_C1], gains[G_C2], gains[G_C3]
    root = math.sqrt(1.0 + x_e * x_e + y_e * y_e)  # tracking.normal_control
    half = 0.5 * theta_e
    sh, ch = math.sin(half), math.cos(half)
    v_n = v_r + c1 * x_e / root
    w_n = omega_r + c2 * v_r * (y_e * ch - x_e * sh) / root + c3 * sh
    av = abs(v_r)  # tracking.step_bound_ok
    bound_ok = av + c1 <= v_bar and abs(omega_r) + c2 * av + c3 <= w_bar
    v_n, w_n = _clip(v_n, v_bar), _clip(w_n, w_bar)
    _, psi, tx, ty, beta, rho_o, rho_l, mer, kmins = step_terms(
        nb, obs, floats[:0], nb[:0], ints, floats)  # no Python terms: empty views
    beta_t, band = gains[G_BETA_T], gains[G_BAND]
    hysteresis = gains[G_HYSTERESIS]
    chosen = facing
    follows = gains[G_FOLLOWS] != 0.0 and gains[G_NEAREST] != 0.0 and beta > 0.0
    way = -1 if v_n >= 0.0 else 1
    if follows and beta <= beta_t:
        if abs(v_n) > band or facing == 0:
            chosen = way
        hysteresis = math.pi
    elif follows and abs(v_n) > band and facing == way:
        hysteresis = math.pi
    v_o, w_o, chosen = _preservation(tx, ty, gains, chosen, hysteresis)
    guard_dt = gains[G_GUARD_DT]
    if guard_dt > 0.0 and beta > 0.0:
        v_o = guard_speed(nb, obs, ints, floats, mer, v_o, w_o, guard_dt,
                          int(gains[G_HALVINGS]))
    if beta <= 0.0:  # preservation.blend
        v, w, process = v_n, w_n, 0
    elif beta <= beta_t:
        a = beta / beta_t
        v, w, process = (1.0 - a) * v_n + a * v_o, (1.0 - a) * w_n + a * w_o, 1
    else:
        v, w, process = v_o, w_o, 2
    out = np.empty(15 + kmins.shape[0])
    out[15:] = kmins
    out[O_V], out[O_W], out[O_PROCESS] = _clip(v, v_bar), _clip(w, w_bar), process
    out[O_BETA], out[O_VN], out[O_WN], out[O_VO], out[O_WO] = beta, v_n, w_n, v_o, w_o
    out[O_RHO_O], out[O_RHO_L], out[O_PSI], out[O_TX], out[O_TY] = rho_o, rho_l, psi, tx, ty
    out[O_BOUND_OK] = 1.0 if bound_ok else 0.0
    out[O_FACING] = chosen
    return out
