"""One function per paper constraint: values, finite-difference gradients, the kinds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.control.constraint_set import (
    CONSTRAINT_KINDS,
    KIND_EQUATIONS,
    KINDS,
    TERM_KINDS,
    ScalableConstraint,
    build_constraint_set,
    expression_constraint,
    formation_scale_2a,
    kind_margins,
    link_distance_2d,
    neighbour_distances,
    obstacle_distance_2b,
    robot_distance_2c,
    scalable_2g,
    sensor_range_2f,
    velocity_2e,
)

H = 1e-6
RNG = np.random.default_rng(7)


def fd_grad(fun, shift_points, h=H):
    """Central differences of fun(points - dp) with respect to dp (the follower moving by dp
    moves everything by -dp in its body frame)."""
    out = []
    for e in (np.array([h, 0.0]), np.array([0.0, h])):
        out.append((np.asarray(fun(*(p - e for p in shift_points)), dtype=float)
                    - np.asarray(fun(*(p + e for p in shift_points)), dtype=float)) / (2 * h))
    return np.stack(out, axis=-1)


def distance_gradient(fn, nb, *args):
    """Gradient of fn's margins w.r.t. p_i from (margin, slope) and neighbour_distances."""
    dist, dgrad = neighbour_distances(nb)
    margin, slope = fn(dist, *args)
    return margin, slope[..., None] * dgrad


@pytest.mark.parametrize("fn,args", [
    (formation_scale_2a, (np.array([1.4, 2.0, 1.4]), 0.3, 1.2)),
    (robot_distance_2c, (0.4,)),
    (sensor_range_2f, (10.0,)),
])
def test_distance_constraints_fd(fn, args):
    for _ in range(20):
        nb = RNG.uniform(-3, 3, (3, 2))
        margin, grad = distance_gradient(fn, nb, *args)
        fd = fd_grad(lambda q: fn(neighbour_distances(q)[0], *args)[0], [nb])
        np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-7)
        # the slope is d margin / d dist
        d = neighbour_distances(nb)[0]
        fd_d = (fn(d + H, *args)[0] - fn(d - H, *args)[0]) / (2 * H)
        np.testing.assert_allclose(fn(d, *args)[1], fd_d, rtol=1e-6)


def test_distance_constraint_values():
    m, _ = formation_scale_2a(np.array([1.0, 2.0]), np.array([2.0, 2.0]), 0.3, 1.2)
    np.testing.assert_allclose(m, [[0.4, 1.4], [1.4, 0.4]])
    assert robot_distance_2c(0.5, 0.4)[0] == pytest.approx(0.1)
    assert sensor_range_2f(9.0, 10.0)[0] == pytest.approx(1.0)
    # formation_scale_2a broadcasts over truth arrays (time x robots), as eval uses it
    m, _ = formation_scale_2a(np.ones((5, 3)), np.full(3, 2.0), 0.3, 1.2)
    assert m.shape == (2, 5, 3)


def test_obstacle_distance_2b():
    obs = np.array([[0.3, -0.4], [2.0, 2.0]])
    margin, grad, rho = obstacle_distance_2b(obs, 0.2)
    assert rho == pytest.approx(0.5) and margin == pytest.approx(0.3)
    np.testing.assert_allclose(grad, fd_grad(lambda o: obstacle_distance_2b(o, 0.2)[0],
                                             [obs]), rtol=1e-6)
    margin, grad, rho = obstacle_distance_2b(np.zeros((0, 2)), 0.2)
    assert rho == math.inf and margin == math.inf and np.all(grad == 0)


def test_link_distance_2d_fd():
    checked = 0
    for _ in range(100):
        A = RNG.uniform(-2, 2, (2, 2))
        obs = RNG.uniform(-2, 2, (20, 2))
        margin, grad, rho = link_distance_2d(A, obs, 0.4)
        if not math.isfinite(rho):
            continue
        assert margin == rho - 0.4
        fd = fd_grad(lambda a, o: link_distance_2d(a, o, 0.4)[0], [A, obs], h=1e-7)
        if not np.all(np.isfinite(fd)) or np.linalg.norm(fd) > 10:
            continue  # a point entered or left D_ij: not differentiable here
        if np.allclose(grad, fd, rtol=1e-5, atol=1e-6):
            checked += 1
    assert checked > 20


def test_velocity_2e():
    assert velocity_2e(0.5, -1.0, 1.8, 1.8) == pytest.approx((1.3, 0.8))
    mv, mw = velocity_2e(np.array([2.0, -0.1]), np.array([0.0, -3.0]), 1.8, 1.8)
    np.testing.assert_allclose(mv, [-0.2, 1.7])
    np.testing.assert_allclose(mw, [1.8, -1.2])


@pytest.mark.parametrize("text", ["v_bar**2 + abs(omega)*dist <= 8",
                                  "1 <= sqrt(dist) + min(v, omega) <= 9",
                                  "2 <= dist*dist <= 30", "v_bar*2 <= 10"])
def test_scalable_2g_expression_fd(text):
    ec = expression_constraint(text)
    for _ in range(10):
        nb = RNG.uniform(0.5, 3, (3, 2)) * RNG.choice([-1, 1], (3, 2))
        lower, upper = scalable_2g(ec, nb, 1.8, 1.8)
        assert (lower is None) == (not math.isfinite(ec.lower))
        assert (upper is None) == (not math.isfinite(ec.upper))
        for k, side in enumerate((lower, upper)):
            if side is None:
                continue
            margin, grad = side
            assert margin.shape == (3,) and grad.shape == (3, 2)
            fd = fd_grad(lambda q, k=k: scalable_2g(ec, q, 1.8, 1.8)[k][0], [nb], h=1e-5)
            np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6)


def test_scalable_2g_python_fd():
    sc = ScalableConstraint(g=lambda p, nb: float(np.linalg.norm(nb[0] - p)), lower=0.5,
                            upper=1.5, gamma=0.3)
    nb = np.array([[1.0, 0.9], [0.0, 2.0]])
    lower, upper = scalable_2g(sc, nb, 1.8, 1.8)
    assert lower[0][0] == pytest.approx(math.hypot(1.0, 0.9) - 0.5)
    assert upper[0][0] == pytest.approx(1.5 - math.hypot(1.0, 0.9))
    for k, side in enumerate((lower, upper)):
        fd = fd_grad(lambda q, k=k: scalable_2g(sc, q, 1.8, 1.8)[k][0], [nb])
        np.testing.assert_allclose(side[1], fd.reshape(1, 2), rtol=1e-5, atol=1e-7)


def test_kinds_one_source_of_truth():
    assert KINDS == ("obstacle_distance", "link_distance", "robot_distance",
                     "formation_scale", "sensor_range", "velocity", "scalable")
    assert dict(CONSTRAINT_KINDS) == KIND_EQUATIONS
    assert sorted(KIND_EQUATIONS.values()) == ["2a", "2b", "2c", "2d", "2e", "2f", "2g"]
    assert tuple(k for k in KINDS if k != "velocity") == TERM_KINDS
    cs = build_constraint_set(
        desired_dist=[1.4, 2.0, 1.4], link_idx=(0, 2), r_minus=0.3, r_plus=1.2, rho_c=0.4,
        c_max=10.0, d_o=0.5, d_l=0.4, gamma_scale=0.2, gamma_robot=0.5, gamma_obstacle=0.8,
        gamma_link=0.8, v_bar=1.8, omega_bar=1.8,
        expressions=[expression_constraint("omega_bar + dist**2 <= 8")])
    assert sorted(cs.kind_names) == sorted(TERM_KINDS)
    km = kind_margins(cs, np.arange(cs.n_terms, dtype=float))
    assert tuple(km) == TERM_KINDS
    assert km["formation_scale"] == 0.0 and km["link_distance"] == cs.n_terms - 1
