"""Q functions, Psi/tau gradients, link distance and the constraint set."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vision_transport.control.constraint_set import (
    ScalableConstraint,
    build_constraint_set,
    evaluate_constraints,
    expression_constraint,
    link_distance,
)
from vision_transport.control.formation import (
    desired_distances,
    follower_links,
    polygon_neighbours,
)
from vision_transport.control.qfunc import (
    dq_a,
    dq_b,
    dq_c,
    psi_tau,
    psi_value,
    q_a,
    q_b,
    q_c,
)

GAM = 0.3


def test_q_known_answers():
    # 1 on its bound, 0 at bound +- gamma (inside), as printed in Section IV-B.
    assert q_b(1.0, 1.0, GAM) == pytest.approx(1.0)
    assert q_b(1.0 + GAM, 1.0, GAM) == pytest.approx(0.0)
    assert q_b(5.0, 1.0, GAM) == 0.0
    assert q_c(2.0, 2.0, GAM) == pytest.approx(1.0)
    assert q_c(2.0 - GAM, 2.0, GAM) == pytest.approx(0.0)
    assert q_a(0.0, 0.0, 3.0, GAM) == pytest.approx(1.0)
    assert q_a(3.0, 0.0, 3.0, GAM) == pytest.approx(1.0)
    assert q_a(1.5, 0.0, 3.0, GAM) == 0.0
    # A value of the printed formula: (g - d - gam)^2 / (g - d + gam^2).
    g = 1.1
    assert q_b(g, 1.0, GAM) == pytest.approx((g - 1.0 - GAM) ** 2 / (g - 1.0 + GAM ** 2))
    g = 2.9
    assert q_a(g, 0.0, 3.0, GAM) == pytest.approx((g - 3.0 + GAM) ** 2 / (3.0 - g + GAM ** 2))
    # Violated: clamped to 1.
    assert q_b(0.5, 1.0, GAM) == 1.0
    assert q_c(2.5, 2.0, GAM) == 1.0


def test_q_continuity_at_joins():
    eps = 1e-9
    for join in (1.0 + GAM,):
        assert abs(q_b(join - eps, 1.0, GAM) - q_b(join + eps, 1.0, GAM)) < 1e-8
        # C^1: the slope vanishes at the inner join.
        assert abs(dq_b(join - eps, 1.0, GAM)) < 1e-7
    for join in (GAM, 3.0 - GAM):
        assert abs(q_a(join - eps, 0.0, 3.0, GAM) - q_a(join + eps, 0.0, 3.0, GAM)) < 1e-8
        assert abs(dq_a(join - eps, 0.0, 3.0, GAM)) < 1e-7
        assert abs(dq_a(join + eps, 0.0, 3.0, GAM)) < 1e-7


@pytest.mark.parametrize("g", [1.0001, 1.05, 1.15, 1.29])
def test_dq_matches_finite_differences(g):
    h = 1e-7
    fd = (q_b(g + h, 1.0, GAM) - q_b(g - h, 1.0, GAM)) / (2 * h)
    assert dq_b(g, 1.0, GAM) == pytest.approx(fd, rel=1e-6)
    gc = 3.0 - (g - 1.0)
    fd = (q_c(gc + h, 3.0, GAM) - q_c(gc - h, 3.0, GAM)) / (2 * h)
    assert dq_c(gc, 3.0, GAM) == pytest.approx(fd, rel=1e-6)
    fd = (q_a(gc + h, 1.0, 3.0, GAM) - q_a(gc - h, 1.0, 3.0, GAM)) / (2 * h)
    assert dq_a(gc, 1.0, 3.0, GAM) == pytest.approx(fd, rel=1e-6)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(g=st.floats(-10, 10), lo=st.floats(-5, 0), width=st.floats(0.5, 5),
       gam=st.floats(0.01, 2))
def test_q_in_unit_interval(g, lo, width, gam):
    hi = lo + width
    gam = min(gam, 0.49 * width)
    for q in (q_b(g, lo, gam), q_c(g, hi, gam), q_a(g, lo, hi, gam)):
        assert 0.0 <= float(q) <= 1.0


# ---------------------------------------------------------------------------------------


def paper_set(i=1, expressions=True):
    sq = [[1, -1], [1, 1], [2, 0]]
    ex = [expression_constraint("v_bar**2 + abs(omega)*dist <= 8"),
          expression_constraint("omega_bar + dist**2 <= 8")] if expressions else []
    return build_constraint_set(
        desired_dist=desired_distances(sq, i), link_idx=follower_links(sq, i), r_minus=0.3,
        r_plus=1.2, rho_c=0.4, c_max=10.0, d_o=0.5, d_l=0.4, gamma_scale=0.2,
        gamma_robot=0.5, gamma_obstacle=0.8, gamma_link=0.8, v_bar=1.8, omega_bar=1.8,
        expressions=ex)


def psi_at(cs, nb, obs, dp):
    """Psi with the follower moved by dp: in its body frame everything moves by -dp."""
    st_ = evaluate_constraints(cs, nb - dp, obs - dp)
    return psi_value(st_.margin, cs.gamma)


def check_tau(cs, nb, obs, rel=1e-6):
    st_ = evaluate_constraints(cs, nb, obs)
    assert np.all(st_.margin > 0), st_.margin  # FD of the clamped Q is 0 where violated
    psi, tau, beta = psi_tau(st_.margin, cs.gamma, st_.grad)
    assert psi == pytest.approx(psi_value(st_.margin, cs.gamma), abs=1e-12)
    h = 1e-6
    fd = np.array([(psi_at(cs, nb, obs, np.array([h, 0])) - psi_at(cs, nb, obs,
                    np.array([-h, 0]))) / (2 * h),
                   (psi_at(cs, nb, obs, np.array([0, h])) - psi_at(cs, nb, obs,
                    np.array([0, -h]))) / (2 * h)])
    assert np.linalg.norm(tau - fd) <= rel * max(np.linalg.norm(fd), 1e-3) + 1e-9
    return psi, tau, beta


def test_tau_matches_finite_differences_several_active():
    cs = paper_set(1)
    # Leader too close (2a lower and 2c active), follower 3 close to its scalable bound,
    # an obstacle within d_o + gamma_o and a point next to a link.
    nb = np.array([[0.55, 0.45], [0.3, 2.3], [-1.1, 1.05]])
    obs = np.array([[0.2, -1.0], [0.3, -1.1], [-0.2, 0.9], [4.0, 4.0]])
    psi, tau, beta = check_tau(cs, nb, obs)
    assert 0.0 < psi < 1.0 and beta > 0.0


def test_tau_next_to_boundary_where_p_is_zero():
    cs = paper_set(1, expressions=False)
    # Obstacle 1e-5 m outside d_o: P ~ 0 for that term, and others active too.
    obs = np.array([[0.0, -0.5 - 1e-5], [0.9, -0.6]])
    nb = np.array([[0.6, 0.5], [0.0, 2.0], [-1.0, 1.0]])
    nb = np.array([[0.6, 0.5], [0.0, 2.0], [-1.0, 1.0]])
    psi, tau, beta = check_tau(cs, nb, obs)
    assert beta > 0.9999
    assert np.all(np.isfinite(tau))


def test_tau_on_boundary_no_division():
    cs = paper_set(1, expressions=False)
    obs = np.array([[0.0, -0.5], [0.0, 0.7]])  # exactly on d_o: P = 0
    nb = np.array([[1.0, 1.0], [0.0, 2.0], [-1.0, 1.0]])
    st_ = evaluate_constraints(cs, nb, obs)
    psi, tau, beta = psi_tau(st_.margin, cs.gamma, st_.grad)
    assert psi == pytest.approx(1.0) and beta == pytest.approx(1.0)
    assert np.all(np.isfinite(tau)) and np.linalg.norm(tau) > 0
    assert st_.margin[-2] == 0.0 and np.all(st_.margin[:-2] > 0) and st_.margin[-1] > 0
    # -tau points away from the obstacle at -y.
    assert tau[1] < 0


def test_link_distance_gradient_fd():
    rng = np.random.default_rng(3)
    for _ in range(50):
        A = rng.uniform(-2, 2, size=(2, 2))
        obs = rng.uniform(-2, 2, size=(30, 2))
        rho, g = link_distance(A, obs)
        if not math.isfinite(rho):
            continue
        h = 1e-7
        fd = []
        for e in (np.array([h, 0.0]), np.array([0.0, h])):
            rp, _ = link_distance(A - e, obs - e)
            rm, _ = link_distance(A + e, obs + e)
            fd.append((rp - rm) / (2 * h))
        if abs(rp - rho) > 1e-5 or abs(rm - rho) > 1e-5:
            continue  # the minimiser switched: not differentiable here
        assert np.allclose(g, fd, rtol=1e-5, atol=1e-6)


def test_link_distance_known_answer():
    A = np.array([[2.0, 0.0]])
    obs = np.array([[1.0, 0.5], [3.0, 0.1], [-1.0, 0.05]])  # only the first is in D_ij
    rho, g = link_distance(A, obs)
    assert rho == pytest.approx(0.5)
    # Moving the follower up (+y) brings the edge end up, the midpoint by half as much.
    assert g[1] == pytest.approx(-0.5)
    rho, _ = link_distance(A, np.array([[3.0, 0.1]]))
    assert rho == math.inf


def test_polygon_neighbours_paper_formation():
    xy = [[0, 0], [-1, -1], [-1, 1], [-2, 0]]  # leader, f1 (right), f2 (left), f3 behind
    nbs = polygon_neighbours(xy)
    assert set(nbs[0]) == {1, 2}
    assert set(nbs[3]) == {1, 2}
    assert set(nbs[1]) == {0, 3}
    # As indices into follower 1's neighbour array [leader, f2, f3]:
    assert follower_links([[1, -1], [1, 1], [2, 0]], 1) == (0, 2)


def test_desired_distances():
    d = desired_distances([[1, -1], [1, 1], [2, 0]], 1)
    assert d == pytest.approx([math.sqrt(2), 2.0, math.sqrt(2)])


def test_margins_and_kinds():
    cs = paper_set(1)
    nb = np.array([[1.0, 1.0], [0.0, 2.0], [-1.0, 1.0]])
    st_ = evaluate_constraints(cs, nb, np.zeros((0, 2)))
    assert st_.rho_o == math.inf and st_.rho_l == math.inf
    assert cs.n_terms == st_.margin.size == 20
    psi, tau, beta = psi_tau(st_.margin, cs.gamma, st_.grad)
    assert psi == 0.0 and beta == 0.0 and np.all(tau == 0.0)


def test_python_scalable_constraint_fd_gradient():
    # Keep the leader (row 0) within 1.5 m: g = ||p_l - p_i||.
    sc = ScalableConstraint(g=lambda p, nb: float(np.linalg.norm(nb[0] - p)), upper=1.5,
                            gamma=0.3)
    cs = build_constraint_set(
        desired_dist=[1.4, 2.0, 1.4], link_idx=(0, 2), r_minus=0.3, r_plus=1.2, rho_c=0.4,
        c_max=10.0, d_o=0.5, d_l=0.4, gamma_scale=0.2, gamma_robot=0.5, gamma_obstacle=0.8,
        gamma_link=0.8, v_bar=1.8, omega_bar=1.8, python=[sc])
    nb = np.array([[1.0, 0.9], [0.0, 2.0], [-1.0, 1.0]])
    psi, tau, beta = check_tau(cs, nb, np.zeros((0, 2)), rel=1e-5)
    assert beta > 0


def test_psi_non_increasing_along_minus_tau():
    """Single integrator p' = -tau (proof of Theorem 2): Psi does not increase."""
    cs = paper_set(1)
    nb = np.array([[0.6, 0.5], [0.2, 2.1], [-1.0, 1.0]])
    # One obstacle point that stays in the same D_ij: rho_o and rho_l stay smooth along the
    # flow (a point entering or leaving D_ij makes rho_l jump; no descent holds across).
    obs = np.array([[0.6, -0.2]])
    p = np.zeros(2)
    dt = 0.002
    last = psi_at(cs, nb, obs, p)
    assert last > 0
    for _ in range(1000):
        st_ = evaluate_constraints(cs, nb - p, obs - p)
        _, tau, _ = psi_tau(st_.margin, cs.gamma, st_.grad)
        p = p - dt * tau
        now = psi_at(cs, nb, obs, p)
        assert now <= last + 1e-12
        last = now
    assert last < 0.5 * psi_at(cs, nb, obs, np.zeros(2))
