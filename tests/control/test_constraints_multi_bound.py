"""Psi/tau when several constraints sit on or beyond their bounds at once."""

from __future__ import annotations

import numpy as np

from vision_transport.control.qfunc import psi_tau


def test_single_violated_term_is_the_product_rule():
    margin = np.array([-0.1, 0.05, 5.0])
    gamma = np.array([0.2, 0.2, 0.2])
    grad = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    psi, tau, beta = psi_tau(margin, gamma, grad)
    # P_0 = 0, so tau = dQ_0 * P_1 * grad_0; dQ/dx at the bound = -(2g+1)/g^2
    q1 = (0.05 - 0.2) ** 2 / (0.05 + 0.04)
    expected = -(2 * 0.2 + 1) / 0.04 * (1 - q1) * grad[0]
    np.testing.assert_allclose(tau, expected, rtol=1e-12)
    assert psi == 1.0 and beta == 1.0


def test_two_violated_terms_still_give_a_direction():
    margin = np.array([-0.1, 0.0, 0.05])
    gamma = np.array([0.2, 0.5, 0.2])
    grad = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    for n_extra in (0, 20):  # the float path (few terms) and the numpy path (many)
        m = np.concatenate([margin, np.full(n_extra, 0.1)])
        g = np.concatenate([gamma, np.full(n_extra, 0.2)])
        gr = np.vstack([grad, np.zeros((n_extra, 2))])
        psi, tau, beta = psi_tau(m, g, gr)
        assert beta == 1.0 and psi == 1.0
        assert np.linalg.norm(tau) > 0
        # both violated terms pull their own way (dQ/dx < 0: tau opposes grad x)
        assert tau[0] < 0 and tau[1] < 0
        # moving along -tau increases both violated margins
        step = -1e-3 * tau
        assert grad[0] @ step > 0 and grad[1] @ step > 0
