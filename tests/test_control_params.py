"""config.control_params: the one Scenario -> control-parameter adapter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.config import load_scenario
from vision_transport.config.control_params import (
    follower_params,
    followers_sq,
    formation_geometry,
    initial_pan,
    leader_params,
    scenario_warnings,
)
from vision_transport.control.formation import desired_distances


@pytest.fixture(scope="module")
def paper_sim():
    return load_scenario("paper-sim")


def test_follower_params_carry_every_scenario_group(paper_sim):
    sc = paper_sim
    p = follower_params(sc, 3)
    assert (p.v_bar, p.omega_bar) == (sc.limits.v_bar_mps, sc.limits.omega_bar_radps)
    assert (p.c1, p.c2, p.c3) == (sc.tracking.c1, sc.tracking.c2, sc.tracking.c3)
    assert (p.k_v, p.k_omega, p.beta_t) == (sc.preservation.k_v, sc.preservation.k_omega,
                                           sc.preservation.beta_t)
    cs = p.constraints
    geom = formation_geometry(sc)
    # (2a) bounds are r-/r+ times the desired distances of follower 3 (leader first)
    dd = desired_distances(followers_sq(sc), 3)
    np.testing.assert_allclose(dd, [2.0, math.hypot(1, 1), math.hypot(1, 1)])
    np.testing.assert_allclose(cs.desired_dist, dd)
    assert (cs.r_minus, cs.r_plus) == (geom.r_minus, geom.r_plus)
    assert (cs.rho_c, cs.c_max) == (sc.formation.rho_c_m, sc.formation.c_max_m)
    assert cs.d_o == sc.preservation.d_o_m and cs.d_l == sc.preservation.d_l_m
    assert len(cs.groups) == len(sc.constraints)  # the paper's two scalable constraints


def test_leader_params_and_setup_knowledge(paper_sim):
    lp = leader_params(paper_sim)
    assert lp.d_o == paper_sim.leader.d_o_m and lp.goal_tolerance_m == paper_sim.goal.tolerance_m
    # follower 1 at (s, q) = (1, -1): the leader is ahead and to its left
    assert 0.0 < initial_pan(paper_sim, 1) < math.pi / 2
    assert initial_pan(paper_sim, 3) == 0.0
    assert scenario_warnings(paper_sim) == []


def test_warnings_name_the_broken_condition():
    sc = load_scenario("paper-sim", ["leader.d_o_m=0.5"])
    assert any("d_o" in w for w in scenario_warnings(sc))


def test_a_slot_beside_the_leader_is_warned_of_edge_on_losses():
    from vision_transport.config.control_params import scenario_warnings, tag_view_warnings
    from vision_transport.config.presets import data_overrides

    # The built-ins' slots see the back tag within 60 deg of its normal.
    for name in ("paper-sim", "paper-experiment", "open-field"):
        assert tag_view_warnings(load_scenario(name)) == []
    # A slot level with the leader (the five-follower hexagon's side slots) does not.
    side = data_overrides({"followers": [{"s_m": 1.0, "q_m": -1.0}, {"s_m": 0.1, "q_m": 1.0}]})
    sc = load_scenario("paper-sim", side)
    text = tag_view_warnings(sc)
    assert len(text) == 1 and text[0].startswith("follower 2's slot (s 0.1 m, q 1 m)")
    assert "tag.side_panels = true" in text[0] and text[0] in scenario_warnings(sc)
    assert tag_view_warnings(load_scenario("paper-sim", [*side, "tag.side_panels=true"])) == []


def test_a_goal_turn_radius_not_above_the_widest_slot_is_warned_of():
    from vision_transport.config.control_params import scenario_warnings

    def turn_warnings(sc):
        return [w for w in scenario_warnings(sc) if "goal_turn_radius_m" in w]

    for name in ("paper-sim", "paper-experiment", "open-field"):
        assert turn_warnings(load_scenario(name)) == []
    # paper-experiment's slots are 0.5 m to either side.
    text = turn_warnings(load_scenario("paper-experiment", ["leader.goal_turn_radius_m=0.5"]))
    assert len(text) == 1 and "|q| = 0.5 m" in text[0]
    assert turn_warnings(load_scenario("paper-experiment", ["leader.goal_turn_radius_m=0"])) == []
    # The crowd's V grows the radius with the team: no warning.
    crowd = load_scenario("paper-experiment", ["layout.kind=random", "layout.family=crowd",
                                               "layout.crowd_formation=v4"])
    assert turn_warnings(crowd) == []


def test_a_turn_radius_not_above_the_widest_slot_is_warned_of():
    from vision_transport.config.control_params import scenario_warnings

    def turn_warnings(sc):
        return [w for w in scenario_warnings(sc) if "on avoidance turns" in w]

    # The built-ins keep |q| under v~/w~ (0.5 < 0.667 m, 1.0 < 1.25 m).
    for name in ("paper-sim", "paper-experiment", "open-field"):
        assert turn_warnings(load_scenario(name)) == []
    # At w~ = 0.4 rad/s paper-experiment's leader turns on 0.5 m, its slots' |q|.
    text = turn_warnings(load_scenario("paper-experiment", ["leader.omega_tilde_radps=0.4"]))
    assert len(text) == 1 and "v~/omega~ = 0.5 m" in text[0] and "|q| = 0.5 m" in text[0]
    # The crowd's V is 2.1 m to either side.
    crowd = load_scenario("paper-experiment", ["layout.kind=random", "layout.family=crowd",
                                               "layout.crowd_formation=v4"])
    assert len(turn_warnings(crowd)) == 1


def test_a_wait_release_of_zero_is_warned_of():
    sc = load_scenario("paper-sim", ["leader.wait_patience_s=10", "leader.wait_release=0"])
    assert any("releases nothing" in w and "leader.wait_release" in w
               for w in scenario_warnings(sc))
    assert not any("releases nothing" in w for w in scenario_warnings(
        load_scenario("paper-sim", ["leader.wait_patience_s=10"])))
