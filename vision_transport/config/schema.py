"""Scenario configuration: the frozen dataclasses of every parameter group.

Each field carries its unit, a one-line doc and, where it matters, a valid range in its
``metadata`` (:func:`_f`); :mod:`vision_transport.config.loader` checks types and ranges
against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from vision_transport.control.baselines import CONTROLLER_KINDS
from vision_transport.control.camera_pan import CAMERA_LAWS
from vision_transport.control.constraint_set import TERM_METHODS
from vision_transport.control.leader import SWITCHING_MODES
from vision_transport.control.preservation import HEADING_MODES


def _f(default: Any, unit: str, doc: str, lo: float | None = None, hi: float | None = None,
       lo_open: bool = False, choices: tuple[str, ...] | None = None,
       allow_inf: bool = False, length: int | None = None) -> Any:
    """A dataclass field with unit, doc and range metadata.

    Every number has a finite range [lo, hi] (``lo_open``: (lo, hi]); ``inf``/``-inf`` are
    refused unless ``allow_inf``, which accepts them besides the finite range (for keys
    whose doc gives infinity a meaning, e.g. "none").
    """
    meta = {"unit": unit, "doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices,
            "allow_inf": allow_inf, "length": length}
    if isinstance(default, list | dict):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class ScenarioMeta:
    """``[scenario]``: what the run is and how long it lasts."""

    name: str = _f("unnamed", "", "scenario name")
    description: str = _f("", "", "one line shown by `vision-transport scenarios`")
    duration_s: float = _f(120.0, "s", "simulated time limit", lo=0.0, hi=1e5,
                            lo_open=True)
    dt_s: float = _f(0.05, "s", "control period", lo=1e-3, hi=1.0)
    seed: int = _f(0, "", "seed of the run's numpy Generator", lo=0, hi=2**63 - 1)
    settle_s: float = _f(8.0, "s", "simulated time after the leader reaches the goal, so the "
                         "followers settle", lo=0.0, hi=1e5)
    presets: tuple[str, ...] = _f((), "", "built-in presets laid under this file's own keys, "
                                  "in order (a later one wins over an earlier; the file's "
                                  "keys, then --preset and --set, over all)")


@dataclass(frozen=True)
class GoalConfig:
    """``[goal]``: p_g in the world frame G."""

    x_m: float = _f(25.0, "m", "goal x", lo=-1e4, hi=1e4)
    y_m: float = _f(25.0, "m", "goal y", lo=-1e4, hi=1e4)
    tolerance_m: float = _f(0.3, "m", "the leader has arrived within this distance", lo=0.0,
                            hi=100.0, lo_open=True)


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
    wait_start: float = _f(0.5, "", "formation wait: the leader slows once a robot pair "
                           "uses this share of (2a)'s upper band (ratio - 1)/(r+ - 1), from "
                           "the followers' shared positions", lo=0.0, hi=1.0)
    wait_stop: float = _f(0.85, "", "formation wait: ... and stands at this share (> "
                          "wait_start; 0: the leader never waits)", lo=0.0, hi=1.0)
    wait_sigma: float = _f(0.0, "", "formation wait: a follower's shared position counts "
                           "as this many of its shared 1-sigma uncertainties further out",
                           lo=0.0, hi=10.0)
    slow_with_followers: bool = _f(True, "", "while a follower's shared 1-sigma is beyond "
                                   "estimator.trust_sigma_m and estimator.untrusted is "
                                   "'slow', the leader slows by estimator.untrusted_scale "
                                   "too (the formation slows together)")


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


#: ``camera.render_mode`` values: every frame whole, or a window around the predicted tag.
RENDER_MODES = ("full", "window")


@dataclass(frozen=True)
class CameraConfig:
    """``[camera]``: the follower's pan camera and the camera-tracking law (Algorithm 2)."""

    width_px: int = _f(640, "px", "image width", lo=16, hi=4096)
    height_px: int = _f(480, "px", "image height", lo=16, hi=4096)
    hfov_deg: float = _f(70.0, "deg", "horizontal field of view", lo=1.0, hi=170.0)
    rate_hz: float = _f(10.0, "Hz", "frame rate", lo=0.0, hi=1e3, lo_open=True)
    near_m: float = _f(0.05, "m", "render near plane", lo=1e-4, hi=1e3)
    far_m: float = _f(30.0, "m", "render far plane", lo=1e-4, hi=1e4)
    delta_c_rad: float = _f(0.5, "rad", "dead zone delta_c of the tracking law", lo=0.0,
                            hi=math.pi)
    k_c: float = _f(0.2, "1/s", "tracking gain k_c", lo=0.0, hi=1e3)
    pan_rate_max_radps: float = _f(3.0, "rad/s", "pan motor rate limit", lo=0.0, hi=1e3,
                                   lo_open=True)
    pan_max_rad: float = _f(2.97, "rad", "pan angle limit |psi| (170 deg)", lo=0.0, hi=math.pi)
    mount_x_m: float = _f(0.05, "m", "pan axis ahead of the body centre", lo=-1.0, hi=1.0)
    mount_z_m: float = _f(0.60, "m", "optical centre height above the ground; above the tag, "
                          "since a level camera at the tag's height cannot tell a tag yawed "
                          "by +a from one yawed by -a at range", lo=0.01, hi=3.0)
    pixel_noise_std: float = _f(2.0, "intensity", "Gaussian image noise std (0-255 scale)",
                                lo=0.0, hi=255.0)
    render_mode: str = _f("window", "", "'window': only around the predicted tag panels, "
                          "full frame on a miss; 'full': every frame", choices=RENDER_MODES)
    window_lost_frames: int = _f(3, "frames", "full frames after this many lost in a row", lo=0,
                                  hi=100_000)
    window_margin_scale: float = _f(1.2, "", "window grows by (scale - 1) x its larger side",
                                    lo=1.0, hi=4.0)
    window_margin_px: float = _f(8.0, "px", "and by this much on every side", lo=0.0,
                                    hi=4096.0)
    cull_full_frames: bool = _f(True, "", "window mode: a full frame renders only the part "
                                "where the true geometry can put a tag panel (nothing when "
                                "none is in view); its detections are the full frame's")
    search_after_s: float = _f(1.0, "s", "with the tag lost this long the camera searches: "
                               "zig-zags around the predicted bearing with growing "
                               "amplitude (inf: never, the paper's law only)", lo=0.0,
                               hi=1e5, allow_inf=True)
    search_rate_radps: float = _f(1.0, "rad/s", "pan rate of the search sweep", lo=0.0,
                                  hi=1e3, lo_open=True)
    light_ambient_spread: float = _f(0.0, "", "lighting varies by seed: the ambient term "
                                     "uniform in 0.6 +- this (0: fixed)", lo=0.0, hi=0.6)
    light_diffuse_spread: float = _f(0.0, "", "... the diffuse term uniform in 0.45 +- this",
                                     lo=0.0, hi=0.45)
    light_direction_spread_rad: float = _f(0.0, "rad", "... the light's direction turned "
                                           "uniformly by +- this in azimuth and elevation",
                                           lo=0.0, hi=0.6)
    latency_s: float = _f(0.0, "s", "capture-to-control latency: a frame's measurement "
                          "reaches the estimator this much after its exposure (carried "
                          "forward with odometry and the leader's broadcast)", lo=0.0,
                          hi=2.0)
    law: str = _f("paper", "", "camera-tracking law: 'paper' (Section III-B) or "
                  "'feedforward' (plus the bearing rate predicted from the belief, the "
                  "leader's broadcast velocities and the follower's own)",
                  choices=CAMERA_LAWS)
    distortion: tuple[float, ...] = _f((0.0, 0.0, 0.0, 0.0, 0.0), "",
                                       "lens distortion k1, k2, p1, p2, k3 (OpenCV's model), "
                                       "applied to the rendered image (a wider view "
                                       "remapped); all 0: an ideal pinhole",
                                       lo=-2.0, hi=2.0, length=5)
    calibration: str = _f("", "", "camera YAML (as `calibrate` writes it) whose K and "
                          "distortion the followers' PnP uses, relative to the working "
                          "directory; '': the true ones")
    exposure_ms: float = _f(0.0, "ms", "motion blur: each image averages "
                            "camera.blur_samples renders across this exposure, the camera "
                            "and every robot moving at their velocities (0: none)",
                            lo=0.0, hi=100.0)
    blur_samples: int = _f(5, "", "renders averaged over an exposure", lo=2, hi=32)


@dataclass(frozen=True)
class TagConfig:
    """``[tag]``: the AprilTag on the leader's back."""

    family: str = _f("tag36h11", "", "tag family", choices=("tag36h11",))
    id: int = _f(0, "", "tag id on the leader's back", lo=0, hi=586)
    size_m: float = _f(0.2, "m", "edge of the tag's black square (<= 0.2: it fits on the "
                       "leader's back)", lo=0.01, hi=0.2)
    center_z_m: float = _f(0.32, "m", "height of the tag centre above the ground", lo=0.01,
                           hi=3.0)
    side_panels: bool = _f(False, "", "also carry tags on the leader's left and right sides")
    left_id: int = _f(1, "", "tag id of the left panel (with side_panels)", lo=0, hi=586)
    right_id: int = _f(2, "", "tag id of the right panel (with side_panels)", lo=0, hi=586)


@dataclass(frozen=True)
class LidarConfig:
    """``[lidar]``: the planar lidar of every robot (rayTestBatch)."""

    beams: int = _f(360, "", "beams over 360 deg", lo=4, hi=4096)
    range_m: float = _f(6.0, "m", "sensing range d_r", lo=0.1, hi=1e3, lo_open=True)
    height_m: float = _f(0.25, "m", "scan plane height (below the payload)", lo=0.01, hi=3.0)
    noise_std_m: float = _f(0.005, "m", "Gaussian range noise std", lo=0.0, hi=10.0)
    isolated_gap_m: float = _f(0.15, "m", "the robots drop a return with no other return "
                               "within this (+ 2 r dtheta per beam apart) among the 2 beams "
                               "on either side (spurious returns; 0: keep every return)",
                               lo=0.0, hi=10.0)
    belief_margin_sigmas: float = _f(2.0, "", "a follower widens the robot filter around "
                                     "each teammate by this many 1-sigma of its own belief "
                                     "of the leader (position, plus heading times the "
                                     "teammate's distance from the leader), at most "
                                     "0.4 m (0: the body radius and share age only)",
                                     lo=0.0, hi=10.0)


@dataclass(frozen=True)
class ObstacleConfig:
    """``[[obstacles]]``: a convex static obstacle.

    ``shape = "cylinder"`` uses radius_m; ``shape = "box"`` uses size_x_m, size_y_m, yaw_rad.
    """

    shape: str = _f("cylinder", "", "cylinder or box", choices=("cylinder", "box"))
    x_m: float = _f(0.0, "m", "centre x in G", lo=-1e4, hi=1e4)
    y_m: float = _f(0.0, "m", "centre y in G", lo=-1e4, hi=1e4)
    radius_m: float = _f(0.5, "m", "cylinder radius", lo=0.0, hi=1e3, lo_open=True)
    size_x_m: float = _f(1.0, "m", "box extent along its x", lo=0.0, hi=1e3, lo_open=True)
    size_y_m: float = _f(1.0, "m", "box extent along its y", lo=0.0, hi=1e3, lo_open=True)
    yaw_rad: float = _f(0.0, "rad", "box yaw", lo=-2 * math.pi, hi=2 * math.pi)
    height_m: float = _f(1.2, "m", "height", lo=0.0, hi=1e3, lo_open=True)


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


@dataclass(frozen=True)
class CommsConfig:
    """``[comms]``: leader broadcast and follower pose sharing."""

    latency_s: float = _f(0.0, "s", "message latency", lo=0.0, hi=100.0)
    drop_rate: float = _f(0.0, "", "probability a message is lost", lo=0.0, hi=1.0)
    keepalive_s: float = _f(1.0, "s", "the leader re-sends T_l at least this often when "
                            "its velocities do not change", lo=0.0, hi=100.0, lo_open=True)
    repeat_s: float = _f(1.0, "s", "the leader sends T_l every step for this long after "
                         "its velocities last changed, so that the last sample before a "
                         "stop gets through a burst of losses (0: only on a change and "
                         "the keep-alive)", lo=0.0, hi=100.0)
    acknowledge: bool = _f(True, "", "each follower's share says the newest T_l sample it "
                           "holds, and the leader re-sends T_l every step until every "
                           "follower holds its newest")


@dataclass(frozen=True)
class VariationConfig:
    """``[variation]``: random initial conditions drawn from the run's seed (off unless
    ``enabled``; sweeps and tunes turn it on with these ranges). Each follower's position
    error is uniform in a disc of radius ``position_m`` (or a box of half side
    ``position_m``) in the leader's start frame, added to ``dx0_m``/``dy0_m``; heading
    and pan errors are uniform in [-r, r]; the leader starts at heading uniform in
    [-leader_heading_rad, leader_heading_rad] in G (goal and obstacles stay put), its
    odometry knowing it, the formation rotated with it."""

    enabled: bool = _f(False, "", "draw the initial conditions below from the run's seed")
    position_m: float = _f(0.1, "m", "follower initial position error, radius", lo=0.0,
                           hi=1.0)
    position_shape: str = _f("disc", "", "position error region", choices=("disc", "box"))
    heading_rad: float = _f(0.1, "rad", "follower initial heading error, half range", lo=0.0,
                            hi=math.pi)
    pan_rad: float = _f(0.1, "rad", "initial pan error, half range", lo=0.0, hi=math.pi)
    leader_heading_rad: float = _f(0.3, "rad", "leader initial heading in G, half range",
                                   lo=0.0, hi=math.pi)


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


#: ``sensing.mode`` values: the rendered camera and noisy lidar, or exact relative poses
#: and noise-free scans (diagnosis: what is the controller's own and what perception's).
SENSING_MODES = ("camera", "ideal")


@dataclass(frozen=True)
class SensingConfig:
    """``[sensing]``: what the robots' software is given. ``"ideal"`` hands every follower
    the leader's exact relative pose on every camera frame (no rendering, no detection) and
    every robot a noise-free scan, in the same records; for diagnosis only."""

    mode: str = _f("camera", "", "'camera': rendered frames, aruco and PnP, noisy lidar; "
                   "'ideal': exact relative poses and noise-free scans", choices=SENSING_MODES)


#: ``world.collision`` values.
COLLISION_MODES = ("stop", "pass")


@dataclass(frozen=True)
class WorldConfig:
    """``[world]``: how the simulated world treats contact."""

    collision: str = _f("stop", "", "a robot whose body touches an obstacle or another robot "
                        "'stop's for the rest of the run, or 'pass'es through (logged either "
                        "way)", choices=COLLISION_MODES)
    collision_margin_m: float = _f(0.0, "m", "bodies closer than this count as touching",
                                   lo=0.0, hi=0.5)


#: ``layout.kind`` values: the scenario's own obstacles and goal, or a generated field.
LAYOUT_KINDS = ("file", "random")


@dataclass(frozen=True)
class LayoutConfig:
    """``[layout]``: a seeded obstacle field and goal, drawn when the scenario is loaded
    (``kind = "random"``), replacing ``[goal]``'s position and ``[[obstacles]]``. The
    resolved scenario holds what was drawn with ``kind = "file"``, so it reruns without
    the generator. The goal is drawn at a distance and a bearing (from the leader's start
    heading, +x of G; pi is straight behind the formation) within the ranges; the
    obstacles are cylinders and boxes between start and goal, placed so that a free
    passage at least the formation's width plus ``min_gap_m`` wide joins start and goal."""

    kind: str = _f("file", "", "'file': the scenario's obstacles and goal; 'random': drawn "
                   "from layout.seed", choices=LAYOUT_KINDS)
    seed: int = _f(0, "", "seed of the layout (independent of scenario.seed)", lo=0,
                   hi=2**63 - 1)
    goal_distance_min_m: float = _f(15.0, "m", "goal distance from the start, low end",
                                    lo=1.0, hi=500.0)
    goal_distance_max_m: float = _f(30.0, "m", "goal distance from the start, high end",
                                    lo=1.0, hi=500.0)
    goal_bearing_min_rad: float = _f(-math.pi, "rad", "goal bearing in G, low end",
                                     lo=-math.pi, hi=math.pi)
    goal_bearing_max_rad: float = _f(math.pi, "rad", "goal bearing in G, high end",
                                     lo=-math.pi, hi=math.pi)
    obstacles_min: int = _f(3, "", "number of obstacles, low end (the gate's walls beyond "
                            "its two obstacles come on top)", lo=0, hi=200)
    obstacles_max: int = _f(8, "", "number of obstacles, high end (the gate's walls beyond "
                            "its two obstacles come on top)", lo=0, hi=200)
    box_fraction: float = _f(0.4, "", "share of obstacles that are boxes", lo=0.0, hi=1.0)
    radius_min_m: float = _f(0.4, "m", "cylinder radius, low end", lo=0.05, hi=20.0)
    radius_max_m: float = _f(1.2, "m", "cylinder radius, high end", lo=0.05, hi=20.0)
    box_side_min_m: float = _f(0.6, "m", "box side, low end", lo=0.05, hi=40.0)
    box_side_max_m: float = _f(2.4, "m", "box side, high end", lo=0.05, hi=40.0)
    min_gap_m: float = _f(0.5, "m", "free width beyond the formation's own width plus its "
                          "obstacle margins, on the narrowest passage", lo=0.0, hi=20.0)
    corridor_m: float = _f(4.0, "m", "obstacles are placed within this distance of the "
                           "start-goal segment", lo=0.0, hi=100.0)
    clear_start_m: float = _f(3.0, "m", "no obstacle within this distance of the start",
                              lo=0.0, hi=100.0)
    clear_goal_m: float = _f(2.0, "m", "no obstacle within this distance of the goal",
                             lo=0.0, hi=100.0)


#: ``faults.intervals[].kind`` values: the faults that can be given as explicit intervals.
FAULT_INTERVAL_KINDS = ("lidar_outage", "camera_freeze", "occlusion", "motor_stop")


@dataclass(frozen=True)
class FaultInterval:
    """``[[faults.intervals]]``: one fault over an explicit time interval.

    ``lidar_outage``: the robot's lidar driver repeats its last scan; ``camera_freeze``:
    the follower's camera repeats its last frame (new stamp, old pixels);
    ``occlusion``: a board stands in the follower's line of sight to the leader's tag;
    ``motor_stop``: the follower's drive stalls (v = omega = 0 applied, its wheel
    odometry reads zero)."""

    kind: str = _f("occlusion", "", "which fault", choices=FAULT_INTERVAL_KINDS)
    robot: str = _f("f1", "", "the robot it acts on: 'leader' (lidar outage only) or "
                    "'f1', 'f2', ...")
    start_s: float = _f(0.0, "s", "start time", lo=0.0, hi=1e6)
    end_s: float = _f(1.0, "s", "end time (exclusive)", lo=0.0, hi=1e6)


@dataclass(frozen=True)
class FaultsConfig:
    """``[faults]``: what goes wrong, all off by default; every random fault is drawn from
    the run's seed (its own streams: turning one fault on moves no other's events).

    Random intervals (lidar outages, camera freezes, occlusions) follow a renewal process
    per robot: the gap from one interval's end to the next start is exponential (mean
    ``1/rate`` or the period less the mean length), each length uniform in [0.5, 1.5] x
    its mean. Message loss in bursts is a Gilbert-Elliott channel per link (sender,
    receiver): the bad state drops every message, the good state none; ``comms_loss_rate``
    is its stationary loss and ``comms_burst_mean`` the mean number of messages lost in a
    row. It acts beside ``comms.drop_rate``."""

    lidar_dropout_rate: float = _f(0.0, "", "probability a beam returns nothing (inf)",
                                   lo=0.0, hi=1.0)
    lidar_spurious_rate: float = _f(0.0, "", "probability a beam returns a spurious short "
                                    "range, uniform in [range_min, its true range]",
                                    lo=0.0, hi=1.0)
    lidar_outage_rate_hz: float = _f(0.0, "1/s", "lidar outages per second per robot "
                                     "(the driver repeats its last scan)", lo=0.0, hi=10.0)
    lidar_outage_mean_s: float = _f(1.0, "s", "mean lidar outage length", lo=0.01, hi=100.0)
    camera_drop_rate: float = _f(0.0, "", "probability a follower's camera frame never "
                                 "arrives", lo=0.0, hi=1.0)
    camera_freeze_rate_hz: float = _f(0.0, "1/s", "camera freezes per second per follower "
                                      "(the last frame repeats)", lo=0.0, hi=10.0)
    camera_freeze_mean_s: float = _f(0.5, "s", "mean camera freeze length", lo=0.01,
                                     hi=100.0)
    occlusion_period_s: float = _f(0.0, "s", "mean time from one occlusion's start to the "
                                   "next, per follower (0: none)", lo=0.0, hi=1e4)
    occlusion_mean_s: float = _f(2.0, "s", "mean occlusion length", lo=0.01, hi=100.0)
    occluder_side_m: float = _f(0.3, "m", "side of the square board that occludes",
                                lo=0.01, hi=5.0)
    occluder_fraction: float = _f(0.4, "", "where the board stands on the line of sight, "
                                  "from the camera (0) to the tag (1)", lo=0.05, hi=0.95)
    comms_loss_rate: float = _f(0.0, "", "stationary message loss of the bursty channel",
                                lo=0.0, hi=0.99)
    comms_burst_mean: float = _f(1.0, "messages", "mean burst length (messages lost in a "
                                 "row)", lo=1.0, hi=1000.0)
    comms_jitter_s: float = _f(0.0, "s", "extra latency per message, uniform in [0, jitter] "
                               "(messages may arrive out of order)", lo=0.0, hi=10.0)
    odometry_robot: str = _f("none", "", "the follower whose odometry drifts: 'none', "
                             "'all' or 'f1', 'f2', ...")
    odometry_scale_error: float = _f(0.0, "", "its odometry reads v (1 + e)", lo=-0.5,
                                     hi=0.5)
    odometry_heading_bias_radps: float = _f(0.0, "rad/s", "its odometry reads omega + b",
                                            lo=-1.0, hi=1.0)
    intervals: tuple[FaultInterval, ...] = field(default_factory=tuple)

    @property
    def active(self) -> bool:
        """Whether any fault is on (a run with none takes none of the faults code)."""
        return bool(self.lidar_dropout_rate or self.lidar_spurious_rate
                    or self.lidar_outage_rate_hz or self.camera_drop_rate
                    or self.camera_freeze_rate_hz or self.occlusion_period_s
                    or self.comms_loss_rate or self.comms_jitter_s or self.intervals
                    or (self.odometry_robot != "none" and (
                        self.odometry_scale_error or self.odometry_heading_bias_radps)))


@dataclass(frozen=True)
class ControllerConfig:
    """``[controller]``: which follower controller runs in the loop, on the same sensed
    data, with everything else unchanged (``control.baselines``; the README's Table I)."""

    kind: str = _f("paper", "", "'paper': Algorithm 3; 'cbf-qp': a CBF-QP per follower; "
                   "'hqp': a hierarchical QP per follower (the QP ones need the extra "
                   "'baselines')", choices=CONTROLLER_KINDS)


@dataclass(frozen=True)
class Scenario:
    """A whole scenario file."""

    scenario: ScenarioMeta = field(default_factory=ScenarioMeta)
    goal: GoalConfig = field(default_factory=GoalConfig)
    leader: LeaderConfig = field(default_factory=LeaderConfig)
    followers: tuple[FollowerConfig, ...] = field(default_factory=tuple)
    formation: FormationConfig = field(default_factory=FormationConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    preservation: PreservationConfig = field(default_factory=PreservationConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    tag: TagConfig = field(default_factory=TagConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    obstacles: tuple[ObstacleConfig, ...] = field(default_factory=tuple)
    constraints: tuple[ConstraintConfig, ...] = field(default_factory=tuple)
    comms: CommsConfig = field(default_factory=CommsConfig)
    variation: VariationConfig = field(default_factory=VariationConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    layout: LayoutConfig = field(default_factory=LayoutConfig)
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
