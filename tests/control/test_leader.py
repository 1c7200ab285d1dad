"""Algorithm 1 (leader guidance) and its parameter condition."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vision_transport.control.formation_wait import (
    WaitHold,
    formation_wait,
    lag_band_use,
    release_wait,
    scale_band_use,
    wait_command,
)
from vision_transport.control.geometry import unicycle_integrate
from vision_transport.control.leader import (
    BRANCH_AT_GOAL,
    BRANCH_FREE,
    BRANCH_RECEDING,
    BRANCH_TURN_LEFT,
    BRANCH_TURN_RIGHT,
    LeaderParams,
    leader_step,
    speed_scale,
)
from vision_transport.control.leader_checks import check_leader_params
from vision_transport.eval.metrics.smoothness import alternating_run, sign_changes

P = LeaderParams(v_tilde=0.5, omega_tilde=0.4, d_o=1.3, d_t=4.0, predict_s=0.5)
P_SGN = LeaderParams(v_tilde=0.5, omega_tilde=0.4, d_o=1.3, d_t=4.0, predict_s=0.5,
                     switching="sgn")
ORIGIN = np.zeros(3)
GOAL = np.array([25.0, 25.0])


def test_speed_scale_eq5():
    assert speed_scale(5.0, 1.3, 4.0) == 1.0
    assert speed_scale(1.0, 1.3, 4.0) == 0.0
    assert speed_scale(1.3 + 2.7 / 2, 1.3, 4.0) == pytest.approx(0.5)


def test_branch_free():
    cmd = leader_step(np.array([[10.0, 0.0]]), ORIGIN, GOAL, P)
    assert cmd.branch == BRANCH_FREE and cmd.v_mps == 0.5
    assert cmd.omega_radps == 0.4  # goal at +45 deg: turn left
    assert cmd.alpha_g_rad == pytest.approx(math.pi / 4)
    cmd = leader_step(np.zeros((0, 2)), ORIGIN, np.array([10.0, -10.0]), P)
    assert cmd.branch == BRANCH_FREE and cmd.omega_radps == -0.4 and cmd.rho_lo_m == math.inf


def test_branch_receding():
    # Obstacle behind within d_t: moving forward increases rho, F > 0 -> towards goal.
    cmd = leader_step(np.array([[-2.0, 0.0]]), ORIGIN, GOAL, P)
    assert cmd.branch == BRANCH_RECEDING and cmd.flag == 1 and cmd.omega_radps == 0.4


def test_branch_turn_left_and_right():
    # Obstacle ahead-right, approaching (F <= 0), alpha_lo < 0: turn positive.
    cmd = leader_step(np.array([[2.5, -0.5]]), ORIGIN, GOAL, P)
    assert cmd.flag <= 0 and cmd.alpha_lo_rad < 0
    assert cmd.branch == BRANCH_TURN_LEFT and cmd.omega_radps == 0.4
    cmd = leader_step(np.array([[2.5, 0.5]]), ORIGIN, GOAL, P)
    assert cmd.branch == BRANCH_TURN_RIGHT and cmd.omega_radps == -0.4
    assert 0 < cmd.v_mps < 0.5


def test_stopped_by_close_obstacle_turns():
    cmd = leader_step(np.array([[1.0, 0.1]]), ORIGIN, GOAL, P)
    assert cmd.v_mps == 0.0 and cmd.flag == 0 and cmd.branch == BRANCH_TURN_RIGHT


def test_goal_deadband_and_stop():
    pose = np.array([0.0, 0.0, math.atan2(25, 25) + 0.01])
    cmd = leader_step(np.zeros((0, 2)), pose, GOAL, P_SGN)
    assert cmd.omega_radps == 0.0 and cmd.v_mps == 0.5
    # The layered law turns in proportion inside goal_layer_rad instead.
    cmd = leader_step(np.zeros((0, 2)), pose, GOAL, P)
    assert cmd.omega_radps == pytest.approx(-0.4 * 0.01 / P.goal_layer_rad)
    cmd = leader_step(np.zeros((0, 2)), np.array([24.9, 24.9, 0.0]), GOAL, P)
    assert cmd.branch == BRANCH_AT_GOAL and cmd.v_mps == 0.0 and cmd.omega_radps == 0.0
    cmd = leader_step(np.zeros((0, 2)), np.array([24.5, 25.0, 0.0]), GOAL, P)
    assert cmd.v_mps == pytest.approx(0.25)  # slowing inside the 1 m radius


def test_leader_reaches_goal_around_obstacle():
    """Closed loop with a cylinder on the straight line: reaches the goal, keeps d_o."""
    centre, radius = np.array([8.0, 8.0]), 1.0
    ang = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    pose = np.zeros(3)
    dt, min_d = 0.05, math.inf
    for _ in range(4000):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        # Lidar: circle points within 6 m, in the body frame.
        pts = centre + radius * np.column_stack([np.cos(ang), np.sin(ang)])
        rel = pts - pose[:2]
        body = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])
        body = body[np.hypot(*body.T) < 6.0]
        cmd = leader_step(body, pose, GOAL, P)
        min_d = min(min_d, cmd.rho_lo_m)
        if cmd.branch == BRANCH_AT_GOAL:
            break
        pose = pose + dt * np.array([cmd.v_mps * c, cmd.v_mps * s, cmd.omega_radps])
    assert cmd.branch == BRANCH_AT_GOAL
    assert min_d > P.d_o


def test_parameter_condition():
    assert check_leader_params(0.5, 0.4, 1.3, 4.0, 6.0) == []
    msgs = check_leader_params(0.5, 0.4, 0.5, 4.0, 6.0)  # the paper's values
    assert len(msgs) == 1 and "v~/omega~" in msgs[0]
    msgs = check_leader_params(0.5, 0.4, 1.3, 3.0, 6.0)
    assert len(msgs) == 1 and "d_t - 2" in msgs[0]
    msgs = check_leader_params(0.5, 0.4, 1.3, 4.0, 3.9)
    assert len(msgs) == 1 and "d_r" in msgs[0]
    assert len(check_leader_params(2.0, 0.4, 1.3, 4.0, 6.0, v_bar=1.8)) >= 2


def _ray_circle(pose, centre, radius, beams=360):
    """Beam angles in the body frame (beams,) and each beam's range to a circle and
    whether it hits it (beams,), (beams,)."""
    ang = np.linspace(-math.pi, math.pi, beams, endpoint=False)
    d = np.column_stack([np.cos(ang + pose[2]), np.sin(ang + pose[2])])
    oc = pose[:2] - np.asarray(centre, dtype=float)
    b = d @ oc
    disc = b * b - (oc @ oc - radius * radius)
    r = -b - np.sqrt(np.maximum(disc, 0.0))
    return ang, r, (disc >= 0) & (r > 0)


def _circle_scan(pose, centre, radius, rng, noise=0.005, range_m=6.0, beams=360):
    """Lidar points (M, 2) in the body frame of a ray-cast circle, with range noise."""
    ang, r, hit = _ray_circle(pose, centre, radius, beams)
    r = r + rng.normal(0.0, noise, r.shape)
    m = hit & (r < range_m)
    return np.column_stack([r[m] * np.cos(ang[m]), r[m] * np.sin(ang[m])])


def _boundary_following(params, radius=2.5, steps=6000, dt=0.05):
    """Drive the leader past a cylinder on the straight line to the goal; returns
    (omega per step, rho_lo per step, reached)."""
    centre, goal = np.array([8.0, 8.0]), np.array([20.0, 20.0])
    rng = np.random.default_rng(0)
    pose, turn, ws, rhos = np.zeros(3), 0, [], []
    for _ in range(steps):
        cmd = leader_step(_circle_scan(pose, centre, radius, rng), pose, goal, params, turn)
        if cmd.branch == BRANCH_AT_GOAL:
            return np.array(ws), np.array(rhos), True
        turn = cmd.turn
        ws.append(cmd.omega_radps)
        rhos.append(cmd.rho_lo_m)
        pose = np.array(unicycle_integrate(*pose, cmd.v_mps, cmd.omega_radps, dt))
    return np.array(ws), np.array(rhos), False


@pytest.mark.parametrize("radius", [1.0, 2.5])
def test_layered_boundary_following_keeps_a_band_without_switching(radius):
    """The layered law follows the obstacle's boundary at d_t - a band, reaches the goal and
    changes the sign of omega far less than once a second; the printed sgn law slides along
    F = 0 by switching every step or two (several sign changes a second)."""
    ws, rhos, reached = _boundary_following(P, radius)
    seconds = 0.05 * len(ws)
    assert reached
    near = rhos[rhos <= P.d_t]
    assert near.size > 100  # it did follow the boundary for a while
    assert P.d_t - 2 * P.v_tilde / P.omega_tilde < near.min() and near.max() <= P.d_t
    assert sign_changes(ws, 0.05) / seconds < 0.2
    ws_sgn, _, reached_sgn = _boundary_following(P_SGN, radius)
    assert reached_sgn and sign_changes(ws_sgn, 0.05) / (0.05 * len(ws_sgn)) > 3.0


def test_layered_omega_is_continuous_in_the_obstacle_bearing():
    """Across the flag's switching surface F = 0 (the nearest point passing abeam) the
    printed law jumps by 2 omega~; the layered one moves in small steps."""
    bearings = np.linspace(-1.2, -1.9, 141)  # an obstacle point at 3 m, right, going aft
    for params, bound in ((P, 0.05), (P_SGN, None)):
        ws = [leader_step(np.array([[3.0 * math.cos(b), 3.0 * math.sin(b)]]), ORIGIN,
                          np.array([0.0, -25.0]), params).omega_radps for b in bearings]
        jumps = np.abs(np.diff(ws))
        if bound is None:
            assert jumps.max() == pytest.approx(0.8)
        else:
            assert jumps.max() < bound


def test_turn_direction_keeps_its_sign_near_dead_ahead():
    import dataclasses

    hyst = dataclasses.replace(P, turn_hysteresis_rad=0.3)
    ahead_left = np.array([[2.5, 0.05]])  # would turn right
    assert leader_step(ahead_left, ORIGIN, GOAL, hyst).turn == -1
    assert leader_step(ahead_left, ORIGIN, GOAL, hyst, prev_turn=1).turn == 1
    assert leader_step(ahead_left, ORIGIN, GOAL, P, prev_turn=1).turn == -1  # default: off
    abeam_left = np.array([[1.5, 2.0]])  # beyond the hysteresis: the printed direction
    assert leader_step(abeam_left, ORIGIN, GOAL, hyst, prev_turn=1).turn == -1


def test_a_goal_nearer_than_any_obstacle_is_headed_for():
    """An obstacle 3 m ahead-left within d_t, approaching; the goal 1.5 m ahead-left,
    short of it: the printed law turns away (right), the layered one (the straight way to
    the goal lies in the obstacle-free disc) turns toward the goal (left)."""
    pts = np.array([[2.0, 2.2]])
    goal = np.array([1.0, 1.1])
    layered = leader_step(pts, ORIGIN, goal, P)
    printed = leader_step(pts, ORIGIN, goal, P_SGN)
    assert printed.branch == BRANCH_TURN_RIGHT and printed.omega_radps < 0
    assert layered.branch == BRANCH_FREE and layered.omega_radps > 0


def test_unknown_switching_is_refused():
    with pytest.raises(ValueError, match="switching"):
        LeaderParams(switching="bang-bang")


# -- the formation wait -------------------------------------------------------------------

def _desired(c):
    c = np.asarray(c, dtype=float)
    return np.linalg.norm(c[:, None, :] - c[None, :, :], axis=-1)


def test_band_use_known_answers():
    """Leader at 0, a follower 2 m behind (desired 2 m), r+ = 1.2: at 2.2 m it uses half
    the band (ratio 1.1), at 2.4 m all of it, at 1.8 m -0.5."""
    dd = _desired([[0.0, 0.0], [-2.0, 0.0]])
    for x, use in ((-2.2, 0.5), (-2.4, 1.0), (-1.8, -0.5), (-2.0, 0.0)):
        got = scale_band_use(np.array([[0.0, 0.0], [x, 0.0]]), dd, 1.2)
        assert got == pytest.approx(use)
    # the follower's position 0.1 m uncertain: counted 0.1 m further out
    got = scale_band_use(np.array([[0.0, 0.0], [-2.1, 0.0]]), dd, 1.2, [0.0, 0.1])
    assert got == pytest.approx(0.5)


def test_band_use_takes_the_worst_pair_and_skips_unknown_robots():
    c = [[0.0, 0.0], [-1.0, 1.0], [-1.0, -1.0]]
    dd = _desired(c)
    pos = np.array(c, dtype=float)
    pos[2] = [-1.0, -1.4]  # f2 0.4 m further right: f1-f2 at 2.4 m of 2 m (use 1.0),
    # leader-f2 at 1.72 m of 1.41 m (use 1.09), the worst
    worst = (math.hypot(1.0, 1.4) / math.sqrt(2.0) - 1.0) / 0.2
    assert scale_band_use(pos, dd, 1.2) == pytest.approx(worst)
    pos[2] = np.nan
    assert scale_band_use(pos, dd, 1.2) == pytest.approx(0.0)
    assert scale_band_use(pos[:1], dd[:1, :1], 1.2) == -math.inf


@given(use=st.floats(-10.0, 10.0), start=st.floats(0.0, 0.9), width=st.floats(0.01, 0.5))
@settings(max_examples=100, deadline=None)
def test_wait_factor_is_a_saturated_ramp(use, start, width):
    stop = start + width
    w = formation_wait(use, start, stop)
    assert 0.0 <= w <= 1.0
    if use <= start:
        assert w == 1.0
    if use >= stop:
        assert w == 0.0
    # monotone: more band used never speeds the leader up
    assert formation_wait(use + 0.01, start, stop) <= w


def test_wait_scales_both_velocities_and_keeps_the_path():
    cmd = leader_step(np.zeros((0, 2)), ORIGIN, np.array([3.0, 4.0]), P)
    assert formation_wait(5.0, 0.0, 0.0) == 1.0  # wait_stop = 0: off
    assert wait_command(cmd, 1.0) is cmd
    half = wait_command(cmd, 0.5)
    assert half.v_mps == pytest.approx(0.5 * cmd.v_mps)
    assert half.omega_radps == pytest.approx(0.5 * cmd.omega_radps)
    assert half.wait == 0.5 and half.branch == cmd.branch
    # same turn radius v / omega: the same path, slower along it
    assert half.v_mps / half.omega_radps == pytest.approx(cmd.v_mps / cmd.omega_radps)


def test_wait_band_must_be_ordered():
    with pytest.raises(ValueError, match="wait_start"):
        LeaderParams(wait_start=0.9, wait_stop=0.5)


def _two_circle_scan(pose, centres, radius, rng, noise=0.005):
    """Lidar points (M, 2) of several cylinders: per beam the nearest return."""
    best = np.full(360, np.inf)
    for c in centres:
        ang, r, hit = _ray_circle(pose, c, radius)
        best = np.where(hit & (r < best), r, best)
    m = np.isfinite(best) & (best < 6.0)
    r = best[m] + rng.normal(0.0, noise, int(m.sum()))
    return np.column_stack([r * np.cos(ang[m]), r * np.sin(ang[m])])


def _through_gap(params, steps=1500, dt=0.05, seed=0):
    """The leader drives to a goal beyond a gate of two cylinders, one either side of its
    path (gap between their surfaces 4 m); returns (omega per step, reached, min rho)."""
    centres, radius = [(6.0, 3.0), (6.0, -3.0)], 1.0
    rng = np.random.default_rng(seed)
    pose, turn, ws, rho = np.array([0.0, 0.05, 0.0]), 0, [], math.inf
    for _ in range(steps):
        cmd = leader_step(_two_circle_scan(pose, centres, radius, rng), pose,
                          np.array([14.0, 0.0]), params, turn)
        if cmd.branch == BRANCH_AT_GOAL:
            return np.array(ws), True, rho
        turn = cmd.turn
        ws.append(cmd.omega_radps)
        rho = min(rho, cmd.rho_lo_m)
        pose = np.array(unicycle_integrate(*pose, cmd.v_mps, cmd.omega_radps, dt))
    return np.array(ws), False, rho


def test_side_layer_passes_between_two_obstacles_without_switching():
    """Between a gate's two obstacles at nearly equal distances the printed side rule
    flips omega_avoid between +omega~ and -omega~ (period-2); the side layer passes
    through the gap with omega continuous."""
    layered = dataclasses.replace(P, side_layer_m=0.2)
    ws, reached, rho = _through_gap(layered)
    assert reached and rho > P.d_o
    assert alternating_run(ws, 0.05) < 3
    assert sign_changes(ws, 0.05) / (0.05 * len(ws)) < 0.2
    assert np.abs(np.diff(ws)).max() < 0.1
    ws_off, _, _ = _through_gap(P)  # side_layer_m = 0: the printed side rule
    assert sign_changes(ws_off, 0.05) > 20
    assert np.abs(np.diff(ws_off)).max() == pytest.approx(2 * P.omega_tilde)


def test_side_layer_keeps_the_printed_turn_at_one_obstacle_ahead():
    """One obstacle dead ahead shows points both sides of the x axis at the same range,
    with no opening between them: the printed turn (full omega~ away), not the blend."""
    layered = dataclasses.replace(P, side_layer_m=0.2)
    pts = _two_circle_scan(np.zeros(3), [(3.0, 0.01)], 1.0, np.random.default_rng(1), 0.0)
    cmd = leader_step(pts, ORIGIN, np.array([20.0, 0.0]), layered)
    assert abs(cmd.omega_radps) == pytest.approx(P.omega_tilde)


def test_opening_between_finds_a_gap_only_where_it_is():
    from vision_transport.control.openings import opening_between

    # Two clusters: left points at y 1.5..2.0, right at y -1.5..-2.0, 2 m ahead; the gap
    # between them (3 m) lies in the sector across the front.
    left = np.column_stack([np.full(6, 2.0), np.linspace(1.5, 2.0, 6)])
    right = np.column_stack([np.full(6, 2.0), np.linspace(-1.5, -2.0, 6)])
    pts = np.vstack([left, right])
    assert opening_between(pts, 0, 6, 2.6)
    assert not opening_between(pts, 0, 6, 3.1)
    wall = np.column_stack([np.full(41, 2.0), np.linspace(-2.0, 2.0, 41)])  # 0.1 m apart
    assert not opening_between(wall, 40, 0, 0.5)


def test_flag_softmin_keeps_lidar_noise_out_of_omega():
    """paper-experiment's leader receding slowly past a box side (nearest point 1.55 m at
    -100 deg, goal behind-right, 5 mm lidar noise on a 1-degree scan): rho^ - rho is about
    1 cm against a layer of Delta T v flag_layer = 1.4 cm, and with two hard minima the
    noise spreads omega_l over scans; the soft minima (1 cm) cut the spread while the
    mean stays where the noise-free scan puts it."""
    pe = LeaderParams(v_tilde=0.2, omega_tilde=0.3, d_o=0.7, d_t=2.2, predict_s=0.5,
                      goal_turn_radius_m=2.0)
    beams = np.radians(np.arange(-160.0, -39.0))
    r = 1.55 / np.cos(beams - math.radians(-100.0))
    goal = np.array([-8.0, -14.0])
    rng = np.random.default_rng(3)

    def scan(ranges):
        return np.column_stack([ranges * np.cos(beams), ranges * np.sin(beams)])

    exact = leader_step(scan(r), ORIGIN, goal, pe).omega_radps
    spread, mean = {}, {}
    for tau in (0.0, 0.01):
        params = dataclasses.replace(pe, flag_softmin_m=tau)
        ws = [leader_step(scan(r + rng.normal(0.0, 0.005, r.shape)), ORIGIN, goal,
                          params).omega_radps for _ in range(300)]
        spread[tau], mean[tau] = float(np.std(ws)), float(np.mean(ws))
    assert spread[0.0] > 0.04 and spread[0.01] < 0.3 * spread[0.0]
    assert abs(mean[0.01] - exact) < 0.01


#: paper-experiment's leader (v~ 0.2 m/s, omega~ 0.3 rad/s, d_o 0.7 m, d_t 2.2 m).
P_LAB = LeaderParams(v_tilde=0.2, omega_tilde=0.3, d_o=0.7, d_t=2.2, predict_s=0.5,
                     goal_tolerance_m=0.15, goal_turn_radius_m=1.0, side_layer_m=0.2,
                     flag_softmin_m=0.01)
#: A gate across the leader's way: walls of cylinders (radius 0.4 m, 0.8 m apart) either
#: side of a 2.1 m opening at x = 4 m, out to 4.65 m from the axis.
GATE = [(4.0, s * (1.45 + 0.8 * k)) for s in (1.0, -1.0) for k in range(5)]


def _drive(params, pose, centres, goal, steps=4000, dt=0.05, seed=0):
    """Leader poses (N, 3) driving to ``goal`` among cylinders of radius 0.4 m, and
    whether it reached it."""
    rng = np.random.default_rng(seed)
    pose, turn, gap, poses = np.asarray(pose, dtype=float), 0, False, []
    for _ in range(steps):
        cmd = leader_step(_two_circle_scan(pose, centres, 0.4, rng), pose, goal, params, turn,
                          gap)
        poses.append(pose)
        if cmd.branch == BRANCH_AT_GOAL:
            return np.array(poses), True
        turn, gap = cmd.turn, cmd.gap
        pose = np.array(unicycle_integrate(*pose, cmd.v_mps, cmd.omega_radps, dt))
    return np.array(poses), False


def _crossing(poses, x=4.0):
    """y where the path first crosses x (nan if it never does)."""
    k = np.flatnonzero(poses[:-1, 0] < x)
    k = k[poses[k + 1, 0] >= x]
    return float(poses[k[0], 1]) if len(k) else math.nan


def test_find_gap_aims_at_the_opening_between_two_near_obstacles():
    from vision_transport.control.openings import find_gap

    pts = _two_circle_scan(np.zeros(3), [(2.0, 1.45), (2.0, -1.45)], 0.4,
                           np.random.default_rng(0), 0.0)
    d2 = np.einsum("ij,ij->i", pts, pts)
    assert find_gap(pts, d2, 2.2, 1.7, 0.0) == pytest.approx(0.0, abs=0.02)
    assert find_gap(pts, d2, 2.2, 2.2, 0.0) is None  # narrower than asked
    assert find_gap(pts, d2, 1.5, 1.7, 0.0) is None  # its sides beyond d_t
    assert find_gap(pts, d2, 2.2, 1.7, 2.0) is None  # more than pi/2 off the goal
    one = _two_circle_scan(np.zeros(3), [(2.0, 0.0)], 0.4, np.random.default_rng(0), 0.0)
    assert find_gap(one, np.einsum("ij,ij->i", one, one), 2.2, 0.1, 0.0) is None


def test_find_gap_takes_a_gate_seen_obliquely_and_not_an_edge_hiding_a_farther_one():
    """The opening is the chord between its edge points, wherever the leader sees it
    from within GAP_FACING_RAD of face-on: 1.6 m off the axis of a 2.1 m gate, 2 m in
    front of it, the chord at the nearer range (1.1 m) would have missed it. A near
    cylinder's edge in front of a farther one, 2 m apart along the beams, is no opening."""
    from vision_transport.control.openings import find_gap

    rng = np.random.default_rng(0)
    pose = np.array([-2.0, 1.6, 0.0])  # the gate's axis is y = 0, its line x = 0
    pts = _two_circle_scan(pose, [(0.0, 1.45), (0.0, -1.45)], 0.4, rng, 0.0)
    d2 = np.einsum("ij,ij->i", pts, pts)
    aim = find_gap(pts, d2, 3.5, 1.9, -0.6)
    assert aim is not None and -1.2 < aim < -0.1  # through it, right of dead ahead
    r, ang = np.sqrt(d2), np.arctan2(pts[:, 1], pts[:, 0])
    o = np.argsort(ang)
    at_nearer = np.minimum(r[o][:-1], r[o][1:]) * 2.0 * np.sin(0.5 * np.diff(ang[o]))
    assert at_nearer.max() < 1.2  # what the chord at the nearer range saw
    hidden = _two_circle_scan(ORIGIN, [(1.5, 0.4), (3.5, 0.0)], 0.4, rng, 0.0)
    h2 = np.einsum("ij,ij->i", hidden, hidden)
    step = np.diff(hidden[np.argsort(np.arctan2(hidden[:, 1], hidden[:, 0]))], axis=0)
    assert np.hypot(step[:, 0], step[:, 1]).max() > 1.5  # a long chord, along the beams
    assert find_gap(hidden, h2, 4.5, 1.0, 0.0) is None
    assert find_gap(pts, d2, 1.5, 1.9, -0.6) is None  # its edges beyond d_t
    assert find_gap(pts, d2, 1.5, 1.9, -0.6, sight=3.5) is not None  # within the sight


def test_the_opening_steered_through_is_held_to_a_wider_facing_limit():
    """Hysteresis on the facing test: a 2.1 m gate seen 54 degrees off its axis (its
    edge points' chord a little beyond GAP_FACING_RAD of the line of sight) is not
    taken as a new opening, but the one already steered through stays (paper-sim
    layout 3 seed 0: at one limit the lidar noise moved the chord across it and gap
    steering engaged on every other scan, omega_l -0.27 / +0.12 rad/s)."""
    from vision_transport.control.openings import GAP_HOLD_FACING_COS2, find_gap

    a = math.radians(54.0)
    pose = np.array([-2.5 * math.cos(a), 2.5 * math.sin(a), 0.0])
    pts = _two_circle_scan(pose, [(0.0, 1.45), (0.0, -1.45)], 0.4,
                           np.random.default_rng(0), 0.0)
    d2 = np.einsum("ij,ij->i", pts, pts)
    assert find_gap(pts, d2, 3.5, 1.9, -1.0) is None
    aim = find_gap(pts, d2, 3.5, 1.9, -1.0, facing_cos2=GAP_HOLD_FACING_COS2)
    assert aim is not None and -0.5 < aim < 0.0
    params = dataclasses.replace(P_LAB, d_t=3.5, gap_width_m=1.9)
    goal = np.array([6.0, -1.0])
    fresh = leader_step(pts, pose, goal, params, 1)
    held = leader_step(pts, pose, goal, params, 1, True, aim)
    assert not fresh.gap and held.gap
    assert held.gap_aim_rad == pytest.approx(aim, abs=0.1)
    assert held.omega_radps < fresh.omega_radps  # turning toward the opening, not away


def test_find_gap_sees_through_a_gate_to_an_obstacle_behind_it():
    """An obstacle 1.1 m behind a 2.1 m gate, seen through it, splits the opening into two
    chords narrower than the width: with depth = inf (consecutive points only) there is
    no opening; with depth = d_o it does not close the gate's."""
    from vision_transport.control.openings import find_gap

    rng = np.random.default_rng(0)
    pts = _two_circle_scan(ORIGIN, [(2.0, 1.45), (2.0, -1.45), (3.5, 0.0)], 0.4, rng, 0.0)
    d2 = np.einsum("ij,ij->i", pts, pts)
    assert find_gap(pts, d2, 2.2, 1.7, 0.0, sight=3.6) is None
    assert find_gap(pts, d2, 2.2, 1.7, 0.0, sight=3.6, depth=0.7) == pytest.approx(
        0.0, abs=0.05)
    assert find_gap(pts, d2, 2.2, 1.7, 0.0, sight=3.6, depth=1.5) is None  # not that deep


def test_gap_steering_takes_the_leader_through_a_gate_it_approaches_off_centre():
    """Approaching a 2.1 m gate 0.6 m off its axis and 0.3 rad off its heading, the
    avoidance turn of Algorithm 1 (away from the nearest point, with the side layer)
    sends paper-experiment's leader along the wall and round it; steering at the opening
    takes it through, without switching."""
    start, goal = np.array([0.0, 0.6, -0.3]), np.array([9.0, 0.0])
    seek = dataclasses.replace(P_LAB, gap_width_m=1.73)
    poses, reached = _drive(seek, start, GATE, goal)
    assert reached and abs(_crossing(poses)) < 0.3
    ws = np.diff(poses[:, 2]) / 0.05
    assert alternating_run(ws, 0.05) < 3
    off, _ = _drive(P_LAB, start, GATE, goal)
    assert not abs(_crossing(off)) < 1.05  # not through the opening


def test_gap_steering_lets_go_of_an_opening_only_well_below_the_formations_width():
    """Hysteresis: an opening whose chord is between GAP_RELEASE and 1 times the width
    is not taken up, but is kept once the leader steers through it."""
    from vision_transport.control.leader import GAP_RELEASE

    pts = _two_circle_scan(np.zeros(3), [(2.0, 1.45), (2.0, -1.45)], 0.4,
                           np.random.default_rng(0), 0.0)
    params = dataclasses.replace(P_LAB, gap_width_m=2.2 / (0.5 + 0.5 * GAP_RELEASE))
    goal = np.array([9.0, 0.3])
    fresh = leader_step(pts, ORIGIN, goal, params)
    kept = leader_step(pts, ORIGIN, goal, params, fresh.turn, prev_gap=True)
    assert not fresh.gap and kept.gap
    assert abs(kept.omega_radps) < 0.05  # through the middle, the goal nearly dead ahead


def test_gap_steering_hands_back_to_the_side_rule_near_d_o():
    """omega_avoid = omega_side + h (omega_gap - omega_side), h = sat((rho_lo - d_o) /
    (d_t - 2 v~/omega~ - d_o)): 0.05 m above d_o the command is within h of the side
    rule's, at the guidance clearance it is gap steering's."""
    seek = dataclasses.replace(P_LAB, gap_width_m=1.73)
    side_only = dataclasses.replace(P_LAB, gap_width_m=0.0)
    span = P_LAB.d_t - 2 * P_LAB.v_tilde / P_LAB.omega_tilde - P_LAB.d_o
    goal = np.array([9.0, 0.0])
    for rho, near_d_o in ((P_LAB.d_o + 0.05, True), (P_LAB.d_o + span + 0.1, False)):
        # The upper cylinder of a 2.1 m gate at x = 1 m, rho_lo from the leader.
        centre = np.array([1.0, 1.45])
        pose = np.array([*(centre - (rho + 0.4) * np.array([0.6, 0.8])), 0.0])
        pts = _two_circle_scan(pose, [(1.0, 1.45), (1.0, -1.45)], 0.4,
                               np.random.default_rng(1), 0.0)
        with_gap = leader_step(pts, pose, goal, seek, 0, True)
        without = leader_step(pts, pose, goal, side_only, 0, False)
        assert with_gap.gap and with_gap.rho_lo_m == pytest.approx(rho, abs=0.01)
        h = min(1.0, max(0.0, (with_gap.rho_lo_m - P_LAB.d_o) / span))
        diff = abs(with_gap.omega_radps - without.omega_radps)
        if near_d_o:
            assert h < 0.35 and diff <= h * 2 * P_LAB.omega_tilde + 1e-9
        else:
            assert h == 1.0 and diff > 0.05  # steering, not the side rule


def test_find_gap_keeps_to_the_opening_it_steers_at():
    """Two openings either side of a cylinder dead ahead: without memory the one nearer
    the goal's bearing is taken, with ``prefer`` (the previous aim) the one steered at,
    though the other is nearer the goal; one more than pi/2 off the goal never is."""
    from vision_transport.control.openings import find_gap

    pts = _two_circle_scan(ORIGIN, [(2.0, 2.4), (2.0, 0.0), (2.0, -2.4)], 0.4,
                           np.random.default_rng(0), 0.0)
    d2 = np.einsum("ij,ij->i", pts, pts)
    left = find_gap(pts, d2, 2.2, 1.7, 0.3, sight=3.5, depth=0.7)
    right = find_gap(pts, d2, 2.2, 1.7, -0.3, sight=3.5, depth=0.7)
    assert left is not None and right is not None and left > 0.1 > -0.1 > right
    assert find_gap(pts, d2, 2.2, 1.7, 0.3, sight=3.5, depth=0.7, prefer=right) == right
    assert find_gap(pts, d2, 2.2, 1.7, 1.5, sight=3.5, depth=0.7, prefer=right) == left


def _run_release(uses, ws, patience=10.0, release=0.25, start=0.5, dt=0.5):
    hold, out = WaitHold(), []
    for k, (use, w) in enumerate(zip(uses, ws, strict=True)):
        w2, hold = release_wait(w, use, hold, k * dt, patience, release, start)
        out.append(w2)
    return out


def test_a_standing_wait_without_progress_is_released_after_its_patience():
    # The leader stands (w = 0) at a use of 0.9 that never falls: released at 10 s.
    n = 40
    out = _run_release([0.9] * n, [0.0] * n)
    assert out[:20] == [0.0] * 20 and out[20:] == [0.25] * 20
    # Released, a larger w passes; below wait_start the release ends and w = 0 holds again.
    out = _run_release([0.9] * 21 + [0.6, 0.4, 0.9, 0.9], [0.0] * 21 + [0.7, 1.0, 0.0, 0.0])
    assert out[20:] == [0.25, 0.7, 1.0, 0.0, 0.0]


def test_a_wait_that_makes_progress_or_moves_is_not_released():
    # The use falls by 0.01 every 9 s: each fall starts the patience again.
    uses = [0.95 - 0.011 * (k // 18) for k in range(60)]
    assert _run_release(uses, [0.0] * 60) == [0.0] * 60
    # Moving (w > 0) resets the patience: 19 standing steps, one moving, 19 standing.
    assert max(_run_release([0.9] * 39, [0.0] * 19 + [0.1] + [0.0] * 19)) == 0.1
    # patience 0: never released.
    assert _run_release([0.9] * 40, [0.0] * 40, patience=0.0) == [0.0] * 40


def test_lag_use_counts_only_the_stretch_beyond_the_slots():
    # Three robots on a line, desired 1 m apart (2 m end to end), r+ = 1.5.
    dd = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 1.0], [2.0, 1.0, 0.0]])
    slots = np.array([[0.0, 0.0], [1.2, 0.0], [2.4, 0.0]])  # each pair at 0.4 of the band
    assert scale_band_use(slots, dd, 1.5) == pytest.approx(0.4)
    assert lag_band_use(slots, slots, dd, 1.5) == pytest.approx(0.0)
    lagging = slots + np.array([[0.0, 0.0], [0.0, 0.0], [0.1, 0.0]])  # the last 0.1 m out
    assert lag_band_use(lagging, slots, dd, 1.5) == pytest.approx(0.2)
    # Slots that compress a pair do not hide a stretch: counted as 0, not negative.
    tight = np.array([[0.0, 0.0], [0.8, 0.0], [1.6, 0.0]])
    at_desired = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert lag_band_use(at_desired, tight, dd, 1.5) == pytest.approx(0.0)
    # No slot known (NaN): the pair's whole use counts, as scale_band_use.
    assert lag_band_use(lagging, np.full((3, 2), np.nan), dd, 1.5) == pytest.approx(
        scale_band_use(lagging, dd, 1.5))
