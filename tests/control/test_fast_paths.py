"""The follower step's fast paths give the numbers of the reference evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from vision_transport.control.constraint_set import (
    ScalableConstraint,
    build_constraint_set,
    evaluate_constraints,
    expression_constraint,
    follower_terms,
)
from vision_transport.control.formation import desired_distances, follower_links
from vision_transport.control.qfunc import psi_tau


def _set(python=()):
    sq = [[1, -1], [1, 1], [2, 0]]
    ex = [expression_constraint("v_bar**2 + abs(omega)*dist <= 8"),
          expression_constraint("omega_bar + dist**2 <= 8"),
          expression_constraint("1 <= sqrt(dist) + min(v, omega) <= 9")]
    return build_constraint_set(
        desired_dist=desired_distances(sq, 1), link_idx=follower_links(sq, 1), r_minus=0.3,
        r_plus=1.2, rho_c=0.4, c_max=10.0, d_o=0.5, d_l=0.4, gamma_scale=0.2,
        gamma_robot=0.5, gamma_obstacle=0.8, gamma_link=0.8, v_bar=1.8, omega_bar=1.8,
        expressions=ex, python=python)


def _psi_tau_oracle(margin, gamma, grad):
    """Algorithm 3 over every term, with numpy, np.delete and the several-on-bound rule
    (independent of both methods of psi_tau)."""
    xc = np.clip(margin, 0.0, gamma)
    den = xc + gamma * gamma
    Q = (xc - gamma) ** 2 / den
    dQ = (xc - gamma) * (xc + 2.0 * gamma * gamma + gamma) / (den * den)
    P = 1.0 - Q
    on = Q >= 1.0
    if on.sum() >= 2:
        w = np.where(on, dQ, 0.0) * np.prod(P[~on])
    else:
        w = np.array([dQ[k] * np.prod(np.delete(P, k)) for k in range(P.size)])
    return 1.0 - np.prod(P), w @ grad, float(Q.max()) if Q.size else 0.0


def test_fast_paths_match_reference():
    sc = ScalableConstraint(g=lambda p, nb: float(np.linalg.norm(nb[0] - p)), upper=1.5,
                            gamma=0.3)
    rng = np.random.default_rng(11)
    for cs in (_set(), _set([sc])):
        for k in range(300):
            nb = np.array([[1.0, 1.0], [0.0, 2.0], [-1.0, 1.0]]) + rng.normal(0, 0.5, (3, 2))
            obs = rng.uniform(-3, 3, (int(rng.integers(0, 60)), 2))
            if k % 7 == 0 and obs.shape[0]:
                obs[0] = 0.5 * nb[0]
            a = evaluate_constraints(cs, nb, obs)
            b = evaluate_constraints(cs, nb, obs, method="reference")
            np.testing.assert_allclose(a.margin, b.margin, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(a.grad, b.grad, rtol=1e-12, atol=1e-12)
            assert (a.rho_o, a.rho_l) == (b.rho_o, b.rho_l)
            psi, tau, beta = psi_tau(a.margin, cs.gamma, a.grad)
            r_psi, r_tau, r_beta = _psi_tau_oracle(a.margin, cs.gamma, a.grad)
            assert abs(psi - r_psi) <= 1e-12 and abs(beta - r_beta) <= 1e-12
            np.testing.assert_allclose(tau, r_tau, rtol=1e-9, atol=1e-12)
            margin, f_psi, f_tau, f_beta, rho_o, rho_l = follower_terms(cs, nb, obs)
            np.testing.assert_array_equal(margin, a.margin)
            assert (f_psi, f_beta, rho_o, rho_l) == (psi, beta, a.rho_o, a.rho_l)
            np.testing.assert_allclose(f_tau, tau, rtol=1e-12, atol=1e-12)


def test_psi_tau_float_and_numpy_paths_agree():
    rng = np.random.default_rng(5)
    for k in range(500):
        n = int(rng.integers(1, 12))
        margin = rng.uniform(-0.2, 1.0, n)
        if k % 4 == 0:
            margin[: int(rng.integers(0, 3))] = 0.0
        gamma = rng.uniform(0.1, 0.8, n)
        grad = rng.normal(0, 1, (n, 2))
        pad = 100  # inactive terms push psi_tau onto its numpy scan
        big = (np.concatenate([margin, np.full(pad, 5.0)]),
               np.concatenate([gamma, np.full(pad, 0.5)]), np.vstack([grad, np.ones((pad, 2))]))
        a, b = psi_tau(margin, gamma, grad), psi_tau(*big)
        r = _psi_tau_oracle(margin, gamma, grad)
        ref = psi_tau(*big, method="reference")
        for x, y, z, w in zip(a, b, r, ref, strict=True):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(x, z, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(w, z, rtol=1e-9, atol=1e-12)


def test_unknown_method_names_the_valid_ones():
    cs = _set()
    nb = np.array([[1.0, 1.0], [0.0, 2.0], [-1.0, 1.0]])
    obs = np.zeros((0, 2))
    for call in (lambda: psi_tau(np.zeros(1), np.ones(1), np.zeros((1, 2)), method="slow"),
                 lambda: evaluate_constraints(cs, nb, obs, method="slow"),
                 lambda: follower_terms(cs, nb, obs, method="slow")):
        with pytest.raises(ValueError, match="'fast', 'reference'"):
            call()
