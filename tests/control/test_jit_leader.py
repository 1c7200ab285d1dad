"""``[leader] method = "jit"`` (the extra ``fast``): the compiled leader step against its
Python reference, field by field, on bench controller's pool, on states built for every
branch and rule of Algorithm 1 and its settled extensions, on random scans; the error
without numba; the config key."""

from __future__ import annotations

import math
import sys
from dataclasses import fields, replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.control.test_leader import GATE, GOAL, ORIGIN, P_LAB, P_SGN, P, _two_circle_scan
from vision_transport.config import load_scenario
from vision_transport.config.control_params import leader_params
from vision_transport.control.geometry import unicycle_integrate
from vision_transport.control.leader import (
    BRANCH_AT_GOAL,
    LeaderCommand,
    LeaderParams,
    leader_step,
    leader_step_python,
)
from vision_transport.errors import ConfigError
from vision_transport.eval.benchmarks.controller import leader_pool

numba = pytest.importorskip("numba", reason="method 'jit' needs the extra 'fast'")
from vision_transport.control import _jit_leader, leader_compiled  # noqa: E402  (numba)

DISCRETE = ("branch", "flag", "turn")


def _jit(params: LeaderParams) -> LeaderParams:
    return replace(params, method="jit")


def _same(a: float, b: float, tol: float = 1e-9) -> bool:
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= tol * max(1.0, abs(a))


def _agree(a: LeaderCommand, b: LeaderCommand) -> None:
    """The compiled command ``b`` is the Python one ``a``: floats within 1e-9, the
    discrete fields and whether a gap was steered at exactly, the same fields in order."""
    assert list(vars(b)) == list(vars(a))
    for f in fields(LeaderCommand):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name in DISCRETE:
            assert type(y) is int and x == y, (f.name, x, y)
        elif f.name == "gap_aim_rad":
            assert (x is None) == (y is None), (x, y)
            assert x is None or _same(x, y), (x, y)
        else:
            assert type(y) is float and _same(x, y), (f.name, x, y)


def _both(pts, pose, goal, params, prev_turn=0, prev_gap=False, prev_aim=None):
    """(the Python command, the compiled one) of one state; they agree."""
    a = leader_step_python(pts, pose, goal, params, prev_turn, prev_gap, prev_aim)
    b = leader_step(pts, pose, goal, _jit(params), prev_turn, prev_gap, prev_aim)
    _agree(a, b)
    return a


@pytest.fixture(scope="module")
def builtins() -> dict[str, LeaderParams]:
    return {name: leader_params(load_scenario(name))
            for name in ("paper-sim", "paper-experiment")}


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_compiled_step_is_the_python_one_on_the_bench_pool(seed, builtins):
    """bench controller's leader pool (random 360-point scans and poses in paper-sim's
    field), stepped in order with each command's memory passed on, under both built-ins'
    leader parameters and the printed law; and the same scans from a lidar whose beams
    start elsewhere than at -pi (in bearing order but for one wrap)."""
    pool = leader_pool(np.random.default_rng(seed), load_scenario("paper-sim"), 64)
    branches = set()
    for params in (*builtins.values(), replace(builtins["paper-sim"], switching="sgn")):
        for roll in (0, 97 + 60 * seed):
            turn, gap, aim = 0, False, None
            for pts, pose, goal, _ in pool:
                a = _both(np.roll(pts, roll, axis=0), pose, goal, params, turn, gap, aim)
                turn, gap, aim = a.turn, a.gap, a.gap_aim_rad
                branches.add(a.branch)
    assert branches >= {1, 2, 3, 4}


def _closed_loop(params, pose, centres, goal, steps, radius=0.4, seed=0):
    """Drive the Python leader among cylinders, the compiled step checked at every state;
    returns the Python commands."""
    rng = np.random.default_rng(seed)
    pose, turn, gap, aim, out = np.asarray(pose, dtype=float), 0, False, None, []
    for _ in range(steps):
        cmd = _both(_two_circle_scan(pose, centres, radius, rng), pose, goal, params,
                    turn, gap, aim)
        out.append(cmd)
        if cmd.branch == BRANCH_AT_GOAL:
            break
        turn, gap, aim = cmd.turn, cmd.gap, cmd.gap_aim_rad
        pose = np.array(unicycle_integrate(*pose, cmd.v_mps, cmd.omega_radps, 0.05))
    return out


def _built_states(builtins):
    """(points, pose, goal, params, prev_turn, prev_gap, prev_aim, what) of every branch
    and rule."""
    rng = np.random.default_rng(4)
    lab, sim = builtins["paper-experiment"], builtins["paper-sim"]
    hyst = replace(P, turn_hysteresis_rad=0.3)
    gate = _two_circle_scan(ORIGIN, [(2.0, 1.45), (2.0, -1.45)], 0.4, rng, 0.0)
    one_ahead = _two_circle_scan(ORIGIN, [(3.0, 0.01)], 1.0, rng, 0.0)
    a54 = math.radians(54.0)
    oblique = np.array([-2.5 * math.cos(a54), 2.5 * math.sin(a54), 0.0])
    held_gate = _two_circle_scan(oblique, [(0.0, 1.45), (0.0, -1.45)], 0.4, rng, 0.0)
    held = replace(P_LAB, d_t=3.5, gap_width_m=1.9)
    near_d_o = np.array([*(np.array([1.0, 1.45]) - 1.15 * np.array([0.6, 0.8])), 0.0])
    near_gate = _two_circle_scan(near_d_o, [(1.0, 1.45), (1.0, -1.45)], 0.4, rng, 0.0)
    none, far = np.zeros((0, 2)), np.array([9.0, 0.0])
    # Receding past a box side (test_leader's soft-minimum case): lambda inside (0, 1).
    beams = np.radians(np.arange(-160.0, -39.0))
    ranges = 1.55 / np.cos(beams - math.radians(-100.0)) + rng.normal(0.0, 0.005, beams.size)
    box, behind = np.column_stack([ranges * np.cos(beams), ranges * np.sin(beams)]), \
        np.array([-8.0, -14.0])
    return [
        (none, ORIGIN, GOAL, P, 0, False, None, "empty scan"),
        (none, np.array([24.9, 24.9, 0.0]), GOAL, P, 0, False, None, "at the goal"),
        (none, np.array([24.5, 25.0, 0.0]), GOAL, P, 0, False, None, "slow radius"),
        (np.array([[10.0, 0.0]]), ORIGIN, GOAL, P, 0, False, None, "free"),
        (np.array([[2.0, 2.2]]), ORIGIN, np.array([1.0, 1.1]), P, 0, False, None,
         "goal nearer than rho"),
        (np.array([[-2.0, 0.0]]), ORIGIN, GOAL, P, 0, False, None, "receding"),
        (np.array([[2.5, -0.5]]), ORIGIN, GOAL, P, 0, False, None, "turn left"),
        (np.array([[2.5, 0.5]]), ORIGIN, GOAL, P, 0, False, None, "turn right"),
        (np.array([[1.0, 0.1]]), ORIGIN, GOAL, P, 0, False, None, "stopped below d_o"),
        (np.array([[2.5, 0.05]]), ORIGIN, GOAL, hyst, 1, False, None, "hysteresis keeps"),
        (np.array([[1.5, 2.0]]), ORIGIN, GOAL, hyst, 1, False, None, "beyond hysteresis"),
        (gate, ORIGIN, far, P_LAB, 0, False, None, "side: opening"),
        (np.roll(gate, len(gate) // 3, axis=0), ORIGIN, far, P_LAB, 0, False, None,
         "side: opening, beams from elsewhere"),
        (one_ahead, ORIGIN, np.array([20.0, 0.0]), replace(P, side_layer_m=0.2), 0, False,
         None, "side: one obstacle"),
        (gate, ORIGIN, far, replace(P_LAB, gap_width_m=1.7), 0, False, None, "gap fresh"),
        # d_t - 2 v~/omega~ <= d_o: no span to hand back over, all or nothing at d_o
        (gate, ORIGIN, far, replace(P_LAB, gap_width_m=1.7, v_tilde=0.5 * P_LAB.omega_tilde
                                    * (P_LAB.d_t - P_LAB.d_o) + 0.05), 0, False, None,
         "gap, no hand-back span"),
        (gate, ORIGIN, far, replace(P_LAB, gap_width_m=2.3), 1, True, None, "gap kept"),
        (gate, ORIGIN, far, replace(P_LAB, gap_width_m=2.3), 1, False, None, "gap not"),
        (held_gate, oblique, np.array([6.0, -1.0]), held, 1, False, None, "facing fresh"),
        (held_gate, oblique, np.array([6.0, -1.0]), held, 1, True, -0.3, "facing held"),
        (near_gate, near_d_o, far, replace(P_LAB, gap_width_m=1.73), 0, True, 0.1,
         "gap handed back near d_o"),
        (np.array([[2.0, 3.5], [3.0, 0.2]]), ORIGIN, GOAL, replace(P, speed_cone_rad=0.5),
         0, False, None, "speed cone"),
        (np.array([[2.0, 3.5]]), ORIGIN, GOAL, replace(P, speed_cone_rad=0.5), 0, False,
         None, "speed cone, nothing ahead"),
        (box, ORIGIN, behind, replace(lab, flag_softmin_m=0.0), 0, False, None, "hard flag"),
        (box, ORIGIN, behind, lab, 0, False, None, "soft flag"),
        (gate, ORIGIN, far, sim, 0, False, None, "paper-sim's leader"),
        (np.array([[-2.0, 0.0]]), ORIGIN, GOAL, P_SGN, 0, False, None, "sgn receding"),
        (np.array([[2.5, -0.5]]), ORIGIN, GOAL, P_SGN, 0, False, None, "sgn left"),
        (np.array([[2.5, 0.5]]), ORIGIN, GOAL, P_SGN, 1, False, None, "sgn right"),
        (none, np.array([0.0, 0.0, math.pi / 4 + 0.01]), GOAL, P_SGN, 0, False, None,
         "sgn dead band"),
        (none, np.array([24.9, 24.9, 0.0]), GOAL, P_SGN, 0, False, None, "sgn at goal"),
    ]


def test_the_compiled_step_is_the_python_one_on_every_branch_and_rule(builtins):
    seen: dict[str, LeaderCommand] = {}
    for pts, pose, goal, params, turn, gap, aim, what in _built_states(builtins):
        seen[what] = _both(pts, pose, goal, params, turn, gap, aim)
    assert {c.branch for c in seen.values()} == {0, 1, 2, 3, 4}
    # The states do what their names say (else the comparison proves less than it says).
    assert seen["slow radius"].v_mps < P.v_tilde and seen["goal nearer than rho"].branch == 1
    assert seen["hysteresis keeps"].turn == 1 and seen["beyond hysteresis"].turn == -1
    assert abs(seen["side: opening"].omega_radps) < 0.5 * P_LAB.omega_tilde
    assert abs(seen["side: one obstacle"].omega_radps) == pytest.approx(P.omega_tilde)
    assert seen["gap fresh"].gap and seen["gap kept"].gap and not seen["gap not"].gap
    assert not seen["facing fresh"].gap and seen["facing held"].gap
    assert seen["gap handed back near d_o"].gap and seen["gap, no hand-back span"].gap
    assert seen["speed cone"].v_mps > 0.0 and seen["speed cone, nothing ahead"].v_mps == 0.5
    hard, soft = seen["hard flag"].avoid_weight, seen["soft flag"].avoid_weight
    assert 0.0 < hard < 1.0 and 0.0 < soft < 1.0 and hard != soft
    assert seen["sgn dead band"].omega_radps == 0.0


def test_the_compiled_step_is_the_python_one_in_closed_loop(builtins):
    """Through a gate (gap steering engaging and holding its aim) with paper-experiment's
    leader, past a cylinder with paper-sim's and with the printed law, to each goal:
    every state of the Python leader's run, both steps."""
    runs = [
        _closed_loop(builtins["paper-experiment"], [0.0, -0.4, 0.2], GATE,
                     np.array([6.0, 1.0]), 2000, seed=1),
        _closed_loop(builtins["paper-sim"], [0.0, 0.0, 0.0], [(4.0, -0.3)],
                     np.array([9.0, -0.5]), 1000, radius=1.0),
        _closed_loop(P_SGN, [0.0, 0.0, 0.0], [(4.0, 0.3)], np.array([9.0, 0.5]), 1200,
                     radius=1.0),
    ]
    assert all(run[-1].branch == BRANCH_AT_GOAL for run in runs)
    assert {c.branch for run in runs for c in run} == {0, 1, 2, 3, 4}
    steered = [k for k, c in enumerate(runs[0]) if c.gap]
    assert len(steered) > 100  # gap steering engaged and held (prev_gap and prev_aim)
    assert any(k - 1 not in steered for k in steered[1:])  # and engaged again


def _world(pose, body_xy) -> np.ndarray:
    """A point given in the body frame of ``pose``, in the world frame."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return pose[:2] + np.array([c * body_xy[0] - s * body_xy[1], s * body_xy[0] + c * body_xy[1]])


@st.composite
def _scenes(draw):
    """A random scan (free points, cylinders anywhere or a gate of two ahead, ray-cast; in
    beam order or shuffled, with repeated points), pose, goal, parameters and memory."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    pose = np.array([*rng.uniform(-10.0, 10.0, 2), rng.uniform(-math.pi, math.pi)])
    goal = _world(pose, rng.uniform(-12.0, 12.0, 2))
    kind = draw(st.sampled_from(["points", "cylinders", "gate"]))
    if kind == "points":
        pts = rng.uniform(-5.0, 5.0, (draw(st.integers(0, 40)), 2))
    elif kind == "cylinders":
        centres = [_world(pose, rng.uniform(-4.0, 4.0, 2)) for _ in range(rng.integers(1, 4))]
        pts = _two_circle_scan(pose, centres, float(rng.uniform(0.2, 1.2)), rng)
    else:
        ahead, half, radius = rng.uniform(0.5, 4.0), rng.uniform(0.5, 2.0), rng.uniform(0.2, 0.6)
        off = rng.uniform(-1.0, 1.0)
        centres = [_world(pose, (ahead, off + k * (half + radius))) for k in (1, -1)]
        pts = _two_circle_scan(pose, centres, radius, rng, float(rng.choice([0.0, 0.005])))
        goal = _world(pose, (ahead + rng.uniform(1.0, 8.0), rng.uniform(-3.0, 3.0)))
    order = draw(st.sampled_from(["beams", "rolled", "shuffled"]))
    if len(pts) and order == "rolled":  # a lidar whose beams start elsewhere than at -pi
        pts = np.roll(pts, int(rng.integers(len(pts))), axis=0)
    elif len(pts) and order == "shuffled":
        pts = pts[rng.permutation(len(pts))]
    if len(pts) > 1 and draw(st.booleans()):
        pts = np.vstack([pts, pts[: len(pts) // 3]])  # ties in bearing
    base = draw(st.sampled_from([P, P_LAB, replace(P_LAB, d_t=3.5)]))
    params = replace(
        base, switching=draw(st.sampled_from(["layer", "sgn"])),
        side_layer_m=draw(st.sampled_from([0.0, 0.2, 1.0])),
        gap_width_m=draw(st.sampled_from([0.0, 0.8, 1.7, 3.0])),
        flag_softmin_m=draw(st.sampled_from([0.0, 0.01, 0.1])),
        speed_cone_rad=draw(st.sampled_from([math.pi, 0.6])),
        turn_hysteresis_rad=draw(st.sampled_from([0.0, 0.3])),
        goal_turn_radius_m=draw(st.sampled_from([0.0, 1.0])))
    memory = (draw(st.sampled_from([-1, 0, 1])), draw(st.booleans()),
              draw(st.one_of(st.none(), st.floats(-1.5, 1.5))))
    return pts, pose, goal, params, memory


@given(scene=_scenes())
@settings(max_examples=300, deadline=None, derandomize=True)
def test_the_compiled_step_is_the_python_one_on_random_scans(scene):
    pts, pose, goal, params, (turn, gap, aim) = scene
    _both(pts, pose, goal, params, turn, gap, aim)


def test_points_of_any_layout_are_taken(builtins):
    """A list, a non-contiguous view, float32 points and None give the command of the
    same points as a contiguous float64 array (an empty one for None)."""
    pool = leader_pool(np.random.default_rng(5), load_scenario("paper-sim"), 2)
    pts, pose, goal, _ = pool[0]
    params = _jit(builtins["paper-sim"])
    wide = np.zeros((len(pts), 3))
    wide[:, :2] = pts
    for other in (pts.tolist(), wide[:, :2], pts.astype(np.float32), None):
        want = np.zeros((0, 2)) if other is None else np.array(other, dtype=float)
        _agree(leader_step(want, pose, goal, params),
               leader_step(other, list(pose), tuple(goal), params))
    _agree(leader_step_python(None, pose, goal, params), leader_step(None, pose, goal, params))


def test_the_packed_constants_are_the_kernels_rows():
    c = _jit(P_LAB).jit_constants
    assert c.shape == (_jit_leader.N_CONSTANTS,) and not c.flags.writeable
    assert len(leader_compiled.PACKED_FIELDS) == _jit_leader.C_CONE + 1
    for k, name in enumerate(leader_compiled.PACKED_FIELDS):
        want = float(P_LAB.switching == "sgn") if name == "switching" else getattr(P_LAB, name)
        assert c[k] == want, name
    assert _jit(P_SGN).jit_constants[_jit_leader.C_SGN] == 1.0
    assert P_LAB.jit_constants is None  # the numpy step's parameters carry none
    assert _jit(P_LAB) != P_LAB and replace(_jit(P_LAB), method="numpy") == P_LAB


def test_an_unknown_method_is_refused():
    with pytest.raises(ValueError, match="unknown method 'numba'"):
        LeaderParams(method="numba")


def test_jit_without_numba_is_a_one_line_error_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.delitem(sys.modules, "vision_transport.control._jit_leader")
    monkeypatch.delattr("vision_transport.control._jit_leader", raising=False)
    with pytest.raises(ConfigError) as err:
        leader_compiled.kernels()
    message = str(err.value)
    assert "'fast'" in message and "pip install vision-transport[fast]" in message
    assert "\n" not in message and err.value.key == "leader.method"
    LeaderParams()  # the default method needs no numba
    with pytest.raises(ConfigError):
        LeaderParams(method="jit")
    sc = load_scenario("paper-sim", ["leader.method=jit"])  # the key itself loads
    with pytest.raises(ConfigError, match="leader.method"):
        leader_params(sc)  # the parameters are where it fails, not a step


def test_the_config_key_maps_onto_the_parameters():
    sc = load_scenario("paper-sim")
    assert sc.leader.method == "numpy" and leader_params(sc).jit_constants is None
    sc = load_scenario("paper-sim", ["leader.method='jit'"])
    lp = leader_params(sc)
    assert lp.method == "jit" and lp.jit_constants is not None
    assert replace(lp, method="numpy") == leader_params(load_scenario("paper-sim"))
    with pytest.raises(ConfigError, match="leader.method") as err:
        load_scenario("paper-sim", ["leader.method='fast'"])
    assert "numpy" in str(err.value) and "jit" in str(err.value)
