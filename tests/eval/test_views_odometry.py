"""The odometry pose in the plots: ``trajectories.png`` draws each robot's odometry path
dashed beside its true one, and ``odometry_error.png`` is written, only where log.csv has
the drive plant's columns (synthetic data with a known offset: fast)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.eval.rundir.read import read_log
from vision_transport.eval.views import plots
from vision_transport.eval.views.odometry import has_odometry, odometry_errors
from vision_transport.eval.views.plots import make_plots

from . import synthetic
from .plant_log import ODOM_OFFSET, add_plant_columns
from .test_plots import EXPECTED


@pytest.fixture
def figures(monkeypatch):
    """file name -> the matplotlib Figure make_plots saved under it."""
    saved = {}
    original = plots.save_figure

    def save(fig, path, sensing):
        saved[path.name] = fig
        return original(fig, path, sensing)

    monkeypatch.setattr(plots, "save_figure", save)
    monkeypatch.setattr("vision_transport.eval.views.odometry_plots.save_figure", save)
    return saved


def _dashed_lines(fig) -> list:
    (ax,) = fig.axes
    return [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]


def test_ideal_plant_has_neither_odometry_path_nor_figure(tmp_path, figures):
    run = synthetic.write_run(tmp_path / "run")
    assert not has_odometry(read_log(run / "log.csv"))
    paths = make_plots(run, synthetic.scenario())
    assert [p.name for p in paths] == EXPECTED
    assert not (run / "plots" / "odometry_error.png").exists()
    assert _dashed_lines(figures["trajectories.png"]) == []


def test_drive_plant_draws_odometry_paths_and_its_error(tmp_path, figures):
    run = synthetic.write_run(tmp_path / "run")
    add_plant_columns(run / "log.csv")
    log = read_log(run / "log.csv")
    paths = make_plots(run, synthetic.scenario())
    assert [p.name for p in paths] == EXPECTED + ["odometry_error.png"]
    assert paths[-1].stat().st_size > 5000
    dashed = _dashed_lines(figures["trajectories.png"])
    assert len(dashed) == len(log.robots)
    for k, line in enumerate(dashed):
        np.testing.assert_allclose(line.get_xdata(), log["x_m"][:, k] + ODOM_OFFSET[0],
                                   atol=1e-6)
        np.testing.assert_allclose(line.get_ydata(), log["y_m"][:, k] + ODOM_OFFSET[1],
                                   atol=1e-6)
    fig = figures["odometry_error.png"]
    assert len(fig.axes) == 2  # no cut: position and heading error only
    pos, heading = (ax.get_lines() for ax in fig.axes)
    assert len(pos) == len(log.robots)
    assert np.allclose(pos[0].get_ydata(), math.hypot(*ODOM_OFFSET[:2]), atol=2e-6)
    assert np.allclose(heading[0].get_ydata(), ODOM_OFFSET[2], atol=2e-6)
    assert fig.axes[-1].get_xlabel() == "t (s)"


def test_a_wheel_speed_cut_adds_its_panels(tmp_path, figures):
    run = synthetic.write_run(tmp_path / "run")
    add_plant_columns(run / "log.csv",
                      cut=lambda t, robot: (0.1, 0.2) if robot == "f2" and t > 5 else (0, 0))
    make_plots(run, synthetic.scenario())
    fig = figures["odometry_error.png"]
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "position error (m)", "heading error (rad)", "cut of v (m/s)",
        r"cut of $\omega$ (rad/s)"]
    cut_v = fig.axes[2].get_lines()[2].get_ydata()  # F2
    t = fig.axes[2].get_lines()[2].get_xdata()
    np.testing.assert_allclose(cut_v, np.where(t > 5, 0.1, 0.0))


def test_heading_error_wraps():
    class Log:
        columns = dict(x_m=np.zeros((3, 1)), y_m=np.zeros((3, 1)),
                       theta_rad=np.array([[3.1], [-3.1], [0.0]]),
                       odom_x_m=np.zeros((3, 1)), odom_y_m=np.ones((3, 1)),
                       odom_theta_rad=np.array([[-3.1], [3.1], [2 * math.pi]]))

        def __getitem__(self, name):
            return self.columns[name]

    pos, heading = odometry_errors(Log())
    np.testing.assert_allclose(pos, 1.0)
    np.testing.assert_allclose(heading[:, 0], [2 * math.pi - 6.2, 6.2 - 2 * math.pi, 0.0],
                               atol=1e-12)
