"""Tracking law, Algorithm 3, payload geometry, camera pan, import isolation."""

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vision_transport.control.camera_pan import pan_integrate, pan_rate
from vision_transport.control.constraint_set import expression_constraint
from vision_transport.control.geometry import wrap_angle
from vision_transport.control.leader import PROCESS_LEADER
from vision_transport.control.payload import payload_geometry, r_plus_discrepancy
from vision_transport.control.preservation import (
    PROCESSES,
    FollowerObservation,
    blend,
    follower_step,
    make_follower_params,
    preservation_control,
)
from vision_transport.control.tracking import check_tracking_bounds, normal_control

SQ = [[1, -1], [1, 1], [2, 0]]


def params(index=1, **kw):
    base = dict(followers_sq=SQ, index=index, v_bar=1.8, omega_bar=1.8, c1=0.4, c2=0.7,
                c3=0.4, k_v=0.2, k_omega=0.2, beta_t=0.5, r_minus=0.3, r_plus=1.2, rho_c=0.4,
                c_max=10.0, d_o=0.5, d_l=0.4, gamma_scale=0.2, gamma_robot=0.5,
                gamma_obstacle=0.8, gamma_link=0.8,
                expressions=[expression_constraint("v_bar**2 + abs(omega)*dist <= 8"),
                             expression_constraint("omega_bar + dist**2 <= 8")])
    base.update(kw)
    return make_follower_params(**base)


NB1 = np.array([[1.0, 1.0], [0.0, 2.0], [-1.0, 1.0]])  # follower 1 in formation


def test_normal_tracking_converges():
    """Follower on a reference unicycle from an initial error: errors go to 0."""
    vr, wr = 0.5, 0.2
    ref = np.array([0.0, 0.0, 0.0])
    fol = np.array([-0.8, 0.6, 0.5])
    dt = 0.01
    for _ in range(10000):
        dx, dy = ref[0] - fol[0], ref[1] - fol[1]
        c, s = math.cos(fol[2]), math.sin(fol[2])
        xe, ye = c * dx + s * dy, -s * dx + c * dy
        the = wrap_angle(ref[2] - fol[2])
        v, w = normal_control(xe, ye, the, vr, wr, 0.4, 0.7, 0.4)
        ref += dt * np.array([vr * math.cos(ref[2]), vr * math.sin(ref[2]), wr])
        fol += dt * np.array([v * c, v * s, w])
    assert math.hypot(xe, ye) < 1e-3 and abs(the) < 1e-3


def test_tracking_bound_check():
    assert check_tracking_bounds(0.5, 0.4, 1.0, 0.4, 0.7, 0.4, 1.8, 1.8) == []
    assert len(check_tracking_bounds(1.5, 0.4, 1.0, 0.4, 0.7, 0.4, 1.8, 1.8)) == 2


def test_preservation_law():
    # tau straight ahead: back off (v < 0), no turn.
    v, w, _ = preservation_control(np.array([2.0, 0.0]), 0.2, 0.2, 1.8, 1.8)
    assert v == pytest.approx(-0.4) and w == 0.0
    # tau straight behind: the wrapped angle is pi; as printed, turn around to face tau...
    v, w, _ = preservation_control(np.array([-1.0, 0.0]), 0.2, 0.2, 1.8, 1.8, "paper")
    assert v == pytest.approx(0.2) and abs(w) == pytest.approx(0.2 * math.pi)
    # ...or (default) drive forward along -tau without turning.
    v, w, _ = preservation_control(np.array([-1.0, 0.0]), 0.2, 0.2, 1.8, 1.8)
    assert v == pytest.approx(0.2) and w == 0.0
    # tau 3/4 pi to the left: "paper" turns left towards it, "nearest" turns right by pi/4
    tau = np.array([math.cos(0.75 * math.pi), math.sin(0.75 * math.pi)])
    _, w_paper, _ = preservation_control(tau, 0.2, 0.2, 1.8, 1.8, "paper")
    _, w_near, _ = preservation_control(tau, 0.2, 0.2, 1.8, 1.8, "nearest")
    assert w_paper == pytest.approx(0.2 * 0.75 * math.pi)
    assert w_near == pytest.approx(-0.2 * 0.25 * math.pi)
    with pytest.raises(ValueError, match="heading mode"):
        preservation_control(tau, 0.2, 0.2, 1.8, 1.8, "sideways")
    v, w, _ = preservation_control(np.array([100.0, 0.0]), 0.2, 5.0, 1.8, 1.8)
    assert v == pytest.approx(-1.8)
    assert blend(0.25, 0.5, 1.0, 1.0, 0.0, -1.0) == (0.5, 0.0, "transition")
    assert blend(0.0, 0.5, 1.0, 1.0, 0.0, 0.0)[2] == "normal"
    assert blend(0.7, 0.5, 1.0, 1.0, 0.0, 0.0) == (0.0, 0.0, "preservation")


def test_follower_step_processes():
    p = params()
    free = follower_step(FollowerObservation(0.1, 0.0, 0.0, 0.5, 0.0, NB1, np.zeros((0, 2))), p)
    assert free.process == "normal" and free.beta == 0.0 and free.v == free.v_n
    assert free.rho_o == math.inf and free.bound_ok
    assert set(free.margins) == {"formation_scale", "robot_distance", "sensor_range",
                                 "scalable", "obstacle_distance", "link_distance"}
    near = follower_step(FollowerObservation(0.1, 0.0, 0.0, 0.5, 0.0, NB1,
                                             np.array([[0.0, -1.15]])), p)
    assert near.process == "transition" and 0 < near.beta <= 0.5
    close = follower_step(FollowerObservation(0.1, 0.0, 0.0, 0.5, 0.0, NB1,
                                              np.array([[0.0, -0.6]])), p)
    assert close.process == "preservation" and close.v == close.v_o
    assert close.rho_o == pytest.approx(0.6)
    # -tau points away from the obstacle at -y.
    assert close.tau[1] < 0


@settings(max_examples=200, deadline=None, derandomize=True)
@given(xe=st.floats(-20, 20), ye=st.floats(-20, 20), the=st.floats(-math.pi, math.pi),
       vr=st.floats(-3, 3), wr=st.floats(-3, 3),
       nb=st.lists(st.floats(-4, 4), min_size=6, max_size=6),
       ob=st.lists(st.floats(-3, 3), min_size=0, max_size=10))
def test_velocity_bounds_always_hold(xe, ye, the, vr, wr, nb, ob):
    p = params()
    obs = np.array(ob[: len(ob) // 2 * 2], dtype=float).reshape(-1, 2)
    cmd = follower_step(FollowerObservation(xe, ye, the, vr, wr,
                                            np.array(nb, dtype=float).reshape(3, 2), obs), p)
    assert abs(cmd.v) <= 1.8 and abs(cmd.omega) <= 1.8
    assert abs(cmd.v_o) <= 1.8 and abs(cmd.omega_o) <= 1.8
    assert 0.0 <= cmd.beta <= 1.0 and cmd.process in PROCESSES


def test_process_names():
    assert PROCESSES == ("normal", "transition", "preservation")
    assert PROCESS_LEADER == "leader" and PROCESS_LEADER not in PROCESSES


def test_follower_step_reference_method():
    fast, ref = params(), params(method="reference")
    assert (fast.method, ref.method) == ("fast", "reference")
    rng = np.random.default_rng(4)
    for _ in range(100):
        obs = FollowerObservation(*rng.normal(0, 0.3, 3), 0.5, float(rng.normal(0, 0.2)),
                                  NB1 + rng.normal(0, 0.3, NB1.shape),
                                  rng.uniform(-2, 2, (int(rng.integers(0, 20)), 2)))
        a, b = follower_step(obs, fast), follower_step(obs, ref)
        assert a.process == b.process and a.margins.keys() == b.margins.keys()
        for x, y in ((a.v, b.v), (a.omega, b.omega), (a.beta, b.beta), (a.psi, b.psi)):
            assert x == pytest.approx(y, rel=1e-9, abs=1e-9)
        np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError, match="'fast', 'reference'"):
        params(method="slow")


def test_payload_paper_values():
    g = payload_geometry(l=0.9, d=1.5, h0=0.1, h_min=0.1, R_s=0.3, R_f=1.0)
    assert g.r_plus == pytest.approx(1.2)
    assert g.r_minus == pytest.approx(0.3)
    assert g.h_p_m == pytest.approx(0.834, abs=5e-4)
    assert g.feasible
    msg = r_plus_discrepancy(g)
    assert "1.2" in msg and "1.4" in msg
    # k0 <= l: R_min = R_s + sqrt(l^2 - k0^2).
    g = payload_geometry(l=0.9, d=1.0, h0=0.1, h_min=0.1, R_s=0.3, R_f=1.0)
    assert g.r_min_m == pytest.approx(0.3 + math.sqrt(0.81 - 0.64))


def test_camera_pan():
    assert pan_rate(0.3, 0.5, 0.2, 3.0) == 0.0
    assert pan_rate(1.0, 0.5, 0.2, 3.0) == pytest.approx(0.1)
    assert pan_rate(-1.0, 0.5, 0.2, 3.0) == pytest.approx(-0.1)
    assert pan_rate(100.0, 0.5, 1.0, 3.0) == 3.0
    assert pan_integrate(2.9, 3.0, 0.1, 2.97) == 2.97
    assert pan_integrate(0.0, -1.0, 0.1, 2.97) == pytest.approx(-0.1)


def test_import_without_pybullet_and_cv2():
    """Every control module imports with neither pybullet nor cv2, and pulls in nothing
    beyond the standard library, numpy/scipy, vision_transport.errors and control itself;
    the exceptions, ``_jit_kernels`` and the interpreter it runs, ``_jit_intervals``, and
    the compiled leader step ``_jit_leader`` (numba, the optional extra ``fast``), are
    imported by nothing else (method "jit" loads them on demand)."""
    code = (
        "import importlib, pkgutil, sys\n"
        "for m in ('cv2', 'pybullet', 'pybullet_data', 'matplotlib'):\n"
        "    sys.modules[m] = None\n"
        "before = set(sys.modules)\n"
        "import vision_transport.control as c\n"
        "names = [m.name for m in pkgutil.iter_modules(c.__path__)]\n"
        "for numba_module in ('_jit_kernels', '_jit_intervals', '_jit_leader'):\n"
        "    names.remove(numba_module)\n"
        "for n in names:\n"
        "    importlib.import_module('vision_transport.control.' + n)\n"
        "assert not {'vision_transport.control._jit_kernels',\n"
        "            'vision_transport.control._jit_intervals',\n"
        "            'vision_transport.control._jit_leader'} & set(sys.modules)\n"
        "ok_top = set(sys.stdlib_module_names) | {'numpy', 'scipy'}\n"
        "ours = {'vision_transport', 'vision_transport.errors'}\n"
        "bad = sorted(m for m in set(sys.modules) - before if sys.modules[m] is not None\n"
        "             and not m.startswith('vision_transport.control')\n"
        "             and m not in ours and m.split('.')[0] not in ok_top\n"
        "             and not m.startswith('_'))\n"
        "assert not bad, bad\n"
        "print(len(names))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) >= 13


@pytest.mark.parametrize("mode", ["paper", "nearest"])
@given(st.floats(-math.pi, math.pi), st.floats(0.01, 10.0), st.floats(-math.pi, math.pi))
def test_both_heading_modes_descend_psi(mode, phi, norm, theta):
    """dPsi/dt = tau . p_dot = v |tau| cos(theta - phi) <= 0 for the unicycle, either mode."""
    tau_world = norm * np.array([math.cos(phi), math.sin(phi)])
    c, s_ = math.cos(theta), math.sin(theta)
    tau_body = np.array([c * tau_world[0] + s_ * tau_world[1],
                         -s_ * tau_world[0] + c * tau_world[1]])
    v, _, _ = preservation_control(tau_body, 0.2, 0.3, 1.8, 1.8, mode)
    assert v * norm * math.cos(theta - phi) <= 1e-12


# -- Algorithm 3 in discrete time ------------------------------------------------------

# F1 of paper-sim (its gamma_scale 0.35 and k_v 0.5) between F2 (too close: (2c)) and its
# formation-scale bound (2a): the state a closed loop reached before shaking in place at
# +-v_bar on alternate steps.
_CREASE_POSE = np.array([-1.551, 0.627, 0.101])
_NEIGHBOURS_G = np.array([[0.0, 0.0], [-1.0, 1.0], [-2.0, 0.0]])  # leader, F2, F3


def _drive(p, pose, steps=200, dt=0.05):
    """Algorithm 3 alone, held for dt per step, with the neighbours standing still.

    Returns (v per step, Psi per step, process per step)."""
    from vision_transport.control.geometry import inverse_transform_points, unicycle_integrate

    vs, psis, procs, facing = [], [], [], 0
    for _ in range(steps):
        nb = inverse_transform_points(pose, _NEIGHBOURS_G)
        cmd = follower_step(FollowerObservation(0.0, 0.0, 0.0, 0.0, 0.0, nb,
                                                np.zeros((0, 2)), facing), p)
        facing = cmd.facing
        vs.append(cmd.v)
        psis.append(cmd.psi)
        procs.append(cmd.process)
        pose = np.array(unicycle_integrate(*pose, cmd.v, cmd.omega, dt))
    return np.array(vs), np.array(psis), procs


def _sign_changes(v, band=0.05):
    a = v[np.abs(v) > band]
    return int(np.count_nonzero(np.signbit(a[1:]) != np.signbit(a[:-1])))


def test_printed_law_shakes_in_place_at_a_crease_of_psi():
    """As printed (no guard, no heading memory), the follower flips v = +-v_bar on every
    step and Psi never falls: the period-2 oscillation of the closed loops."""
    vs, psis, procs = _drive(params(k_v=0.5, gamma_scale=0.35), _CREASE_POSE.copy())
    assert _sign_changes(vs) > 150 and np.max(np.abs(vs[-50:])) == pytest.approx(1.8)
    assert psis[-1] >= psis[0] and procs[-1] == "preservation"


def test_guarded_law_descends_psi_in_discrete_time():
    """With the descent guard and the heading hysteresis, every preservation step lowers
    Psi or holds it (v cut to 0 while the heading turns), the follower leaves preservation,
    and v changes sign a handful of times."""
    p = params(k_v=0.5, gamma_scale=0.35, guard_dt=0.05, heading_hysteresis_rad=0.35)
    vs, psis, procs = _drive(p, _CREASE_POSE.copy())
    pres = [k for k, proc in enumerate(procs) if proc == "preservation"]
    assert pres and all(psis[k + 1] <= psis[k] + 1e-12 for k in pres if k + 1 < len(psis))
    assert procs[-1] != "preservation" and psis[-1] < psis[0]
    assert _sign_changes(vs) <= 5


@settings(max_examples=60, deadline=None)
@given(st.floats(-4.0, 2.0), st.floats(-3.0, 3.0), st.floats(-math.pi, math.pi))
def test_a_guarded_preservation_step_never_raises_its_merit(x, y, theta):
    """From any state in the preservation process, one guarded step held for dt
    (neighbours still) does not raise the guard's merit, the sum of every term's extended
    Q (the descent guard's contract), violated bounds included."""
    from vision_transport.control.constraint_set import follower_terms
    from vision_transport.control.geometry import inverse_transform_points, unicycle_integrate
    from vision_transport.control.preservation import guard_merit

    p = params(k_v=0.5, guard_dt=0.05, heading_hysteresis_rad=0.35)
    pose = np.array([x, y, theta])
    nb = inverse_transform_points(pose, _NEIGHBOURS_G)
    obs = FollowerObservation(0.0, 0.0, 0.0, 0.0, 0.0, nb, np.zeros((0, 2)))
    cmd = follower_step(obs, p)
    if cmd.process != "preservation":
        return
    after = np.array(unicycle_integrate(*pose, cmd.v, cmd.omega, 0.05))

    def merit(at):
        terms = follower_terms(p.constraints, inverse_transform_points(at, _NEIGHBOURS_G),
                               np.zeros((0, 2)))
        return guard_merit(p.constraints, terms[0])

    assert merit(after) <= merit(pose) + 1e-9


def test_heading_memory_keeps_its_target_past_square():
    from vision_transport.control.preservation import heading_error

    e = 0.5 * math.pi + 0.1  # heading 0.1 rad past square to +tau
    assert heading_error(e, "nearest") == pytest.approx(e - math.pi)  # flips to -tau
    assert heading_error(e, "nearest", facing=1, hysteresis_rad=0.35) == pytest.approx(e)
    assert heading_error(e + 0.3, "nearest", facing=1,
                         hysteresis_rad=0.35) == pytest.approx(e + 0.3 - math.pi)


def test_search_zigzag_widens_and_lands_on_its_turning_points():
    from vision_transport.control.camera_pan import search_offset, search_pan_rate

    assert [search_offset(k, 0.5) for k in range(4)] == [0.5, -1.0, 1.5, -2.0]
    assert search_pan_rate(0.0, 0.5, 1.0, 0.05) == 1.0  # rate-limited
    assert search_pan_rate(0.49, 0.5, 1.0, 0.05) == pytest.approx(0.2)  # lands, no overshoot
    assert search_pan_rate(0.0, 0.5, 1.0, 0.0) == 0.0


def test_guarded_law_returns_from_a_broken_bound():
    """Beyond (2a)'s upper bound Psi = 1 is flat; the guard's merit (Psi plus the
    violation) still falls, so the follower drives back instead of stopping."""
    p = params(k_v=0.2, guard_dt=0.05, heading_hysteresis_rad=0.35)
    vs, psis, procs = _drive(p, np.array([-1.35, -1.15, -2.4]), steps=300)
    assert psis[0] >= 1.0 and psis[-1] < 1.0
    assert np.max(np.abs(vs[:20])) > 0.1


def test_transition_faces_the_way_the_normal_law_drives():
    """In the transition blend, omega^o turns to the one of +-tau along which v^o drives
    the way v^n does (forward along -tau when v^n >= 0): the nearer one backed the
    follower while v^n drove it forward, and the blend stalled it."""
    from vision_transport.control.geometry import inverse_transform_points

    # F1 off its slot, heading away from the formation, in the (2a) band.
    pose = np.array([-1.51, -0.46, -1.79])
    nb = inverse_transform_points(pose, _NEIGHBOURS_G)
    obs = FollowerObservation(0.3, 0.0, 0.0, 0.5, 0.0, nb, np.zeros((0, 2)))
    on = follower_step(obs, params(gamma_scale=0.25, transition_follows_normal=True))
    off = follower_step(obs, params(gamma_scale=0.25, transition_follows_normal=False))
    assert on.process == off.process == "transition" and on.v_n > 0
    assert on.facing == -1
    assert off.facing == 1 and off.v_o < 0  # the nearer target: backing up


def test_transition_keeps_its_facing_while_the_normal_law_has_no_way():
    """A v^n within the band of 0 has no direction: its sign flipped from step to step
    (the leader slowing) and omega^o with it between -omega_bar and +1.1 rad/s, a
    period-2 (paper-sim, a generated layout, ideal sensing); within the band the last
    step's facing is kept, beyond it v^n decides."""
    from dataclasses import replace

    from vision_transport.control.geometry import inverse_transform_points

    pose = np.array([-1.51, -0.46, -1.79])
    nb = inverse_transform_points(pose, _NEIGHBOURS_G)
    base = params(gamma_scale=0.25, transition_follows_normal=True)
    banded = replace(base, facing_band_mps=0.05)

    def facing(p, v_r, last):
        cmd = follower_step(FollowerObservation(0.0, 0.0, 0.0, v_r, 0.0, nb, np.zeros((0, 2)),
                                                facing=last), p)
        assert cmd.process == "transition"
        return cmd.facing

    assert facing(base, 0.004, 1) == -1 and facing(base, -0.004, -1) == 1  # flips
    assert facing(banded, 0.004, 1) == 1 and facing(banded, -0.004, -1) == -1  # kept
    assert facing(banded, 0.3, 1) == -1 and facing(banded, -0.3, -1) == 1  # v^n decides
    assert facing(banded, 0.004, 0) == -1  # nothing to keep: the sign rule


def test_turn_angle_is_continuous_on_the_circle():
    """The nearest mode's turn beyond pi/2 (a kept target) is (pi/2) sin(err): equal to
    the error at pi/2, the same on both sides of +-pi (a target straight behind whose
    side the noise flips gives a small omega^o, not +-k_omega pi), 0 straight behind; the
    paper's mode keeps the printed error."""
    from vision_transport.control.preservation import turn_angle

    assert turn_angle(0.5 * math.pi) == pytest.approx(0.5 * math.pi)
    assert turn_angle(0.5 * math.pi + 1e-9) == pytest.approx(0.5 * math.pi)
    for d in (1e-6, 0.05, 0.35):
        a, b = turn_angle(math.pi - d), turn_angle(-math.pi + d)
        assert abs(a - b) <= 2.0 * 0.5 * math.pi * math.sin(d) + 1e-12
        assert abs(a) <= 0.5 * math.pi * math.sin(d) + 1e-12
    assert turn_angle(math.pi) == pytest.approx(0.0, abs=1e-12)
    assert turn_angle(0.3) == 0.3 and turn_angle(-1.2) == -1.2
    assert turn_angle(3.0, "paper") == 3.0
    grid = np.linspace(-math.pi, math.pi, 2001)
    vals = np.array([turn_angle(x) for x in grid])
    # Lipschitz pi/2 (the slope of (pi/2) sin at +-pi): no jump anywhere
    assert np.max(np.abs(np.diff(vals))) <= 0.5 * math.pi * (grid[1] - grid[0]) + 1e-12


def test_transition_target_behind_gives_no_period_2():
    """A transition that faces -tau (v^n > 0) with tau within 20 deg of dead ahead, its
    lateral sign flipping with the noise on alternate steps (paper-experiment layout 10
    seed 0, F2 at 155.5 s): omega^o was -0.9 / +0.9 rad/s; continued on the circle it is
    at most k_omega (pi/2) sin(20 deg) either way."""
    k_omega = 0.3
    for ang in (0.12, -0.26, 0.33, -0.02, 0.26, -0.03):  # tau's bearing, rad
        tau = 0.5 * np.array([math.cos(ang), math.sin(ang)])
        _, w, facing = preservation_control(tau, 0.1, k_omega, 1.2, 2.618, "nearest", -1,
                                            math.pi)
        assert facing == -1
        assert abs(w) <= k_omega * 0.5 * math.pi * math.sin(abs(ang)) + 1e-12


def test_preservation_keeps_the_transitions_facing_across_beta_t():
    """beta thrown across beta_t by the camera noise on alternate steps (paper-experiment
    layout 8 seed 1, F1): the transition faced -tau (v^n > 0), preservation took the nearer
    +tau (-tau 93 deg away) and omega alternated -0.44 / +0.46 rad/s. Preservation keeps the
    transition's choice while v^n drives that way: omega keeps its sign across beta_t."""
    p = make_follower_params(
        followers_sq=[[1.4, -0.5], [1.4, 0.5]], index=1, v_bar=1.2, omega_bar=2.618, c1=0.2,
        c2=0.4, c3=0.4, k_v=0.1, k_omega=0.3, beta_t=0.5, r_minus=0.6577, r_plus=1.325,
        rho_c=0.5, c_max=5.0, d_o=0.3, d_l=0.3, gamma_scale=0.1, gamma_robot=0.3,
        gamma_obstacle=0.3, gamma_link=0.3, heading_hysteresis_rad=0.05,
        transition_follows_normal=True, facing_band_mps=0.05, guard_dt=0.05)
    leader = [1.338, 1.082]

    def step(f2, facing):
        obs = FollowerObservation(0.058, -0.041, -0.097, 0.048, 0.032,
                                  np.array([leader, f2]), np.zeros((0, 2)), facing=facing)
        return follower_step(obs, p)

    tr = step([0.018, 0.674], 0)  # believed 0.674 m from F2: the blend
    pr = step([0.037, 0.655], tr.facing)  # 0.655 m, past the (2a) bound: preservation
    assert tr.process == "transition" and pr.process == "preservation"
    assert tr.v_n > 0.05 and tr.facing == pr.facing == -1
    assert tr.omega < 0.0 and pr.omega < 0.0
