"""The one adapter from a :class:`~vision_transport.config.Scenario` to the control
parameters: the leader's (Algorithm 1), each follower's (Algorithms 2-3, with the
constraint set (2a)-(2g)), the payload geometry (Section II-B) and the setup knowledge the robots
start with. The agents, the benchmarks and the tests all build their parameters here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np

from vision_transport.config.passage import passage_widths
from vision_transport.config.plant import plant_warnings
from vision_transport.config.schema import Scenario
from vision_transport.control.constraint_set import ScalableConstraint, expression_constraint
from vision_transport.control.leader import LeaderParams
from vision_transport.control.leader_checks import check_leader_params
from vision_transport.control.payload import PayloadGeometry, payload_geometry
from vision_transport.control.preservation import (
    FollowerCommand,
    FollowerObservation,
    FollowerParams,
    follower_step,
    make_follower_params,
)
from vision_transport.control.sightlines import TAG_VIEW_MAX_RAD
from vision_transport.control.tracking import check_tracking_bounds


def formation_geometry(sc: Scenario) -> PayloadGeometry:
    """R_min, r-, r+ and the payload height h_p (Section II-B) for the scenario's cables."""
    f = sc.formation
    return payload_geometry(f.cable_length_m, f.attach_height_m, f.payload_height_m,
                            f.h_min_m, f.suspension_radius_m, f.formation_radius_m)


def followers_sq(sc: Scenario) -> np.ndarray:
    """Desired curvilinear displacements (s_k, q_k) of the followers, shape (n_f, 2), m."""
    return np.array([[f.s_m, f.q_m] for f in sc.followers], dtype=float).reshape(-1, 2)


def leader_params(sc: Scenario) -> LeaderParams:
    """Algorithm 1's constants from ``[leader]`` and ``[goal]``.

    Raises:
        ConfigError: ``leader.method = "jit"`` without the extra ``fast`` (numba); the
            compiling is paid here (:func:`.leader_compiled.leader_constants`), not in a
            step.
    """
    ld = sc.leader
    return LeaderParams(
        v_tilde=ld.v_tilde_mps, omega_tilde=ld.omega_tilde_radps, d_o=ld.d_o_m,
        d_t=ld.d_t_m, predict_s=ld.predict_s, goal_deadband_rad=ld.goal_deadband_rad,
        goal_tolerance_m=sc.goal.tolerance_m, switching=ld.switching,
        flag_layer=ld.flag_layer, distance_layer_m=ld.distance_layer_m,
        goal_layer_rad=ld.goal_layer_rad, turn_hysteresis_rad=ld.turn_hysteresis_rad,
        goal_turn_radius_m=ld.goal_turn_radius_m, side_layer_m=ld.side_layer_m,
        gap_width_m=passage_widths(sc).formation_m if ld.gap_seek else 0.0,
        flag_softmin_m=ld.flag_softmin_m,
        wait_start=ld.wait_start,
        wait_stop=ld.wait_stop, wait_sigma=ld.wait_sigma, wait_patience_s=ld.wait_patience_s,
        wait_release=ld.wait_release, wait_bend_floor=ld.wait_bend_floor,
        speed_cone_rad=ld.speed_cone_rad, method=ld.method)


def follower_params(sc: Scenario, number: int,
                    python_constraints: Sequence[ScalableConstraint] = (),
                    margins: bool = True) -> FollowerParams:
    """Follower ``number``'s (1-based) controller constants and constraint set.

    Maps ``[limits]`` (2e), ``[tracking]``, ``[preservation]``, ``[formation]`` (2a, 2c,
    2f; r- and r+ from :func:`formation_geometry`) and ``[[constraints]]`` plus
    ``python_constraints`` (2g) onto :func:`~vision_transport.control.preservation.
    make_follower_params`.
    """
    geom = formation_geometry(sc)
    pv, lim, tr = sc.preservation, sc.limits, sc.tracking
    expressions = tuple(expression_constraint(c.expr, c.lower, c.upper, c.gamma, c.name)
                        for c in sc.constraints)
    return make_follower_params(
        followers_sq=followers_sq(sc), index=number, v_bar=lim.v_bar_mps,
        omega_bar=lim.omega_bar_radps, c1=tr.c1, c2=tr.c2, c3=tr.c3, k_v=pv.k_v,
        k_omega=pv.k_omega, beta_t=pv.beta_t, r_minus=geom.r_minus,
        r_plus=geom.r_plus, rho_c=sc.formation.rho_c_m, c_max=sc.formation.c_max_m,
        d_o=pv.d_o_m, d_l=pv.d_l_m, gamma_scale=pv.gamma_scale_m,
        gamma_robot=pv.gamma_robot_m, gamma_obstacle=pv.gamma_obstacle_m,
        gamma_link=pv.gamma_link_m, expressions=expressions,
        python=tuple(python_constraints), margins=margins, heading_mode=pv.heading_mode,
        guard_dt=sc.scenario.dt_s if pv.descent_guard else 0.0,
        heading_hysteresis_rad=pv.heading_hysteresis_rad,
        transition_follows_normal=pv.transition_follows_normal,
        facing_band_mps=pv.transition_facing_band_mps, method=pv.method)


def follower_controller(sc: Scenario, params: FollowerParams
                        ) -> Callable[[FollowerObservation], FollowerCommand]:
    """The follower controller ``[controller] kind`` selects, as one function of a step's
    observation: Algorithm 3 (:func:`~vision_transport.control.preservation.follower_step`
    with ``params``) for ``"paper"``, the distributed CBF-QP or HQP of
    :mod:`vision_transport.control.baselines.distributed` (on the same constraint set,
    looking ahead over ``scenario.dt_s``) for ``"cbf-qp"`` and ``"hqp"``.

    Raises:
        ConfigError: a QP baseline without the optional extra ``baselines``.
    """
    kind = sc.controller.kind
    if kind == "paper":
        return partial(follower_step, params=params)
    from vision_transport.control.baselines.distributed import (
        cbf_qp_step,
        hqp_step,
        make_baseline_params,
    )

    step = {"cbf-qp": cbf_qp_step, "hqp": hqp_step}[kind]
    bp = make_baseline_params(params, sc.scenario.dt_s)
    return lambda obs: step(obs, bp).command


def scenario_warnings(sc: Scenario) -> list[str]:
    """Parameter conditions of the paper that the scenario breaks (empty if none).

    Section III-A's v~/w~ < d_o < d_t - 2 v~/w~ < d_r - 2 v~/w~ for the leader, and
    Section IV-A's velocity bounds of the normal tracking law, and wheel limits of the
    ``[plant]`` below ``[limits]`` (what will be cut). Reported, not enforced: a user may
    study what happens when they fail.
    """
    ld, lim, tr = sc.leader, sc.limits, sc.tracking
    out = check_leader_params(ld.v_tilde_mps, ld.omega_tilde_radps, ld.d_o_m, ld.d_t_m,
                              sc.lidar.range_m, lim.v_bar_mps, lim.omega_bar_radps)
    q_max = max(abs(f.q_m) for f in sc.followers)
    out += check_tracking_bounds(ld.v_tilde_mps, ld.omega_tilde_radps, q_max, tr.c1, tr.c2,
                                 tr.c3, lim.v_bar_mps, lim.omega_bar_radps)
    if ld.switching == "layer" and 0.0 < ld.goal_turn_radius_m <= q_max:
        # On a turn of radius R <= |q| the inside follower's offset path runs backwards
        # (the crowd's V on paper-experiment's 1 m: the leader stood 98 % of the run).
        out.append(f"leader.goal_turn_radius_m = {ld.goal_turn_radius_m:g} m is not above "
                   f"the widest slot's |q| = {q_max:g} m: on goal turns the inside "
                   "follower's path runs backwards; raise it above |q|")
    turn = ld.v_tilde_mps / ld.omega_tilde_radps
    if turn <= q_max:
        # Algorithm 1's avoidance turns at omega~ on this radius or less (eq. (5) slows v):
        # the crowd's wedge on paper-experiment (|q| 2.1 m against 0.67 m) stood for good.
        out.append(f"v~/omega~ = {turn:.3g} m is not above the widest slot's |q| = "
                   f"{q_max:g} m: on avoidance turns the inside follower's path runs "
                   "backwards; lower leader.omega_tilde_radps (and grow d_o, d_t to keep "
                   "Section III-A) or narrow the formation")
    if ld.wait_patience_s > 0.0 and ld.wait_release <= 0.0:
        out.append(f"leader.wait_patience_s = {ld.wait_patience_s:g} s releases nothing "
                   "with leader.wait_release = 0; raise leader.wait_release")
    geom = formation_geometry(sc)
    if not geom.feasible:
        out.append(f"payload geometry infeasible (R_f outside [R_min, l + R_s]): {geom}")
    out += nominal_band_warnings(sc)
    out += plant_warnings(sc)
    out += tag_view_warnings(sc)
    return out


def tag_view_warnings(sc: Scenario) -> list[str]:
    """The followers whose formation slot sees the leader's back tag more than
    :data:`TAG_VIEW_MAX_RAD` off its normal (none with ``tag.side_panels``, whose panels
    face the side slots), and those whose line of sight to the tag passes within
    :data:`SIGHTLINE_MIN_GAP_M` of another follower's body. The tag is
    :func:`~vision_transport.control.sightlines.back_tag_x` behind the leader's centre,
    facing -x (the asset); the camera's pan axis
    ``camera.mount_x_m`` ahead of the slot, the formation on a straight path
    (:mod:`vision_transport.control.sightlines`)."""
    from vision_transport.control.formation import formation_slots
    from vision_transport.control.sightlines import (
        back_tag_x,
        sightline_clearances,
        tag_view_angles,
    )

    slots = formation_slots(followers_sq(sc))
    tag_x = back_tag_x(sc.leader.body_radius_m)
    angles = tag_view_angles(slots, tag_x, sc.camera.mount_x_m)
    gaps = sightline_clearances(slots, [f.body_radius_m for f in sc.followers], tag_x,
                                sc.camera.mount_x_m)
    out = []
    for number, f in enumerate(sc.followers, start=1):
        where = f"follower {number}'s slot (s {f.s_m:g} m, q {f.q_m:g} m)"
        if not sc.tag.side_panels and angles[number - 1] > TAG_VIEW_MAX_RAD:
            out.append(f"{where} sees the leader's back tag "
                       f"{math.degrees(angles[number - 1]):.0f} deg off its normal (more than "
                       f"{math.degrees(TAG_VIEW_MAX_RAD):.0f}): expect edge-on losses; "
                       "set tag.side_panels = true, or move the slot further behind")
        if gaps[number - 1] < SIGHTLINE_MIN_GAP_M:
            out.append(f"{where} sees the leader's tag past another follower's body "
                       f"{gaps[number - 1]:.2f} m off its line of sight (less than "
                       f"{SIGHTLINE_MIN_GAP_M:g}): expect occluded losses; move the slot "
                       "off the line through the other")
    return out


#: A follower's line of sight to the back tag must clear every other follower's body by
#: this much, m: the tag is 0.1-0.2 m wide and the formation is never exact.
SIGHTLINE_MIN_GAP_M = 0.1


def nominal_band_warnings(sc: Scenario) -> list[str]:
    """The constraints whose Q band the desired formation itself sits in.

    Each follower's constraint set is evaluated with every robot at its formation slot on
    a straight path and no obstacle: a term with margin below its width gamma has Q > 0
    there, so the follower is never in the normal tracking process, and its v^o pushes it
    off its slot all the time (paper-sim's former gamma_scale 0.35 did this to (2a)).
    """
    from vision_transport.control.constraint_set import evaluate_constraints
    from vision_transport.control.formation import formation_slots, neighbour_robots

    sq = followers_sq(sc)
    slots = formation_slots(sq)  # (n_f + 1, 2), row 0 the leader
    out = []
    for number in range(1, len(sc.followers) + 1):
        cs = follower_params(sc, number, margins=False).constraints
        nb = slots[list(neighbour_robots(len(sc.followers), number))] - slots[number]
        margin = evaluate_constraints(cs, nb, np.zeros((0, 2))).margin
        kinds = np.searchsorted(cs.kind_starts, np.arange(cs.n_terms), side="right") - 1
        inside = np.flatnonzero(margin < cs.gamma)
        for kind in sorted({int(kinds[k]) for k in inside}):
            rows = [k for k in inside if kinds[k] == kind]
            worst = min(rows, key=lambda k: margin[k] - cs.gamma[k])
            kind_name = cs.kind_names[kind]
            out.append(f"follower {number} sits in the Q band of {kind_name} at its formation "
                       f"slot: margin {margin[worst]:.3g} < width {cs.gamma[worst]:.3g} "
                       f"(it never tracks in the normal process)")
    return out


def desired_relative_leader(s_m: float, q_m: float) -> np.ndarray:
    """The leader's pose in follower i's body frame in the desired formation on a straight
    path, (3,): (s, -q, 0). The followers start in formation, so this is their prior."""
    return np.array([s_m, -q_m, 0.0])


def initial_pan(sc: Scenario, number: int) -> float:
    """Pan angle pointing at the leader's slot in the desired formation, rad (setup
    knowledge, not truth: the camera is aimed once before the start)."""
    f = sc.followers[number - 1]
    psi = math.atan2(-f.q_m, f.s_m - sc.camera.mount_x_m)
    return max(-sc.camera.pan_max_rad, min(sc.camera.pan_max_rad, psi))
