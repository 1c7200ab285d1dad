"""Scenario tables of the robots and their controllers: ``[leader]`` (Algorithm 1),
``[[followers]]``, ``[formation]``, ``[limits]``, ``[tracking]``, ``[preservation]``
(Algorithm 3), ``[[constraints]]`` (2g), ``[estimator]`` and ``[controller]``."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vision_transport.config.fields import spec as _f
from vision_transport.control.baselines import CONTROLLER_KINDS
from vision_transport.control.constraint_set import TERM_METHODS
from vision_transport.control.leader import LEADER_METHODS, SWITCHING_MODES
from vision_transport.control.preservation import HEADING_MODES


@dataclass(frozen=True)
class LeaderConfig:
    """``[leader]``: Algorithm 1 parameters (Section III-A, eq. 5-6)."""

    v_tilde_mps: float = _f(0.5, "m/s", "leader speed bound v~_l", lo=0.0, hi=100.0,
                            lo_open=True)
    omega_tilde_radps: float = _f(0.4, "rad/s", "leader turn rate omega~_l", lo=0.0,
                                  hi=100.0, lo_open=True)
    d_o_m: float = _f(1.3, "m", "leader's own obstacle distance d_o (see DESIGN: must exceed "
                      "v~/omega~)", lo=0.0, hi=1e3, lo_open=True)
    d_t_m: float = _f(4.0, "m", "avoidance threshold d_t", lo=0.0, hi=1e3,
                      lo_open=True)
    predict_s: float = _f(0.5, "s", "forward prediction time Delta T of eq. (6)", lo=0.0,
                          hi=1e3, lo_open=True)
    goal_deadband_rad: float = _f(0.02, "rad", "|alpha_g| below which omega_l = 0 "
                                  "(sgn chatter guard)", lo=0.0, hi=math.pi)
    buffer_length: int = _f(400, "samples", "length k of the broadcast trajectory T_l(t); "
                            "when full the oldest sample goes, unless the rest would cover "
                            "less than twice the farthest follower's s of path (then an "
                            "interior one)", lo=3, hi=100_000)
    body_radius_m: float = _f(0.2, "m", "leader body radius", lo=0.05, hi=1.0)
    switching: str = _f("layer", "", "'layer': Algorithm 1's switches with boundary layers "
                        "(continuous omega_l, see README); 'sgn': as printed",
                        choices=SWITCHING_MODES)
    flag_layer: float = _f(0.25, "", "layer width of the flag: avoidance fades out as "
                           "(rho^ - rho)/(Delta T v) goes from 0 to this", lo=0.0, hi=1.0,
                           lo_open=True)
    flag_softmin_m: float = _f(0.01, "m", "the flag's layer takes rho^ - rho_lo as the "
                               "difference of two soft minima (temperature this) of the "
                               "scan's ranges instead of two minima, which lidar noise "
                               "makes jitter at low speed; 0: the minima", lo=0.0, hi=1.0)
    distance_layer_m: float = _f(0.5, "m", "avoidance fades in from rho_lo = d_t to d_t - this",
                                 lo=0.0, hi=1e3, lo_open=True)
    goal_layer_rad: float = _f(0.15, "rad", "omega_l = omega~ sat(alpha_g / this) toward the "
                               "goal", lo=0.0, hi=10.0, lo_open=True)
    goal_turn_radius_m: float = _f(2.0, "m", "turns toward the goal keep at least this "
                                   "radius (omega_l <= v_l / radius; the avoidance turns "
                                   "do not), so that the formation can follow; 0: off",
                                   lo=0.0, hi=100.0)
    turn_hysteresis_rad: float = _f(0.0, "rad", "with 'layer': keep the avoidance turn "
                                    "direction while the nearest point is within this of "
                                    "dead ahead (0: off)", lo=0.0, hi=math.pi / 2)
    side_layer_m: float = _f(0.2, "m", "with 'layer': between two obstacles (an opening "
                             "of 2 d_o between them) the avoidance turn is omega~ "
                             "sat((rho_L - rho_R) / this) instead of a switch on the "
                             "nearer side (0: the printed side rule)", lo=0.0, hi=10.0)
    gap_seek: bool = _f(True, "", "with 'layer': within d_t of an obstacle, where two "
                        "edges in front (within hypot(d_t, width)) face the leader across an "
                        "opening wider than the formation (its passage plus margins, as the "
                        "layout generator counts it) toward the goal, the avoidance turn "
                        "steers through it (at a point d_t beyond its middle) instead of away "
                        "from the nearest point")
    goal_margin_sigmas: float = _f(2.0, "", "with a drive plant: the leader stops this many "
                                   "of its own position 1-sigmas inside goal.tolerance_m "
                                   "(at most half of it), so that it arrives on truth, not "
                                   "only in its belief (0: at the tolerance)", lo=0.0,
                                   hi=100.0)
    speed_cone_rad: float = _f(math.pi, "rad", "eq. (5) slows the leader by the nearest "
                               "obstacle point within this of dead ahead once the nearest "
                               "of all is beyond d_o (pi: every point, the paper's law)",
                               lo=0.0, hi=math.pi, lo_open=True)
    wait_start: float = _f(0.5, "", "formation wait: the leader slows once a robot pair "
                           "uses this share of (2a)'s upper band (ratio - 1)/(r+ - 1), from "
                           "the followers' shared positions", lo=0.0, hi=1.0)
    wait_stop: float = _f(0.85, "", "formation wait: ... and stands at this share (> "
                          "wait_start; 0: the leader never waits)", lo=0.0, hi=1.0)
    wait_sigma: float = _f(0.0, "", "formation wait: a follower's shared position counts "
                           "as this many of its shared 1-sigma uncertainties further out",
                           lo=0.0, hi=10.0)
    wait_patience_s: float = _f(0.0, "s", "formation wait: a wait that has stood the "
                                "leader this long without the band share falling by 0.01 "
                                "is released (a deadlock: the followers' references stand "
                                "too; 0, the default: never released; released, the "
                                "first dev pilots broke (2a))", lo=0.0, hi=1e4)
    wait_release: float = _f(0.25, "", "formation wait: the released leader moves at no "
                             "less than this share of its speed, until the band share "
                             "falls below wait_start", lo=0.0, hi=1.0)
    wait_bend_floor: float = _f(0.0, "", "formation wait: where only the bent path "
                                "stretches the pairs (each follower on its slot, no pair "
                                "beyond what its slots use), the leader slows to no less "
                                "than this share of its speed, never stands (standing "
                                "keeps the path bent; 0, the default: it stands; 0.25 "
                                "freed a wedge's stall but broke (2a) instead)", lo=0.0,
                                hi=1.0)
    slow_with_followers: bool = _f(True, "", "while a follower's shared 1-sigma is beyond "
                                   "estimator.trust_sigma_m and estimator.untrusted is "
                                   "'slow', the leader slows by estimator.untrusted_scale "
                                   "too (the formation slows together)")
    method: str = _f("numpy", "", "how Algorithm 1's step is computed: 'numpy' (every "
                     "figure of the README) or 'jit' (one call compiled with numba, the "
                     "extra 'fast'; the same commands to rounding, not bit for bit)",
                     choices=LEADER_METHODS)


@dataclass(frozen=True)
class FollowerConfig:
    """``[[followers]]``: one follower and its desired curvilinear displacement.

    ``^l c_i^d = (s_m, q_m)``: the follower sits s_m behind the leader along its path and
    q_m to its left (negative: right).
    """

    s_m: float = _f(1.0, "m", "arc length behind the leader along its path", lo=0.0, hi=1e3,
                    lo_open=True)
    q_m: float = _f(0.0, "m", "lateral offset, left positive", lo=-1e3, hi=1e3)
    dx0_m: float = _f(0.0, "m", "initial position error along the leader's heading", lo=-1e3,
                      hi=1e3)
    dy0_m: float = _f(0.0, "m", "initial position error, left of the leader's heading",
                      lo=-1e3, hi=1e3)
    dtheta0_rad: float = _f(0.0, "rad", "initial heading error", lo=-math.pi, hi=math.pi)
    body_radius_m: float = _f(0.2, "m", "follower body radius", lo=0.05, hi=1.0)


@dataclass(frozen=True)
class FormationConfig:
    """``[formation]``: cable and payload geometry (Section II-B) and distance bounds."""

    cable_length_m: float = _f(0.9, "m", "cable length l", lo=0.0, hi=1e3, lo_open=True)
    attach_height_m: float = _f(1.5, "m", "cable attachment height d on each robot", lo=0.0,
                                hi=1e3, lo_open=True)
    payload_height_m: float = _f(0.1, "m", "payload height h_0", lo=0.0, hi=1e3)
    h_min_m: float = _f(0.1, "m", "minimum safe payload clearance h_min", lo=0.0, hi=1e3)
    suspension_radius_m: float = _f(0.3, "m", "suspension circle radius R_s", lo=0.0, hi=1e3,
                                 lo_open=True)
    formation_radius_m: float = _f(1.0, "m", "formation circle radius R_f", lo=0.0, hi=1e3,
                                lo_open=True)
    rho_c_m: float = _f(0.4, "m", "inter-robot safety distance rho_c (2c)", lo=0.0,
                     hi=1e3, lo_open=True)
    c_max_m: float = _f(10.0, "m", "camera range c_max (2f)", lo=0.0, hi=1e3,
                     lo_open=True)


@dataclass(frozen=True)
class LimitsConfig:
    """``[limits]``: velocity bounds of (2e)."""

    v_bar_mps: float = _f(1.8, "m/s", "linear velocity bound v_bar", lo=0.0, hi=100.0,
                          lo_open=True)
    omega_bar_radps: float = _f(1.8, "rad/s", "angular velocity bound omega_bar", lo=0.0,
                                hi=100.0, lo_open=True)


@dataclass(frozen=True)
class TrackingConfig:
    """``[tracking]``: gains of the normal tracking law (Section IV-A)."""

    c1: float = _f(0.4, "m/s", "gain c1", lo=0.0, hi=1e3, lo_open=True)
    c2: float = _f(0.7, "1/m", "gain c2", lo=0.0, hi=1e3, lo_open=True)
    c3: float = _f(0.4, "rad/s", "gain c3", lo=0.0, hi=1e3, lo_open=True)


@dataclass(frozen=True)
class PreservationConfig:
    """``[preservation]``: Algorithm 3 and the widths gamma of the Q functions."""

    k_v: float = _f(0.2, "m/s", "gain k_v^o", lo=0.0, hi=1e3, lo_open=True)
    k_omega: float = _f(0.2, "1/s", "gain k_omega^o", lo=0.0, hi=1e3, lo_open=True)
    beta_t: float = _f(0.5, "", "preservation threshold beta_t", lo=0.0, hi=1.0, lo_open=True)
    d_o_m: float = _f(0.5, "m", "follower obstacle distance d_o (2b)", lo=0.0,
                      hi=1e3, lo_open=True)
    d_l_m: float = _f(0.4, "m", "link (cable polygon edge) obstacle distance d_l (2d)", lo=0.0,
                      hi=1e3, lo_open=True)
    gamma_robot_m: float = _f(0.5, "m", "width delta_r of the inter-robot distance Q "
                              "(rho_c..c_max, 2c+2f)", lo=1e-6, hi=1e3)
    gamma_scale_m: float = _f(0.2, "m", "width of the formation-scale Q (2a); the paper lists "
                              "none", lo=1e-6, hi=1e3)
    heading_mode: str = _f("nearest", "", "omega_o turns to the nearer of +-tau ('nearest') or "
                           "to +tau as printed ('paper')", choices=HEADING_MODES)
    gamma_obstacle_m: float = _f(0.8, "m", "width delta_o of the obstacle distance Q", lo=1e-6,
                                 hi=1e3)
    gamma_link_m: float = _f(0.8, "m", "width delta_l of the link distance Q", lo=1e-6,
                             hi=1e3)
    heading_hysteresis_rad: float = _f(0.05, "rad", "'nearest' keeps its target of +-tau "
                                       "until the heading is pi/2 + this from it", lo=0.0,
                                       hi=math.pi / 2)
    transition_follows_normal: bool = _f(True, "", "in the transition process omega_o turns "
                                         "to the one of +-tau along which v_o drives the "
                                         "way v_n does, and preservation keeps that choice "
                                         "while v_n still drives that way (false: the "
                                         "nearer one)")
    transition_facing_band_mps: float = _f(0.05, "m/s", "with transition_follows_normal: "
                                           "while |v_n| is within this, the last step's "
                                           "choice of +-tau is kept (0: the sign of v_n "
                                           "on every step)", lo=0.0, hi=10.0)
    descent_guard: bool = _f(True, "", "cut v_o until one control period of it lowers Psi "
                             "(discrete-time guard, see README); false: as printed")
    method: str = _f("fast", "", "how the constraint terms are evaluated: 'fast' (numpy, "
                     "every figure of the README), 'reference' (the per-constraint "
                     "functions, the tested oracle) or 'jit' (compiled with numba, the "
                     "extra 'fast'; the same numbers to rounding, not bit for bit)",
                     choices=TERM_METHODS)


@dataclass(frozen=True)
class ConstraintConfig:
    """``[[constraints]]``: a scalable constraint (2g) lower <= expr <= upper."""

    name: str = _f("scalable", "", "label in logs and summary")
    expr: str = _f("0", "", "expression in the safe grammar of control.expressions")
    lower: float = _f(-math.inf, "", "lower bound delta^- (-inf: none)", lo=-1e9, hi=1e9,
                      allow_inf=True)
    upper: float = _f(math.inf, "", "upper bound delta^+ (inf: none)", lo=-1e9, hi=1e9,
                      allow_inf=True)
    gamma: float = _f(0.5, "", "width gamma of its Q function", lo=1e-6, hi=1e9)


#: ``estimator.untrusted`` values: what a follower does while its belief of the leader is
#: too uncertain to act on.
UNTRUSTED_ACTIONS = ("hold", "slow", "continue")


@dataclass(frozen=True)
class EstimatorConfig:
    """``[estimator]``: the follower's belief of the leader between detections
    (perception/estimator.py: a covariance propagated with odometry and the leader's
    broadcast) and when to stop acting on it."""

    trust_sigma_m: float = _f(0.25, "m", "1-sigma position uncertainty beyond which the "
                              "belief is not trusted", lo=0.0, hi=1e3, lo_open=True)
    untrusted: str = _f("slow", "", "while untrusted: 'hold' still, 'slow' (speeds scaled "
                        "by untrusted_scale), or 'continue' on the prediction as if trusted",
                        choices=UNTRUSTED_ACTIONS)
    untrusted_scale: float = _f(0.5, "", "speed scale of 'slow'", lo=0.0, hi=1.0)
    walk_xy: float = _f(0.05, "m/sqrt(s)", "position random walk of the prediction", lo=0.0,
                        hi=100.0)
    stale_speed_sigma_mps: float = _f(0.25, "m/s", "once nothing has come from the leader "
                                      "for comms.keepalive_s + comms.latency_s + 2 dt, the "
                                      "belief's position 1-sigma grows by this times the "
                                      "time since (the leader's velocities may have changed "
                                      "unheard; 0: never)", lo=0.0, hi=10.0)
    walk_theta: float = _f(0.03, "rad/sqrt(s)", "heading random walk of the prediction",
                           lo=0.0, hi=100.0)
    drive_meas_rel: float = _f(0.0015, "", "with a drive plant (plant.model != 'ideal'): "
                               "PnP position 1-sigma per metre of range (the ideal plant "
                               "keeps 0.02). Measured: the belief's error just after a "
                               "detection on the dev runs (docs/guide/plant.md)", lo=0.0,
                               hi=1.0, lo_open=True)
    drive_meas_theta_rad: float = _f(0.012, "rad", "with a drive plant: PnP heading 1-sigma "
                                     "(the ideal plant keeps 0.08). Measured: the runs' "
                                     "heading_error_rms_rad, 0.006-0.028 rad", lo=0.0,
                                     hi=3.2, lo_open=True)
    drive_walk_xy: float = _f(0.003, "m/sqrt(s)", "with a drive plant: the position random "
                              "walk of the prediction, for what the odometry error model "
                              "does not say (the broadcast's latency, the wheels' lag "
                              "behind the leader's broadcast command); replaces walk_xy",
                              lo=0.0, hi=100.0)
    drive_walk_theta: float = _f(0.003, "rad/sqrt(s)", "with a drive plant: the heading "
                                 "random walk of the prediction; replaces walk_theta",
                                 lo=0.0, hi=100.0)


@dataclass(frozen=True)
class ControllerConfig:
    """``[controller]``: which follower controller runs in the loop, on the same sensed
    data, with everything else unchanged (``control.baselines``; the README's Table I)."""

    kind: str = _f("paper", "", "'paper': Algorithm 3; 'cbf-qp': a CBF-QP per follower; "
                   "'hqp': a hierarchical QP per follower (the QP ones need the extra "
                   "'baselines')", choices=CONTROLLER_KINDS)
