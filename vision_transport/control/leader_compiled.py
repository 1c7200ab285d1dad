"""``[leader] method = "jit"``: Algorithm 1 in one compiled call (:mod:`._jit_leader`).

:func:`leader_constants` packs a :class:`.leader.LeaderParams`' constants into the one
float64 array the kernel takes (and compiles it, once per process), :func:`leader_step_jit`
calls it; :func:`.leader.leader_step` builds the command. numba is the optional extra
``fast``; without it, choosing ``"jit"`` raises a one-line
:class:`~vision_transport.errors.ConfigError` naming the extra, when the parameters are
made. Nothing here imports numba at import time.
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np

from vision_transport.control.jit_loader import kernel_points, load_kernels
from vision_transport.control.openings import GAP_FACING_COS2, GAP_HOLD_FACING_COS2

_KERNELS = "vision_transport.control._jit_leader"
#: LeaderParams' fields in the kernel's rows ``C_*`` (:mod:`._jit_leader`), up to
#: ``speed_cone_rad``; ``switching`` as 1.0 for "sgn".
PACKED_FIELDS = ("v_tilde", "omega_tilde", "d_o", "d_t", "predict_s", "goal_deadband_rad",
                 "goal_tolerance_m", "goal_slow_radius_m", "switching", "flag_layer",
                 "distance_layer_m", "goal_layer_rad", "turn_hysteresis_rad",
                 "goal_turn_radius_m", "side_layer_m", "gap_width_m", "flag_softmin_m",
                 "speed_cone_rad")


def kernels() -> ModuleType:
    """The compiled leader step's module, or a one-line error naming the extra.

    Raises:
        ConfigError: numba is not installed.
    """
    return load_kernels(_KERNELS, "leader.method")


def leader_constants(params, gap_release: float, aim_layer_rad: float) -> np.ndarray:
    """``params``' constants as the kernel takes them: (N_CONSTANTS,) float64, read-only,
    in the rows ``C_*`` of :mod:`._jit_leader` (:data:`PACKED_FIELDS`, then gap
    steering's sight hypot(d_t, gap_width_m), m, ``gap_release`` and ``aim_layer_rad``
    (:data:`.leader.GAP_RELEASE`, :data:`.leader.GAP_AIM_LAYER_RAD`) and the facing
    limits of :mod:`.openings`).

    The first call in a process compiles the kernel (or loads it from numba's cache), so
    that the first step does not pay for it (0.1-10 s).

    Raises:
        ConfigError: numba is not installed.
    """
    k = kernels()
    p = params
    c = np.array([p.v_tilde, p.omega_tilde, p.d_o, p.d_t, p.predict_s, p.goal_deadband_rad,
                  p.goal_tolerance_m, p.goal_slow_radius_m, float(p.switching == "sgn"),
                  p.flag_layer, p.distance_layer_m, p.goal_layer_rad, p.turn_hysteresis_rad,
                  p.goal_turn_radius_m, p.side_layer_m, p.gap_width_m, p.flag_softmin_m,
                  p.speed_cone_rad, math.hypot(p.d_t, p.gap_width_m), gap_release,
                  aim_layer_rad, GAP_FACING_COS2, GAP_HOLD_FACING_COS2], dtype=float)
    c.flags.writeable = False
    if not k.leader_step.signatures:  # numba's own record of what it has compiled
        # One call types (so compiles) every helper, whichever branch it takes.
        k.leader_step(np.array([[2.0, 0.5], [2.0, -0.5]]), 0.0, 0.0, 0.0, 9.0, 0.0, c, 0, 0,
                      math.nan)
    return c


def leader_step_jit(points_body, pose, goal_xy, constants: np.ndarray, prev_turn: int = 0,
                    prev_gap: bool = False, prev_aim: float | None = None) -> np.ndarray:
    """:func:`.leader.leader_step`'s arguments to the compiled step
    (:func:`._jit_leader.leader_step`), ``constants`` from :func:`leader_constants`.

    Args:
        points_body: obstacle points in the leader body frame, (M, 2), m; M may be 0.
            Finite (a scan's returns are: ``LaserScan.points``): the
            kernel's comparisons skip a nan where numpy's minima would return it.
        pose: the leader's odometry pose (x, y, theta) in G, (3,), m, m, rad.
        goal_xy: the goal in G, (2,), m.
        prev_turn, prev_gap, prev_aim: the previous command's ``turn``, ``gap`` and
            ``gap_aim_rad`` (rad or None).

    Returns:
        (11,) float64: v m/s, omega rad/s, branch, rho_lo m (inf if none), alpha_lo rad,
        alpha_g rad, flag, goal distance m, turn, avoid weight, the gap's aim rad (nan
        without one): the rows ``O_*`` of :mod:`._jit_leader`.
    """
    return kernels().leader_step(
        kernel_points(points_body), float(pose[0]), float(pose[1]), float(pose[2]),
        float(goal_xy[0]), float(goal_xy[1]), constants, prev_turn, 1 if prev_gap else 0,
        math.nan if prev_aim is None else prev_aim)


def command_fields(out: np.ndarray) -> dict:
    """The fields of :class:`.leader.LeaderCommand`, in its order, of the compiled step's
    ``out`` (:func:`leader_step_jit`), for the record to be built without the frozen
    dataclass's __init__: that sets the 12 fields one object.__setattr__ at a time."""
    o = out.tolist()  # Python floats: indexing the array would box numpy scalars
    return {"v_mps": o[0], "omega_radps": o[1], "branch": int(o[2]), "rho_lo_m": o[3],
            "alpha_lo_rad": o[4], "alpha_g_rad": o[5], "flag": int(o[6]),
            "goal_distance_m": o[7], "turn": int(o[8]), "avoid_weight": o[9], "wait": 1.0,
            "gap_aim_rad": None if math.isnan(o[10]) else o[10]}
