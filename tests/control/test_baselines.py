"""The CBF-QP and HQP baselines: they keep their barrier rows where the QP is feasible,
report infeasibility as a typed result, agree with Algorithm 3 far from every constraint,
and their centralised forms couple the followers; the missing extra is one line."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vision_transport.config import load_scenario
from vision_transport.config.control_params import follower_params, followers_sq
from vision_transport.control.baselines import FALLBACK, STATUSES, _qp
from vision_transport.control.baselines.barrier import displacement_jacobian
from vision_transport.control.baselines.central import (
    TeamMember,
    central_cbf_qp,
    central_hqp,
    team_problem,
)
from vision_transport.control.baselines.distributed import (
    HQP_LEVELS,
    cbf_qp_step,
    follower_rows,
    hqp_step,
    make_baseline_params,
    term_levels,
)
from vision_transport.control.formation import formation_slots, neighbour_robots
from vision_transport.control.geometry import inverse_transform_points, unicycle_integrate
from vision_transport.control.preservation import (
    PROCESS_NORMAL,
    FollowerObservation,
    follower_step,
)
from vision_transport.errors import ConfigError

SC = load_scenario("paper-sim")
FP = [follower_params(SC, i) for i in (1, 2, 3)]
BP = [make_baseline_params(fp, SC.scenario.dt_s) for fp in FP]
SLOTS = formation_slots(followers_sq(SC))  # leader at the origin, followers behind
FAST = settings(max_examples=30, derandomize=True, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


def at_slots(i: int, x_e=0.0, y_e=0.0, theta_e=0.0, v_r=0.5, omega_r=0.0,
             obstacles=None) -> FollowerObservation:
    """Follower i (1-based) at its slot, everyone else at theirs."""
    nb = SLOTS[neighbour_robots(3, i)] - SLOTS[i]
    obs = np.zeros((0, 2)) if obstacles is None else np.asarray(obstacles, dtype=float)
    return FollowerObservation(x_e, y_e, theta_e, v_r, omega_r, nb, obs)


small = st.floats(-0.3, 0.3)


@FAST
@given(x_e=small, y_e=small, theta_e=small, v_r=st.floats(0.0, 0.5),
       omega_r=st.floats(-0.3, 0.3), i=st.sampled_from([1, 2, 3]))
def test_unconstrained_case_is_the_normal_law(x_e, y_e, theta_e, v_r, omega_r, i):
    """In formation with no obstacle point, Algorithm 3 is in its normal process and both
    baselines give the same command (the clipped normal law) within solver tolerance."""
    obs = at_slots(i, x_e, y_e, theta_e, v_r, omega_r, [[8.0, 8.0], [-9.0, 7.5]])
    ours = follower_step(obs, FP[i - 1])
    assert ours.process == PROCESS_NORMAL
    for step in (cbf_qp_step, hqp_step):
        r = step(obs, BP[i - 1])
        assert r.status == "optimal"
        assert r.command.v == pytest.approx(ours.v, abs=1e-9)
        assert r.command.omega == pytest.approx(ours.omega, abs=1e-9)
        assert r.command.process == PROCESS_NORMAL
        assert (r.command.v_n, r.command.omega_n) == (ours.v_n, ours.omega_n)
        assert r.command.beta == ours.beta == 0.0


@st.composite
def perturbed(draw):
    i = draw(st.sampled_from([1, 2, 3]))
    base = at_slots(i)
    shift = np.array(draw(st.lists(st.floats(-0.6, 0.6), min_size=6, max_size=6)))
    nb = base.neighbours_body + shift.reshape(3, 2)
    pts = draw(st.lists(st.tuples(st.floats(-4, 4), st.floats(-4, 4)), max_size=12))
    obs = np.array(pts, dtype=float).reshape(-1, 2)
    obs = obs[np.hypot(obs[:, 0], obs[:, 1]) > 0.05]
    return i, FollowerObservation(draw(small), draw(small), draw(small),
                                  draw(st.floats(0.0, 0.8)), draw(small), nb, obs)


@FAST
@given(perturbed())
def test_feasible_steps_keep_every_barrier_row_and_the_box(case):
    i, obs = case
    bp = BP[i - 1]
    fr = follower_rows(obs, bp)
    cbf = cbf_qp_step(obs, bp)
    hqp = hqp_step(obs, bp)
    assert cbf.status in STATUSES and hqp.status in STATUSES
    assert hqp.status != "infeasible"  # the slack levels always have a solution
    for r in (cbf, hqp):
        c = r.command
        assert abs(c.v) <= bp.follower.v_bar and abs(c.omega) <= bp.follower.omega_bar
    if cbf.status == "optimal":
        u = np.array([cbf.command.v, cbf.command.omega])
        assert np.all(fr.A @ u >= fr.b - 1e-9)
        # a feasible CBF-QP means no HQP level needs a slack: the same rows hold, and the
        # HQP's last level is the same problem: the same command
        assert hqp.status == "optimal" and max(hqp.slack, default=0.0) == 0.0
        u = np.array([hqp.command.v, hqp.command.omega])
        assert np.all(fr.A @ u >= fr.b - 1e-9)
        assert np.allclose(u, [cbf.command.v, cbf.command.omega], atol=1e-9)
    else:
        assert (cbf.command.v, cbf.command.omega) == FALLBACK
        assert cbf.command.process != PROCESS_NORMAL
        assert hqp.status == "relaxed"


def test_the_barrier_row_is_the_margin_after_one_step_to_first_order():
    """h(x_{k+1}) from the exact unicycle step matches the linearised row's prediction
    to O(dt^2) for the robot-distance term of a neighbour ahead."""
    bp = BP[0]
    obs = at_slots(1)
    fr = follower_rows(obs, bp)
    u = np.array([0.6, 0.4])
    k = int(np.flatnonzero(fr.rows == 2 * 3)[0])  # robot distance to the leader
    dp0, J = displacement_jacobian(*fr.u_ref, bp.dt)
    predicted = fr.margin[fr.rows[k]] + fr.grad[fr.rows[k]] @ (dp0 + J @ (u - fr.u_ref))
    after = unicycle_integrate(0.0, 0.0, 0.0, u[0], u[1], bp.dt)
    nb = inverse_transform_points(np.array(after), obs.neighbours_body)
    exact = float(np.hypot(*nb[0])) - bp.follower.constraints.rho_c
    assert predicted == pytest.approx(exact, abs=bp.dt ** 2)


def boxed_in() -> FollowerObservation:
    """Two neighbours 0.2 m ahead and behind (rho_c = 0.4 m): moving away from one is
    moving into the other, so no command keeps both barrier rows."""
    nb = np.array([[0.2, 0.0], [-0.2, 0.0], [-1.0, 1.0]])
    return FollowerObservation(0.0, 0.0, 0.0, 0.5, 0.0, nb, np.zeros((0, 2)))


def test_infeasibility_is_a_typed_result_and_the_cbf_qp_stops():
    obs = boxed_in()
    cbf = cbf_qp_step(obs, BP[0])
    assert cbf.status == "infeasible"
    assert (cbf.command.v, cbf.command.omega) == FALLBACK
    hqp = hqp_step(obs, BP[0])
    assert hqp.status == "relaxed"
    assert hqp.slack[0] > 1e-3  # the safety level could not hold all its rows
    assert abs(hqp.command.v) <= BP[0].follower.v_bar


def test_levels_follow_the_kinds():
    cs = FP[0].constraints
    lv = term_levels(FP[0])
    assert lv.shape == (cs.n_terms,)
    for name, start in zip(cs.kind_names, cs.kind_starts, strict=True):
        want = next(k for k, names in enumerate(HQP_LEVELS) if name in names)
        assert lv[start] == want


def team(poses: np.ndarray, obstacles=None) -> list[TeamMember]:
    """Members for followers at world ``poses`` (3, 3), the leader at the origin."""
    allp = np.vstack([[0.0, 0.0, 0.0], poses])
    out = []
    for i in (1, 2, 3):
        nbr = tuple(neighbour_robots(3, i))
        nb = inverse_transform_points(allp[i], allp[list(nbr), :2])
        obs = FollowerObservation(0.0, 0.0, 0.0, 0.5, 0.0, nb,
                                  np.zeros((0, 2)) if obstacles is None else obstacles)
        out.append(TeamMember(BP[i - 1], obs, allp[i], nbr))
    return out


def test_centralised_forms_agree_far_from_constraints_and_couple_pairs():
    poses = np.column_stack([SLOTS[1:], [0.05, -0.05, 0.0]])
    members = team(poses)
    pr = team_problem(members)
    assert pr.A.shape[1] == 6
    # pair rows: some rows carry two followers' variables
    blocks = np.abs(pr.A).reshape(pr.A.shape[0], 3, 2).sum(axis=2) > 0
    assert np.any(blocks.sum(axis=1) == 2)
    for fn in (central_cbf_qp, central_hqp):
        r = fn(members)
        assert r.status == "optimal" and r.commands.shape == (3, 2)
        assert r.variables >= 6 and r.constraints == pr.b.size
        assert np.allclose(r.commands.ravel(), pr.u_ref, atol=1e-9)


def test_centralised_infeasible_is_typed():
    poses = np.array([[-1.0, 0.1, 0.0], [-1.0, -0.1, 0.0], [-2.0, 0.0, 0.0]])
    members = team(poses)
    # follower 1 squeezed between follower 2 and a leader 0.2 m away on the other side
    allp = np.array([[-1.0, 0.3, 0.0], *poses])
    members[0] = TeamMember(BP[0], FollowerObservation(
        0.0, 0.0, 0.0, 0.5, 0.0, inverse_transform_points(allp[1], allp[[0, 2, 3], :2]),
        np.zeros((0, 2))), allp[1], members[0].neighbours)
    r = central_cbf_qp(members)
    assert r.status in ("optimal", "infeasible")
    h = central_hqp(members)
    assert h.status in ("optimal", "relaxed")
    assert np.all(np.abs(h.commands) <= np.array([1.8, 1.8]) + 1e-12)


def test_a_missing_solver_is_one_config_error_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "quadprog", None)
    monkeypatch.setattr(_qp, "_SOLVER", None)
    with pytest.raises(ConfigError) as err:
        make_baseline_params(FP[0], 0.05)
    text = str(err.value)
    assert "'baselines'" in text and "\n" not in text
