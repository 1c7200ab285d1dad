"""The centralised baselines: every follower's command from one problem.

The decision variables are u = (v_1, omega_1, ..., v_n, omega_n): 2 n_f of them. Follower
i contributes the barrier rows of its own terms (:func:`.distributed.follower_rows`, the
same rows as the distributed forms); a distance-type term of a neighbour j that is a
follower ((2a), (2c), (2f) and the expression rows of (2g), all functions of
||p_j - p_i||) depends on p_j as well, with grad_{p_j} h = -grad_{p_i} h, so its row
also carries j's linearised displacement (:func:`.barrier.displacement_jacobian`), with
j's body frame rotated into i's by theta_i - theta_j. Such a pair row appears in both
followers' sets; the one of the follower with the smaller number is kept (the paper's
"n n_r / 2 constraints in total after removing duplicates", Section IV-D). Obstacle,
link and Python-defined rows stay with their follower; the leader's motion is held still
as in the distributed forms.

Rows grow as n_f^2 (every follower has n_f neighbours) times the constraints per
neighbour, and the QPs are dense in 2 n_f variables (plus a slack level's slacks): the
polynomial growth of Section IV-D.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vision_transport.control.baselines import FALLBACK
from vision_transport.control.baselines.barrier import (
    displacement_jacobian,
    solve_cascade,
    solve_tracking,
)
from vision_transport.control.baselines.distributed import (
    HQP_LEVELS,
    BaselineParams,
    FollowerRows,
    follower_rows,
)
from vision_transport.control.preservation import FollowerObservation


@dataclass(frozen=True)
class TeamMember:
    """One follower as the centralised problem sees it.

    Attributes:
        params: its baseline parameters (constraint set, normal law, box, dt, gamma).
        obs: its observation (body frame), as the distributed forms take it.
        pose: (3,) its pose (x m, y m, theta rad) in the common frame.
        neighbours: the robot index of each neighbour row of ``obs`` (0 the leader,
            k >= 1 follower k; :func:`..formation.neighbour_robots`).
    """

    params: BaselineParams
    obs: FollowerObservation
    pose: np.ndarray
    neighbours: tuple[int, ...]


@dataclass(frozen=True)
class TeamStep:
    """One centralised step.

    Attributes:
        status: one of :data:`..baselines.STATUSES`.
        commands: (n_f, 2) every follower's (v m/s, omega rad/s); all
            :data:`..baselines.FALLBACK` when infeasible.
        variables: the most decision variables of its QPs. constraints: the rows.
        solves: QPs solved. slack: per HQP level, the largest slack (empty: CBF-QP).
    """

    status: str
    commands: np.ndarray
    variables: int
    constraints: int
    solves: int
    slack: tuple[float, ...] = ()


@dataclass(frozen=True)
class TeamProblem:
    """The stacked rows A u >= b (A (m, 2 n_f)), each row's HQP level (m,), the
    reference (2 n_f,), weights (2 n_f,) and the box bound ub (2 n_f,) (lb = -ub)."""

    A: np.ndarray
    b: np.ndarray
    level: np.ndarray
    u_ref: np.ndarray
    weights: np.ndarray
    ub: np.ndarray


def team_problem(team: Sequence[TeamMember]) -> TeamProblem:
    """Stack every follower's rows with the pair couplings (see the module docstring)."""
    n = len(team)
    frs: list[FollowerRows] = [follower_rows(m.obs, m.params) for m in team]
    lin = [displacement_jacobian(float(fr.u_ref[0]), float(fr.u_ref[1]), m.params.dt)
           for fr, m in zip(frs, team, strict=True)]
    # dp0 - J u0 of every follower: the constant part of its linearised displacement.
    const = [dp0 - J @ fr.u_ref for (dp0, J), fr in zip(lin, frs, strict=True)]
    blocks_A, blocks_b, levels = [], [], []
    for i, (m, fr) in enumerate(zip(team, frs, strict=True)):
        cs = m.params.follower.constraints
        number = i + 1
        robot = np.full(fr.rows.size, -1)
        dist_rows = fr.rows < cs.n_dist
        if cs.n_nb:
            robot[dist_rows] = np.asarray(m.neighbours)[fr.rows[dist_rows] % cs.n_nb]
        keep = ~((robot >= 1) & (robot < number))  # the pair row of a smaller number
        rows = fr.rows[keep]
        robot = robot[keep]
        g = fr.grad[rows]
        A = np.zeros((rows.size, 2 * n))
        A[:, 2 * i:2 * i + 2] = fr.A[keep]
        b = fr.b[keep].copy()
        for r in np.unique(robot[robot >= 1]):
            sel = robot == r
            j = int(r) - 1
            d = float(m.pose[2] - team[j].pose[2])  # theta_i - theta_j
            c, s = math.cos(d), math.sin(d)
            # grad_{p_j} h in j's body frame: R_j^T R_i (-g) = R(theta_i - theta_j) (-g)
            gj = -np.column_stack((c * g[sel, 0] - s * g[sel, 1], s * g[sel, 0] + c * g[sel, 1]))
            A[sel, 2 * j:2 * j + 2] = gj @ lin[j][1]
            b[sel] -= gj @ const[j]
        blocks_A.append(A)
        blocks_b.append(b)
        levels.append(m.params.levels[rows])
    u_ref = np.concatenate([fr.u_ref for fr in frs])
    weights = np.concatenate([[1.0, m.params.weight_omega] for m in team])
    ub = np.concatenate([[m.params.follower.v_bar, m.params.follower.omega_bar] for m in team])
    return TeamProblem(np.concatenate(blocks_A), np.concatenate(blocks_b),
                       np.concatenate(levels), u_ref, weights, ub)


def _commands(u: np.ndarray | None, pr: TeamProblem) -> np.ndarray:
    if u is None:
        return np.tile(np.array(FALLBACK, dtype=float), (pr.u_ref.size // 2, 1))
    return np.clip(u, -pr.ub, pr.ub).reshape(-1, 2)


def central_cbf_qp(team: Sequence[TeamMember]) -> TeamStep:
    """The centralised CBF-QP: min sum_i (v_i - v_i^n)^2 + w (omega_i - omega_i^n)^2 over
    all followers' commands, subject to every follower's barrier rows with the pair
    couplings and the velocity boxes (2e)."""
    pr = team_problem(team)
    sol = solve_tracking(pr.A, pr.b, pr.u_ref, pr.weights, -pr.ub, pr.ub)
    return TeamStep("optimal" if sol.ok else "infeasible", _commands(sol.x, pr),
                    pr.u_ref.size, int(pr.b.size), 1)


def central_hqp(team: Sequence[TeamMember]) -> TeamStep:
    """The centralised HQP: the cascade of :func:`.barrier.solve_cascade` with the levels
    of :data:`.distributed.HQP_LEVELS` over all followers at once."""
    pr = team_problem(team)
    sol = solve_cascade(pr.A, pr.b, pr.level, len(HQP_LEVELS), pr.u_ref, pr.weights,
                        -pr.ub, pr.ub)
    status = "infeasible" if not sol.ok else "relaxed" if sol.relaxed else "optimal"
    return TeamStep(status, _commands(sol.u, pr), sol.variables, int(pr.b.size),
                    sol.solves, sol.slack)
