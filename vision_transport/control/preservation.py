"""Algorithm 3: the follower's strategy with constraints, and the follower step.

Per step: the normal tracking law gives (v^n, w^n); the constraint set gives Psi_i, its
gradient tau_i and beta_i = max_k Q_k; then (Algorithm 3)

    phi^d = atan2(tau_y, tau_x)
    v^o^  = -k_v cos(theta_i - phi^d) |tau|,    w^o^ = -k_w wrap(theta_i - phi^d)
    (or, by default, the heading error reduced to (-pi/2, pi/2]: :func:`heading_error`;
    a target kept beyond pi/2 turns by (pi/2) sin(err): :func:`turn_angle`)
    v^o   = sat(v^o^, v_bar) v^o^,              w^o  = sat(w^o^, w_bar) w^o^

with sat(x, y) = 1 if |x| <= y, else sgn(x) y / x, so that sat(x, y) x = y sgn(x) outside
the box, and theta_i = 0 (everything is in the follower's own body frame), so
theta_i - phi^d is wrap(-phi^d) (wrapped, as DESIGN.md settles). The process follows
beta_i: beta = 0 normal; 0 < beta <= beta_t the blend ((beta_t - beta) u^n + beta u^o)/beta_t;
beta > beta_t preservation (u^o). The normal law's output is clipped to the velocity box
too, so |v| <= v_bar and |w| <= w_bar hold in every process (the blend of two points of
the box stays in the box); ``bound_ok`` reports whether the Section IV-A check
(|v_r| + c1 <= v_bar, |w_r| + c2|v_r| + c3 <= w_bar) held, i.e. whether the clip was
guaranteed idle.

Design choice (documented in the brief): :func:`follower_step` takes the output of
Algorithm 2 (x_e, y_e, theta_e, v_r, w_r; see :func:`.follower.follower_reference`) in
its observation rather than the leader trajectory, so that it stays a pure function of
one step's measurements; the runner calls Algorithm 2 first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from vision_transport.control._jit_terms import follower_step_jit, step_constants
from vision_transport.control.constraint_set import (
    ConstraintSet,
    ExpressionConstraint,
    ScalableConstraint,
    build_constraint_set,
    get_evaluator,
    kind_margins,
    velocity_2e,
)
from vision_transport.control.evaluator import ConstraintEvaluator
from vision_transport.control.formation import desired_distances, follower_links
from vision_transport.control.geometry import wrap_angle
from vision_transport.control.guard_merit import guard_merit
from vision_transport.control.tracking import normal_control, step_bound_ok

__all__ = [
    "HEADING_MODES", "PROCESSES", "PROCESS_NORMAL", "PROCESS_PRESERVATION",
    "PROCESS_TRANSITION", "FollowerCommand", "FollowerObservation", "FollowerParams",
    "blend", "descent_guard", "facing_of", "follower_step", "follower_step_python",
    "guard_merit", "heading_error",
    "make_follower_params", "predicted_merit", "preservation_control", "turn_angle",
]

PROCESS_NORMAL = "normal"
PROCESS_TRANSITION = "transition"
PROCESS_PRESERVATION = "preservation"
#: The three processes of a follower, in the paper's order: the one source of truth for
#: their names (the log's ``process`` column; the leader's rows say
#: :data:`.leader.PROCESS_LEADER`).
PROCESSES = (PROCESS_NORMAL, PROCESS_TRANSITION, PROCESS_PRESERVATION)


@dataclass(frozen=True)
class FollowerParams:
    """Constants of follower i's controller (build with :func:`make_follower_params`).

    Attributes:
        v_bar, omega_bar: velocity bounds (the box of :func:`.constraint_set.velocity_2e`),
            m/s, rad/s.
        c1, c2, c3: normal tracking gains (m/s, 1/m, rad/s).
        k_v, k_omega: preservation gains k_v^o (m/s), k_omega^o (1/s).
        beta_t: threshold beta_t in (0, 1).
        constraints: the precomputed :class:`ConstraintSet`.
        margins: whether :func:`follower_step` reports per-kind minimum margins.
        heading_mode: how omega^o turns the heading (:func:`heading_error`).
        method: the name of the constraint evaluator, ``"fast"``, ``"reference"`` or
            ``"jit"`` (:data:`.constraint_set.EVALUATORS`; the same numbers up to
            rounding; ``"jit"`` needs the extra ``fast``).
        guard_dt: control period over which the preservation command is held, s; > 0
            turns on the discrete-time descent guard (:func:`descent_guard`), 0 gives
            Algorithm 3 as printed.
        guard_halvings: how many times the guard halves v^o before it stops the robot.
        heading_hysteresis_rad: how far past pi/2 the "nearest" heading keeps the last
            step's target (:func:`heading_error`), rad; 0: no memory.
        transition_follows_normal: in the transition process (and ``"nearest"``), omega^o
            turns to the one of +-tau along which v^o drives the way v^n does (forward
            along -tau when v^n >= 0), so that the blend does not cancel itself; in the
            preservation process that choice is kept while v^n still drives that way
            (omega^o continuous in beta at beta_t).
        facing_band_mps: with ``transition_follows_normal``, a v^n within this of 0 keeps
            the last step's choice (0: the sign of v^n decides on every step), m/s.
        evaluator: the evaluator named ``method``, resolved on construction.
        step_constants: where the evaluator compiles the whole step (``"jit"`` without
            Python scalable constraints), its constants: the set's and the controller's
            (:func:`._jit_terms.step_constants`), else None.
    """

    v_bar: float
    omega_bar: float
    c1: float
    c2: float
    c3: float
    k_v: float
    k_omega: float
    beta_t: float
    constraints: ConstraintSet
    margins: bool = True
    heading_mode: str = "nearest"
    method: str = "fast"
    guard_dt: float = 0.0
    guard_halvings: int = 4
    heading_hysteresis_rad: float = 0.0
    transition_follows_normal: bool = False
    facing_band_mps: float = 0.0
    evaluator: ConstraintEvaluator = field(init=False, repr=False, compare=False)
    step_constants: np.ndarray | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.heading_mode not in HEADING_MODES:
            # here, not in the step: the compiled step reads any other mode as "paper"
            raise ValueError(f"unknown heading mode {self.heading_mode!r}; valid: "
                             f"{HEADING_MODES}")
        object.__setattr__(self, "evaluator", get_evaluator(self.method))
        consts = None
        if self.evaluator.compiles_step(self.constraints):
            consts = step_constants(self.constraints, self.v_bar, self.omega_bar, self.c1,
                                    self.c2, self.c3, self.k_v, self.k_omega, self.beta_t,
                                    self.guard_dt, self.guard_halvings,
                                    self.heading_hysteresis_rad,
                                    self.heading_mode == "nearest",
                                    self.transition_follows_normal, self.facing_band_mps)
        object.__setattr__(self, "step_constants", consts)


def make_follower_params(*, followers_sq, index: int, v_bar: float, omega_bar: float,
                         c1: float, c2: float, c3: float, k_v: float, k_omega: float,
                         beta_t: float, r_minus: float, r_plus: float, rho_c: float,
                         c_max: float, d_o: float, d_l: float, gamma_scale: float,
                         gamma_robot: float, gamma_obstacle: float, gamma_link: float,
                         expressions: Sequence[ExpressionConstraint] = (),
                         python: Sequence[ScalableConstraint] = (),
                         margins: bool = True, heading_mode: str = "nearest",
                         method: str = "fast", guard_dt: float = 0.0,
                         guard_halvings: int = 4,
                         heading_hysteresis_rad: float = 0.0,
                         transition_follows_normal: bool = False,
                         facing_band_mps: float = 0.0) -> FollowerParams:
    """FollowerParams for follower ``index`` (1-based) from plain floats.

    ``followers_sq`` is (n_f, 2): every follower's (s_m, q_m). The neighbour order of
    :class:`FollowerObservation` is then leader, then the other followers by index
    (:func:`.formation.neighbour_robots`); Q_i comes from the formation polygon
    (:func:`.formation.follower_links`). The runner maps PreservationConfig,
    TrackingConfig, LimitsConfig, FormationConfig and ConstraintConfig (via
    :func:`.constraint_set.expression_constraint`) onto these.

    Raises:
        ValueError: unknown ``heading_mode`` or ``method``.
        ConfigError: ``method="jit"`` without the extra ``fast`` (numba).
    """
    cs = build_constraint_set(
        desired_dist=desired_distances(followers_sq, index),
        link_idx=follower_links(followers_sq, index), r_minus=r_minus, r_plus=r_plus,
        rho_c=rho_c, c_max=c_max, d_o=d_o, d_l=d_l, gamma_scale=gamma_scale,
        gamma_robot=gamma_robot, gamma_obstacle=gamma_obstacle, gamma_link=gamma_link,
        v_bar=v_bar, omega_bar=omega_bar, expressions=expressions, python=python)
    # A missing extra fails here, and the compiling ("jit") is paid here, not in a step.
    get_evaluator(method).warm_up(cs)
    if guard_dt < 0.0 or guard_halvings < 0:
        raise ValueError("guard_dt and guard_halvings must be >= 0")
    return FollowerParams(v_bar, omega_bar, c1, c2, c3, k_v, k_omega, beta_t, cs, margins,
                          heading_mode, method, guard_dt, guard_halvings,
                          heading_hysteresis_rad, transition_follows_normal,
                          facing_band_mps)


@dataclass(frozen=True)
class FollowerObservation:
    """What follower i knows at one step, all in its body frame.

    Attributes:
        x_e, y_e, theta_e: desired pose ^iO_i^d (= tracking errors), m, m, rad.
        v_r, omega_r: reference velocities of eq. (8), m/s, rad/s.
        neighbours_body: (n_nb, 2) ^i p_j, leader first then the other followers by index
            (the leader's row is the measured/estimated ^i m_l position), m.
        obstacles_body: (M, 2) obstacle points with robot points removed, m.
        facing: the ``facing`` of this follower's last command (0 at start).
    """

    x_e: float
    y_e: float
    theta_e: float
    v_r: float
    omega_r: float
    neighbours_body: np.ndarray
    obstacles_body: np.ndarray
    facing: int = 0


@dataclass(frozen=True)
class FollowerCommand:
    """Output of :func:`follower_step`.

    Attributes:
        v, omega: the command, m/s and rad/s, within the velocity box.
        process: one of :data:`PROCESSES`.
        beta: beta_i. psi: Psi_i.
        v_n, omega_n: normal law (clipped to the box). v_o, omega_o: preservation law.
        x_e, y_e, theta_e: tracking errors, m, m, rad.
        rho_o: min obstacle distance (inf if none), m. rho_l: min link distance, m.
        tau: (2,) gradient of Psi_i in the body frame.
        bound_ok: the Section IV-A velocity-bound check held for this reference.
        margins: per-kind minimum margins (empty if disabled).
        facing: which of +-tau omega^o turned to (+1, -1; 0 without a gradient).
    """

    v: float
    omega: float
    process: str
    beta: float
    v_n: float
    omega_n: float
    v_o: float
    omega_o: float
    x_e: float
    y_e: float
    theta_e: float
    rho_o: float
    rho_l: float
    psi: float
    tau: np.ndarray
    bound_ok: bool
    margins: dict
    facing: int = 0


HEADING_MODES = ("nearest", "paper")


def _compiled_command(o: list, out: np.ndarray, obs: FollowerObservation, margins: dict
                      ) -> FollowerCommand:
    """The FollowerCommand of the compiled step's ``out`` (``o``: it as a list), built
    without the frozen dataclass's __init__: that sets the 18 fields one
    object.__setattr__ at a time, 3.1 us, as long as the step's arithmetic; this is
    0.7 us."""
    cmd = object.__new__(FollowerCommand)
    cmd.__dict__.update({
        "v": o[0], "omega": o[1], "process": PROCESSES[int(o[2])], "beta": o[3],
        "v_n": o[4], "omega_n": o[5], "v_o": o[6], "omega_o": o[7], "x_e": obs.x_e,
        "y_e": obs.y_e, "theta_e": obs.theta_e, "rho_o": o[8], "rho_l": o[9],
        "psi": o[10], "tau": out[11:13], "bound_ok": o[13] != 0.0, "margins": margins,
        "facing": int(o[14])})
    return cmd


def heading_error(theta_minus_phi: float, mode: str = "nearest", facing: int = 0,
                  hysteresis_rad: float = 0.0) -> float:
    """The angle omega^o steers to zero, rad.

    ``"paper"``: wrap(theta_i - phi^d) to (-pi, pi], as Algorithm 3 prints it. The heading
    turns to face +tau (the direction in which Psi grows) and v^o backs away from it; when
    tau points behind the robot (typically: the leader has pulled ahead), the follower
    first makes a U-turn, during which cos(theta - phi) passes 0 and it barely moves.

    ``"nearest"``: the same difference reduced to (-pi/2, pi/2], i.e. the heading turns
    to the nearer of +tau and -tau and v^o drives forward or backward along -tau. v^o is
    the paper's expression in both modes, so dPsi/dt = -k_v cos^2(theta - phi)|tau|^2 <= 0
    (the Lyapunov argument of Theorem 1) holds in both; "nearest" never turns by more
    than pi/2. With ideal sensing on open-field, "paper" spends 59 % of the follower steps
    in the preservation process and breaks the formation; "nearest" spends none (see the
    README, "Things we settled").

    The choice between +tau and -tau flips where tau is square to the heading, and v^o
    (proportional to cos(theta - phi)) drives the robot to exactly there: the minimum of
    Psi along its heading line. There a millimetre of motion flips the sign of
    cos(theta - phi), the target flips, omega^o flips, and the heading never turns. So
    ``facing`` (the last step's choice: +1 for +tau, -1 for -tau, 0 for none) is kept
    until the heading is more than pi/2 + ``hysteresis_rad`` from it.
    """
    e = wrap_angle(theta_minus_phi)
    if mode == "paper":
        return e
    if mode != "nearest":
        raise ValueError(f"unknown heading mode {mode!r}; valid: {HEADING_MODES}")
    if facing:
        kept = e if facing > 0 else wrap_angle(e + math.pi)
        if abs(kept) <= 0.5 * math.pi + hysteresis_rad:
            return kept
    if e > 0.5 * math.pi:
        return e - math.pi
    if e <= -0.5 * math.pi:
        return e + math.pi
    return e


def turn_angle(heading_err: float, mode: str = "nearest") -> float:
    """What omega^o = -k_omega x turns by for a heading error (:func:`heading_error`), rad.

    ``"paper"``: the error itself, as Algorithm 3 prints it. ``"nearest"``: the error up
    to pi/2, continued beyond by (pi/2) sin(err), which is continuous on the circle (0 at
    +-pi). Beyond pi/2 the nearest mode only goes for a target it keeps (the hysteresis,
    and the transition's choice that follows the normal law: up to pi), and a kept target
    straight behind is exactly where the wrap to (-pi, pi] decides the way to turn by the
    sign of tau's small lateral component: the camera noise flipped it from step to step
    and omega^o went -0.90, +0.86, -0.84, +0.94 rad/s (paper-experiment layout 10 seed 0,
    F2 at 155.5 s, tau within 20 deg of dead ahead, facing -tau; omega +-0.2 rad/s after
    the blend: a period-2 that never turned the heading). The continuation turns less the
    farther behind the target is, down to 0 straight behind, where turning either way is
    as good (there: |omega^o| <= 0.16 rad/s, 0.04 rad/s blended). A memory of the last
    step's turn instead held omega^o at -1 rad/s for 55 s against the normal law (the
    blend's small weight never completes the turn, so the target stayed behind).
    """
    if mode == "nearest" and abs(heading_err) > 0.5 * math.pi:
        return 0.5 * math.pi * math.sin(heading_err)
    return heading_err


def facing_of(theta_minus_phi: float, heading_err: float) -> int:
    """+1 if the heading error ``heading_err`` is taken to +tau, -1 if to -tau."""
    return 1 if abs(wrap_angle(theta_minus_phi - heading_err)) < 0.5 * math.pi else -1


def preservation_control(tau, k_v: float, k_omega: float, v_bar: float,
                         omega_bar: float, mode: str = "nearest", facing: int = 0,
                         hysteresis_rad: float = 0.0) -> tuple[float, float, int]:
    """(v^o, omega^o, facing) of Algorithm 3, lines 4-7, for theta_i = 0 in the body frame.

    Paper: Section IV-B

    ``mode``, ``facing`` and ``hysteresis_rad`` select how omega^o turns the heading
    (:func:`heading_error`, :func:`turn_angle`); the returned ``facing`` is the target
    this step chose (0 when tau = 0). The saturation sat(x, y) x applies where the margin
    of the velocity box is negative (:func:`.constraint_set.velocity_2e`).
    """
    tx, ty = float(tau[0]), float(tau[1])
    norm = math.hypot(tx, ty)
    if norm == 0.0:
        return 0.0, 0.0, 0
    e = wrap_angle(-math.atan2(ty, tx))  # theta_i - phi^d with theta_i = 0
    v_hat = -k_v * math.cos(e) * norm
    err = heading_error(e, mode, facing, hysteresis_rad)
    w_hat = -k_omega * turn_angle(err, mode)
    # sat(x, y) x = y sgn(x) exactly in reals; copysign keeps it exact in floats too
    # (y / |x| * x can round to one ulp above y). A margin y - |x| >= 0 iff |x| <= y.
    margin_v, margin_w = velocity_2e(v_hat, w_hat, v_bar, omega_bar)
    v_o = v_hat if margin_v >= 0.0 else math.copysign(v_bar, v_hat)
    w_o = w_hat if margin_w >= 0.0 else math.copysign(omega_bar, w_hat)
    return v_o, w_o, facing_of(e, err)


def predicted_merit(cs: ConstraintSet, neighbours: np.ndarray, obstacles: np.ndarray,
                    v: float, omega: float, dt: float, method: str = "fast") -> float:
    """:func:`guard_merit` after driving (v, omega) for dt with everything else where it is
    now.

    The robot's displacement over dt is the exact unicycle step of eq. (1) from the body
    frame's origin; the neighbours (n_nb, 2) and obstacle points (M, 2), in the body frame
    now, are re-expressed in the body frame then. Neighbours are held still: over one
    control period their motion is the tracking error the next step sees.
    """
    return get_evaluator(method).predicted_merit(cs, neighbours, obstacles, v, omega, dt)


def descent_guard(merit: float, v: float, omega: float, neighbours: np.ndarray,
                  obstacles: np.ndarray, params: FollowerParams) -> float:
    """The preservation speed, cut until a control period of it lowers the merit (the sum
    of every term's Q, extended beyond the bounds: :func:`guard_merit`).

    Algorithm 3's descent argument (Theorem 1: dPsi/dt = -k_v cos^2(theta - phi)|tau|^2
    <= 0) is a continuous-time one. Held for a control period dt, the saturated v^o =
    +-v_bar moves v_bar dt (9 cm in paper-sim) whatever the gradient says, which steps
    across a crease of Psi where two constraints meet (a follower between a neighbour
    and its formation-scale bound): tau reverses, v^o reverses, and the follower shakes
    in place at full speed on alternate steps with Psi never falling. The guard predicts
    the merit after the period (:func:`predicted_merit`) and halves v until it falls, at
    most ``guard_halvings`` times, then stops (v = 0, omega unchanged: turning in place
    does not move p_i, so the merit cannot rise). The heading law is untouched.

    Returns:
        v, m/s, with |v| <= the given |v| and the same sign (or 0).
    """
    p = params
    return p.evaluator.guard_speed(p.constraints, merit, v, omega, neighbours, obstacles,
                                   p.guard_dt, p.guard_halvings)


def blend(beta: float, beta_t: float, v_n: float, w_n: float, v_o: float,
          w_o: float) -> tuple[float, float, str]:
    """The three processes of Algorithm 3, lines 8-16: (v, omega, process name).

    Paper: Section IV-C

    beta = 0 normal tracking, 0 < beta <= beta_t the transition blend, beta > beta_t
    constraint preservation.
    """
    if beta <= 0.0:
        return v_n, w_n, PROCESS_NORMAL
    if beta <= beta_t:
        a = beta / beta_t
        return (1.0 - a) * v_n + a * v_o, (1.0 - a) * w_n + a * w_o, PROCESS_TRANSITION
    return v_o, w_o, PROCESS_PRESERVATION


def follower_step(obs: FollowerObservation, params: FollowerParams) -> FollowerCommand:
    """One step of Algorithm 3 for follower i (tracking law + constraint preservation).

    Paper: Algorithm 3

    :func:`follower_step_python`, or where ``params.step_constants`` is set (``"jit"``
    without Python scalable constraints) the same step in one compiled call
    (:func:`._jit_kernels.follower_step`: the same operations in the same order, the
    commands equal to the Python step's within 1e-12 in the tests).
    """
    p = params
    if p.step_constants is None:
        return follower_step_python(obs, p)
    out = follower_step_jit(p.constraints, p.step_constants, obs.x_e, obs.y_e,
                            obs.theta_e, obs.v_r, obs.omega_r, obs.facing,
                            obs.neighbours_body, obs.obstacles_body)
    o = out.tolist()
    margins = ({name: o[15 + i] for name, i in p.constraints.kind_report} if p.margins
               else {})
    return _compiled_command(o, out, obs, margins)


def follower_step_python(obs: FollowerObservation, params: FollowerParams
                         ) -> FollowerCommand:
    """:func:`follower_step` in Python around the evaluator's calls: the reference of
    the compiled step, and the step of ``"fast"`` and ``"reference"``.

    Paper: Algorithm 3

    With ``params.guard_dt > 0`` the preservation law's v^o passes the discrete-time
    :func:`descent_guard` before it enters the command (transition and preservation).
    The constraint terms and the guard's predictions come from ``params.evaluator``
    (:class:`.evaluator.ConstraintEvaluator`); everything else here is the same code for
    every evaluator.
    """
    p = params
    v_n, w_n = normal_control(obs.x_e, obs.y_e, obs.theta_e, obs.v_r, obs.omega_r,
                              p.c1, p.c2, p.c3)
    bound_ok = step_bound_ok(obs.v_r, obs.omega_r, p.c1, p.c2, p.c3, p.v_bar, p.omega_bar)
    v_n = min(max(v_n, -p.v_bar), p.v_bar)
    w_n = min(max(w_n, -p.omega_bar), p.omega_bar)

    # The terms, Psi and tau; the guard's merit and the kinds' minima where the evaluator
    # has them from the same call ("jit"), else None.
    ev = p.evaluator
    margin, psi, tau, beta, rho_o, rho_l, merit, margins = ev.step_terms(
        p.constraints, obs.neighbours_body, obs.obstacles_body)
    facing, hysteresis = obs.facing, p.heading_hysteresis_rad
    follows = p.transition_follows_normal and p.heading_mode == "nearest" and beta > 0.0
    way = -1 if v_n >= 0.0 else 1  # the one of +-tau along which v^o drives as v^n does
    if follows and beta <= p.beta_t:
        # In the blend, v^o backing along -tau while v^n drives forward cancel each other
        # and the follower stalls as the leader pulls away: face the way v^n drives. A v^n
        # near 0 has no way: its sign flipped from step to step (v^n = +-0.005 m/s, the
        # leader slowing) and with it omega^o between -omega_bar and +1.1 rad/s, a
        # period-2 (paper-sim, layout 13 seed 1, ideal sensing), so it keeps the last one.
        if abs(v_n) > p.facing_band_mps or not obs.facing:
            facing = way
        hysteresis = math.pi
    elif follows and abs(v_n) > p.facing_band_mps and obs.facing == way:
        # Preservation keeps the transition's choice while v^n still drives that way, so
        # that omega^o is continuous in beta at beta_t. Without it a beta that the camera
        # noise threw across beta_t on alternate steps (0.27, 1.0, 0.43, 0.59; the
        # neighbour's distance believed 0.656-0.684 m, true 0.685-0.700 m, 1-3 cm from the
        # (2a) bound with gamma 0.1 m) alternated the target: -tau in the transition (v^n
        # > 0), the nearer +tau in preservation (-tau 93-98 deg from the heading, past
        # pi/2 + 0.05), omega -0.25, +0.46, -0.44, +0.43 rad/s (paper-experiment layout 8
        # seed 1, F1 at 125.7 s). Preservation never picks the far one of +-tau itself.
        hysteresis = math.pi
    v_o, w_o, facing = preservation_control(tau, p.k_v, p.k_omega, p.v_bar, p.omega_bar,
                                            p.heading_mode, facing, hysteresis)
    if p.guard_dt > 0.0 and beta > 0.0:  # wherever v^o enters the command
        if merit is None:
            merit = ev.merit(p.constraints, margin)
        v_o = descent_guard(merit, v_o, w_o, obs.neighbours_body, obs.obstacles_body, p)
    v, w, process = blend(beta, p.beta_t, v_n, w_n, v_o, w_o)
    # The blend of two points of the box is in the box; the clip only absorbs rounding.
    v = min(max(v, -p.v_bar), p.v_bar)
    w = min(max(w, -p.omega_bar), p.omega_bar)
    if not p.margins:
        margins = {}
    elif margins is None:
        margins = kind_margins(p.constraints, margin)
    return FollowerCommand(v, w, process, beta, v_n, w_n, v_o, w_o, obs.x_e, obs.y_e,
                           obs.theta_e, rho_o, rho_l, psi, tau, bound_ok, margins, facing)
