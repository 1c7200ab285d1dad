"""``run --record`` and ``--video``: what the recording holds, that recording changes no
result, and the video read back (frame count, size, duration)."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from vision_transport.config import load_scenario
from vision_transport.errors import ConfigError
from vision_transport.eval.rundir.read import read_camera, read_log
from vision_transport.eval.rundir.recording import read_frames_csv, read_meta, read_scans
from vision_transport.studies.run import run_scenario

# Dropped frames give lost frames (and frames without an image) in 2 s.
OVERRIDES = ["plant.model=ideal", "scenario.duration_s=2.0", "camera.width_px=320",
             "camera.height_px=240", "faults.camera_drop_rate=0.2"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    sc = load_scenario("paper-experiment", OVERRIDES)
    run_dir = tmp_path_factory.mktemp("rec") / "run"
    summary, _ = run_scenario(sc, out_dir=run_dir, plots=False, record_timing=False,
                              video=True)
    assert summary["video"] == "video.mp4"
    return run_dir


def test_recording_holds_every_exposure_and_scan(recorded):
    frames = read_frames_csv(recorded)
    camera = read_camera(recorded / "camera.csv")
    assert len(frames["t_s"]) == len(camera["t_s"]) > 0
    np.testing.assert_array_equal(frames["follower"], camera["follower"])
    np.testing.assert_array_equal(frames["frame"], camera["frame"])
    np.testing.assert_array_equal(frames["detected"], camera["detected"] == 1)
    assert frames["detected"].any()
    for k in np.flatnonzero(frames["detected"]):
        assert np.all(np.isfinite(frames["corners"][k]))
    assert np.all(np.isnan(frames["corners"][~frames["detected"]]))
    assert (frames["file"] == "").any()  # the dropped frames
    for name in frames["file"][frames["file"] != ""]:
        img = cv2.imread(str(recorded / "record" / name))
        assert img is not None and img.shape == (240, 320, 3)
    log = read_log(recorded / "log.csv")
    scans = read_scans(recorded)
    assert scans["ranges"].shape[:2] == (len(log.t_s), len(log.robots))
    np.testing.assert_allclose(scans["t_s"], log.t_s)
    assert list(scans["robots"]) == list(log.robots)
    meta = read_meta(recorded)
    assert meta["robots"] == list(log.robots) and meta["tag_mounts"]


def test_recorded_corners_are_where_the_tag_was(recorded):
    """The corners kept are the detection's: the tag's true outline, projected, is within
    a few pixels (320x240)."""
    from vision_transport.eval.rundir.recording import RecordedRun
    from vision_transport.perception.visibility import tag_corners_px

    view = RecordedRun(recorded)
    cam, frames = view.camera, view.frames
    checked = 0
    for k in np.flatnonzero(frames["detected"])[:20]:
        c = view.camera_row(int(frames["follower"][k]), int(frames["frame"][k]))
        pose = np.array([cam["true_x_m"][c], cam["true_y_m"][c], cam["true_theta_rad"][c]])
        uv = tag_corners_px(view.cam.K, cam["pan_rad"][c], view.mount_x_m, view.mount_z_m,
                            pose, view.mounts[int(frames["tag_id"][k])], view.tag_size_m,
                            view.cam.dist)
        assert np.max(np.abs(uv - frames["corners"][k])) < 3.0
        checked += 1
    assert checked > 0


def test_recording_changes_no_result(recorded, tmp_path):
    sc = load_scenario("paper-experiment", OVERRIDES)
    plain, _ = run_scenario(sc, out_dir=tmp_path / "plain", plots=False, record_timing=False)
    for name in ("log.csv", "camera.csv"):
        assert (tmp_path / "plain" / name).read_bytes() == (recorded / name).read_bytes()
    assert not (tmp_path / "plain" / "record").exists()


def test_video_frames_size_and_duration(recorded):
    import imageio.v2 as iio

    frames = read_frames_csv(recorded)
    n = int(np.sum(frames["follower"] == 1))
    reader = iio.get_reader(str(recorded / "video.mp4"))
    meta = reader.get_meta_data()
    images = [im for im in reader]
    reader.close()
    assert len(images) == n
    # two followers at 320x240 and a 240x240 map, widths rounded up to 16
    assert images[0].shape == (240, 2 * 320 + 240, 3)
    assert meta["fps"] == pytest.approx(10.0)
    assert meta["duration"] == pytest.approx(n / 10.0, abs=0.15)
    # every frame without a detection has a red border on its follower's panel, and a
    # detected one has none
    t1 = frames["t_s"][frames["follower"] == 1]
    for k in range(len(frames["t_s"])):
        j = int(np.argmin(np.abs(t1 - frames["t_s"][k])))
        r, g, b = images[j][120, (frames["follower"][k] - 1) * 320 + 1]
        red = r > 150 and g < 90 and b < 90
        assert red == (not frames["detected"][k]), k
    assert not frames["detected"].all()


def test_video_command_makes_the_same_video(recorded, tmp_path):
    from vision_transport.cli import main

    out = tmp_path / "again.mp4"
    assert main(["video", str(recorded), "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert not list(tmp_path.glob(".*tmp*"))


def test_video_of_an_unrecorded_run_is_a_one_line_error(tmp_path, capsys):
    from vision_transport.cli import main

    sc = load_scenario("paper-experiment", ["scenario.duration_s=0.2", "camera.width_px=160",
                                            "camera.height_px=120"])
    run_scenario(sc, out_dir=tmp_path / "run", plots=False)
    assert main(["video", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "record" in err[0] and str(tmp_path / "run") in err[0]
    assert not (tmp_path / "run" / "video.mp4").exists()


def test_video_of_an_ideal_sensing_run_says_there_is_nothing_to_show(tmp_path):
    from vision_transport.eval.views.video import make_video

    sc = load_scenario("paper-experiment", ["scenario.duration_s=0.3", "sensing.mode=ideal"])
    run_scenario(sc, out_dir=tmp_path / "run", plots=False, record=True)
    with pytest.raises(ConfigError, match="no camera frame"):
        make_video(tmp_path / "run")
    assert not list((tmp_path / "run").glob("*.mp4"))


def test_rerun_without_record_removes_the_old_recording(tmp_path):
    sc = load_scenario("paper-experiment", ["scenario.duration_s=0.2", "camera.width_px=160",
                                            "camera.height_px=120"])
    run_scenario(sc, out_dir=tmp_path / "run", plots=False, video=True)
    assert (tmp_path / "run" / "record" / "frames.csv").is_file()
    run_scenario(sc, out_dir=tmp_path / "run", plots=False)
    assert not (tmp_path / "run" / "record").exists()
    assert not (tmp_path / "run" / "video.mp4").exists()


def test_missing_viz_extra_names_it(monkeypatch):
    from vision_transport.eval.views import video

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(ConfigError, match=r"extra 'viz'.*pip install vision-transport\[viz\]"):
        video.require_viz()


def test_video_draws_odometry_only_where_log_csv_has_it(recorded, tmp_path, monkeypatch):
    """A drive plant's odometry (here the true pose + a known offset) changes only the
    map: rings at the odometry poses, dashed trails and the legend entry "odometry". An
    ideal-plant run never reaches the odometry drawing."""
    import shutil

    from vision_transport.eval.views import video

    from .plant_log import ODOM_OFFSET, add_plant_columns

    plant = tmp_path / "plant"
    shutil.copytree(recorded, plant)
    add_plant_columns(plant / "log.csv")
    ideal_view, plant_view = video._RunView(recorded), video._RunView(plant)
    assert ideal_view.odom is None and plant_view.odom is not None
    t = float(ideal_view.times[-1])
    size = ideal_view.cam.height
    ideal, drawn = (video.compose_frame(v, t, size) for v in (ideal_view, plant_view))
    width = 2 * ideal_view.cam.width  # the camera panels come first
    np.testing.assert_array_equal(ideal[:, :width], drawn[:, :width])
    changed = np.any(ideal[:, width:] != drawn[:, width:], axis=-1)
    assert changed[size - 24:, :90].any()  # the legend entry, bottom left
    tf = plant_view.map_transform(size, t)
    s = plant_view.step_at(t)
    for r in range(len(ideal_view.log.robots)):
        x, y = plant_view.log["x_m"][s, r], plant_view.log["y_m"][s, r]
        u, v = tf.ipx([x + ODOM_OFFSET[0], y + ODOM_OFFSET[1]])
        ring = int(ideal_view.sc.leader.body_radius_m * tf.scale) + 2
        assert changed[v - ring - 2: v + ring + 3, u - ring - 2: u + ring + 3].any(), r

    def never(*args, **kwargs):
        raise AssertionError("odometry drawn without odometry columns")

    for name in ("_draw_odometry_trails", "_draw_odometry_poses", "_draw_odometry_key"):
        monkeypatch.setattr(video, name, never)
    np.testing.assert_array_equal(video.compose_frame(ideal_view, t, size), ideal)
