"""The ``odometry_drift`` and ``motor_stop`` faults in the plant: a drift changes its
robot's true radii and track and nothing else, a stall zeroes its wheels' torque; the
removed ``[faults]`` odometry keys and old scenario.toml files that still carry them."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import tomli_w

from vision_transport.config import dump_toml, load_scenario, to_dict
from vision_transport.config.presets import data_overrides
from vision_transport.errors import ConfigError
from vision_transport.sim.faults import FaultInjector
from vision_transport.sim.plant import DiffDrivePlant, Plant
from vision_transport.sim.simulation import Simulation
from vision_transport.studies.tasks import finished_summary

NAMES = ("leader", "f1", "f2")
DT = 0.05
SMALL = ["plant.model=ideal", "plant.leader_fix=none", "camera.width_px=160",
         "camera.height_px=120", "scenario.duration_s=3.0"]


def _intervals(*items: dict) -> str:
    return data_overrides({"faults": {"intervals": list(items)}})[0]


def _drift(robot: str, start: float = 1.0, end: float = 2.0, **errors: float) -> dict:
    errors = errors or {"left_radius_error": -0.02, "right_radius_error": 0.02}
    return {"kind": "odometry_drift", "robot": robot, "start_s": start, "end_s": end,
            **errors}


class _Leader:
    """The leader's software as the plant sees it: it dead-reckons what it is told."""

    def __init__(self) -> None:
        self.odom = np.zeros(3)
        self.told: list[tuple[float, float] | None] = []

    def integrate(self, dt_s: float) -> None:
        self.told.append(None)          # the ideal plant: its command is its odometry

    def integrate_odometry(self, v: float, w: float, dt_s: float) -> None:
        self.told.append((v, w))

    def absolute_fix(self, fix: np.ndarray) -> None:
        raise AssertionError("no fix in these tests")


class _Follower:
    def __init__(self) -> None:
        self.pan_rad = 0.0
        self.told: list[tuple[float, float]] = []

    def odometry(self, v: float, w: float) -> None:
        self.told.append((v, w))

    def integrate(self, rate: float, dt_s: float) -> None:
        self.pan_rad += rate * dt_s


def _drive(model: str, *faults: dict, steps: int = 60, v: float = 0.5, w: float = 0.1):
    """The plant of ``model`` driven open loop: every robot commanded (v, w) for
    ``steps`` steps. Returns (true poses (steps + 1, 3, 3), leader, followers, plant)."""
    extra = [f"plant.model={model}"] + ([_intervals(*faults)] if faults else [])
    sc = load_scenario("paper-experiment", [*SMALL, *extra])
    inj = FaultInjector(sc, np.random.SeedSequence(1), NAMES) if sc.faults.active else None
    leader, followers = _Leader(), [_Follower(), _Follower()]
    poses = np.array([[0.0, 0.0, 0.0], [-1.0, -0.5, 0.0], [-1.0, 0.5, 0.0]])
    if model == "ideal":
        plant = Plant(NAMES, DT, leader, followers, inj, sc.plant)
    else:
        plant = DiffDrivePlant(sc, NAMES, DT, leader, followers, inj, poses,
                               np.random.SeedSequence(7))
    lead = SimpleNamespace(command=SimpleNamespace(v_mps=v, omega_radps=w))
    fol = [SimpleNamespace(v_mps=v, omega_radps=w, pan_rate_radps=0.0)] * 2
    out = [poses]
    for k in range(steps):
        out.append(plant.act(out[-1], k * DT, lead, fol, ()))
    return np.array(out), leader, followers, plant


def _step_turns(path: np.ndarray) -> np.ndarray:
    return np.diff(np.unwrap(path[:, 2]))


@pytest.mark.parametrize("model", ["ideal", "diff_drive"])
@pytest.mark.parametrize("robot", ["leader", "f1"])
def test_a_drift_moves_only_its_robot_and_only_in_its_interval(model, robot):
    clean, lc, fc, _ = _drive(model)
    drift, ld, fd, _ = _drive(model, _drift(robot))
    r = NAMES.index(robot)
    for other in set(range(3)) - {r}:
        assert np.array_equal(clean[:, other], drift[:, other])
    # Up to the interval's start (t = 1 s: the step from index 20) nothing differs.
    assert np.array_equal(clean[:21, r], drift[:21, r])
    assert not np.array_equal(clean[21, r], drift[21, r])
    # Inside it the robot turns left faster: the right wheel is the larger by 4 %, about
    # 0.04 v / b = 0.07 rad/s more than commanded (diff_drive: about its calibration).
    extra = _step_turns(drift[:, r])[22:40] - _step_turns(clean[:, r])[22:40]
    assert np.mean(extra) / DT == pytest.approx(0.04 * 0.5 / 0.287, rel=0.1)
    # Its odometry does not know: the same readings with and without the drift.
    assert lc.told == ld.told and [f.told for f in fc] == [f.told for f in fd]
    if model == "ideal":
        # After the interval (t >= 2 s) the motion is the command's again, exactly.
        assert np.allclose(_step_turns(drift[:, r])[41:], 0.1 * DT, rtol=0, atol=1e-12)
        step = np.hypot(*np.diff(drift[41:, r, :2], axis=0).T)
        assert np.allclose(step, 0.5 * DT * np.sinc(0.1 * DT / 2 / math.pi), atol=1e-12)


def test_a_drift_scales_the_drawn_calibration_and_the_mean_radius_the_distance():
    _, _, _, plant = _drive("diff_drive", _drift("f2", 0.0, 10.0, track_error=0.1),
                            steps=1)
    clean, _, _, _ = _drive("diff_drive", w=0.4)
    wide, _, _, _ = _drive("diff_drive", _drift("f2", 0.0, 10.0, track_error=0.1), w=0.4)
    # A 10 % wider track turns 1/1.1 as fast on the same wheels.
    turn_clean, turn_wide = _step_turns(clean[:, 2])[10:], _step_turns(wide[:, 2])[10:]
    assert np.mean(turn_wide) / np.mean(turn_clean) == pytest.approx(1 / 1.1, rel=0.02)
    assert plant.calibrations[2].track_m != 0.287          # the drawn one is kept
    far, _, _, _ = _drive("ideal", _drift("f1", 0.0, 10.0, left_radius_error=0.05,
                                          right_radius_error=0.05), w=0.0)
    assert far[-1, 1, 0] - far[0, 1, 0] == pytest.approx(1.05 * 0.5 * 60 * DT, rel=1e-9)


def test_all_drifts_every_follower_and_not_the_leader():
    sc = load_scenario("paper-experiment", [*SMALL, _intervals(_drift("all"))])
    inj = FaultInjector(sc, np.random.SeedSequence(0), NAMES)
    assert inj.geometry_scale("leader", 1.5) is None
    assert inj.geometry_scale("f1", 1.5) == inj.geometry_scale("f2", 1.5) == (0.98, 1.02, 1.0)
    assert inj.geometry_scale("f1", 0.99) is None and inj.geometry_scale("f1", 2.0) is None
    assert [e for e in inj.transitions(1.0)] == [("odometry_drift", "f1", "start"),
                                                 ("odometry_drift", "f2", "start")]


def test_motor_stop_coasts_the_wheels_to_a_stop_leader_included():
    stop = {"kind": "motor_stop", "robot": "leader", "start_s": 1.0, "end_s": 2.0}
    path, leader, _, _ = _drive("diff_drive", stop, w=0.0, steps=40)
    step = np.hypot(*np.diff(path[:, 0, :2], axis=0).T)
    assert step[19] == pytest.approx(0.5 * DT, rel=0.2)    # full speed (and slip) before
    assert 0.0 < step[20] < step[19]                        # the wheels coast down...
    assert np.all(step[27:40] < 0.01 * step[19])           # ...stopped within 0.35 s
    _, _, _, plant = _drive("diff_drive", stop, w=0.0, steps=40)
    assert np.abs(plant._states[0].speed).max() < 1e-6 * 0.5 / 0.033
    path, leader, _, _ = _drive("diff_drive", stop, w=0.0)
    step = np.hypot(*np.diff(path[:, 0, :2], axis=0).T)
    assert step[45] > 0.0 and leader.told[-1][0] > 0.4      # and drive again after
    assert leader.told[30:40] == [(0.0, 0.0)] * 10             # its encoders say so
    ideal, leader, _, _ = _drive("ideal", stop, w=0.0)
    assert np.ptp(ideal[21:41, 0], axis=0).max() == 0.0      # the ideal plant: no motion
    assert leader.told[20:40] == [(0.0, 0.0)] * 20 and leader.told[40] is None


def test_the_leaders_estimate_drifts_from_the_truth_it_does_not_see():
    """Closed loop, the ideal plant: the leader dead-reckons its commands, so without a
    fault its estimate is its true pose, and with a drift on it the two part."""

    def gap(*extra):
        with Simulation(load_scenario("paper-experiment", [*SMALL, *extra])) as sim:
            while not sim.done:
                sim.step()
            return float(np.hypot(*(sim._leader.odom[:2] - sim.truth.poses[0, :2])))

    assert gap() < 1e-9
    assert gap(_intervals(_drift("leader", 0.0, 10.0, left_radius_error=-0.1,
                                 right_radius_error=0.1))) > 0.02


# -- configuration ---------------------------------------------------------------------


@pytest.mark.parametrize("key,value", [("odometry_robot", '"f1"'),
                                       ("odometry_scale_error", "0.05"),
                                       ("odometry_heading_bias_radps", "0.02")])
def test_the_removed_keys_name_their_replacement(key, value):
    with pytest.raises(ConfigError) as err:
        load_scenario("paper-experiment", [f"faults.{key}={value}"])
    assert err.value.key == f"faults.{key}"
    assert "removed" in str(err.value) and 'kind = "odometry_drift"' in str(err.value)
    assert "left_radius_error" in str(err.value)


def test_the_removed_keys_at_their_no_op_values_are_dropped():
    sc = load_scenario("paper-experiment", ["faults.odometry_robot=none",
                                            "faults.odometry_scale_error=0.0",
                                            "faults.odometry_heading_bias_radps=0"])
    assert sc == load_scenario("paper-experiment")


def test_drift_keys_only_on_a_drift_interval_and_robots_that_exist():
    bad = [({"kind": "occlusion", "robot": "f1", "track_error": 0.1},
            "faults.intervals[0].track_error"),
           ({"kind": "odometry_drift", "robot": "f7"}, "faults.intervals[0].robot"),
           ({"kind": "camera_freeze", "robot": "leader"}, "faults.intervals[0].robot"),
           ({"kind": "motor_stop", "robot": "all"}, "faults.intervals[0].robot"),
           ({"kind": "odometry_drift", "robot": "f1", "left_radius_error": 0.6},
            "faults.intervals[0].left_radius_error")]
    for item, key in bad:
        with pytest.raises(ConfigError) as err:
            load_scenario("paper-experiment", [_intervals({"start_s": 0.0, "end_s": 1.0,
                                                          **item})])
        assert err.value.key == key
    load_scenario("paper-experiment", [_intervals(_drift("leader"), {
        "kind": "motor_stop", "robot": "leader", "start_s": 0.0, "end_s": 1.0})])


def _as_written_before(sc, **old: object) -> str:
    """``sc``'s scenario.toml as a run before the removal wrote it: the three odometry
    keys in ``[faults]`` and no drift keys in its intervals."""
    data = to_dict(sc)
    data["faults"].update({"odometry_robot": "none", "odometry_scale_error": 0.0,
                           "odometry_heading_bias_radps": 0.0, **old})
    for iv in data["faults"]["intervals"]:
        for key in ("left_radius_error", "right_radius_error", "track_error"):
            del iv[key]
    return tomli_w.dumps(data)


def test_an_old_run_directory_still_loads_and_resumes(tmp_path):
    stop = {"kind": "motor_stop", "robot": "f1", "start_s": 1.0, "end_s": 2.0}
    sc = load_scenario("paper-experiment", [_intervals(stop)])
    run = tmp_path / "run"
    run.mkdir()
    (run / "scenario.toml").write_text(_as_written_before(sc), encoding="utf-8")
    (run / "summary.json").write_text('{"warnings": []}', encoding="utf-8")
    assert load_scenario(str(run / "scenario.toml")) == sc
    assert finished_summary(run, dump_toml(sc)) == {"warnings": []}
    # Not a run of another scenario, and not one that drifted by the removed keys.
    other = load_scenario("paper-experiment", [_intervals({**stop, "end_s": 3.0})])
    assert finished_summary(run, dump_toml(other)) is None
    (run / "scenario.toml").write_text(
        _as_written_before(sc, odometry_robot="all", odometry_scale_error=0.05),
        encoding="utf-8")
    assert finished_summary(run, dump_toml(sc)) is None
    with pytest.raises(ConfigError, match="odometry_drift"):
        load_scenario(str(run / "scenario.toml"))
