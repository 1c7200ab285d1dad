"""RunWriter and the atomic writers: final names only on success, summary last."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from vision_transport.eval.rundir.schema import CAMERA_COLUMNS, EXTRA_LOG_COLUMNS, LOG_COLUMNS
from vision_transport.eval.rundir.writer import (
    RunWriter,
    atomic_write_text,
    format_cell,
    format_float,
    format_log_row,
)

from . import synthetic

DESIGN_LOG = ("t_s, robot, x_m, y_m, theta_rad, v_mps, omega_radps, process, beta, rho_o_m, "
              "rho_l_m, xe_m, ye_m, thetae_rad, pan_rad")
DESIGN_CAMERA = ("t_s, follower, frame, detected, tag_id, est_x_m, est_y_m, est_theta_rad, "
                 "true_x_m, true_y_m, true_theta_rad, pan_rad, delta_rad, omega_cam_radps, "
                 "render_ms, detect_ms")


def test_column_orders_match_design():
    assert tuple(DESIGN_LOG.split(", ")) == LOG_COLUMNS[:len(DESIGN_LOG.split(", "))]
    design = tuple(DESIGN_CAMERA.split(", "))
    assert CAMERA_COLUMNS[:len(design)] == design
    # extensions after
    assert CAMERA_COLUMNS[len(design):] == ("window_px", "fallback", "loss_cause")


def test_number_formatting_is_fixed():
    assert format_float(1.0) == "1.000000"
    assert format_float(-1e-9) == "0.000000"          # no negative zero
    assert format_float(-0.0) == "0.000000"
    assert format_float(math.inf) == "inf"
    assert format_float(-math.inf) == "-inf"
    assert format_float(math.nan) == ""
    assert format_float(None) == ""
    assert format_cell("render_ms", 1.23456) == "1.235"
    assert format_cell("detected", True) == "1"
    assert format_cell("frame", np.int64(12)) == "12"
    assert format_cell("robot", "f1") == "f1"
    row = format_log_row({"t_s": 0.05, "robot": "leader", "x_m": np.float64(0.1),
                          "process": "leader"})
    assert row == "0.050000,leader,0.100000,,,,,leader,,,,,,," + "," * len(EXTRA_LOG_COLUMNS) + "\n"


def test_bad_rows_are_rejected(tmp_path):
    with RunWriter(tmp_path / "r") as rw:
        with pytest.raises(ValueError, match="unknown column"):
            rw.log_row(t_s=0.0, robot="leader", speed=1.0)
        with pytest.raises(ValueError, match="process"):
            rw.log_row(t_s=0.0, robot="f1", process="cruising")
        with pytest.raises(ValueError, match="required"):
            rw.camera_row(frame=0)


def test_success_gives_final_files_and_summary_last(tmp_path):
    run = tmp_path / "run"
    with RunWriter(run) as rw:
        rw.write_scenario("[scenario]\nname = 'x'\n")
        rw.log_row(t_s=0.0, robot="leader", x_m=0.0, process="leader")
        rw.camera_row(t_s=0.0, follower=1, frame=0, detected=False, render_ms=1.0,
                      detect_ms=2.0, pnp_ms=None)
        # Streaming: only the partial files exist until finish().
        assert (run / "log.csv.partial").exists()
        assert not (run / "log.csv").exists()
        rw.finish()
        assert not (run / "summary.json").exists()
        rw.write_summary({"a": 1.0, "b": math.inf, "c": np.float32(0.5), "d": [np.int64(3)]})
    assert sorted(p.name for p in run.iterdir()) == [
        "belief.csv", "camera.csv", "collisions.csv", "faults.csv", "log.csv", "scenario.toml",
        "summary.json", "timing.csv"]
    assert json.loads((run / "summary.json").read_text()) == {"a": 1.0, "b": None, "c": 0.5,
                                                             "d": [3]}
    assert (run / "log.csv").read_text().splitlines()[0] == ",".join(LOG_COLUMNS)
    cam = (run / "camera.csv").read_text().splitlines()
    assert cam[1] == "0.000000,1,0,0,,,,,,,,,,,1.000,2.000,,,"
    assert (run / "timing.csv").read_text().splitlines()[1] == "0.000000,1,0,1.000,2.000,,,,,"


def test_collision_rows(tmp_path):
    run = tmp_path / "run"
    with RunWriter(run) as rw:
        rw.collision_row(t_s=1.25, robot="f2", other="obstacle:3", distance_m=-0.0125)
        rw.collision_row(t_s=2.0, robot="leader", other="f1", distance_m=0.0)
        with pytest.raises(ValueError, match="required"):
            rw.collision_row(t_s=2.0, robot="leader", distance_m=0.0)
        with pytest.raises(ValueError, match="unknown column"):
            rw.collision_row(t_s=2.0, robot="leader", other="f1", depth=0.0)
        assert not (run / "collisions.csv").exists()   # streamed to the partial file
    assert (run / "collisions.csv").read_text().splitlines() == [
        "t_s,robot,other,distance_m,by_person", "1.250000,f2,obstacle:3,-0.012500,",
        "2.000000,leader,f1,0.000000,"]


def test_exception_leaves_no_summary_and_no_csv(tmp_path):
    run = tmp_path / "run"
    with pytest.raises(RuntimeError, match="boom"), RunWriter(run) as rw:
        rw.log_row(t_s=0.0, robot="leader")
        raise RuntimeError("boom")
    assert not list(run.glob("*.csv")) and not list(run.glob("*.partial"))
    assert not (run / "summary.json").exists()

    # Also after finish() and even after the summary: a failure undoes the run.
    with pytest.raises(RuntimeError, match="late"), RunWriter(run) as rw:
        rw.log_row(t_s=0.0, robot="leader")
        rw.finish()
        rw.write_summary({"ok": True})
        raise RuntimeError("late")
    assert not list(run.glob("*.csv")) and not (run / "summary.json").exists()


def test_new_run_removes_stale_summary_and_outputs(tmp_path):
    run = tmp_path / "run"
    with RunWriter(run) as rw:
        rw.log_row(t_s=0.0, robot="leader")
        rw.save_frame(1, 3, np.zeros((4, 5, 3), np.uint8))
        rw.write_summary({"run": 1})
    (run / "plots").mkdir()
    (run / "plots" / "old.png").write_bytes(b"x")
    (run / "notes.txt").write_text("mine")
    with pytest.raises(KeyError), RunWriter(run):
        # The stale summary is gone as soon as the new run starts.
        assert not (run / "summary.json").exists()
        assert not (run / "log.csv").exists()
        assert not (run / "frames" / "f1_000003.png").exists()
        assert not (run / "plots" / "old.png").exists()
        raise KeyError("fail")
    assert not (run / "summary.json").exists()
    assert (run / "notes.txt").read_text() == "mine"   # files not ours are left alone


def test_save_frame_round_trips_rgb(tmp_path):
    rgb = np.zeros((6, 8, 3), np.uint8)
    rgb[..., 0] = 200   # red
    rgb[2, 3] = (10, 20, 30)
    with RunWriter(tmp_path / "r") as rw:
        path = rw.save_frame(2, 17, rgb)
    assert path.name == "f2_000017.png"
    back = cv2.imread(str(path), cv2.IMREAD_COLOR)[:, :, ::-1]
    np.testing.assert_array_equal(back, rgb)
    with RunWriter(tmp_path / "r2") as rw, pytest.raises(ValueError):
        rw.save_frame(1, 0, np.zeros((4, 4), np.uint8))


def test_atomic_write_replaces_whole_file(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write_text(p, "old")
    atomic_write_text(p, "new text")
    assert p.read_text() == "new text"
    assert [q.name for q in tmp_path.iterdir()] == ["a.txt"]   # no temp file left


def test_identical_rows_give_identical_bytes(tmp_path):
    a = synthetic.write_run(tmp_path / "a", record_timing=False, timing_offset_ms=0.0)
    b = synthetic.write_run(tmp_path / "b", record_timing=False, timing_offset_ms=3.7)
    for name in ("log.csv", "camera.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes()
    # Wall-clock timings live in timing.csv, outside the determinism contract.
    assert (a / "timing.csv").read_bytes() != (b / "timing.csv").read_bytes()
    # With record_timing=True camera.csv carries them (and so differs).
    c = synthetic.write_run(tmp_path / "c", record_timing=True, timing_offset_ms=3.7)
    assert (a / "log.csv").read_bytes() == (c / "log.csv").read_bytes()
    assert (a / "camera.csv").read_bytes() != (c / "camera.csv").read_bytes()
