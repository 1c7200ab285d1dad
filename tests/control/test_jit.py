"""method="jit" (the extra ``fast``): the compiled follower step against the reference
implementation, the interval programs against the expression closures, and the error
without numba."""

from __future__ import annotations

import math
import sys
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.control.test_reference_vs_fast import TEXTS, scenes
from vision_transport.control.constraint_set import (
    build_constraint_set,
    evaluate_constraints,
    follower_terms,
    kind_margins,
)
from vision_transport.control.expressions import parse_expression
from vision_transport.control.interval_program import compile_program, run_program
from vision_transport.control.preservation import (
    FollowerObservation,
    descent_guard,
    follower_step,
    follower_step_python,
    guard_merit,
    predicted_merit,
)
from vision_transport.errors import ConfigError
from vision_transport.eval.benchmarks.controller import (
    _observations,
    _paper_params,
    extra_constraints,
)

numba = pytest.importorskip("numba", reason="method 'jit' needs the extra 'fast'")
from vision_transport.control import _jit_intervals, _jit_kernels  # noqa: E402  (numba)

EDGE_TEXTS = TEXTS + (
    "dist - 1/dist >= -3", "min(dist, 2*v) + max(omega, dist**3) <= 9",
    "sqrt(dist - 0.5) * v <= 3", "(dist*omega)**2 <= 4", "abs(v - dist) / (dist + 1) <= 2",
    "dist**-1 + omega**-2 <= 5", "dist**0.5 - v**3 >= -10", "-dist + -omega <= 3",
    "abs(dist - 2) <= 5", "v / (dist - 1) <= 4", "dist**-3 * v <= 2", "+dist * -v <= 1",
    "max(v, omega, dist) - min(dist, 1, v_bar) <= 3",
)
DISTANCES = (0.0, 1e-9, 0.3, 1.0, 1.41, 2.5, 7.0, 1e200)


def _same(a: float, b: float, tol: float = 1e-12) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= tol * max(1.0, abs(a))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_interval_programs_give_the_closures_numbers():
    """Every grammar construct, on the edge distances (0, inf results, nan), and the
    benchmark's 200 random expressions: the plain interpreter and the compiled one give
    Expression.interval's [lo, hi]."""
    texts = EDGE_TEXTS + tuple(c.expr for c in extra_constraints(200, 0))
    for text in texts:
        e = parse_expression(text)
        for v_bar, omega_bar in ((1.8, 1.8), (0.5, 0.2)):
            prog = compile_program(e.tree, v_bar, omega_bar)
            stlo, sthi = np.empty(max(prog.depth, 1)), np.empty(max(prog.depth, 1))
            for d in DISTANCES:
                lo, hi = e.interval(d, v_bar, omega_bar)
                py = run_program(prog, d)
                jit = _jit_intervals.run_program(prog.ops, prog.args, 0, prog.ops.size, d,
                                                 stlo, sthi)
                for got in (py, jit):
                    assert _same(lo, got[0]) and _same(hi, got[1]), (text, d, (lo, hi), got)


def test_a_constant_expression_is_one_push():
    prog = compile_program(parse_expression("v_bar*2 + omega**2 <= 10").tree, 1.5, 0.5)
    assert prog.ops.tolist() == [0] and prog.args.tolist() == [[3.0, 3.25]]


@settings(max_examples=300, deadline=None, derandomize=True)
@given(scenes())
def test_jit_terms_are_the_reference_numbers(scene):
    cs, nb, obs = scene
    ref = follower_terms(cs, nb, obs, method="reference")
    jit = follower_terms(cs, nb, obs, method="jit")
    np.testing.assert_allclose(jit[0], ref[0], rtol=1e-12, atol=1e-12)
    assert abs(jit[1] - ref[1]) <= 1e-9 and abs(jit[3] - ref[3]) <= 1e-9
    if not ref[5] < 1e-12:
        # A point on a link (the scenes put one there) has a link distance of 0 whose
        # gradient's side is the sign of a rounding error (BLAS's fused multiply-add in
        # the reference, separate roundings here): tau is compared off the link only.
        scale = 1.0 + float(np.linalg.norm(ref[2]))
        np.testing.assert_allclose(jit[2], ref[2], rtol=1e-9, atol=1e-9 * scale)
    assert _same(jit[4], ref[4]) and _same(jit[5], ref[5])
    assert kind_margins(cs, jit[0]).keys() == kind_margins(cs, ref[0]).keys()
    # every term's gradient (the baselines' linearisation)
    full_ref = evaluate_constraints(cs, nb, obs, method="reference")
    full = evaluate_constraints(cs, nb, obs, method="jit")
    np.testing.assert_allclose(full.margin, full_ref.margin, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(full.dist, full_ref.dist, rtol=1e-15, atol=0)
    off_link = np.ones(cs.n_terms, dtype=bool)
    off_link[-1] = not ref[5] < 1e-12  # a point on a link: see above
    np.testing.assert_allclose(full.grad[off_link], full_ref.grad[off_link], rtol=1e-9,
                               atol=1e-9)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(scenes(), st.floats(-1.8, 1.8), st.floats(-1.8, 1.8))
def test_jit_prediction_is_the_reference_merit(scene, v, omega):
    cs, nb, obs = scene
    ref = predicted_merit(cs, nb, obs, v, omega, 0.05, method="reference")
    jit = predicted_merit(cs, nb, obs, v, omega, 0.05, method="jit")
    assert _same(jit, ref, 1e-9)
    margin = follower_terms(cs, nb, obs, method="reference")[0]
    assert _same(_jit_kernels.merit(margin, cs.gamma), guard_merit(cs, margin), 1e-12)


def test_jit_follower_step_is_the_reference_on_the_benchmark_pools():
    """Algorithm 3 with the descent guard (paper-sim's parameters, +0/10/100 scalable
    constraints): the same command and process as method="reference" on every input of
    the benchmark pools, every process among them."""
    seen = set()
    for extra in (0, 10, 100):
        base = _paper_params(extra)
        assert base.guard_dt > 0.0
        ref, jit = replace(base, method="reference"), replace(base, method="jit")
        for seed in (0, 1):
            for obs in _observations(np.random.default_rng(seed)):
                a, b = follower_step(obs, ref), follower_step(obs, jit)
                seen.add(a.process)
                assert a.process == b.process and a.facing == b.facing
                for f in ("v", "omega", "v_o", "omega_o", "beta", "psi", "rho_o", "rho_l"):
                    assert _same(getattr(a, f), getattr(b, f), 1e-9), f
                assert list(a.margins) == list(b.margins)
                assert all(_same(a.margins[k], b.margins[k]) for k in a.margins)
    assert seen == {"normal", "transition", "preservation"}


COMMAND_FIELDS = ("v", "omega", "beta", "v_n", "omega_n", "v_o", "omega_o", "x_e", "y_e",
                  "theta_e", "rho_o", "rho_l", "psi")


def _python_and_compiled(obs: FollowerObservation, p):
    """(follower_step_python, follower_step) of ``obs``, asserted the same command: every
    field in the same order and of the same type, the floats within 1e-12."""
    a, b = follower_step_python(obs, p), follower_step(obs, p)
    assert list(vars(b)) == list(vars(a))  # every field, in order
    assert (a.process, a.facing, a.bound_ok) == (b.process, b.facing, b.bound_ok)
    for f in COMMAND_FIELDS:
        assert _same(getattr(a, f), getattr(b, f)), (f, getattr(a, f), getattr(b, f))
    np.testing.assert_allclose(b.tau, a.tau, rtol=1e-12, atol=1e-15)
    assert list(a.margins) == list(b.margins)
    assert all(_same(a.margins[k], b.margins[k]) for k in a.margins)
    assert type(b.bound_ok) is bool and type(b.facing) is int
    return a, b


def test_the_one_call_step_is_its_python_reference_on_every_branch():
    """follower_step with "jit" (one compiled call) against follower_step_python on the
    same parameters: every field equal within 1e-12, over the benchmark pools, each
    heading mode, the transition's choice with and without a facing band, the
    hysteresis, the guard on and off, margins off, and the last step's facing +-1 / 0."""
    base = replace(_paper_params(0), method="jit")
    assert base.step_constants is not None
    variants = [base, replace(base, heading_mode="paper"), replace(base, guard_dt=0.0),
                replace(base, margins=False, guard_halvings=0),
                replace(base, transition_follows_normal=True, facing_band_mps=0.05,
                        heading_hysteresis_rad=0.1),
                replace(base, transition_follows_normal=True, facing_band_mps=0.0)]
    seen, facings, kept = set(), set(), 0
    for p in variants:
        for seed in (0, 1, 2):
            for o in _observations(np.random.default_rng(seed)):
                for facing in (-1, 0, 1):
                    obs = replace(o, facing=facing)
                    a, b = _python_and_compiled(obs, p)
                    seen.add(a.process)
                    facings.add(b.facing)
                    kept += b.facing == facing
    assert seen == {"normal", "transition", "preservation"} and facings == {-1, 0, 1}
    assert kept > 0


def test_the_one_call_step_reads_every_gain_from_its_own_row():
    """Gains that are all different (paper-sim has v_bar = omega_bar, c1 = c3 and k_v =
    beta_t = v_r), references of both signs large enough to clip the normal law and to
    fail the bound check, no obstacle points, the transition's choice on and off: the
    Python step's command field by field."""
    base = replace(_paper_params(0), method="jit", v_bar=1.3, omega_bar=1.9, c1=0.37,
                   c2=0.71, c3=0.53, k_v=0.9, k_omega=1.7, beta_t=0.42, guard_dt=0.07,
                   guard_halvings=3, heading_hysteresis_rad=0.13, facing_band_mps=0.04)
    rng = np.random.default_rng(7)
    clipped = unbounded = negative = 0
    for follows in (True, False):
        p = replace(base, transition_follows_normal=follows)
        for o in _observations(np.random.default_rng(5)):
            v_r, omega_r = float(rng.choice([-0.9, -0.2, 0.3, 1.2])), float(rng.normal(0, 1))
            for obstacles in (o.obstacles_body, np.zeros((0, 2))):
                obs = replace(o, v_r=v_r, omega_r=omega_r, x_e=float(rng.normal(0, 1.5)),
                              obstacles_body=obstacles, facing=int(rng.integers(-1, 2)))
                a, _ = _python_and_compiled(obs, p)
                clipped += abs(a.v_n) == p.v_bar or abs(a.omega_n) == p.omega_bar
                unbounded += not a.bound_ok
                negative += a.v_n < 0.0
    assert clipped and unbounded and negative
    with pytest.raises(ValueError, match="heading mode"):
        replace(base, heading_mode="nearer")  # the kernel would read it as "paper"


def test_the_one_call_step_only_where_it_covers_the_set():
    """Python scalable constraints, or another evaluator: no compiled step (the
    Python step around the evaluator's calls)."""
    from tests.control.test_reference_vs_fast import PYTHON

    base = _paper_params(0)
    assert base.step_constants is None
    assert replace(base, method="reference").step_constants is None
    with_py = replace(base, constraints=replace(base.constraints, python=PYTHON))
    assert replace(with_py, method="jit").step_constants is None


def test_the_compiled_guard_halves_as_the_reference_does():
    """descent_guard with every halving in one compiled call against the reference's
    one prediction at a time, on speeds that need 0 to all halvings."""
    base = _paper_params(0)
    ref, jit = replace(base, method="reference"), replace(base, method="jit")
    cuts = set()
    for obs in _observations(np.random.default_rng(3)):
        cs = ref.constraints
        margin = follower_terms(cs, obs.neighbours_body, obs.obstacles_body, "reference")[0]
        merit = guard_merit(cs, margin)
        for v, omega in ((1.8, 0.3), (-1.8, -1.0), (0.4, 0.0), (0.0, 1.0)):
            a = descent_guard(merit, v, omega, obs.neighbours_body, obs.obstacles_body, ref)
            b = descent_guard(merit, v, omega, obs.neighbours_body, obs.obstacles_body, jit)
            assert a == b
            cuts.add(round(a / v, 4) if v else None)
    assert {1.0, 0.0} <= cuts  # kept and stopped among them


def test_python_constraints_and_degenerate_scenes_under_jit():
    """Python scalable constraints (evaluated in Python, passed in), no obstacle points,
    no links and a neighbour on the follower: the reference numbers."""
    from tests.control.test_reference_vs_fast import PYTHON

    cs = build_constraint_set(
        desired_dist=np.array([1.0, 1.4]), link_idx=[0, 1], r_minus=0.5, r_plus=1.3,
        rho_c=0.3, c_max=8.0, d_o=0.5, d_l=0.4, gamma_scale=0.2, gamma_robot=0.5,
        gamma_obstacle=0.8, gamma_link=0.8, v_bar=1.0, omega_bar=1.0, python=PYTHON)
    nb = np.array([[0.9, 0.2], [0.0, 0.0]])
    for obs in (np.zeros((0, 2)), np.array([[0.4, 0.1], [2.0, -1.0]])):
        ref = follower_terms(cs, nb, obs, method="reference")
        jit = follower_terms(cs, nb, obs, method="jit")
        np.testing.assert_allclose(jit[0], ref[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(jit[2], ref[2], rtol=1e-9, atol=1e-9)
        for v in (0.5, -1.0):
            assert _same(predicted_merit(cs, nb, obs, v, 0.4, 0.05, "jit"),
                         predicted_merit(cs, nb, obs, v, 0.4, 0.05, "reference"), 1e-9)
    p = replace(_paper_params(0), method="jit")
    obs = FollowerObservation(0.1, 0.0, 0.0, 0.5, 0.0, np.array([[1.0, 1.0], [0.0, 2.0],
                                                                 [-1.0, 1.0]]),
                              np.zeros((0, 2)))
    assert follower_step(obs, p).rho_o == math.inf


def test_jit_without_numba_is_a_one_line_error_naming_the_extra(monkeypatch):
    from vision_transport.control import _jit_terms
    from vision_transport.control.preservation import make_follower_params

    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.delitem(sys.modules, "vision_transport.control._jit_kernels")
    monkeypatch.delattr("vision_transport.control._jit_kernels", raising=False)
    with pytest.raises(ConfigError) as err:
        _jit_terms.kernels()
    assert "'fast'" in str(err.value) and "\n" not in str(err.value)
    assert err.value.key == "preservation.method"
    kw = dict(followers_sq=np.array([[1.0, -1.0], [1.0, 1.0]]), index=1, v_bar=1.0,
              omega_bar=1.0, c1=0.4, c2=0.7, c3=0.4, k_v=0.2, k_omega=0.2, beta_t=0.5,
              r_minus=0.3, r_plus=1.4, rho_c=0.4, c_max=10.0, d_o=0.5, d_l=0.4,
              gamma_scale=0.2, gamma_robot=0.5, gamma_obstacle=0.8, gamma_link=0.8)
    make_follower_params(**kw)  # the default method needs no numba
    with pytest.raises(ConfigError):
        make_follower_params(**kw, method="jit")


def test_a_guarded_step_with_python_constraints_under_jit():
    """Python scalable constraints: the guard predicts one halving at a time through the
    compiled margins; the commands are the reference's."""
    from tests.control.test_reference_vs_fast import PYTHON
    from vision_transport.control.preservation import make_follower_params

    kw = dict(followers_sq=np.array([[1.0, -1.0], [1.0, 1.0], [2.0, 0.0]]), index=1,
              v_bar=1.8, omega_bar=1.8, c1=0.4, c2=0.7, c3=0.4, k_v=0.2, k_omega=0.2,
              beta_t=0.5, r_minus=0.3, r_plus=1.4, rho_c=0.4, c_max=10.0, d_o=0.5, d_l=0.4,
              gamma_scale=0.2, gamma_robot=0.5, gamma_obstacle=0.8, gamma_link=0.8,
              python=PYTHON, guard_dt=0.05)
    ref = make_follower_params(**kw, method="reference")
    jit = make_follower_params(**kw, method="jit")
    guarded = 0
    for obs in _observations(np.random.default_rng(4)):
        a, b = follower_step(obs, ref), follower_step(obs, jit)
        guarded += a.process != "normal"
        assert a.process == b.process
        assert _same(a.v, b.v, 1e-9) and _same(a.omega, b.omega, 1e-9)
    assert guarded > 10


def test_the_baselines_linearise_with_the_compiled_evaluation_alike():
    """The CBF-QP and HQP on method "jit" (their full gradient block compiled): the
    reference's status and command on the benchmark pool."""
    pytest.importorskip("quadprog", reason="the baselines need the extra 'baselines'")
    from vision_transport.control.baselines.distributed import (
        cbf_qp_step,
        hqp_step,
        make_baseline_params,
    )

    base = _paper_params(0)
    ref = make_baseline_params(replace(base, method="reference"), 0.05)
    jit = make_baseline_params(replace(base, method="jit"), 0.05)
    statuses = set()
    for obs in _observations(np.random.default_rng(5)):
        for step in (cbf_qp_step, hqp_step):
            a, b = step(obs, ref), step(obs, jit)
            statuses.add(a.status)
            assert a.status == b.status
            assert _same(a.command.v, b.command.v, 1e-7)
            assert _same(a.command.omega, b.command.omega, 1e-7)
    assert len(statuses) >= 2
