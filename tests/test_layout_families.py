"""The layout families (``layout.family``): each generator yields solvable worlds across
its documented parameter ranges, deterministic per seed, disjoint between the splits; what
makes each family what it is (a blocked straight line, an offset opening, a narrow passage
between the scaled and the nominal width, a goal behind with walls beside the start); and
bad parameters as one ConfigError naming the key, never an endless redraw."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vision_transport.config import ObstacleConfig, dump_toml, load_scenario
from vision_transport.config.control_params import nominal_band_warnings
from vision_transport.config.families import FAMILY_NAMES, family_corridor, solvable
from vision_transport.config.layout import generate_layout
from vision_transport.config.passage import (
    RouteFrame,
    narrowest_gap,
    obstacle_gap,
    passage_widths,
    point_distance,
    route_clearance,
)
from vision_transport.errors import ConfigError

ROBOTS = ("paper-experiment", "paper-sim")


def draw(robots: str, family: str, seed: int, *extra: str, split: str = "dev"):
    sc = load_scenario(robots, ["variation.enabled=true", "layout.kind=file",
                                f"layout.family={family}", f"layout.seed={seed}",
                                f"layout.split={split}", *extra])
    return sc, generate_layout(sc)


def check_world(sc, lay) -> None:
    """Solvable by the stated rule, and every obstacle clear of the goal zone."""
    widths = passage_widths(sc)
    ok, width = solvable(lay.goal_xy, lay.obstacles, family_corridor(sc.layout, widths),
                         widths)
    assert ok and width == pytest.approx(lay.gap_m)
    assert lay.obstacles
    goal = np.asarray(lay.goal_xy)
    for ob in lay.obstacles:
        assert math.hypot(ob.x_m - goal[0], ob.y_m - goal[1]) > 0.0
    assert lay.duration_s > 0


#: Each family's parameters at the ends of their documented ranges (as far as these
#: robots allow).
EXTREMES = {
    "wall": [("layout.wall_opening_min_w=0", "layout.wall_opening_max_w=0"),
             ("layout.wall_opening_min_w=0.3", "layout.wall_opening_max_w=0.3",
              "layout.wall_offset_max_w=5")],
    "chicane": [("layout.chicane_count_min=2", "layout.chicane_count_max=2"),
                ("layout.chicane_count_min=8", "layout.chicane_count_max=8",
                 "layout.chicane_spacing_w=1", "layout.chicane_overlap_min_w=0.4")],
    "clutter": [("layout.clutter_count_min=1", "layout.clutter_count_max=1"),
                ("layout.clutter_count_min=30", "layout.clutter_count_max=30",
                 "layout.clutter_size_scale=0.5")],
    "narrow": [("layout.narrow_length_min_w=0.05", "layout.narrow_length_max_w=0.05"),
               ("layout.narrow_length_min_w=3", "layout.narrow_length_max_w=3",
                "layout.narrow_margin_m=0")],
    "behind": [("layout.behind_bearing_rad=0", "layout.behind_clearance_min_w=0",
                "layout.behind_clearance_max_w=0"),
               ("layout.behind_bearing_rad=1.5", "layout.obstacles_min=8",
                "layout.obstacles_max=8")],
}


@pytest.mark.parametrize("robots", ROBOTS)
@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_every_family_is_solvable_and_deterministic(robots, family):
    for seed in range(3):
        sc, lay = draw(robots, family, seed)
        check_world(sc, lay)
        assert lay.family == family and lay.redraws >= 0
        assert draw(robots, family, seed)[1] == lay  # same seed, same world
    for extra in EXTREMES[family]:
        check_world(*draw(robots, family, 5, *extra))


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_test_split_draws_other_worlds(family):
    dev = {draw("paper-experiment", family, s)[1].obstacles for s in range(3)}
    test = {draw("paper-experiment", family, s, split="test")[1].obstacles for s in range(3)}
    assert not dev & test


def test_resolved_name_says_split_and_family():
    sc = load_scenario("paper-experiment", ["layout.kind=random", "layout.family=wall",
                                            "layout.seed=3", "layout.split=test"])
    assert sc.scenario.name == "paper-experiment-test-wall-layout3"
    assert sc.scenario.description.startswith("wall layout 3 (test)")
    assert sc.layout.family == "wall" and sc.layout.kind == "file"


@pytest.mark.parametrize("robots", ROBOTS)
def test_chicane_blocks_the_straight_line_and_alternates(robots):
    for seed in range(3):
        sc, lay = draw(robots, "chicane", seed)
        widths = passage_widths(sc)
        # The straight route is closed to the scaled disc: the team must slalom.
        assert route_clearance(lay.goal_xy, lay.obstacles) < widths.scaled_m / 2
        frame = RouteFrame(np.asarray(lay.goal_xy))
        sides = [np.sign(np.array([o.x_m, o.y_m]) @ frame.n) for o in lay.obstacles]
        assert len(sides) >= sc.layout.chicane_count_min
        assert all(a == -b for a, b in zip(sides, sides[1:], strict=False))


@pytest.mark.parametrize("robots", ROBOTS)
def test_narrow_passage_lies_between_the_scaled_and_the_nominal_width(robots):
    for seed in range(3):
        sc, lay = draw(robots, "narrow", seed)
        w = passage_widths(sc)
        assert w.scaled_m < lay.gap_m < w.nominal_m + 0.15  # the grid's resolution


def test_wall_opening_is_a_little_wider_than_w():
    for seed in range(3):
        sc, lay = draw("paper-sim", "wall", seed)
        w = passage_widths(sc).min_m
        assert len(lay.obstacles) == 2
        assert w - 0.15 <= lay.gap_m <= w * (1 + sc.layout.wall_opening_max_w) + 0.15


def test_behind_puts_the_goal_behind_and_walls_beside_the_start():
    for seed in range(4):
        sc, lay = draw("paper-experiment", "behind", seed)
        assert abs(abs(lay.bearing_rad) - math.pi) <= sc.layout.behind_bearing_rad + 1e-6
        beside = [o for o in lay.obstacles[:2]]
        assert {np.sign(o.y_m) for o in beside} == {1.0, -1.0}
        assert all(abs(o.x_m) < 2.0 for o in beside)


def test_obstacle_gaps_hand_values_and_sampling():
    cyl = ObstacleConfig(shape="cylinder", x_m=3.0, y_m=0.0, radius_m=0.5)
    square = ObstacleConfig(shape="box", x_m=0.0, y_m=0.0, size_x_m=2.0, size_y_m=2.0)
    turned = ObstacleConfig(shape="box", x_m=0.0, y_m=3.0, size_x_m=2.0, size_y_m=2.0,
                            yaw_rad=math.pi / 4)
    assert obstacle_gap(square, cyl) == pytest.approx(1.5)
    assert obstacle_gap(cyl, square) == pytest.approx(1.5)
    # the turned square's lowest corner is at y = 3 - sqrt(2), 2 - sqrt(2) above the top.
    assert obstacle_gap(square, turned) == pytest.approx(2.0 - math.sqrt(2.0))
    assert obstacle_gap(square, dataclasses.replace(cyl, x_m=1.2)) == 0.0
    # exact, so never more than the gap between dense samples of one surface and the other
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = dataclasses.replace(turned, x_m=float(rng.uniform(-4, 4)),
                                yaw_rad=float(rng.uniform(-3, 3)), size_y_m=0.4)
        t = np.linspace(0.0, 2 * math.pi, 2000, endpoint=False)
        ring = np.stack((cyl.x_m + 0.5 * np.cos(t), cyl.y_m + 0.5 * np.sin(t)), axis=1)
        sampled = point_distance(ring, a).min()
        assert obstacle_gap(a, cyl) == pytest.approx(sampled, abs=2e-3)


def test_narrowest_gap_keeps_to_the_route_and_the_floor():
    wall = ObstacleConfig(shape="box", x_m=2.0, y_m=1.0, size_x_m=3.0, size_y_m=0.2)
    post = ObstacleConfig(shape="cylinder", x_m=2.0, y_m=2.9, radius_m=0.2)
    far = ObstacleConfig(shape="cylinder", x_m=2.0, y_m=30.0, radius_m=0.2)
    half = dataclasses.replace(wall, x_m=5.0)  # meets the wall: a piece of it
    gap = 2.9 - 0.2 - 1.1
    assert narrowest_gap((6.0, 0.0), (wall, post, far, half), 5.0, 1.0) == pytest.approx(gap)
    assert narrowest_gap((6.0, 0.0), (wall, post, far), 5.0, gap + 0.1) == math.inf
    assert narrowest_gap((6.0, 0.0), (wall, post), 1.5, 1.0) == math.inf


def test_family_duration_counts_the_gaps_off_the_widest_route():
    """behind dev layout 5: the leader crept 150 s through a 1.6 m gap between a start
    wall and a scattered box (eq. (5) at 1-3 cm/s) and timed out 5.5 m from the goal; the
    widest route's bottleneck had given it 254 s."""
    sc, lay = draw("paper-experiment", "behind", 5)
    widths = passage_widths(sc)
    gap = narrowest_gap(lay.goal_xy, lay.obstacles, family_corridor(sc.layout, widths),
                        widths.scaled_m)
    assert gap < 1.7 < lay.gap_m
    assert lay.duration_s >= 600.0


def test_mixed_family_is_the_old_generator():
    a = generate_layout(load_scenario("paper-sim", ["layout.kind=file", "layout.seed=4"]))
    b = generate_layout(load_scenario("paper-sim", ["layout.kind=file", "layout.seed=4",
                                                    "layout.family=mixed"]))
    assert a == b and a.family == "mixed" and a.redraws == 0


@pytest.mark.parametrize(("extra", "key"), [
    (["layout.family=narrow", "layout.narrow_margin_m=0.5"], "layout.narrow_margin_m"),
    (["layout.family=chicane", "layout.family_corridor_w=0.5", "layout.corridor_m=1"],
     "layout.family_corridor_w"),
    (["layout.family=wall", "layout.family_corridor_w=0.5", "layout.corridor_m=0.5"],
     "layout.family_corridor_w"),
    (["layout.family=clutter", "layout.clutter_count_min=30", "layout.clutter_count_max=30",
      "layout.clutter_size_scale=0.5", "layout.corridor_m=0.6", "layout.family_corridor_w=0.5",
      "layout.redraw_max=1"], "layout.redraw_max"),
    (["layout.family=wall", "layout.wall_opening_min_w=0.4", "layout.wall_opening_max_w=0.2"],
     "layout.wall_opening_max_w"),
    (["layout.family=hedge"], "layout.family"),
    # A leader that needs more room than W: no opening of the family is passable.
    (["layout.family=wall", "leader.d_o_m=1.05", "layout.wall_opening_min_w=0",
      "layout.wall_opening_max_w=0"], "layout.wall_opening_max_w"),
])
def test_bad_family_parameters_name_the_key(extra, key):
    with pytest.raises(ConfigError) as err:
        load_scenario("paper-experiment", ["layout.kind=random", *extra])
    assert err.value.key == key
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("world", ["mixed", "wall"])
def test_crowd_brings_4_to_6_followers_and_a_world_for_them(world):
    from vision_transport.config.control_params import tag_view_warnings

    sizes, panels = {}, {}
    for seed in range(4):
        sc = load_scenario("paper-experiment", [
            "variation.enabled=true", "layout.kind=random", "layout.family=crowd",
            f"layout.crowd_world={world}", f"layout.seed={seed}"])
        sizes[seed], panels[seed] = len(sc.followers), sc.tag.side_panels
        assert sc.scenario.name == f"paper-experiment-crowd-layout{seed}"
        assert sc.layout.family == "crowd" and sc.layout.kind == "file"
        # The world is solvable for the crowd, not for the scenario's own two.
        widths = passage_widths(sc)
        from vision_transport.config.layout import layout_corridor

        ok, _ = solvable((sc.goal.x_m, sc.goal.y_m), sc.obstacles, layout_corridor(sc), widths)
        assert ok
        # No slot's view of the tag is spoilt: the V is bent, the hexagon has panels.
        assert tag_view_warnings(sc) == []
        # The inner follower's turn keeps paper-experiment's 1 m - 0.5 m.
        q_max = max(abs(f.q_m) for f in sc.followers)
        assert sc.leader.goal_turn_radius_m == pytest.approx(max(1.0, q_max + 0.5), abs=1e-3)
    assert sizes == {0: 4, 1: 5, 2: 6, 3: 5}
    assert panels == {0: False, 1: False, 2: False, 3: True}


def test_a_straight_v_hides_the_tag_and_the_loader_says_so():
    from vision_transport.config.control_params import tag_view_warnings

    sc = load_scenario("paper-experiment")
    straight = tuple(dataclasses.replace(sc.followers[0], s_m=s, q_m=q)
                     for s, q in ((1.05, -1.05), (1.05, 1.05), (2.1, -2.1), (2.1, 2.1)))
    warnings = tag_view_warnings(dataclasses.replace(sc, followers=straight))
    assert len(warnings) == 2
    assert all("past another follower's body" in w for w in warnings)
    assert "follower 3's slot" in warnings[0] and "follower 4's slot" in warnings[1]


def test_crowd_keeps_to_formations_that_fit_the_constraints_at_their_slots():
    # paper-sim's (2g) pair "v_bar^2 + |omega| dist <= 8" and "omega_bar + dist^2 <= 8"
    # allow no pair beyond 2.49 m, and its (2a) band (0.25 m, r+ = 1.2) no pair under
    # 1.25 m: the hexagon at 1 m sits in the band, grown to 1.25 m it breaks (2g). Only
    # the pentagon fits, at the first 5 % step of its spacing that leaves the band.
    for seed in range(4):
        sc = load_scenario("paper-sim", ["layout.kind=random", "layout.family=crowd",
                                         f"layout.seed={seed}"])
        assert "pentagon4" in sc.scenario.description and len(sc.followers) == 4
        # the pentagon's side is its front pair's distance
        f1 = sc.followers[0]
        assert math.hypot(f1.s_m, f1.q_m) == pytest.approx(1.3, abs=2e-3)
        assert nominal_band_warnings(sc) == []
    for name, says in (("columns6", "v_bar^2 + |omega| dist <= 8' is broken at its slots"),
                       ("hexagon5", "sits in the Q band of formation_scale")):
        with pytest.raises(ConfigError) as err:
            load_scenario("paper-sim", ["layout.kind=random", "layout.family=crowd",
                                        f"layout.crowd_formation={name}"])
        assert err.value.key == "layout.crowd_formation"
        assert says in str(err.value)
    # A spacing given is kept as it is, band or not.
    with pytest.raises(ConfigError, match="formation_scale"):
        load_scenario("paper-sim", ["layout.kind=random", "layout.family=crowd",
                                    "layout.crowd_formation=pentagon4",
                                    "layout.crowd_spacing_m=1.0"])


def test_crowd_formation_can_be_chosen_and_reruns_from_its_file(tmp_path):
    sc = load_scenario("paper-experiment", ["layout.kind=random", "layout.family=crowd",
                                            "layout.crowd_formation=columns6",
                                            "layout.seed=1"])
    assert [(f.s_m, f.q_m) for f in sc.followers][-1] == (pytest.approx(3.154),
                                                          pytest.approx(1.051))
    # The resolved scenario (as a run directory's scenario.toml holds it) reruns as a
    # plain file with the crowd's followers and world.
    path = tmp_path / "crowd.toml"
    path.write_text(dump_toml(sc))
    assert load_scenario(str(path)) == sc
