"""The Q and P functions of Section IV-B, Psi_i and its gradient tau_i.

Q functions, exactly as printed (Section IV-B), with g the constrained quantity:

* two-sided  Q_a(g) = (g - d- - gam)^2 / (g - d- + gam^2)   on [d-, d- + gam],
                      0                                     on (d- + gam, d+ - gam],
                      (g - d+ + gam)^2 / (d+ - g + gam^2)   on (d+ - gam, d+];
* lower-bounded Q_b(g) = (g - d - gam)^2 / (g - d + gam^2) on [d, d + gam), 0 above;
* upper-bounded Q_c(g) = (g - d + gam)^2 / (d - g + gam^2) on (d - gam, d], 0 below.

All three are one function of the margin x >= 0 to the active bound (x = g - d for a
lower bound, x = d - g for an upper one):  q(x) = (x - gam)^2 / (x + gam^2) on [0, gam],
0 beyond, which is 1 on the bound, 0 with zero slope at x = gam (C^1 join), and in [0, 1]
since (x - gam)^2 <= x + gam^2 for 0 <= x <= 2 gam + 1. Beyond the bound (x < 0, the
constraint violated) we clamp Q = 1, and the derivative keeps the slope it has on the bound,
-(2 gam + 1)/gam^2, so that tau still points back into the feasible set (a zero slope there
would leave the follower with no direction at all). With x clipped to [0, gam] both
q and q' are branch-free numpy expressions.

Because gam < (d+ - d-)/2 (Section IV-B), at most one side of a two-sided Q is non-zero,
so 1 - Q_a = (1 - Q_b)(1 - Q_c): internally every two-sided constraint is stored as its
two one-sided halves, which gives the same Psi, tau and beta.

Psi_i = 1 - prod_k P_k with P = 1 - Q (Algorithm 3), tau_i = grad_{p_i} Psi_i =
sum_k grad Q_k prod_{j != k} P_j, evaluated with prefix and suffix products (O(n), and
never divides by P_k, which is 0 on a bound; the paper's form -sum grad P_k (1-Psi)/P_k
would). :func:`psi_tau` has two implementations of the same numbers: ``"fast"`` (the
follower step's: only the active terms, in plain floats when there are few) and
``"reference"`` (numpy over every term, written to be read).
"""

from __future__ import annotations

import numpy as np

__all__ = ["PSI_TAU_METHODS", "check_method", "dq_a", "dq_b", "dq_c", "dq_margin", "psi_tau",
           "psi_value", "q_a", "q_b", "q_c", "q_margin"]

#: The implementations of :func:`psi_tau` (and of the constraint evaluation).
PSI_TAU_METHODS = ("fast", "reference")

_FLOAT_TERMS = 64  # psi_tau scans at most this many terms with plain floats
_FLOAT_ACTIVE = 16  # and works in plain floats on at most this many active terms


def check_method(method: str) -> None:
    """Raise ValueError unless ``method`` is one of :data:`PSI_TAU_METHODS`."""
    if method not in PSI_TAU_METHODS:
        raise ValueError(f"unknown method {method!r}; valid: "
                         f"{', '.join(repr(m) for m in PSI_TAU_METHODS)}")


# ---------------------------------------------------------------------------------------
# Q functions and their derivatives


def q_margin(x, gamma):
    """q(x) for margins x >= 0 to the active bound (1 at x <= 0, 0 at x >= gamma).

    Args:
        x: margin(s) to the bound, in the constraint's unit (float or array).
        gamma: width(s) gamma > 0, same unit.

    Returns:
        Q in [0, 1], the shape of the broadcast of x and gamma.
    """
    xc = np.clip(x, 0.0, gamma)
    return (xc - gamma) ** 2 / (xc + gamma * gamma)


def dq_margin(x, gamma):
    """dq/dx = (x - gam)(x + 2 gam^2 + gam)/(x + gam^2)^2 on [0, gam]; 0 beyond gam; the
    on-bound slope -(2 gam + 1)/gam^2 for x < 0 (see the module docstring); 1/unit."""
    xc = np.clip(x, 0.0, gamma)
    den = xc + gamma * gamma
    return (xc - gamma) * (xc + 2.0 * gamma * gamma + gamma) / (den * den)


def q_b(g, lower, gamma):
    """Q_b of a lower-bounded constraint g >= lower; 1 where violated.

    Paper: Section IV-B
    """
    return q_margin(np.subtract(g, lower), gamma)


def q_c(g, upper, gamma):
    """Q_c of an upper-bounded constraint g <= upper; 1 where violated.

    Paper: Section IV-B
    """
    return q_margin(np.subtract(upper, g), gamma)


def q_a(g, lower, upper, gamma):
    """Q_a of a two-sided constraint lower <= g <= upper; needs gamma < (upper-lower)/2.

    Paper: Section IV-B
    """
    return np.maximum(q_b(g, lower, gamma), q_c(g, upper, gamma))


def dq_b(g, lower, gamma):
    """dQ_b/dg."""
    return dq_margin(np.subtract(g, lower), gamma)


def dq_c(g, upper, gamma):
    """dQ_c/dg (the margin upper - g decreases with g)."""
    return -dq_margin(np.subtract(upper, g), gamma)


def dq_a(g, lower, upper, gamma):
    """dQ_a/dg: the derivative of whichever side is active (the nearer bound)."""
    g = np.asarray(g, dtype=float)
    near_lower = (g - lower) <= (upper - g)
    out = np.where(near_lower, dq_b(g, lower, gamma), dq_c(g, upper, gamma))
    return float(out) if out.ndim == 0 else out


# ---------------------------------------------------------------------------------------
# Psi and tau


def psi_value(margin: np.ndarray, gamma: np.ndarray) -> float:
    """Psi_i = 1 - prod_k (1 - Q_k) alone (for checks and finite differences)."""
    return 1.0 - float(np.prod(1.0 - q_margin(margin, gamma)))


def psi_tau(margin: np.ndarray, gamma: np.ndarray, grad: np.ndarray, method: str = "fast"):
    """Psi_i, tau_i and beta_i from one-sided terms (Algorithm 3, lines 1-3).

    Paper: Section IV-B

    Several terms on or beyond their bounds at once (Q = 1, P = 0 for two or more k): then
    every term of the product rule holds a zero factor and tau = 0, which would leave the
    follower with no direction at all exactly when it most needs one (the paper's Theorem 1
    assumes such states are never reached; with sensing noise they are). There we use
    tau = sum_{k on bound} dQ_k grad x_k prod_{j not on bound} P_j: each violated term pulls
    back into the feasible set, weighted by the rest as the product rule weights a single
    violated term. With exactly one term on its bound this is the product rule itself.

    Args:
        margin: (n,) margins x_k to each term's bound (>= 0 satisfied; inf: inactive).
        gamma: (n,) widths gamma_k > 0.
        grad: (n, 2) gradients of the margins with respect to p_i.
        method: ``"fast"`` (only the active terms, margin < gamma: the others have P = 1
            and zero gradient, so they change neither the products nor the sum; plain
            floats for few of them) or ``"reference"`` (numpy over every term). Both give
            the same numbers up to rounding.

    Returns:
        (psi, tau (2,), beta) with beta = max_k Q_k (0 for n = 0).

    Raises:
        ValueError: unknown ``method``.
    """
    if method == "fast":
        return _psi_tau_fast(margin, gamma, grad)
    check_method(method)
    return _psi_tau_reference(margin, gamma, grad)


def _psi_tau_reference(margin: np.ndarray, gamma: np.ndarray, grad: np.ndarray):
    """:func:`psi_tau` over every term with numpy: Q, P = 1 - Q, prefix/suffix products."""
    margin = np.asarray(margin, dtype=float)
    n = margin.shape[0]
    if n == 0:
        return 0.0, np.zeros(2), 0.0
    Q = q_margin(margin, gamma)
    dQ = dq_margin(margin, gamma)
    P = 1.0 - Q
    on_bound = Q >= 1.0
    if np.count_nonzero(on_bound) >= 2:
        w = np.where(on_bound, dQ, 0.0) * np.prod(P[~on_bound])
    else:
        prefix = np.concatenate(([1.0], np.cumprod(P)[:-1]))          # prod_{j<k} P_j
        suffix = np.concatenate((np.cumprod(P[::-1])[::-1][1:], [1.0]))  # prod_{j>k} P_j
        w = dQ * prefix * suffix
    tau = w @ np.asarray(grad, dtype=float).reshape(n, 2)
    return 1.0 - float(np.prod(P)), tau, float(Q.max())


def _psi_tau_floats(xs: list, gs: list, rows: list):
    """psi_tau over the active terms only (margins xs < widths gs, gradient rows), in plain
    floats: few active terms are the usual case, and numpy's per-call overhead dominates."""
    m = len(xs)
    if m == 1:
        # One active term: psi = Q, tau = dQ grad x, the product rule with no other factor
        # (the same float operations as the general loop below, without its lists).
        x, g = xs[0], gs[0]
        xc = x if x > 0.0 else 0.0
        t = xc - g
        den = xc + g * g
        q = t * t / den
        dq = t * (xc + g * (2.0 * g + 1.0)) / (den * den)
        gx, gy = rows[0]
        return 1.0 - (1.0 - q), np.array([0.0 + dq * gx, 0.0 + dq * gy]), q
    Qs, dQs = [], []
    for x, g in zip(xs, gs, strict=True):
        xc = x if x > 0.0 else 0.0  # x < g already
        t = xc - g
        den = xc + g * g
        Qs.append(t * t / den)
        dQs.append(t * (xc + g * (2.0 * g + 1.0)) / (den * den))
    pre = [1.0] * (m + 1)
    for k in range(m):
        pre[k + 1] = pre[k] * (1.0 - Qs[k])
    on_bound = [k for k in range(m) if Qs[k] >= 1.0]
    if len(on_bound) >= 2:
        # Every product-rule term holds a zero factor here (see psi_tau).
        rest = 1.0
        for k in range(m):
            if Qs[k] < 1.0:
                rest *= 1.0 - Qs[k]
        w = [dQs[k] * rest if Qs[k] >= 1.0 else 0.0 for k in range(m)]
    else:
        suf = 1.0
        w = [0.0] * m
        for k in range(m - 1, -1, -1):
            w[k] = dQs[k] * pre[k] * suf  # dQ_k prod_{j<k} P_j prod_{j>k} P_j
            suf *= 1.0 - Qs[k]
    tx = ty = 0.0
    for wk, (gx, gy) in zip(w, rows, strict=True):
        tx += wk * gx
        ty += wk * gy
    return 1.0 - pre[m], np.array([tx, ty]), max(Qs)


def _psi_tau_fast(margin: np.ndarray, gamma: np.ndarray, grad: np.ndarray):
    """``psi_tau(..., method="fast")``: the active terms only, plain floats for few."""
    n = margin.shape[0]
    if n <= _FLOAT_TERMS:
        # Few terms (the paper's setting): find the active ones with plain floats too.
        ml = margin.tolist()
        gl = gamma.tolist()
        act_l = [k for k in range(n) if ml[k] < gl[k]]
        m = len(act_l)
        if m == 0:
            return 0.0, np.zeros(2), 0.0
        if m <= _FLOAT_ACTIVE:
            return _psi_tau_floats([ml[k] for k in act_l], [gl[k] for k in act_l],
                                   grad[act_l].tolist())
        act = np.array(act_l)
    else:
        act = np.flatnonzero(margin < gamma)
        m = act.size
        if m == 0:
            return 0.0, np.zeros(2), 0.0
        if m <= _FLOAT_ACTIVE:
            return _psi_tau_floats(margin[act].tolist(), gamma[act].tolist(),
                                   grad[act].tolist())
    x = margin[act]
    g = gamma[act]
    xc = np.maximum(x, 0.0)  # x < gamma already
    t = xc - g
    den = xc + g * g
    Q = t * t / den
    dQ = t * (xc + g * (2.0 * g + 1.0)) / (den * den)
    P = 1.0 - Q
    on_bound = Q >= 1.0
    if np.count_nonzero(on_bound) >= 2:
        rest = float(np.prod(P[~on_bound]))
        tau = (np.where(on_bound, dQ, 0.0) * rest) @ grad[act]
        return 1.0, tau, float(Q.max())
    pre = P.cumprod()
    suf = P[::-1].cumprod()[::-1]
    excl = np.ones(m)
    excl[1:] = pre[:-1]   # prod_{j<k} P_j
    excl[:-1] *= suf[1:]  # times prod_{j>k} P_j
    tau = (dQ * excl) @ grad[act]
    return 1.0 - float(pre[-1]), tau, float(Q.max())
