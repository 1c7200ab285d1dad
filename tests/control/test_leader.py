"""Algorithm 1 (leader guidance) and its parameter condition."""

import math

import numpy as np
import pytest

from vision_transport.control.leader import (
    BRANCH_AT_GOAL,
    BRANCH_FREE,
    BRANCH_RECEDING,
    BRANCH_TURN_LEFT,
    BRANCH_TURN_RIGHT,
    LeaderParams,
    check_leader_params,
    leader_step,
    speed_scale,
)

P = LeaderParams(v_tilde=0.5, omega_tilde=0.4, d_o=1.3, d_t=4.0, predict_s=0.5)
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
    cmd = leader_step(np.zeros((0, 2)), pose, GOAL, P)
    assert cmd.omega_radps == 0.0 and cmd.v_mps == 0.5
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
