"""summarize() on the synthetic run: every metric against hand-computed values."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from vision_transport.config import PreservationConfig
from vision_transport.eval.metrics.summary import format_summary_lines, summarize
from vision_transport.eval.rundir.read import read_log
from vision_transport.eval.rundir.writer import RunWriter

from . import synthetic

DESIGN_TOP = ["scenario", "seed", "goal_reached", "time_to_goal_s", "sim_time_s",
              "wall_time_s", "real_time_factor", "steps", "camera_frames", "tag_loss_rate",
              "min_payload_height_m", "constraint_violations", "controller_step_us",
              "perception_ms", "leader", "followers"]
DESIGN_FOLLOWER = ["tag_loss_rate", "longest_tag_loss_s", "pose_error_rms_m",
                   "heading_error_rms_rad", "min_obstacle_distance_m", "min_link_distance_m",
                   "min_robot_distance_m", "max_robot_distance_m", "max_abs_v_mps",
                   "max_abs_omega_radps", "tracking_error_rms_m", "final_tracking_error_m",
                   "process_fraction"]
EXTRA = {"wall_time_s": 10.0, "leader_step_us": [1.0, 2.0, 3.0],
         "follower_step_us": [4.0, 4.0, 6.0, 6.0]}


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    run = synthetic.write_run(tmp_path_factory.mktemp("base") / "run")
    return summarize(run, synthetic.scenario(), EXTRA)


def test_keys_exactly_as_design(base):
    assert list(base) == DESIGN_TOP + ["constraint_margins", "sensing_mode", "success",
                                       "collisions", "smoothness", "faults", "plant",
                                       "efficiency"]
    assert base["plant"] == {"model": "ideal"}
    assert base["faults"] == {"active": False, "events": 0, "by_fault": {}}
    assert list(base["smoothness"]) == ["leader", "1", "2"]
    assert base["sensing_mode"] == "camera"
    assert list(base["constraint_violations"]) == [
        "obstacle_distance", "link_distance", "robot_distance", "formation_scale",
        "sensor_range", "velocity", "scalable"]
    assert list(base["controller_step_us"]) == ["leader_mean", "leader_std", "follower_mean",
                                                "follower_std"]
    assert list(base["perception_ms"]) == ["render_mean", "detect_mean"]
    assert list(base["leader"]) == ["min_obstacle_distance_m", "max_abs_v_mps",
                                    "max_abs_omega_radps", "wait_fraction", "longest_stand_s",
                                    "final_belief_error_m"]
    assert base["leader"]["final_belief_error_m"] == 0.0
    assert list(base["followers"]) == ["1", "2"]
    for f in base["followers"].values():
        # DESIGN keys in order, then the documented ground-truth extension.
        assert list(f) == DESIGN_FOLLOWER + [
            "true_tracking_error_rms_m", "true_final_tracking_error_m", "loss_causes",
            "belief_coverage_90", "belief_coverage_steps", "belief_singular_steps",
            "belief_error_rms_m", "error_vs_outage"]
        assert list(f["process_fraction"]) == ["normal", "transition", "preservation"]


def test_run_level_values(base):
    assert base["scenario"] == "synthetic" and base["seed"] == 7
    assert base["goal_reached"] is True
    assert base["time_to_goal_s"] == pytest.approx(15.4)      # leader x = 7.7 >= 8 - 0.31
    assert base["sim_time_s"] == pytest.approx(19.9)
    assert base["wall_time_s"] == 10.0
    assert base["real_time_factor"] == pytest.approx(1.99)
    assert base["steps"] == 200 and base["camera_frames"] == 400
    assert base["tag_loss_rate"] == pytest.approx((8 + 3 + 50) / 400)
    assert base["controller_step_us"] == pytest.approx(
        {"leader_mean": 2.0, "leader_std": math.sqrt(2 / 3), "follower_mean": 5.0,
         "follower_std": 1.0})
    assert base["perception_ms"] == pytest.approx({"render_mean": 5.5, "detect_mean": 2.0})


def test_violation_counts(base):
    assert base["constraint_violations"] == {
        "obstacle_distance": 0, "link_distance": 0,
        "robot_distance": 5,        # F1 squeezed to 0.3 m from F2 on steps 30..34
        "formation_scale": 7,       # the squeeze (0.15 < r-) and the stretch (1.456 > r+)
        "sensor_range": 0,
        "velocity": 5,              # F1 fast x3, leader spin, F2 spin
        "scalable": 3,              # step 80 (8.24 > 8) and the stretch (9.64 > 8)
    }


def test_geometry_values(base):
    f1, f2 = base["followers"]["1"], base["followers"]["2"]
    # The cylinder at (5, 2.5), r 0.5 passes 2.0 m from L, 3.0 m from F1, 1.0 m from F2.
    assert base["leader"]["min_obstacle_distance_m"] == pytest.approx(2.0)
    assert f1["min_obstacle_distance_m"] == pytest.approx(3.0)
    assert f2["min_obstacle_distance_m"] == pytest.approx(1.0)
    # Both followers' polygon edges reach F2's position: 1.0 m.
    assert f1["min_link_distance_m"] == pytest.approx(1.0)
    assert f2["min_link_distance_m"] == pytest.approx(1.0)
    assert f1["min_robot_distance_m"] == pytest.approx(0.3)
    assert f2["min_robot_distance_m"] == pytest.approx(0.3)
    assert f1["max_robot_distance_m"] == pytest.approx(2.8)
    assert f2["max_robot_distance_m"] == pytest.approx(2.8)
    # Payload: lowest while F1 is squeezed (step 30: L (1.5, 0), F1 (0.5, 0.7), F2 (0.5, 1)):
    # centroid (5/6, 1.7/3); L is farthest, R = hypot(2/3, 1.7/3).
    lean = math.hypot(2 / 3, 1.7 / 3) - 0.3
    assert base["min_payload_height_m"] == pytest.approx(1.5 - 0.1 - math.sqrt(0.81 - lean**2))


def test_velocity_tracking_and_process(base):
    f1, f2 = base["followers"]["1"], base["followers"]["2"]
    assert base["leader"]["max_abs_v_mps"] == pytest.approx(0.5)
    # the formation wait: 3 + 40 steps standing, 20 at half speed; the longest stand 40
    assert base["leader"]["wait_fraction"] == pytest.approx(63 / synthetic.T)
    assert base["leader"]["longest_stand_s"] == pytest.approx(40 * synthetic.DT)
    assert base["leader"]["max_abs_omega_radps"] == pytest.approx(2.0)
    assert (f1["max_abs_v_mps"], f1["max_abs_omega_radps"]) == pytest.approx((2.0, 0.0))
    assert (f2["max_abs_v_mps"], f2["max_abs_omega_radps"]) == pytest.approx((0.5, 2.5))
    assert f1["tracking_error_rms_m"] == pytest.approx(math.sqrt(0.125))
    assert f1["final_tracking_error_m"] == pytest.approx(0.0)
    assert f2["tracking_error_rms_m"] == pytest.approx(0.1)
    assert f2["final_tracking_error_m"] == pytest.approx(0.1)
    assert (f1["true_tracking_error_rms_m"], f1["true_final_tracking_error_m"]) == \
        pytest.approx((1.0, 1.0))
    assert (f2["true_tracking_error_rms_m"], f2["true_final_tracking_error_m"]) == \
        pytest.approx((0.2, 0.2))
    assert f1["process_fraction"] == pytest.approx(
        {"normal": 0.75, "transition": 0.1, "preservation": 0.15})
    assert f2["process_fraction"] == pytest.approx(
        {"normal": 1.0, "transition": 0.0, "preservation": 0.0})


def test_camera_values(base):
    f1, f2 = base["followers"]["1"], base["followers"]["2"]
    assert f1["tag_loss_rate"] == pytest.approx(11 / 200)
    assert f1["longest_tag_loss_s"] == pytest.approx(0.8)
    assert f2["tag_loss_rate"] == pytest.approx(0.25)
    assert f2["longest_tag_loss_s"] == pytest.approx(5.0)
    assert f1["pose_error_rms_m"] == pytest.approx(0.05)
    assert f1["heading_error_rms_rad"] == pytest.approx(0.1)
    assert f2["pose_error_rms_m"] == pytest.approx(0.02)
    assert f2["heading_error_rms_rad"] == pytest.approx(0.05, abs=1e-6)  # wraps; 6 dp


def test_margins(base):
    m = base["constraint_margins"]
    assert m["obstacle_distance"] == pytest.approx(
        {"worst_m": 1.0, "bound_m": 0.5, "margin_m": 0.5})
    assert m["link_distance"] == pytest.approx({"worst_m": 1.0, "bound_m": 0.4, "margin_m": 0.6})
    assert m["robot_distance"] == pytest.approx(
        {"worst_m": 0.3, "bound_m": 0.4, "margin_m": -0.1})
    assert m["sensor_range"] == pytest.approx({"worst_m": 2.8, "bound_m": 10.0, "margin_m": 7.2})
    hi = math.hypot(1.0, 1.8) / math.sqrt(2)
    assert m["formation_scale"] == pytest.approx(
        {"min_ratio": 0.15, "max_ratio": hi, "r_minus": 0.3, "r_plus": 1.2,
         "margin": 1.2 - hi})
    assert m["velocity"] == pytest.approx(
        {"max_abs_v_mps": 2.0, "v_bar_mps": 1.8, "margin_v_mps": -0.2,
         "max_abs_omega_radps": 2.5, "omega_bar_radps": 1.8, "margin_omega_radps": -0.7})
    s1, s2 = m["scalable"].values()
    assert s1 == pytest.approx({"min_value": 3.24, "max_value": 3.24 + 2.5 * 2.0,
                                "lower": -math.inf, "upper": 8.0, "margin": 8 - 8.24})
    assert (s2["min_value"], s2["max_value"]) == pytest.approx((1.8 + 0.09, 1.8 + 2.8**2))
    assert m["payload_height"]["bound_m"] == 0.1


def test_obstacle_and_link_violations(tmp_path):
    # d_o = 1.2: F2 (y = 1) is within 1.2 m of the cylinder while |x2 - 5| < 0.8, i.e.
    # steps 105..135; d_l = 1.1: while |x2 - 5| < sqrt(1.6^2 - 1.5^2), steps 109..131.
    sc = synthetic.scenario(preservation=PreservationConfig(d_o_m=1.2, d_l_m=1.1))
    run = synthetic.write_run(tmp_path / "run")
    s = summarize(run, sc, {})
    assert s["constraint_violations"]["obstacle_distance"] == 31
    assert s["constraint_violations"]["link_distance"] == 23
    assert s["constraint_margins"]["obstacle_distance"]["margin_m"] == pytest.approx(-0.2)
    # Nothing the logs cannot tell: null-able fields are NaN.
    assert math.isnan(s["wall_time_s"]) and math.isnan(s["real_time_factor"])
    assert math.isnan(s["controller_step_us"]["leader_mean"])


def test_goal_not_reached_and_no_camera(tmp_path):
    sc = synthetic.scenario(goal=dataclasses.replace(synthetic.scenario().goal, x_m=50.0))
    run = tmp_path / "run"
    with RunWriter(run) as rw:
        for k in range(3):
            rw.log_row(t_s=0.1 * k, robot="leader", x_m=0.0, y_m=0.0, v_mps=0.0,
                       omega_radps=0.0, process="leader")
            for f, y in (("f1", -1.0), ("f2", 1.0)):
                rw.log_row(t_s=0.1 * k, robot=f, x_m=-1.0, y_m=y, v_mps=0.0, omega_radps=0.0,
                           process="normal")
        rw.finish()
    (run / "camera.csv").unlink()
    (run / "timing.csv").unlink()
    s = summarize(run, sc, {"wall_time_s": 0.0})
    assert s["goal_reached"] is False and math.isnan(s["time_to_goal_s"])
    assert s["camera_frames"] == 0 and math.isnan(s["tag_loss_rate"])
    assert math.isnan(s["followers"]["1"]["tracking_error_rms_m"])
    assert math.isnan(s["followers"]["1"]["true_tracking_error_rms_m"])
    assert math.isnan(s["real_time_factor"])


def test_unknown_extra_key_is_an_error(tmp_path):
    run = synthetic.write_run(tmp_path / "run")
    with pytest.raises(ValueError, match="wall_tim"):
        summarize(run, synthetic.scenario(), {"wall_tim": 1.0})


def test_summary_json_round_trip_and_lines(tmp_path, base):
    run = tmp_path / "run"
    with RunWriter(run) as rw:
        rw.write_summary(base)
    back = json.loads((run / "summary.json").read_text())
    assert list(back) == list(base)
    assert back["constraint_margins"]["scalable"]["v_bar^2 + |omega| dist <= 8"]["lower"] is None
    for summary in (base, back):
        lines = format_summary_lines(summary)
        text = "\n".join(lines)
        assert "goal reached at t = 15.40 s" in text
        assert "15.2 %" in text and "F1 5.5 %" in text and "F2 25.0 %" in text
        assert "real-time factor 1.99x" in text
        assert "collisions: 0; success: no" in text
        assert "omega sign changes per s: L 0.00, F1 0.00, F2 0.00; period-2" in text
        assert "(2b) obstacle distance: min 1.000 m vs d_o 0.500 m, margin +0.500 m" in text
        assert "(2c) robot distance: min 0.300 m vs rho_c 0.400 m, margin -0.100 m; 5" in text
        assert all(isinstance(x, str) and "\n" not in x for x in lines)


def test_read_log_layout(tmp_path):
    run = synthetic.write_run(tmp_path / "run")
    log = read_log(run / "log.csv")
    assert log.robots == ("leader", "f1", "f2")
    assert log.xy.shape == (200, 3, 2)
    np.testing.assert_allclose(log.xy[120, 2], [5.0, 1.0])
    assert log["process"][160, 1] == "transition"


def _clean_trajectory() -> synthetic.Trajectory:
    """The synthetic run without its injected violations."""
    traj = synthetic.trajectory()
    traj.v[:] = 0.5
    traj.omega[:] = 0.0
    traj.xy[:, 1, 1], traj.xy[:, 2, 1] = -1.0, 1.0
    return traj


def test_success_and_collisions(tmp_path):
    run = synthetic.write_run(tmp_path / "run", _clean_trajectory())
    s = summarize(run, synthetic.scenario(), {})
    assert not any(s["constraint_violations"].values()) and s["goal_reached"]
    assert s["success"] is True
    assert s["collisions"] == {"count": 0, "robots": {"leader": 0, "1": 0, "2": 0},
                               "first_t_s": None, "events": []}
    with open(run / "collisions.csv", "a", encoding="utf-8") as fh:
        fh.write("1.000000,f1,obstacle:0,-0.010000\n2.500000,leader,f2,-0.020000\n")
    s = summarize(run, synthetic.scenario(), {})
    assert s["success"] is False
    c = s["collisions"]
    assert c["count"] == 2 and c["first_t_s"] == 1.0
    assert c["robots"] == {"leader": 1, "1": 1, "2": 1}   # a robot pair counts for both
    assert c["events"] == [
        {"t_s": 1.0, "robot": "f1", "other": "obstacle:0", "distance_m": -0.01,
         "by_person": False},
        {"t_s": 2.5, "robot": "leader", "other": "f2", "distance_m": -0.02,
         "by_person": False}]  # a file from before people has no by_person column
    (run / "collisions.csv").unlink()   # a run directory from before collisions.csv
    assert summarize(run, synthetic.scenario(), {})["collisions"]["count"] == 0


def test_violations_alone_fail_a_run(base):
    assert base["goal_reached"] and base["collisions"]["count"] == 0
    assert base["success"] is False


def test_smoothness_of_the_synthetic_run(base):
    sm = base["smoothness"]
    # the leader's omega is 0 but one -2.0 spike (step 100): no reversal, no run
    assert sm["leader"]["omega_sign_changes_per_s"] == 0.0
    assert sm["leader"]["mean_abs_domega_radps"] == pytest.approx(2 * 2.0 / 199)
    # F1's v: 0.5, three steps of 2.0, 0.5: |dv| 1.5 twice over 199 steps
    assert sm["1"]["mean_abs_dv_mps"] == pytest.approx(3.0 / 199)
    assert sm["1"]["period2"] is False and sm["1"]["period2_longest_steps"] == 1
