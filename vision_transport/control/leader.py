"""Reactive leader guidance: Algorithm 1 with the speed scaling eq. (5) and the flag eq. (6).

The leader sees obstacle points ``O_l`` (M, 2) in its body frame (x forward, y left) and
knows its own odometry pose in G (it starts at G's origin, so odometry frame = G) and the
goal p_g in G.

Settled where the paper leaves it open (DESIGN.md):

* Goal dead band: ``omega_l = omega~ sgn(alpha_g)`` (branches 1 and 2) chatters around
  alpha_g = 0 at a fixed control period, so omega_l = 0 while |alpha_g| <= ``goal_deadband_rad``
  (config ``leader.goal_deadband_rad``, default 0.02 rad ~ omega~ dt). The avoidance turns
  (branches 3 and 4) are not affected.
* Goal arrival: within ``goal_tolerance_m`` of p_g the leader stops (v = omega = 0,
  branch 0); inside ``goal_slow_radius_m`` v_l is further scaled by distance/radius so
  that it slows down before stopping instead of overshooting the tolerance disc.
* With no obstacle point at all, rho_lo = inf (branch 1, full speed).
* Boundary layers (``switching = "layer"``, the default; ``"sgn"`` is the law as printed):
  run at a fixed control period, Algorithm 1 slides along its switching surfaces
  (F = 0 between branches 2 and 3/4, rho_lo = d_t between 1 and 3/4) by alternating
  omega_l = +omega~ / -omega~ every step or two, and every switch is a new broadcast that
  the followers track. The layered law replaces each switch by a continuous blend:

      lambda = sat((rho^ - rho_lo) / (Delta T v_l) / flag_layer)    in [0, 1]
      mu     = sat((d_t - rho_lo) / distance_layer_m)               in [0, 1]
      omega_l = omega_goal + (1 - lambda) mu (omega_avoid - omega_goal)

  with omega_goal = omega~ sat(alpha_g / goal_layer_rad) and omega_avoid the branch 3/4
  turn. (rho^ - rho_lo)/(Delta T v) is about -cos(alpha_lo), so approaching an obstacle
  (F <= 0) still gives the printed avoidance turn in full; the blend acts only while the
  leader recedes within ``flag_layer`` of tangent, and in the band d_t - layer < rho_lo <=
  d_t. The flag's layer takes rho^ - rho_lo from soft minima (``flag_softmin_m`` = tau >
  0): softmin_tau(r) = min r - tau log sum exp(-(r - min r)/tau) over the scan's ranges
  r (and the predicted ones for rho^). rho^ - rho_lo as two hard minima of the same
  noisy scan is noisy (std 3.5 mm with the lidar's 5 mm along a box side: argmin picks
  among the points within the noise of the perpendicular foot), and at
  paper-experiment's slow speeds the layer Delta T v_l flag_layer is 1.4 cm, so lambda,
  and omega_l with it, jumped by about 0.1 rad/s from scan to scan, in alternating runs
  of 6 (a boundary layer is no thicker than the noise of its switching function allows).
  The soft minimum averages the points within about tau of the minimum: at tau = 1 cm
  the std halves (1.8 mm) and the mean is unchanged (the offsets of the two soft minima
  cancel). Only lambda uses it; the flag F, rho_lo and alpha_lo are the hard ones.
  Optionally (``turn_hysteresis_rad`` > 0, default 0) the direction of the avoidance
  turn keeps its last sign while the nearest point is within that angle of dead
  ahead; 0.3 rad sent paper-experiment's leader round the far side of its box (goal at
  86.9 s instead of 57.9 s), and without it the layered law changes the sign of omega_l
  0.05 times a second in paper-sim.
* Side layer (``side_layer_m`` > 0, ``"layer"`` only): branches 3 and 4 turn away from the
  side of the nearest point, so between two obstacles at nearly the same distance, one on
  either side, the nearest point changes side with the lidar noise and the leader's own
  motion and omega_avoid flips between +omega~ and -omega~ from one step to the next (the
  period-2 of the layout benchmark: paper-experiment's leader between a gate's two
  obstacles, rho_lo 1.8 m, omega_l +0.27 / -0.22 rad/s on alternate steps). The switching
  surface is rho_L = rho_R (the nearest points left and right of the body x axis), and
  the layered law blends across it:

      omega_avoid = omega~ sat((rho_L - rho_R) / side_layer_m)

  which is the printed turn wherever the two sides differ by the layer or more, and turns
  less (0: straight on between them) where they are nearly equal. Only where the two
  points are on different obstacles with an opening the leader fits through between
  them, in the sector they span across the front (a gap of at least 2 d_o between
  angularly consecutive scan points, :func:`.openings.opening_between`): the two sides
  of one obstacle dead ahead are the same surface, and there the printed turn decides (a blend
  would drive the leader at it).
* Gap steering (``gap_width_m`` > 0, ``"layer"`` only): within d_t of a gate whose
  opening is narrower than 2 d_t, Algorithm 1 turns away from whichever side is nearer,
  and unless it arrives on the gate's axis and heading along it the leader ends up
  following one side's boundary away from the opening and goes round the whole gate (on
  the layout benchmark without it, the formation came inside a Q band in 8 % of the
  paper-experiment runs, though half the layouts' passages were narrower). Where the scan
  shows an opening wider than ``gap_width_m`` toward the goal
  (:func:`.openings.find_gap`: two edge points in front within the sight hypot(d_t,
  gap_width_m), whose chord faces the leader, with whatever lies between them more than
  d_o beyond the chord), the avoidance turn steers through it (at a point d_t beyond its
  middle), omega_avoid = omega~ sat(alpha_gap / GAP_AIM_LAYER_RAD), as the goal turn
  steers at the goal; once it does, it lets go only where no opening is wider than
  :data:`GAP_RELEASE` ``gap_width_m`` within the sight over GAP_RELEASE and facing it
  within :data:`.openings.GAP_HOLD_FACING_RAD` (70 degrees against 60; hysteresis on
  all three; the command's ``gap``). The sight is more than d_t because the leader follows a
  wall at about d_t (the distance layer starts there): passing a gate in such a wall, its
  edges are sqrt(d_t^2 + (w/2)^2) away, and with a sight of d_t paper-sim's leader (d_t
  4.5 m, gates 4.5 m wide) went along 16 m walls at 4.5 m and round their ends. Only
  points in front (x > 0): with the points all round, free space between an obstacle
  ahead and one abeam made "openings" whose aim held the leader at an edge
  (paper-experiment layouts 0 and 1: rho_lo 0.7-0.8 m for 90-150 s, eq. (5)'s speed near
  0).
  Near d_o gap steering hands back to the side rule: omega_avoid = omega_side + h
  (omega_gap - omega_side), h = sat((rho_lo - d_o) / (d_t - 2 v~/omega~ - d_o)), 1 at
  the guidance clearance, 0 at d_o, so an aim past an edge nearer than d_o cannot bring
  v_l to 0 with omega_l ~ 0.
  The flag's and the distance's blends and the speed scaling eq. (5) are unchanged. The
  config sets the width to the formation's (the passage plus margins the layout
  generator guarantees, :func:`vision_transport.scenarios.passage.passage_widths`).
* Goal turn radius (``"layer"`` only): omega_goal is also bounded by v_l /
  ``goal_turn_radius_m``. At omega~ = 0.4 rad/s and v~ = 0.5 m/s the leader turns on a
  1.25 m radius, tighter than the formation is wide: a follower on the outside of such a
  turn needs v_l (1 + |q| omega_l / v_l), lags, and breaks (2a) (on generated layouts most
  (2a) violations came from the leader's first turn toward a goal behind it). The
  avoidance turns keep omega~: they are what Section III-A's d_o condition is made of.
  Within 2 radii of the goal the bound is off (the leader slows there).
* Goal nearer than any obstacle (``"layer"`` only): when dist(p_g) < rho_lo the disc of
  radius rho_lo about the leader is free and holds the goal, so the leader heads for it
  (branch 1). Without it the boundary-following orbit of an obstacle within d_t of the
  goal passed the goal 0.5-1 m off, round and round (3 of 10 generated paper-sim layouts).
* Formation wait (``wait_stop`` > 0; an addition, the paper's leader never waits):
  both velocities of Algorithm 1 scaled by w from the followers' shared positions
  (:mod:`.formation_wait`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vision_transport.control import leader_compiled
from vision_transport.control.geometry import wrap_angle
from vision_transport.control.leader_speed import speed_range, speed_scale
from vision_transport.control.openings import (
    GAP_FACING_COS2,
    GAP_HOLD_FACING_COS2,
    find_gap,
    side_blend,
)

#: Gap steering engages at an opening wider than ``gap_width_m`` and lets go of it only
#: below GAP_RELEASE ``gap_width_m`` (:func:`.openings.find_gap`).
GAP_RELEASE = 0.9
#: Gap steering turns at omega~ sat(alpha_gap / GAP_AIM_LAYER_RAD): wider than the goal's
#: layer, since the aim point, d_t beyond an opening whose edges are scan points, moves by
#: a few centimetres from scan to scan.
GAP_AIM_LAYER_RAD = 0.5
#: The ``process`` of the leader's rows in the log (the followers' are
#: :data:`.preservation.PROCESSES`).
PROCESS_LEADER = "leader"

#: Branch numbers of :class:`LeaderCommand`: 0 at the goal, 1-4 the four cases of Alg. 1.
BRANCH_AT_GOAL = 0
BRANCH_FREE = 1
BRANCH_RECEDING = 2
BRANCH_TURN_LEFT = 3
BRANCH_TURN_RIGHT = 4


#: ``LeaderParams.switching`` values (the config's ``leader.switching`` choices).
SWITCHING_MODES = ("layer", "sgn")
#: ``LeaderParams.method`` values (``leader.method``): the numpy step or the compiled one.
LEADER_METHODS = ("numpy", "jit")


@dataclass(frozen=True)
class LeaderParams:
    """Constants of Algorithm 1.

    Attributes:
        v_tilde: speed bound v~_l, m/s. omega_tilde: turn rate omega~_l, rad/s.
        d_o: leader's obstacle distance of eq. (5) (speed 0 below it), m.
        d_t: avoidance threshold of Algorithm 1 (full speed above it), m.
        predict_s: forward prediction time Delta T of eq. (6), s.
        goal_deadband_rad: |alpha_g| at or below which omega_l = 0 in branches 1-2, rad.
        goal_tolerance_m: the leader stops within this distance of p_g, m.
        goal_slow_radius_m: v_l is scaled by dist/goal_slow_radius_m inside it, m
            (0 disables the slow-down).
        switching: ``"layer"`` (boundary layers, see the module docstring) or ``"sgn"``
            (Algorithm 1 as printed, with the goal dead band).
        flag_layer: width of the flag's layer, as a fraction of Delta T v_l (-).
        flag_softmin_m: with ``"layer"``, the flag's layer takes rho^ - rho_lo as the
            difference of two soft minima of this temperature (module docstring; 0: of
            the two minima), m.
        distance_layer_m: width of the layer inside d_t, m.
        goal_layer_rad: |alpha_g| from which omega_l = omega~ toward the goal, rad.
        turn_hysteresis_rad: the avoidance turn keeps its sign while |alpha_lo| is below
            this, rad.
        goal_turn_radius_m: with ``"layer"``, the turn toward the goal keeps at least
            this radius, |omega_goal| <= v_l / radius (0: no limit), m.
        side_layer_m: with ``"layer"``, the width of the side layer (module docstring):
            omega_avoid = omega~ sat((rho_L - rho_R) / side_layer_m) between two obstacles
            (0: the printed side rule), m.
        gap_width_m: with ``"layer"``, the narrowest opening between two obstacles within
            d_t that the avoidance turn steers into (:func:`.openings.find_gap`; 0: off), m.
        wait_start, wait_stop: the formation wait (module docstring) starts to slow the
            leader when a pair uses ``wait_start`` of (2a)'s upper band and stops it at
            ``wait_stop`` (fractions of r+ - 1, 0 <= start < stop; ``wait_stop = 0``:
            the leader never waits).
        wait_sigma: each follower's shared position counts as this many of its shared
            1-sigma uncertainties further out (:func:`.formation_wait.scale_band_use`'s
            ``uncertainty``), -.
        wait_patience_s, wait_release: a wait that stood the leader this long without
            progress is released to at least ``wait_release`` of its speed
            (:func:`.formation_wait.release_wait`; 0 s: never), s and -.
        wait_bend_floor: the wait's factor is at least ``min(w_lag, wait_bend_floor)``,
            w_lag the wait on each pair's use beyond what its slots use
            (:func:`.formation_wait.lag_band_use`): the bent path alone slows the leader
            to this share, never stands it (0: off), -.
        speed_cone_rad: eq. (5)'s rho_lo counts only the points within this of dead
            ahead once the nearest point is beyond d_o (:func:`speed_range`; pi: every
            point, the paper's law), rad.
        method: ``"numpy"`` (:func:`leader_step_python`) or ``"jit"`` (compiled, the
            extra ``fast``). jit_constants: with ``"jit"``, the constants the compiled
            step takes (:func:`.leader_compiled.leader_constants`), else None.
    """

    v_tilde: float = 0.5
    omega_tilde: float = 0.4
    d_o: float = 1.3
    d_t: float = 4.0
    predict_s: float = 0.5
    goal_deadband_rad: float = 0.02
    goal_tolerance_m: float = 0.3
    goal_slow_radius_m: float = 1.0
    switching: str = "layer"
    flag_layer: float = 0.25
    distance_layer_m: float = 0.5
    goal_layer_rad: float = 0.15
    turn_hysteresis_rad: float = 0.0
    goal_turn_radius_m: float = 0.0
    side_layer_m: float = 0.0
    gap_width_m: float = 0.0
    flag_softmin_m: float = 0.0
    wait_start: float = 0.0
    wait_stop: float = 0.0
    wait_sigma: float = 0.0
    wait_patience_s: float = 0.0
    wait_release: float = 0.0
    wait_bend_floor: float = 0.0
    speed_cone_rad: float = math.pi
    method: str = "numpy"
    jit_constants: np.ndarray | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.switching not in SWITCHING_MODES:
            raise ValueError(f"unknown switching {self.switching!r}; valid: {SWITCHING_MODES}")
        if self.method not in LEADER_METHODS:
            raise ValueError(f"unknown method {self.method!r}; valid: {LEADER_METHODS}")
        if self.wait_stop > 0.0 and not 0.0 <= self.wait_start < self.wait_stop:
            raise ValueError(f"need 0 <= wait_start < wait_stop, got {self.wait_start}, "
                             f"{self.wait_stop}")
        # A missing extra fails here, and the compiling is paid here, not in a step.
        object.__setattr__(self, "jit_constants", None if self.method == "numpy" else
                           leader_compiled.leader_constants(self, GAP_RELEASE,
                                                            GAP_AIM_LAYER_RAD))


@dataclass(frozen=True)
class LeaderCommand:
    """Output of :func:`leader_step`.

    Attributes:
        v_mps: linear velocity v_l, m/s. omega_radps: angular velocity omega_l, rad/s.
        branch: 0 at goal, 1 far from obstacles, 2 near but receding (F > 0),
            3 turn left (nearest obstacle on the right), 4 turn right.
        rho_lo_m: distance to the nearest obstacle point, m (inf if none).
        alpha_lo_rad: bearing of the nearest obstacle point, rad (0 if none).
        alpha_g_rad: bearing of the goal in the leader frame, rad.
        flag: F = sgn(rho^_lo(t + dT) - rho_lo(t)) of eq. (6), in {-1, 0, 1}.
        goal_distance_m: distance to the goal, m.
        turn: sign of the avoidance turn omega_avoid (+1 left, -1 right; 0 when no
            obstacle is within d_t), kept for the next step's hysteresis.
        avoid_weight: (1 - lambda) mu of the layered law (1 or 0 with ``"sgn"``): how
            much of omega_l is the avoidance turn.
        wait: the formation wait's factor w the velocities were scaled by (1: none;
            :func:`.formation_wait.wait_command`).
        gap_aim_rad: the bearing of the aim point of the opening the avoidance turn
            steered through (gap steering) in the body frame, rad (None without one),
            kept for the next step's hysteresis and choice among openings.
    """

    v_mps: float
    omega_radps: float
    branch: int
    rho_lo_m: float
    alpha_lo_rad: float
    alpha_g_rad: float
    flag: int
    goal_distance_m: float
    turn: int = 0
    avoid_weight: float = 0.0
    wait: float = 1.0
    gap_aim_rad: float | None = None

    @property
    def gap(self) -> bool:
        """Whether the avoidance turn steered through an opening (gap steering)."""
        return self.gap_aim_rad is not None


def _sgn(x: float) -> int:
    """The paper's sgn: x/|x| for x != 0 and 0 otherwise."""
    return (x > 0.0) - (x < 0.0)


def _sat01(x: float) -> float:
    return min(1.0, max(0.0, x))


def _softmin(r: np.ndarray, tau: float) -> float:
    m = float(np.min(r))
    return m - tau * math.log(float(np.sum(np.exp((m - r) / tau))))


def _soft_approach(d2: np.ndarray, pred: np.ndarray, a: float, tau: float) -> float:
    """rho^ - rho_lo of the flag's layer from soft minima of temperature ``tau`` (module
    docstring), m. ``d2``: the points' squared ranges; ``pred``: ``d2 - 2 a x``, their
    squared ranges from the position ``a`` ahead on the body x axis, less a^2."""
    r_hat = np.sqrt(np.maximum(pred + a * a, 0.0))
    return _softmin(r_hat, tau) - _softmin(np.sqrt(d2), tau)


def leader_step(points_body: np.ndarray, pose, goal_xy, params: LeaderParams,
                prev_turn: int = 0, prev_gap: bool = False,
                prev_aim: float | None = None) -> LeaderCommand:
    """One step of Algorithm 1: the speed scaling phi (:func:`speed_scale`), the flag F
    from the prediction of eq. (6), and the four branches (with ``params.switching =
    "layer"``, blended across their switching surfaces: module docstring):
    :func:`leader_step_python`, or with ``method = "jit"`` the same operations in the
    same order in one compiled call (:func:`._jit_leader.leader_step`; within 1e-9).

    Paper: Algorithm 1, eq. (6)

    Args:
        points_body: obstacle points O_l in the leader body frame, (M, 2), m; M may be 0.
        pose: leader odometry pose (x, y, theta) in G, (3,), m, m, rad.
        goal_xy: goal p_g in G, (2,), m.
        params: :class:`LeaderParams`.
        prev_turn: the ``turn`` of the previous step's command (0 at start).
        prev_gap: the ``gap`` of the previous step's command (False at start).
        prev_aim: its ``gap_aim_rad`` (None at start or without one).

    Returns:
        :class:`LeaderCommand`.
    """
    if params.jit_constants is None:
        return leader_step_python(points_body, pose, goal_xy, params, prev_turn, prev_gap,
                                  prev_aim)
    out = leader_compiled.leader_step_jit(points_body, pose, goal_xy, params.jit_constants,
                                          prev_turn, prev_gap, prev_aim)
    cmd = object.__new__(LeaderCommand)  # without __init__'s 12 object.__setattr__ calls
    cmd.__dict__.update(leader_compiled.command_fields(out))
    return cmd


def leader_step_python(points_body: np.ndarray, pose, goal_xy, params: LeaderParams,
                       prev_turn: int = 0, prev_gap: bool = False,
                       prev_aim: float | None = None) -> LeaderCommand:
    """:func:`leader_step` in numpy: the reference of the compiled step, and the step of
    ``method = "numpy"`` (arguments and result as :func:`leader_step`'s).

    Paper: Algorithm 1, eq. (6)
    """
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    dxg, dyg = float(goal_xy[0]) - x, float(goal_xy[1]) - y
    dist_g = math.hypot(dxg, dyg)
    alpha_g = wrap_angle(math.atan2(dyg, dxg) - th)  # Algorithm 1, line 3
    pts = points_body
    px, py, d2, rho, alpha_lo = _nearest_point(pts)
    v = speed_scale(speed_range(px, py, d2, rho, params.d_o, params.speed_cone_rad),
                    params.d_o, params.d_t) * params.v_tilde  # eq. (5)
    a = params.predict_s * v
    pred, rho_hat, flag = _flag(px, d2, rho, a)
    if dist_g <= params.goal_tolerance_m:
        return LeaderCommand(0.0, 0.0, BRANCH_AT_GOAL, rho, alpha_lo, alpha_g, flag, dist_g)
    if params.goal_slow_radius_m > 0.0 and dist_g < params.goal_slow_radius_m:
        v *= dist_g / params.goal_slow_radius_m
    turn = _avoid_sign(rho, alpha_lo, prev_turn, params)
    if params.switching == "sgn":
        return _printed_branches(v, turn, rho, alpha_lo, alpha_g, flag, dist_g, params)
    w_goal = _goal_turn(v, alpha_g, dist_g, params)
    if rho > params.d_t or dist_g < rho:
        # dist_g < rho_lo: the disc of radius rho_lo about the leader holds no obstacle
        # point and holds the goal, so the straight way to it is free.
        return LeaderCommand(v, w_goal, BRANCH_FREE, rho, alpha_lo, alpha_g, flag, dist_g)
    # Past the early returns rho_lo <= d_t, so the scan has points and turn != 0.
    w_avoid, gap = _avoid_turn(pts, py, d2, rho, turn, alpha_g, prev_gap, prev_aim, params)
    weight = _avoid_weight(d2, pred, a, rho, rho_hat, params)
    w = w_goal + weight * (w_avoid - w_goal)
    # The branch logged is the one that dominates the blend.
    if weight < 0.5:
        branch = BRANCH_RECEDING
    else:
        branch = BRANCH_TURN_LEFT if turn > 0 else BRANCH_TURN_RIGHT
    return LeaderCommand(v, w, branch, rho, alpha_lo, alpha_g, flag, dist_g, turn, weight,
                         gap_aim_rad=gap)


def _nearest_point(pts):
    """(px (M,), py (M,), d2 (M,) squared ranges, rho_lo m, alpha_lo rad) of the scan's
    nearest point; (None, None, None, inf, 0) for an empty scan."""
    if pts is not None and len(pts):
        px, py = pts[:, 0], pts[:, 1]
        d2 = px * px + py * py
        k = int(np.argmin(d2))
        return px, py, d2, math.sqrt(float(d2[k])), math.atan2(float(py[k]), float(px[k]))
    return None, None, None, math.inf, 0.0


def _flag(px, d2, rho: float, a: float):
    """(pred, rho^, F) of eq. (6): the prediction a = Delta T v_l ahead along the body x
    axis (theta_l = 0 in the body frame), ||p - p^||^2 = ||p||^2 - 2 a x + a^2, so
    ``pred`` = d2 - 2 a x per point (None for an empty scan, where F = 1)."""
    if px is None:
        return None, rho, 1
    pred = d2 - (2.0 * a) * px  # ||p - p^||^2 - a^2 per point
    rho_hat = math.sqrt(max(float(np.min(pred)) + a * a, 0.0))
    return pred, rho_hat, _sgn(rho_hat - rho)


def _avoid_sign(rho: float, alpha_lo: float, prev_turn: int, params: LeaderParams) -> int:
    """The sign of the avoidance turn (+1 left: branch 3, -1 right: branch 4; 0 beyond
    d_t), kept from the last step near dead ahead (``turn_hysteresis_rad``)."""
    turn = 0
    if rho <= params.d_t:
        turn = 1 if alpha_lo < 0.0 else -1  # branch 3 turns left, branch 4 right
        if (params.switching != "sgn" and prev_turn and turn != prev_turn
                and abs(alpha_lo) < params.turn_hysteresis_rad):
            turn = prev_turn
    return turn


def _printed_branches(v: float, turn: int, rho: float, alpha_lo: float, alpha_g: float,
                      flag: int, dist_g: float, params: LeaderParams) -> LeaderCommand:
    """Branches 1-4 of Algorithm 1 as printed (``switching = "sgn"``), with the goal dead
    band."""
    w_goal = 0.0 if abs(alpha_g) <= params.goal_deadband_rad else \
        math.copysign(params.omega_tilde, alpha_g)
    if rho > params.d_t:
        return LeaderCommand(v, w_goal, BRANCH_FREE, rho, alpha_lo, alpha_g, flag, dist_g)
    if flag > 0:
        return LeaderCommand(v, w_goal, BRANCH_RECEDING, rho, alpha_lo, alpha_g, flag,
                             dist_g, turn)
    branch = BRANCH_TURN_LEFT if turn > 0 else BRANCH_TURN_RIGHT
    return LeaderCommand(v, turn * params.omega_tilde, branch, rho, alpha_lo, alpha_g, flag,
                         dist_g, turn, 1.0)


def _goal_turn(v: float, alpha_g: float, dist_g: float, params: LeaderParams) -> float:
    """omega_goal of the layered law: omega~ sat(alpha_g / goal_layer_rad), bounded by
    v_l / ``goal_turn_radius_m`` away from the goal, rad/s."""
    w_goal_max = params.omega_tilde
    if params.goal_turn_radius_m > 0.0 and dist_g > 2.0 * params.goal_turn_radius_m:
        # Not near the goal: there v slows toward 0 and the bound would keep the leader
        # from ever turning onto it (it circled goals it had passed within 0.5 m).
        w_goal_max = min(w_goal_max, v / params.goal_turn_radius_m)
    return w_goal_max * max(-1.0, min(1.0, alpha_g / params.goal_layer_rad))


def _avoid_turn(pts, py, d2, rho: float, turn: int, alpha_g: float, prev_gap: bool,
                prev_aim: float | None, params: LeaderParams) -> tuple[float, float | None]:
    """(omega_avoid rad/s, the aim's bearing rad or None) of the layered law: the printed
    turn, or the side layer's blend, or gap steering handed back to the side rule near
    d_o (module docstring)."""
    w_avoid = turn * params.omega_tilde
    gap = None
    if params.gap_width_m > 0.0:
        # Hysteresis: the chord of an opening seen from its edge points moves by a beam
        # spacing from scan to scan, and a switch (or a blend by width) at one threshold
        # flickered with it (omega_l +0.29 / -0.30 rad/s at an on/off switch; 0.0 / +0.22
        # rad/s with a weight faded in over 10 % of the width, paper-sim layout 0).
        hold = GAP_RELEASE if prev_gap else 1.0
        # The sight widens with the width's hysteresis: at d_t exactly, an opening's edge
        # point crossing d_t with the noise made a second opening nearer the goal's
        # bearing come and go (omega_l +0.08 / -0.12 rad/s on alternate steps,
        # paper-experiment layout 0).
        # With memory: of two openings, the one steered at (paper-experiment layout 15:
        # a second one nearer the goal's bearing seen on every other scan switched the aim
        # -0.24 / -0.01 rad, omega_l -0.06 / +0.05 rad/s on alternate steps).
        gap = find_gap(pts, d2, params.d_t, params.gap_width_m * hold, alpha_g,
                       math.hypot(params.d_t, params.gap_width_m) / hold, params.d_o,
                       prev_aim if prev_gap else None,
                       GAP_HOLD_FACING_COS2 if prev_gap else GAP_FACING_COS2)
    # Gap steering hands back to the side rule as rho_lo falls from the guidance clearance
    # d_t - 2 v~/omega~ (a gate's edge no nearer than Algorithm 1 keeps the leader) to d_o:
    # an aim past an edge closer than d_o let eq. (5) bring v_l to 0 with omega_l ~ 0
    # (paper-experiment layout 0, with openings taken all round: 150 s at rho_lo -> d_o).
    hand = 1.0
    if gap is not None:
        span = params.d_t - 2.0 * params.v_tilde / params.omega_tilde - params.d_o
        hand = _sat01((rho - params.d_o) / span) if span > 0.0 else float(rho > params.d_o)
    if (gap is None or hand < 1.0) and params.side_layer_m > 0.0:
        side = side_blend(py, d2, pts, params.side_layer_m, 2.0 * params.d_o)
        if side is not None:
            w_avoid = side * params.omega_tilde
    if gap is not None:
        w_gap = params.omega_tilde * max(-1.0, min(1.0, gap / GAP_AIM_LAYER_RAD))
        w_avoid += hand * (w_gap - w_avoid)
    return w_avoid, gap


def _avoid_weight(d2, pred, a: float, rho: float, rho_hat: float, params: LeaderParams
                  ) -> float:
    """(1 - lambda) mu of the layered law: how much of omega_l is the avoidance turn."""
    # With v = 0 (rho_lo < d_o) eq. (6) predicts no motion, F = 0: avoidance in full.
    lam = 0.0
    if a > 0.0:
        approach = (_soft_approach(d2, pred, a, params.flag_softmin_m)
                    if params.flag_softmin_m > 0.0 else rho_hat - rho)
        lam = _sat01(approach / (a * params.flag_layer))
    mu = _sat01((params.d_t - rho) / params.distance_layer_m)
    return (1.0 - lam) * mu
