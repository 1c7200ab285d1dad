"""method="reference" and method="fast" give the same numbers on random constraint sets."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vision_transport.control.constraint_set import (
    ScalableConstraint,
    build_constraint_set,
    evaluate_constraints,
    expression_constraint,
    follower_terms,
    kind_margins,
)
from vision_transport.control.qfunc import psi_tau

TEXTS = (
    "v_bar**2 + abs(omega)*dist <= 8",
    "omega_bar + dist**2 <= 8",
    "1 <= sqrt(dist) + min(v, omega) <= 9",
    "dist - 0.3*abs(v) >= 0.2",
    "2 <= dist*dist <= 30",
    "v_bar*2 <= 10",                       # no dist: a constant interval
    "max(dist, 1.5) - v*omega <= 6",
    "0.5 <= abs(dist - 2) + v**2",
)


def _norm_to_leader(p, nb):
    return float(np.linalg.norm(nb[0] - p))


def _x_of_last(p, nb):
    return float(nb[-1][0] - p[0])


def _sum_sq(p, nb):
    return float(np.sum((nb - p) ** 2))


PYTHON = (
    ScalableConstraint(g=_norm_to_leader, upper=1.5, gamma=0.3),
    ScalableConstraint(g=_x_of_last, lower=-2.5, upper=0.5, gamma=0.4,
                       grad=lambda p, nb: np.array([-1.0, 0.0])),
    ScalableConstraint(g=_sum_sq, lower=1.0, gamma=0.6, name="spread"),
)

coord = st.floats(-4.0, 4.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coord, coord)


@st.composite
def scenes(draw):
    n_nb = draw(st.integers(1, 4))
    dd = np.array(draw(st.lists(st.floats(0.3, 3.0), min_size=n_nb, max_size=n_nb)))
    if draw(st.booleans()):  # anywhere: typically several terms violated at once
        nb = np.array(draw(st.lists(point, min_size=n_nb, max_size=n_nb)), dtype=float)
    else:  # near the desired distances: few active terms, the product rule
        ang = np.array(draw(st.lists(st.floats(-np.pi, np.pi), min_size=n_nb,
                                     max_size=n_nb)))
        f = np.array(draw(st.lists(st.floats(0.5, 1.3), min_size=n_nb, max_size=n_nb)))
        nb = (dd * f)[:, None] * np.column_stack((np.cos(ang), np.sin(ang)))
    obs = np.array(draw(st.lists(point, max_size=25)), dtype=float).reshape(-1, 2)
    if obs.shape[0] and draw(st.booleans()):
        obs[0] = 0.5 * nb[0]  # a point on the leader link
    texts = draw(st.lists(st.sampled_from(TEXTS), max_size=5))
    gam = st.floats(0.05, 1.0)
    cs = build_constraint_set(
        desired_dist=dd,
        link_idx=draw(st.lists(st.integers(0, n_nb - 1), max_size=2, unique=True)),
        r_minus=draw(st.floats(0.2, 0.9)), r_plus=draw(st.floats(1.1, 2.0)),
        rho_c=draw(st.floats(0.1, 0.6)), c_max=draw(st.floats(3.0, 10.0)),
        d_o=draw(st.floats(0.2, 1.0)), d_l=draw(st.floats(0.2, 1.0)),
        gamma_scale=draw(gam), gamma_robot=draw(gam), gamma_obstacle=draw(gam),
        gamma_link=draw(gam), v_bar=draw(st.floats(0.2, 2.0)),
        omega_bar=draw(st.floats(0.2, 2.0)),
        expressions=[expression_constraint(t, gamma=draw(gam)) for t in texts],
        python=draw(st.lists(st.sampled_from(PYTHON), max_size=3)))
    return cs, nb, obs


@settings(max_examples=300, deadline=None, derandomize=True)
@given(scenes())
def test_reference_and_fast_agree(scene):
    cs, nb, obs = scene
    fast = evaluate_constraints(cs, nb, obs, method="fast")
    ref = evaluate_constraints(cs, nb, obs, method="reference")
    assert fast.margin.shape == ref.margin.shape == (cs.n_terms,)
    np.testing.assert_allclose(ref.margin, fast.margin, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ref.grad, fast.grad, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(ref.dist, fast.dist)
    assert (ref.rho_o, ref.rho_l) == (fast.rho_o, fast.rho_l)
    assert kind_margins(cs, ref.margin) == kind_margins(cs, fast.margin)

    f = follower_terms(cs, nb, obs, method="fast")
    r = follower_terms(cs, nb, obs, method="reference")
    np.testing.assert_allclose(r[0], f[0], rtol=1e-12, atol=1e-12)
    assert abs(r[1] - f[1]) <= 1e-9 and abs(r[3] - f[3]) <= 1e-9
    scale = 1.0 + float(np.linalg.norm(f[2]))
    np.testing.assert_allclose(r[2], f[2], rtol=1e-9, atol=1e-9 * scale)
    assert (r[4], r[5]) == (f[4], f[5])


margins = st.one_of(st.floats(-0.5, 1.5), st.just(0.0), st.just(np.inf))


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(st.tuples(margins, st.floats(0.05, 1.0), point), max_size=120))
def test_psi_tau_methods_agree(terms):
    n = len(terms)
    margin = np.array([t[0] for t in terms], dtype=float).reshape(n)
    gamma = np.array([t[1] for t in terms], dtype=float).reshape(n)
    grad = np.array([t[2] for t in terms], dtype=float).reshape(n, 2)
    psi_f, tau_f, beta_f = psi_tau(margin, gamma, grad, method="fast")
    psi_r, tau_r, beta_r = psi_tau(margin, gamma, grad, method="reference")
    assert abs(psi_f - psi_r) <= 1e-9 and abs(beta_f - beta_r) <= 1e-9
    scale = 1.0 + float(np.linalg.norm(tau_f))
    np.testing.assert_allclose(tau_r, tau_f, rtol=1e-9, atol=1e-9 * scale)
