"""The drive plant in the closed loop: the same seed gives the same logs, the plant's
streams shift no other, motor faults stall the wheels, the robots are given their measured
odometry, and the run directory and summary carry the plant."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vision_transport.config import load_scenario
from vision_transport.config.presets import data_overrides
from vision_transport.eval.rundir.read import read_log
from vision_transport.eval.rundir.schema import LOG_COLUMNS, PLANT_LOG_FILE_COLUMNS
from vision_transport.sim.plant import DiffDrivePlant, Plant, run_calibrations
from vision_transport.sim.simulation import Simulation
from vision_transport.studies.run import run_scenario

SMALL = ["camera.width_px=320", "camera.height_px=240", "scenario.duration_s=3.0"]
DRIVE = ["plant.model=diff_drive"]


def _scenario(*extra: str):
    return load_scenario("paper-experiment", [*SMALL, *extra])


def _run(tmp_path, name, *extra):
    summary, run_dir = run_scenario(_scenario(*extra), tmp_path / name, plots=False,
                                    record_timing=False)
    return summary, run_dir


def test_same_seed_same_diff_drive_logs(tmp_path):
    s1, a = _run(tmp_path, "a", *DRIVE)
    _, b = _run(tmp_path, "b", *DRIVE)
    for name in ("log.csv", "camera.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    header = (a / "log.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == PLANT_LOG_FILE_COLUMNS
    log = read_log(a / "log.csv")
    # The robots start where their odometry starts; the drawn geometry is reported.
    assert np.allclose(log["odom_x_m"][0], log["x_m"][0])
    summary = json.loads((a / "summary.json").read_text())
    cals = run_calibrations(_scenario(*DRIVE))
    assert summary["plant"]["model"] == "diff_drive"
    assert summary["plant"]["robots"]["leader"]["track_m"] == pytest.approx(cals[0].track_m)
    assert summary["leader"]["final_belief_error_m"] == pytest.approx(
        float(np.hypot(log["odom_x_m"][-1, 0] - log["x_m"][-1, 0],
                       log["odom_y_m"][-1, 0] - log["y_m"][-1, 0])), abs=1e-5)
    assert s1["leader"]["final_belief_error_m"] > 0.0
    # Another seed draws another calibration.
    other = run_calibrations(_scenario(*DRIVE, "scenario.seed=1"))
    assert other[0] != cals[0]


def test_ideal_run_has_no_plant_columns(tmp_path):
    summary, run_dir = _run(tmp_path, "ideal", "scenario.duration_s=1.0", "plant.model=ideal")
    assert tuple((run_dir / "log.csv").read_text().splitlines()[0].split(",")) == LOG_COLUMNS
    assert summary["plant"] == {"model": "ideal"}
    assert summary["leader"]["final_belief_error_m"] == 0.0


def test_plant_shifts_no_other_stream():
    extra = ["variation.enabled=true", "sensing.mode=ideal"]
    with (Simulation(_scenario(*extra, "plant.model=ideal")) as ideal,
          Simulation(_scenario(*extra, *DRIVE)) as dd):
        assert isinstance(ideal._plant, Plant) and isinstance(dd._plant, DiffDrivePlant)
        assert ideal.initial.as_dict() == dd.initial.as_dict()
        assert dd._plant.calibrations == run_calibrations(dd.scenario)


def _steps(sc):
    with Simulation(sc) as sim:
        out = []
        while not sim.done:
            out.append(sim.step())
    return out


def test_motor_stop_stalls_the_wheels_within_the_lag():
    stop = data_overrides({"faults": {"intervals": [
        {"kind": "motor_stop", "robot": "f1", "start_s": 1.0, "end_s": 3.0}]}})[0]
    steps = _steps(_scenario(*DRIVE, "sensing.mode=ideal", stop))
    t = np.array([s.t_s for s in steps])
    f1 = np.array([s.truth.poses[1] for s in steps])
    moving = np.linalg.norm(np.diff(f1[:, :2], axis=0), axis=1)
    stalled = (t[1:] > 1.5) & (t[1:] < 3.0)  # 1 s + the wheels' ramp and lag
    assert moving[(t[1:] > 0.5) & (t[1:] < 1.0)].max() > 1e-3
    assert moving[stalled].max() < 1e-4
    # Its odometry says so: the odometry pose stands still too.
    odom = np.array([s.drive[1].odom_pose for s in steps])
    assert np.abs(np.diff(odom[:, :2], axis=0))[stalled].max() < 1e-4


def test_followers_predict_with_the_measured_odometry():
    sc = _scenario(*DRIVE, "sensing.mode=ideal", "plant.alpha3=0.01")
    with Simulation(sc) as sim:
        record = None
        for _ in range(30):
            record = sim.step()
        f1 = sim._followers[0]
        held = f1.estimator._v[2:]
    assert record is not None
    # Not the command: the encoders' reading over the step (lag, slip and ticks).
    assert held != (record.followers[0].v_mps, record.followers[0].omega_radps)


def test_leader_fix_bounds_the_belief_error():
    drift = ["plant.alpha1=0.01", "plant.alpha3=0.01", "scenario.duration_s=8.0",
             "sensing.mode=ideal"]
    errors = {}
    for fix in ("none", "absolute"):
        steps = _steps(_scenario(*DRIVE, *drift, f"plant.leader_fix={fix}"))
        last = steps[-1]
        errors[fix] = float(np.hypot(*(np.array(last.drive[0].odom_pose[:2])
                                       - last.truth.poses[0, :2])))
    assert errors["absolute"] < errors["none"]
    assert errors["absolute"] < 0.15


def test_the_followers_hear_the_leaders_own_sigma(tmp_path):
    import csv

    _, run_dir = _run(tmp_path, "heard", *DRIVE, "plant.leader_fix=none")
    with (run_dir / "belief.csv").open() as f:
        heard = [float(r["leader_sigma_m"]) for r in csv.DictReader(f)]
    # Odometry alone: the leader's 1-sigma grows as it drives, and its broadcast says so.
    assert heard[0] == 0.0 and heard[-1] > 0.0
    assert all(b >= a for a, b in zip(heard[::2], heard[2::2], strict=False))
