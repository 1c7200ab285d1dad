"""One log schema: the writer's headers, the reader, the metrics and the plots all use
the columns of ``vision_transport.eval.rundir.schema``."""

from __future__ import annotations

import csv
import math

import pytest

from vision_transport.control.constraint_set import KINDS
from vision_transport.control.leader import PROCESS_LEADER
from vision_transport.control.preservation import PROCESSES
from vision_transport.eval.metrics import run_data, timing
from vision_transport.eval.metrics import summary as metrics
from vision_transport.eval.rundir import read as logs
from vision_transport.eval.rundir import schema
from vision_transport.eval.rundir.writer import RunWriter, format_cell
from vision_transport.eval.views import plots

from . import synthetic


class RecordingColumns(dict):
    """A column dict that remembers every column name asked for (item or ``in``)."""

    def __init__(self, data, seen: set[str]):
        super().__init__(data)
        self.seen = seen

    def __getitem__(self, key):
        self.seen.add(key)
        return super().__getitem__(key)

    def __contains__(self, key):
        self.seen.add(key)
        return super().__contains__(key)

    def get(self, key, default=None):
        self.seen.add(key)
        return super().get(key, default)


def _recording_readers(monkeypatch, module, seen: dict[str, set[str]]) -> None:
    """Make ``module``'s read_log / read_camera hand out recording column dicts."""

    def read_log(path, n_followers=None):
        log = logs.read_log(path, n_followers)
        return logs.RunLog(t_s=log.t_s, robots=log.robots,
                           columns=RecordingColumns(log.columns, seen["log"]))

    def read_camera(path):
        return RecordingColumns(logs.read_camera(path), seen["camera"])

    monkeypatch.setattr(module, "read_log", read_log)
    monkeypatch.setattr(module, "read_camera", read_camera)


@pytest.fixture
def run(tmp_path):
    return synthetic.write_run(tmp_path / "run")


def test_column_tuples_are_consistent():
    assert schema.LOG_COLUMNS == schema.DESIGN_LOG_COLUMNS + schema.EXTRA_LOG_COLUMNS
    assert set(schema.TRACKING_ERROR_COLUMNS) <= set(schema.DESIGN_LOG_COLUMNS)
    assert schema.EXTRA_LOG_COLUMNS == (schema.CONSTRAINT_VELOCITY_COLUMNS
                                        + schema.TRUE_TRACKING_ERROR_COLUMNS
                                        + schema.BELIEF_COLUMNS
                                        + schema.LEADER_WAIT_COLUMNS)
    assert set(schema.CAMERA_TIMING_COLUMNS) <= set(schema.CAMERA_COLUMNS)
    assert set(schema.CAMERA_TIMING_COLUMNS) <= set(schema.TIMING_COLUMNS)
    for columns in (schema.LOG_COLUMNS, schema.CAMERA_COLUMNS, schema.TIMING_COLUMNS,
                    schema.SENSING_COLUMNS):
        assert len(set(columns)) == len(columns)
    every = (set(schema.LOG_COLUMNS) | set(schema.CAMERA_COLUMNS)
             | set(schema.TIMING_COLUMNS) | set(schema.COLLISION_COLUMNS)
             | set(schema.FAULT_COLUMNS) | set(schema.BELIEF_CSV_COLUMNS))
    assert set(schema.COLUMN_FORMATS) <= every
    assert every >= schema.ROBOT_COLUMNS
    assert dict(schema.STREAMED_FILES) == {"log.csv": schema.LOG_COLUMNS,
                                           "camera.csv": schema.CAMERA_COLUMNS,
                                           "timing.csv": schema.TIMING_COLUMNS,
                                           "collisions.csv": schema.COLLISION_COLUMNS,
                                           "faults.csv": schema.FAULT_COLUMNS,
                                           "belief.csv": schema.BELIEF_CSV_COLUMNS}


def test_names_come_from_the_control_package():
    assert (*PROCESSES, PROCESS_LEADER) == schema.LOG_PROCESSES
    assert metrics.CONSTRAINT_KEYS == KINDS


def test_robot_names_round_trip():
    assert [schema.robot_name(k) for k in range(3)] == ["leader", "f1", "f2"]
    assert [schema.follower_number(s) for s in ("f1", "F12", "3", "4.0")] == [1, 12, 3, 4]


def test_writer_formats_cells_by_the_schema():
    for column in schema.LOG_COLUMNS + schema.CAMERA_COLUMNS + schema.TIMING_COLUMNS:
        kind = schema.column_format(column)
        if kind == schema.TEXT:
            assert format_cell(column, "f1") == "f1"
        elif kind == schema.INT:
            assert format_cell(column, 3.0) == "3"
        elif kind == schema.MS:
            assert format_cell(column, 1.0) == "1." + "0" * schema.MS_DIGITS
        else:
            assert kind == schema.FLOAT
            assert format_cell(column, 1.0) == "1." + "0" * schema.FLOAT_DIGITS


def test_writer_headers_are_the_schema_columns(run):
    for name, columns in schema.STREAMED_FILES.items():
        with open(run / name, newline="") as fh:
            assert tuple(next(csv.reader(fh))) == columns, name
    with RunWriter(run.parent / "empty") as rw:
        rw.finish()
    assert ((run.parent / "empty" / schema.LOG_NAME).read_text()
            == ",".join(schema.LOG_COLUMNS) + "\n")


def test_reader_returns_the_schema_columns(run):
    log = logs.read_log(run / schema.LOG_NAME)
    assert tuple(log.columns) == tuple(c for c in schema.LOG_COLUMNS
                                       if c not in ("t_s", "robot"))
    assert log.robots == ("leader", "f1", "f2")
    camera = logs.read_camera(run / schema.CAMERA_NAME)
    assert tuple(camera) == schema.CAMERA_COLUMNS
    assert tuple(logs.read_csv_columns(run / schema.TIMING_NAME)) == schema.TIMING_COLUMNS
    for name, values in logs.read_csv_columns(run / schema.LOG_NAME).items():
        assert (values.dtype.kind == "U") == schema.read_as_text(name), name


def test_metrics_read_only_schema_columns(run, monkeypatch):
    seen = {"log": set(), "camera": set(), "timing": set()}
    _recording_readers(monkeypatch, run_data, seen)
    monkeypatch.setattr(timing, "read_csv_columns", lambda path: RecordingColumns(
        logs.read_csv_columns(path), seen["timing"]))
    summary = metrics.summarize(run, synthetic.scenario(), {})
    assert seen["log"] <= set(schema.LOG_COLUMNS)
    assert seen["camera"] <= set(schema.CAMERA_COLUMNS)
    assert seen["timing"] <= set(schema.TIMING_COLUMNS)
    # the ground-truth extension columns were there and used
    assert {"true_xe_m", "true_ye_m", "process", "x_m", "y_m"} <= seen["log"]
    assert {"detected", "est_x_m", "true_theta_rad"} <= seen["camera"]
    assert {"render_ms", "detect_ms"} <= seen["timing"]
    assert not math.isnan(summary["followers"]["1"]["true_tracking_error_rms_m"])


def test_plots_read_only_schema_columns(run, monkeypatch):
    seen = {"log": set(), "camera": set()}
    _recording_readers(monkeypatch, plots, seen)
    plots.make_plots(run, synthetic.scenario())
    # the drive plant's columns are looked for (absent here: an ideal-plant log)
    assert seen["log"] <= set(schema.LOG_COLUMNS) | set(schema.PLANT_LOG_COLUMNS)
    assert seen["camera"] <= set(schema.CAMERA_COLUMNS)
    # every extension column is drawn (the tracking and constraint-velocity figures)
    assert set(schema.EXTRA_LOG_COLUMNS) <= seen["log"]
    assert {"pan_rad", "rho_o_m", "rho_l_m", "process"} <= seen["log"]
    assert {"delta_rad", "detected", "follower"} <= seen["camera"]
