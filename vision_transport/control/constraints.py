"""Constraint functions Q/P (Section IV-B), the constraint set (2a)-(2g), Psi_i and tau_i.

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
would).

Gradients are with respect to the follower's own position p_i in its body frame: moving
p_i by dp moves every neighbour and obstacle point by -dp in that frame, so
grad_{p_i} ||^i p_j|| = -^i p_j / ||^i p_j|| (the paper prints the opposite sign).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from vision_transport.control.expressions import (
    BoundExpression,
    Expression,
    ExpressionError,
    parse_expression,
)

__all__ = [
    "ConstraintSet", "ConstraintState", "ExpressionConstraint", "ExpressionError",
    "Expression", "ScalableConstraint", "build_constraint_set", "desired_distances",
    "dq_a", "dq_b", "dq_c", "dq_margin", "evaluate_constraints", "expression_constraint",
    "follower_links", "follower_terms", "kind_margins", "link_distance", "neighbour_robots",
    "parse_expression", "psi_value",
    "polygon_neighbours", "psi_tau", "q_a", "q_b", "q_c", "q_margin",
]

_ONES2 = np.ones(2)
_ONES2.flags.writeable = False  # a constant, not state

KINDS = ("formation_scale", "robot_distance", "sensor_range", "scalable",
         "obstacle_distance", "link_distance")


# ---------------------------------------------------------------------------------------
# Q functions and their derivatives


def q_margin(x, gamma):
    """q(x) for margins x >= 0 to the active bound (1 at x <= 0, 0 at x >= gamma)."""
    xc = np.clip(x, 0.0, gamma)
    return (xc - gamma) ** 2 / (xc + gamma * gamma)


def dq_margin(x, gamma):
    """dq/dx = (x - gam)(x + 2 gam^2 + gam)/(x + gam^2)^2 on [0, gam]; 0 beyond gam; the
    on-bound slope -(2 gam + 1)/gam^2 for x < 0 (see the module docstring)."""
    xc = np.clip(x, 0.0, gamma)
    den = xc + gamma * gamma
    return (xc - gamma) * (xc + 2.0 * gamma * gamma + gamma) / (den * den)


def q_b(g, lower, gamma):
    """Q_b of a lower-bounded constraint g >= lower (Section IV-B); 1 where violated."""
    return q_margin(np.subtract(g, lower), gamma)


def q_c(g, upper, gamma):
    """Q_c of an upper-bounded constraint g <= upper (Section IV-B); 1 where violated."""
    return q_margin(np.subtract(upper, g), gamma)


def q_a(g, lower, upper, gamma):
    """Q_a of a two-sided constraint lower <= g <= upper; needs gamma < (upper-lower)/2."""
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


_FLOAT_TERMS = 64  # psi_tau scans at most this many terms with plain floats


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


def psi_tau(margin: np.ndarray, gamma: np.ndarray, grad: np.ndarray):
    """Psi_i, tau_i and beta_i from one-sided terms (Algorithm 3, lines 1-3).

    Only the active terms (margin < gamma) are touched: the others have P = 1 and zero
    gradient, so they change neither the products nor the sum. The products over the
    active terms use prefix and suffix products (no division by P, which is 0 on a bound).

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

    Returns:
        (psi, tau (2,), beta) with beta = max_k Q_k (0 for n = 0).
    """
    n = margin.shape[0]
    if n <= _FLOAT_TERMS:
        # Few terms (the paper's setting): find the active ones with plain floats too.
        ml = margin.tolist()
        gl = gamma.tolist()
        act_l = [k for k in range(n) if ml[k] < gl[k]]
        m = len(act_l)
        if m == 0:
            return 0.0, np.zeros(2), 0.0
        if m <= 16:
            return _psi_tau_floats([ml[k] for k in act_l], [gl[k] for k in act_l],
                                   grad[act_l].tolist())
        act = np.array(act_l)
    else:
        act = np.flatnonzero(margin < gamma)
        m = act.size
        if m == 0:
            return 0.0, np.zeros(2), 0.0
        if m <= 16:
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


def psi_value(margin: np.ndarray, gamma: np.ndarray) -> float:
    """Psi_i = 1 - prod_k (1 - Q_k) alone (for checks and finite differences)."""
    return 1.0 - float(np.prod(1.0 - q_margin(margin, gamma)))


# ---------------------------------------------------------------------------------------
# Formation bookkeeping


def neighbour_robots(n_followers: int, i: int) -> list[int]:
    """Robot indices of N_i in the order neighbour arrays use: leader 0, then followers.

    Robots are numbered 0 (leader), 1..n_followers; ``i`` is the follower (1-based).
    """
    return [r for r in range(n_followers + 1) if r != i]


def desired_distances(sq, i: int) -> np.ndarray:
    """||^i c_j^d|| for j in N_i (leader first), (n_f,), m.

    Args:
        sq: (n_f, 2) desired curvilinear displacements (s_k, q_k) of the followers behind
            the leader; the leader is (0, 0) and follower k sits at (-s_k, q_k).
        i: the follower, 1-based.
    """
    sq = np.asarray(sq, dtype=float).reshape(-1, 2)
    c = np.vstack([[0.0, 0.0], np.column_stack([-sq[:, 0], sq[:, 1]])])
    nb = neighbour_robots(sq.shape[0], i)
    return np.hypot(*(c[nb] - c[i]).T)


def polygon_neighbours(desired_xy) -> list[tuple[int, int]]:
    """Q_j of every robot: its two neighbours on the formation polygon.

    Args:
        desired_xy: (n, 2) desired positions, index 0 the leader.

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


def follower_links(sq, i: int) -> tuple[int, ...]:
    """Q_i of follower i as indices into its neighbour array (leader first)."""
    sq = np.asarray(sq, dtype=float).reshape(-1, 2)
    xy = np.vstack([[0.0, 0.0], np.column_stack([-sq[:, 0], sq[:, 1]])])
    a, b = polygon_neighbours(xy)[i]
    nb = neighbour_robots(sq.shape[0], i)
    links = sorted({nb.index(a), nb.index(b)})
    return tuple(links)


# ---------------------------------------------------------------------------------------
# Link distance (2d)


def link_distance(neighbours_link: np.ndarray, obstacles: np.ndarray):
    """rho_il and its gradient with respect to p_i (constraint 2d).

    For edge L_ij from p_i (the origin of the body frame) to a = ^i p_j and an obstacle
    point b = ^i p_o in D_ij (0 < b.a < a.a), the distance is |s| with
    s = cross(a, b)/|a| = b^T G a / ||G a|| (G the +90 deg rotation, as in the paper).
    With a = P_j - P_i and b = P_o - P_i (world positions), d a/d P_i = d b/d P_i = -I, so

        d cross/d P_i = (a_y - b_y, b_x - a_x),  d|a|/d P_i = -a/|a|,
        d s/d P_i     = (a_y - b_y, b_x - a_x)/|a| + s a/|a|^2,

    and d|s|/d P_i = sgn(s) d s/d P_i. (Checked against finite differences in the tests;
    the paper's printed closed form is not this.) Membership in D_ij is locally constant.

    Args:
        neighbours_link: (L, 2) the ^i p_j of j in Q_i.
        obstacles: (M, 2) obstacle points in the body frame.

    Returns:
        (rho_il, grad (2,)); (inf, 0) if no obstacle point lies in any D_ij.
    """
    if obstacles.shape[0] == 0 or neighbours_link.shape[0] == 0:
        return math.inf, np.zeros(2)
    rho, g = _link_distance(neighbours_link.tolist(), obstacles)
    return rho, np.array(g)


def _link_distance(A: list, obstacles: np.ndarray):
    """:func:`link_distance` with the link ends as a list of (x, y), M > 0 points, and the
    gradient as a tuple."""
    # One matmul gives, for every point, t = b.a/|a|^2 (rows 0..L-1; the point is in D_ij
    # iff 0 < t < 1) and the signed distance cross(a, b)/|a| (rows L..2L-1), each a
    # contiguous row over the M points. Rows with a = 0 (coincident robots) are zeroed.
    L = len(A)
    rows = [None] * (2 * L)
    for r, (ax, ay) in enumerate(A):
        na2 = ax * ax + ay * ay
        if na2 > 0.0:
            inv2 = 1.0 / na2
            inv = 1.0 / math.sqrt(na2)
            rows[r] = (ax * inv2, ay * inv2)
            rows[L + r] = (-ay * inv, ax * inv)
        else:
            rows[r] = rows[L + r] = (0.0, 0.0)
    pc = np.array(rows) @ obstacles.T
    t = pc[:L]
    dist = np.where(t * (1.0 - t) > 0.0, np.abs(pc[L:]), math.inf)
    k = int(dist.argmin())
    best = dist.item(k)
    if best == math.inf:
        return math.inf, (0.0, 0.0)
    M = dist.shape[1]
    j, m = divmod(k, M)
    ax, ay = A[j]
    bx, by = obstacles[m].tolist()
    na2 = ax * ax + ay * ay
    na = math.sqrt(na2)
    s = pc.item(k + L * M)  # pc[L + j, m]
    sg = 1.0 if s >= 0.0 else -1.0
    gx = (ay - by) / na + s * ax / na2
    gy = (bx - ax) / na + s * ay / na2
    return best, (sg * gx, sg * gy)


# ---------------------------------------------------------------------------------------
# Scalable constraints


@dataclass(frozen=True)
class ScalableConstraint:
    """A position-only scalable constraint lower <= g(p_i, neighbours) <= upper (2g).

    Attributes:
        g: ``g(p_i (2,), neighbours (n_nb, 2)) -> float``, both in the follower's body
            frame (p_i is the origin there, but g is evaluated at shifted p_i for the
            numerical gradient).
        lower, upper: bounds (-inf/inf for none).
        gamma: width of its Q function.
        grad: optional ``grad(p_i, neighbours) -> (2,)``, dg/dp_i; central differences
            (step ``h``) when None.
        name: label.
    """

    g: Callable
    lower: float = -math.inf
    upper: float = math.inf
    gamma: float = 0.5
    grad: Callable | None = None
    name: str = "scalable"
    h: float = 1e-6

    def value_grad(self, neighbours: np.ndarray) -> tuple[float, np.ndarray]:
        """(g, dg/dp_i) at p_i = 0."""
        origin = np.zeros(2)
        val = float(self.g(origin, neighbours))
        if self.grad is not None:
            return val, np.asarray(self.grad(origin, neighbours), dtype=float)
        h = self.h
        gx = (self.g(np.array([h, 0.0]), neighbours) - self.g(np.array([-h, 0.0]), neighbours))
        gy = (self.g(np.array([0.0, h]), neighbours) - self.g(np.array([0.0, -h]), neighbours))
        return val, np.array([gx, gy]) / (2.0 * h)


@dataclass(frozen=True)
class ExpressionConstraint:
    """A scalable constraint lower <= expr(v, omega, dist) <= upper from a scenario file.

    Applies to every neighbour j in N_i with dist = ||^i p_j||.
    """

    expression: Expression
    lower: float
    upper: float
    gamma: float
    name: str = "scalable"


def expression_constraint(text: str, lower: float = -math.inf, upper: float = math.inf,
                          gamma: float = 0.5, name: str = "scalable") -> ExpressionConstraint:
    """Parse ``text``; bounds are the intersection of its comparison and lower/upper.

    Raises:
        ExpressionError: bad expression, no finite bound, or lower >= upper.
    """
    expr = parse_expression(text)
    lo, hi = max(lower, expr.lower), min(upper, expr.upper)
    if not (math.isfinite(lo) or math.isfinite(hi)):
        raise ExpressionError(f"{text!r}: no finite bound (write e.g. 'expr <= 8' or give "
                              "lower/upper)")
    if not lo < hi:
        raise ExpressionError(f"{text!r}: lower bound {lo} must be below upper bound {hi}")
    if not gamma > 0.0:
        raise ExpressionError(f"{text!r}: gamma must be > 0")
    return ExpressionConstraint(expr, lo, hi, float(gamma), name)


# ---------------------------------------------------------------------------------------
# The constraint set of one follower


@dataclass(frozen=True)
class _ExprGroup:
    """Expression constraints sharing one compiled expression (vectorised over bounds)."""

    fn: BoundExpression = field(compare=False)
    row_lower: tuple  # per row of this group: True for a lower bound (uses lo), else hi
    lower: np.ndarray  # (m_l,) finite lower bounds
    lower_gamma: np.ndarray
    upper: np.ndarray  # (m_u,) finite upper bounds
    upper_gamma: np.ndarray


@dataclass(frozen=True)
class ConstraintSet:
    """Everything constant about follower i's constraints, precomputed once.

    Terms are one-sided and ordered by kind: neighbour distances (2a lower/upper, 2c,
    2f), expression constraints (2g via 4a), Python scalable constraints, obstacle (2b),
    link (2d). Build with :func:`build_constraint_set`.
    """

    n_nb: int
    nb_idx: np.ndarray     # (K,) neighbour index of each distance term
    nb_bound: np.ndarray   # (K,) bound
    nb_sign: np.ndarray    # (K,) +1 lower bound (x = d - b), -1 upper (x = b - d)
    nb_gamma: np.ndarray   # (K,)
    groups: tuple
    python: tuple
    d_o: float
    gamma_o: float
    d_l: float
    gamma_l: float
    link_idx: np.ndarray   # indices of Q_i into the neighbour array
    nb_sbound: np.ndarray  # (K,) sign * bound
    dist_idx: np.ndarray   # (Kd,) neighbour index of every distance-type term
    coef_template: np.ndarray  # (Kd,) d margin/d dist, expression part filled per step
    row_sign: np.ndarray   # (R,) +1 lower / -1 upper for every (expression, bound) row
    row_sbound: np.ndarray  # (R,) sign * bound
    row_bound: np.ndarray  # (R,) bound
    row_sign2: np.ndarray  # (R, 1) row_sign as a column (precomputed broadcast shape)
    row_sbound2: np.ndarray  # (R, 1)
    gamma: np.ndarray      # (n,) all widths in term order
    kind_starts: np.ndarray  # start index of every non-empty kind, for reduceat
    kind_names: tuple
    n_terms: int
    fd_step: float = 1e-6
    # Broadcast shapes of the distance-type terms as a (4 + R, n_nb) block (rows: 2a lower,
    # 2a upper, 2c, 2f, then the expression rows), precomputed for evaluate_constraints.
    blk_sign: np.ndarray | None = field(default=None, compare=False, repr=False)  # (4+R, 1)
    blk_sbound: np.ndarray | None = field(default=None, compare=False, repr=False)  # (4+R, n)
    nb_negsign3: np.ndarray | None = field(default=None, compare=False, repr=False)  # (4,1,1)
    row_negsign2: np.ndarray | None = field(default=None, compare=False, repr=False)  # (R, 1)
    blk_negsign: tuple | None = field(default=None, compare=False, repr=False)  # -blk_sign
    gamma_list: tuple | None = field(default=None, compare=False, repr=False)  # gamma


def build_constraint_set(*, desired_dist, link_idx, r_minus: float, r_plus: float,
                         rho_c: float, c_max: float, d_o: float, d_l: float,
                         gamma_scale: float, gamma_robot: float, gamma_obstacle: float,
                         gamma_link: float, v_bar: float, omega_bar: float,
                         expressions: Sequence[ExpressionConstraint] = (),
                         python: Sequence[ScalableConstraint] = ()) -> ConstraintSet:
    """Precompute follower i's constraint set (2a)-(2g).

    Args:
        desired_dist: (n_nb,) ||^i c_j^d|| for j in N_i (see :func:`desired_distances`), m.
        link_idx: indices into the neighbour array of the robots in Q_i
            (see :func:`follower_links`).
        r_minus, r_plus: scale ratios of (2a) (see :mod:`.payload`).
        rho_c, c_max: inter-robot distance bounds of (2c) and (2f), merged two-sided with
            width ``gamma_robot`` (delta_r), m.
        d_o, d_l: obstacle and link safety distances of (2b), (2d), m.
        gamma_scale, gamma_obstacle, gamma_link: widths of (2a), (2b) (delta_o),
            (2d) (delta_l).
        v_bar, omega_bar: velocity bounds (2e), used for the interval bound of (2g).
        expressions: scalable constraints from scenario files.
        python: scalable constraints defined in Python.
    """
    dd = np.asarray(desired_dist, dtype=float).ravel()
    n_nb = dd.size
    j = np.arange(n_nb)
    ones = np.ones(n_nb)
    # Kind blocks of the neighbour-distance terms: 2a lower, 2a upper, 2c, 2f.
    nb_idx = np.concatenate([j, j, j, j])
    nb_bound = np.concatenate([r_minus * dd, r_plus * dd, rho_c * ones, c_max * ones])
    nb_sign = np.concatenate([ones, -ones, ones, -ones])
    nb_gamma = np.concatenate([gamma_scale * ones, gamma_scale * ones,
                               gamma_robot * ones, gamma_robot * ones])

    # Group expression constraints by their AST so equal expressions are evaluated once.
    by_key: dict[str, list[ExpressionConstraint]] = {}
    for ec in expressions:
        by_key.setdefault(ec.expression.key, []).append(ec)
    groups = []
    scal_gamma = []
    for ecs in by_key.values():
        lows = [(e.lower, e.gamma) for e in ecs if math.isfinite(e.lower)]
        ups = [(e.upper, e.gamma) for e in ecs if math.isfinite(e.upper)]
        bound = ecs[0].expression.bind(v_bar, omega_bar)
        if not bound.depends_on_dist:  # a constant: still give arrays, for the row stack
            c_lo, c_hi = bound(None)
            bound = BoundExpression(
                lambda d, c_lo=c_lo, c_hi=c_hi: (np.full(d.shape, c_lo), np.full(d.shape, c_hi)),
                False)
        grp = _ExprGroup(bound,
                         (True,) * len(lows) + (False,) * len(ups),
                         np.array([b for b, _ in lows]), np.array([g for _, g in lows]),
                         np.array([b for b, _ in ups]), np.array([g for _, g in ups]))
        groups.append(grp)
        # Term layout of a group: lower bounds x neighbours, then upper bounds x neighbours.
        scal_gamma.append(np.repeat(grp.lower_gamma, n_nb))
        scal_gamma.append(np.repeat(grp.upper_gamma, n_nb))
    py_gamma = []
    for sc in python:
        if math.isfinite(sc.lower):
            py_gamma.append(sc.gamma)
        if math.isfinite(sc.upper):
            py_gamma.append(sc.gamma)
    scal = np.concatenate(scal_gamma + [np.array(py_gamma, dtype=float)]) if (
        scal_gamma or py_gamma) else np.zeros(0)
    gamma = np.concatenate([nb_gamma, scal, [gamma_obstacle, gamma_link]])

    sizes = [n_nb * 2, n_nb, n_nb, scal.size, 1, 1]
    starts, names, pos = [], [], 0
    for name, size in zip(KINDS, sizes, strict=True):
        if size:
            starts.append(pos)
            names.append(name)
        pos += size
    link = np.asarray(link_idx, dtype=int).ravel()
    if link.size and (link.min() < 0 or link.max() >= n_nb):
        raise ValueError(f"link indices {link.tolist()} out of range for {n_nb} neighbours")
    for g_ in [gamma_scale, gamma_robot, gamma_obstacle, gamma_link]:
        if not g_ > 0.0:
            raise ValueError("every gamma must be > 0")
    expr_terms = sum((g.lower.size + g.upper.size) * n_nb for g in groups)
    row_sign = np.concatenate([np.concatenate([np.ones(g.lower.size), -np.ones(g.upper.size)])
                               for g in groups]) if groups else np.zeros(0)
    row_bound = np.concatenate([np.concatenate([g.lower, g.upper]) for g in groups]) \
        if groups else np.zeros(0)
    dist_idx = np.concatenate([nb_idx, np.tile(j, expr_terms // max(n_nb, 1))]).astype(int)
    coef_template = np.concatenate([nb_sign, np.zeros(expr_terms)])
    blk_sign = np.concatenate([[1.0, -1.0, 1.0, -1.0], row_sign])[:, None]
    blk_sbound = np.vstack([(nb_sign * nb_bound).reshape(4, n_nb),
                            np.repeat((row_sign * row_bound)[:, None], n_nb, axis=1)])
    return ConstraintSet(n_nb, nb_idx, nb_bound, nb_sign, nb_gamma, tuple(groups),
                         tuple(python), float(d_o), float(gamma_obstacle), float(d_l),
                         float(gamma_link), link, nb_sign * nb_bound, dist_idx,
                         coef_template, row_sign, row_sign * row_bound, row_bound,
                         row_sign[:, None].copy(), (row_sign * row_bound)[:, None].copy(),
                         gamma, np.array(starts), tuple(names),
                         int(gamma.size), 1e-6, blk_sign, blk_sbound,
                         np.array([-1.0, 1.0, -1.0, 1.0]).reshape(4, 1, 1),
                         -row_sign[:, None], tuple((-blk_sign).ravel().tolist()),
                         tuple(gamma.tolist()))


@dataclass(frozen=True)
class ConstraintState:
    """The constraint terms of one step.

    Attributes:
        margin: (n,) margins to the bounds (negative: violated), in the term's units.
        grad: (n, 2) gradients of the margins with respect to p_i.
        dist: (n_nb,) ||^i p_j||, m.
        rho_o: min obstacle distance, m (inf if no point).
        rho_l: min link distance, m (inf if no point lies in any D_ij).
    """

    margin: np.ndarray
    grad: np.ndarray
    dist: np.ndarray
    rho_o: float
    rho_l: float


def evaluate_constraints(cs: ConstraintSet, neighbours: np.ndarray,
                         obstacles: np.ndarray) -> ConstraintState:
    """Margins and margin gradients of every term of ``cs`` for one step.

    Args:
        neighbours: (n_nb, 2) ^i p_j in the follower body frame, leader first, m.
        obstacles: (M, 2) obstacle points in the body frame, m (M may be 0).
    """
    margin, grad, dist, rho_o, rho_l = _evaluate(cs, neighbours, obstacles)
    return ConstraintState(margin, grad, dist, rho_o, rho_l)


def _evaluate(cs: ConstraintSet, nb: np.ndarray, obstacles: np.ndarray):
    """(margin, grad, dist, rho_o, rho_l) of :func:`evaluate_constraints`."""
    if cs.blk_sign is None:  # a ConstraintSet not made by build_constraint_set
        return _evaluate_reference(cs, nb, obstacles)
    core = _margins(cs, nb, obstacles)
    margin, dist, V, inv2h, py_grads, g_o, g_l, rho_o, rho_l = core
    n = cs.n_nb
    grad = np.empty((cs.n_terms, 2))
    Kd = cs.dist_idx.size
    if n:
        unit = nb / np.maximum(dist, 1e-12)[:, None]  # grad_{p_i} dist_j = -unit_j
        g3 = grad[:Kd].reshape(-1, n, 2)
        np.multiply(cs.nb_negsign3, unit, out=g3[:4])
        if V is not None:
            # d margin/d dist by central differences; grad = -coef * unit
            negcoef = (V[4:, 2 * n:] - V[4:, n:2 * n]) * (cs.row_negsign2 * np.array(inv2h))
            np.multiply(negcoef[:, :, None], unit, out=g3[4:])
    if py_grads:
        grad[Kd:Kd + len(py_grads)] = py_grads
    grad[-2] = g_o
    grad[-1] = g_l
    return margin, grad, dist, rho_o, rho_l


def _margins(cs: ConstraintSet, nb: np.ndarray, obstacles: np.ndarray):
    """Margins of every term, and what their gradients are made of.

    Returns (margin (n,), dist (n_nb,), V, inv2h, python-term gradients, obstacle and link
    gradients (2-tuples), rho_o, rho_l); V (4 + R, 3 n_nb) holds the values of the
    distance-type rows at [d, d - h, d + h] (None without expression constraints) and
    inv2h the 0.5/h per neighbour.
    """
    n = cs.n_nb
    dist = np.hypot(nb[:, 0], nb[:, 1])
    margin = np.empty(cs.n_terms)
    Kd = cs.dist_idx.size
    V = inv2h = None
    if n:
        # Every distance-type term is sign * value(dist_j) - sign * bound: one (4 + R, n)
        # block, rows 2a lower/upper, 2c, 2f (value = dist), then every (expression,
        # bound) row (value = lo or hi of the expression's interval).
        if cs.groups:
            # Evaluate every compiled expression once on [d, d - h, d + h].
            dl = dist.tolist()
            fd = cs.fd_step
            hl = [fd * (d if not d < 1.0 else 1.0) for d in dl]  # fd * np.maximum(d, 1)
            stacked = np.array(dl + [d - h for d, h in zip(dl, hl, strict=True)]
                               + [d + h for d, h in zip(dl, hl, strict=True)])
            vals = [stacked] * 4
            for grp in cs.groups:
                lo, hi = grp.fn(stacked)
                vals.extend(lo if use_lo else hi for use_lo in grp.row_lower)
            V = np.array(vals)  # (4 + R, 3n); np.array is ~4x faster than vstack here
            np.subtract(cs.blk_sign * V[:, :n], cs.blk_sbound,
                        out=margin[:Kd].reshape(-1, n))
            inv2h = [0.5 / h for h in hl]
        else:
            np.subtract(cs.blk_sign * dist, cs.blk_sbound, out=margin[:Kd].reshape(-1, n))
    py_grads = []
    pos = Kd
    for sc in cs.python:
        val, gv = sc.value_grad(nb)
        if math.isfinite(sc.lower):
            margin[pos] = val - sc.lower
            py_grads.append(gv)
            pos += 1
        if math.isfinite(sc.upper):
            margin[pos] = sc.upper - val
            py_grads.append(-gv)
            pos += 1

    # (2b): nearest obstacle point; grad_{p_i} ||p_o|| = -p_o/||p_o||.
    g_o = g_l = (0.0, 0.0)
    rho_o = rho_l = math.inf
    if obstacles.shape[0]:
        k = int(((obstacles * obstacles) @ _ONES2).argmin())
        px, py = obstacles[k].tolist()
        rho_o = math.hypot(px, py)
        if rho_o > 0.0:
            g_o = (-px / rho_o, -py / rho_o)
        link = cs.link_idx
        if link.size:
            rho_l, g_l = _link_distance(nb[link].tolist(), obstacles)
    margin[-2] = rho_o - cs.d_o
    margin[-1] = rho_l - cs.d_l
    return margin, dist, V, inv2h, py_grads, g_o, g_l, rho_o, rho_l


def follower_terms(cs: ConstraintSet, neighbours: np.ndarray, obstacles: np.ndarray):
    """(margin, psi, tau, beta, rho_o, rho_l) of one step: :func:`evaluate_constraints`
    followed by :func:`psi_tau`, building gradient rows only for the active terms when
    there are few terms (the follower step's path; the same numbers)."""
    if cs.blk_sign is None or cs.n_terms > _FLOAT_TERMS:
        margin, grad, _, rho_o, rho_l = _evaluate(cs, neighbours, obstacles)
        return (margin, *psi_tau(margin, cs.gamma, grad), rho_o, rho_l)
    core = _margins(cs, neighbours, obstacles)
    margin, dist, V, inv2h, py_grads, g_o, g_l, rho_o, rho_l = core
    ml = margin.tolist()
    gl = cs.gamma_list
    act = [k for k in range(len(ml)) if ml[k] < gl[k]]
    if not act:
        return margin, 0.0, np.zeros(2), 0.0, rho_o, rho_l
    if len(act) > 16:
        grad = _evaluate(cs, neighbours, obstacles)[1]
        return (margin, *psi_tau(margin, cs.gamma, grad), rho_o, rho_l)
    n = cs.n_nb
    Kd = cs.dist_idx.size
    n_t = len(ml)
    rows = []
    nbl = Vl = None
    for k in act:
        if k < Kd:
            if nbl is None:
                nbl = neighbours.tolist()
                dl = dist.tolist()
            r, j = divmod(k, n)
            d = dl[j]
            d = d if not d < 1e-12 else 1e-12  # np.maximum(dist, 1e-12)
            ux, uy = nbl[j][0] / d, nbl[j][1] / d
            if r < 4:
                c = cs.blk_negsign[r]
            else:
                if Vl is None:
                    Vl = V.tolist()
                c = (Vl[r][2 * n + j] - Vl[r][n + j]) * (cs.blk_negsign[r] * inv2h[j])
            rows.append((c * ux, c * uy))
        elif k == n_t - 2:
            rows.append(g_o)
        elif k == n_t - 1:
            rows.append(g_l)
        else:
            rows.append(tuple(np.asarray(py_grads[k - Kd], dtype=float).ravel().tolist()))
    psi, tau, beta = _psi_tau_floats([ml[k] for k in act], [gl[k] for k in act], rows)
    return margin, psi, tau, beta, rho_o, rho_l


def _evaluate_reference(cs: ConstraintSet, nb: np.ndarray, obstacles: np.ndarray):
    """The straightforward evaluation (for a ConstraintSet without the block fields)."""
    n = cs.n_nb
    dist = np.hypot(nb[:, 0], nb[:, 1])
    unit = nb / np.maximum(dist, 1e-12)[:, None]
    margin = np.empty(cs.n_terms)
    grad = np.empty((cs.n_terms, 2))
    K = cs.nb_idx.size
    margin[:K] = cs.nb_sign * dist[cs.nb_idx] - cs.nb_sbound
    Kd = cs.dist_idx.size
    pos = K
    if cs.groups:
        h = cs.fd_step * np.maximum(dist, 1.0)
        stacked = np.concatenate((dist, dist - h, dist + h))
        vals = []
        for grp in cs.groups:
            lo, hi = grp.fn(stacked)
            vals.extend(lo if use_lo else hi for use_lo in grp.row_lower)
        V = np.array(vals)
        n2 = 2 * n
        end = K + cs.row_bound.size * n
        sign = cs.row_sign2
        margin[K:end] = (sign * V[:, :n] - cs.row_sbound2).ravel()
        coef = cs.coef_template.copy()
        coef[K:end] = ((V[:, n2:] - V[:, n:n2]) * (sign * (0.5 / h))).ravel()
        pos = end
        grad[:Kd] = unit[cs.dist_idx] * (-coef)[:, None]
    else:
        grad[:Kd] = unit[cs.dist_idx] * (-cs.coef_template)[:, None]
    for sc in cs.python:
        val, gv = sc.value_grad(nb)
        if math.isfinite(sc.lower):
            margin[pos] = val - sc.lower
            grad[pos] = gv
            pos += 1
        if math.isfinite(sc.upper):
            margin[pos] = sc.upper - val
            grad[pos] = -gv
            pos += 1
    if obstacles.shape[0]:
        k = int(((obstacles * obstacles) @ _ONES2).argmin())
        px, py = float(obstacles[k, 0]), float(obstacles[k, 1])
        rho_o = math.hypot(px, py)
        if rho_o > 0.0:
            grad[-2, 0] = -px / rho_o
            grad[-2, 1] = -py / rho_o
        else:
            grad[-2] = 0.0
    else:
        rho_o = math.inf
        grad[-2] = 0.0
    rho_l, g_l = link_distance(nb[cs.link_idx], obstacles)
    margin[-2] = rho_o - cs.d_o
    margin[-1] = rho_l - cs.d_l
    grad[-1] = g_l
    return margin, grad, dist, rho_o, rho_l


def kind_margins(cs: ConstraintSet, margin: np.ndarray) -> dict[str, float]:
    """The minimum margin of every constraint kind present, in the kind's units."""
    return dict(zip(cs.kind_names, np.minimum.reduceat(margin, cs.kind_starts).tolist(),
                    strict=True))
