"""``vision-transport export RUN_DIR --mcap OUT.mcap``: the MCAP file read back with the
mcap reader and protobuf decoding (channels, schemas, counts, times, the payload of each
kind of message), the CLI's exit codes, and the errors."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap")
pytest.importorskip("mcap_protobuf")
pytest.importorskip("foxglove_schemas_protobuf")

from mcap.reader import make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402

from vision_transport.cli import main  # noqa: E402
from vision_transport.config import load_scenario  # noqa: E402
from vision_transport.errors import ConfigError  # noqa: E402
from vision_transport.eval.rundir.read import read_camera, read_csv_columns, read_log  # noqa: E402
from vision_transport.eval.rundir.recording import read_frames_csv, read_meta, read_scans  # noqa: E402
from vision_transport.eval.views.mcap_export import (  # noqa: E402
    PIXEL_CORNER_OFFSET_PX,
    export_mcap,
    quaternion_from_matrix,
    require_mcap,
)
from vision_transport.perception.camera_model import (  # noqa: E402
    pan_camera_in_world,
    read_camera_yaml,
    rot_z,
)
from vision_transport.studies.run import run_scenario  # noqa: E402

DURATION_S = 2.0
# Dropped frames give lost frames and frames without an image.
OVERRIDES = ["plant.model=ideal", f"scenario.duration_s={DURATION_S}", "camera.width_px=320",
             "camera.height_px=240", "faults.camera_drop_rate=0.2"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    sc = load_scenario("paper-experiment", OVERRIDES)
    out = tmp_path_factory.mktemp("mcap") / "run"
    run_scenario(sc, out_dir=out, plots=False, record=True, record_timing=False)
    return out


@pytest.fixture(scope="module")
def exported(run_dir, tmp_path_factory):
    """(path, counts, summary, topic -> [(log_time, publish_time, decoded or raw bytes)])."""
    path, counts = export_mcap(run_dir, tmp_path_factory.mktemp("out") / "run.mcap")
    messages: dict[str, list] = {}
    factory = DecoderFactory()
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            # protobuf decoded; JSON as its bytes (mcap has no JSON decoder factory)
            decode = factory.decoder_for(channel.message_encoding, schema)
            messages.setdefault(channel.topic, []).append(
                (msg.log_time, msg.publish_time, decode(msg.data) if decode else msg.data))
    return path, counts, summary, messages


def _stamp_ns(ts) -> int:
    return ts.seconds * 1_000_000_000 + ts.nanos


def _matrix(q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _expected_topics() -> dict[str, str]:
    out = {}
    for k in (1, 2):
        out[f"/f{k}/camera/image"] = "foxglove.CompressedImage"
        out[f"/f{k}/camera/calibration"] = "foxglove.CameraCalibration"
        out[f"/f{k}/camera/annotations"] = "foxglove.ImageAnnotations"
    for r in ("leader", "f1", "f2"):
        out[f"/{r}/scan"] = "foxglove.LaserScan"
    out.update({"/tf": "foxglove.FrameTransforms", "/scene": "foxglove.SceneUpdate",
                "/scene/payload": "foxglove.SceneUpdate", "/log": "vision_transport.LogRow",
                "/camera_rows": "vision_transport.CameraRow"})
    return out


def test_channels_and_schemas(exported):
    path, counts, summary, _ = exported
    expected = _expected_topics()
    got = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert got == expected
    assert list(counts) == list(expected)  # the CLI prints them in this order
    for c in summary.channels.values():
        schema = summary.schemas[c.schema_id]
        if schema.name.startswith("foxglove."):
            assert (c.message_encoding, schema.encoding) == ("protobuf", "protobuf")
        else:
            assert (c.message_encoding, schema.encoding) == ("json", "jsonschema")
            js = json.loads(schema.data)
            assert js["type"] == "object" and "t_s" in js["properties"]
    assert summary.chunk_indexes and all(ci.compression in ("zstd", "lz4")
                                         for ci in summary.chunk_indexes)
    assert path.suffix == ".mcap" and not list(path.parent.glob(".*.tmp"))


def test_message_counts_match_the_recording(exported, run_dir):
    _, counts, summary, messages = exported
    frames = read_frames_csv(run_dir)
    log = read_log(run_dir / "log.csv")
    scans = read_scans(run_dir)
    n_log_rows = len(read_csv_columns(run_dir / "log.csv")["t_s"])
    n_camera_rows = len(read_camera(run_dir / "camera.csv")["t_s"])
    steps = len(log.t_s)
    assert scans["ranges"].shape[0] == steps
    expected = {"/tf": steps, "/scene": 1, "/scene/payload": steps, "/log": n_log_rows,
                "/camera_rows": n_camera_rows}
    for k in (1, 2):
        mine = frames["follower"] == k
        n_images = int(np.sum(mine & (frames["file"] != "")))
        expected[f"/f{k}/camera/image"] = n_images
        expected[f"/f{k}/camera/calibration"] = n_images
        expected[f"/f{k}/camera/annotations"] = int(mine.sum())
    for r in log.robots:
        expected[f"/{r}/scan"] = steps
    assert counts == {t: expected[t] for t in counts}
    assert {t: len(m) for t, m in messages.items()} == expected
    by_id = {c.id: c.topic for c in summary.channels.values()}
    assert {by_id[i]: n for i, n in summary.statistics.channel_message_counts.items()} == expected
    # the fault run has frames without an image, so images < annotations somewhere
    assert sum(expected[f"/f{k}/camera/image"] for k in (1, 2)) < len(frames["t_s"])


def test_times_are_simulation_time(exported):
    _, _, _, messages = exported
    end_ns = int(round(DURATION_S * 1e9))
    for topic, msgs in messages.items():
        times = [t for t, _, _ in msgs]
        assert times == sorted(times), topic
        assert times[0] >= 0 and times[-1] <= end_ns, topic
        assert all(t == p for t, p, _ in msgs), topic
    assert messages["/tf"][0][0] == 0 and messages["/scene"][0][0] == 0
    assert messages["/tf"][-1][0] == end_ns
    for t, _, img in messages["/f1/camera/image"]:
        assert _stamp_ns(img.timestamp) == t
    for t, _, tf in messages["/tf"][:5]:
        assert all(_stamp_ns(x.timestamp) == t for x in tf.transforms)


def test_images_are_the_recorded_jpegs(exported, run_dir):
    _, _, _, messages = exported
    frames = read_frames_csv(run_dir)
    for k in (1, 2):
        rows = np.flatnonzero((frames["follower"] == k) & (frames["file"] != ""))
        msgs = messages[f"/f{k}/camera/image"]
        assert len(msgs) == len(rows)
        for (t, _, img), r in zip(msgs, rows, strict=True):
            assert img.format == "jpeg" and img.frame_id == f"f{k}_camera"
            assert t == round(frames["t_s"][r] * 1e9)
            assert img.data == (run_dir / "record" / frames["file"][r]).read_bytes()


def test_calibration_is_camera_yaml(exported, run_dir):
    _, _, _, messages = exported
    cam = read_camera_yaml(run_dir / "camera.yaml")
    images = messages["/f1/camera/image"]
    calibs = messages["/f1/camera/calibration"]
    assert [t for t, _, _ in calibs] == [t for t, _, _ in images]
    c = calibs[0][2]
    np.testing.assert_allclose(np.array(c.K).reshape(3, 3), cam.K, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(c.P).reshape(3, 4),
                               np.hstack((cam.K, np.zeros((3, 1)))), atol=1e-12)
    np.testing.assert_allclose(np.array(c.R).reshape(3, 3), np.eye(3))
    np.testing.assert_allclose(c.D, np.asarray(cam.dist).ravel()[:5])
    assert (c.width, c.height, c.distortion_model) == (cam.width, cam.height, "plumb_bob")
    assert c.frame_id == "f1_camera"


def test_annotations_are_the_detections(exported, run_dir):
    _, _, _, messages = exported
    frames = read_frames_csv(run_dir)
    cam = read_camera(run_dir / "camera.csv")
    cause = {(int(f), int(i)): str(c) for f, i, c in
             zip(cam["follower"], cam["frame"], cam["loss_cause"], strict=True)}
    seen_lost = seen_detected = 0
    for k in (1, 2):
        rows = np.flatnonzero(frames["follower"] == k)
        for (_, _, ann), r in zip(messages[f"/f{k}/camera/annotations"], rows, strict=True):
            if frames["detected"][r]:
                (pts,) = ann.points
                assert pts.type == pts.LINE_LOOP and len(pts.points) == 4
                uv = np.array([[p.x, p.y] for p in pts.points])
                np.testing.assert_allclose(uv - PIXEL_CORNER_OFFSET_PX, frames["corners"][r],
                                           atol=1e-9)
                assert ann.texts[0].text == f"id {frames['tag_id'][r]}"
                seen_detected += 1
            else:
                assert not ann.points
                c = cause[(k, int(frames["frame"][r]))]
                assert ann.texts[0].text == (f"lost: {c}" if c else "lost")
                assert ann.texts[0].text_color.r > 0.5 > ann.texts[0].text_color.g
                seen_lost += 1
    assert seen_detected and seen_lost


def test_transforms_put_the_camera_where_the_simulation_had_it(exported, run_dir):
    """world -> f<i> -> f<i>_camera composed from /tf equals pan_camera_in_world with the
    step's pan: the images line up in Foxglove's 3D panel."""
    _, _, _, messages = exported
    log = read_log(run_dir / "log.csv")
    meta = read_meta(run_dir)
    for s in (0, len(log.t_s) // 2, len(log.t_s) - 1):
        tf = {(x.parent_frame_id, x.child_frame_id): x for x in messages["/tf"][s][2].transforms}
        assert set(tf) == {("world", "leader"), ("world", "f1"), ("world", "f2"),
                           ("f1", "f1_camera"), ("f2", "f2_camera")}
        for r in (1, 2):
            body, camera = tf[("world", f"f{r}")], tf[(f"f{r}", f"f{r}_camera")]
            R_wb = _matrix(body.rotation)
            t_wb = np.array([body.translation.x, body.translation.y, body.translation.z])
            R_bc = _matrix(camera.rotation)
            t_bc = np.array([camera.translation.x, camera.translation.y, camera.translation.z])
            R_wc, t_wc = pan_camera_in_world(log["x_m"][s, r], log["y_m"][s, r],
                                             log["theta_rad"][s, r], log["pan_rad"][s, r],
                                             meta["mount_x_m"], meta["mount_z_m"])
            np.testing.assert_allclose(R_wb @ R_bc, R_wc, atol=1e-9)
            np.testing.assert_allclose(R_wb @ t_bc + t_wb, t_wc, atol=1e-9)


def test_quaternion_from_matrix_round_trips():
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = _matrix(type("Q", (), dict(zip("xyzw", q, strict=True)))())
        got = quaternion_from_matrix(R)
        assert got[3] >= 0
        np.testing.assert_allclose(_matrix(type("Q", (), dict(zip("xyzw", got,
                                                                   strict=True)))()), R,
                                   atol=1e-12)
    assert quaternion_from_matrix(rot_z(math.pi)) == pytest.approx((0, 0, 1, 0), abs=1e-12)


def test_scans_are_the_recorded_ranges(exported, run_dir):
    _, _, _, messages = exported
    scans = read_scans(run_dir)
    sc = load_scenario(str(run_dir / "scenario.toml"))
    for r, robot in enumerate(scans["robots"]):
        msgs = messages[f"/{robot}/scan"]
        for s in (0, len(msgs) - 1):
            t, _, scan = msgs[s]
            assert t == round(scans["t_s"][s] * 1e9) and scan.frame_id == robot
            np.testing.assert_array_equal(np.array(scan.ranges, np.float32),
                                          scans["ranges"][s, r])
            n = scans["ranges"].shape[2]
            step = (scan.end_angle - scan.start_angle) / (n - 1)
            assert scan.start_angle == pytest.approx(scans["angle_min"][r])
            assert step == pytest.approx(scans["angle_increment"][r])
            assert scan.pose.position.z == pytest.approx(sc.lidar.height_m)
    assert np.isinf(np.array(messages["/f1/scan"][0][2].ranges)).any()  # no return: inf


def test_scene_holds_obstacles_goal_and_payload(exported, run_dir):
    _, _, _, messages = exported
    sc = load_scenario(str(run_dir / "scenario.toml"))
    (t, _, scene), = messages["/scene"]
    ids = [e.id for e in scene.entities]
    assert ids == [f"obstacle:{k}" for k in range(len(sc.obstacles))] + ["goal"]
    for e, ob in zip(scene.entities, sc.obstacles, strict=False):
        (prim,) = list(e.cylinders) + list(e.cubes)
        assert e.frame_id == "world" and _stamp_ns(e.lifetime) == 0
        assert prim.size.z == pytest.approx(ob.height_m)
        assert prim.pose.position.z == pytest.approx(ob.height_m / 2)
        assert (prim.pose.position.x, prim.pose.position.y) == pytest.approx((ob.x_m, ob.y_m))
        if ob.shape == "cylinder":
            assert prim.size.x == pytest.approx(2 * ob.radius_m)
        else:
            assert (prim.size.x, prim.size.y) == pytest.approx((ob.size_x_m, ob.size_y_m))
    log = read_log(run_dir / "log.csv")
    for s in (0, len(log.t_s) - 1):
        (payload,) = messages["/scene/payload"][s][2].entities
        assert payload.id == "payload"
        (cyl,) = payload.cylinders
        centroid = log.xy[s].mean(axis=0)
        assert (cyl.pose.position.x, cyl.pose.position.y) == pytest.approx(tuple(centroid))
        assert cyl.pose.position.z > 0


def test_log_and_camera_rows_are_json(exported, run_dir):
    _, _, _, messages = exported
    cols = read_csv_columns(run_dir / "log.csv")
    rows = [json.loads(d) for _, _, d in messages["/log"]]
    assert list(rows[0]) == list(cols)
    for i in (0, 1, len(rows) - 1):
        for name, values in cols.items():
            got, want = rows[i][name], values[i]
            if isinstance(want, str):
                assert got == want
            elif math.isnan(want):
                assert got is None
            elif math.isinf(want):
                assert got == ("inf" if want > 0 else "-inf")
            else:
                assert got == pytest.approx(want)
    assert isinstance(rows[1]["searching"], int) and rows[0]["robot"] == "leader"
    cam_rows = [json.loads(d) for _, _, d in messages["/camera_rows"]]
    camera = read_camera(run_dir / "camera.csv")
    assert [r["follower"] for r in cam_rows] == camera["follower"].tolist()
    assert [r["frame"] for r in cam_rows] == camera["frame"].astype(int).tolist()


def test_export_is_deterministic(exported, run_dir, tmp_path):
    path = exported[0]
    again, _ = export_mcap(run_dir, tmp_path / "again.mcap")
    assert again.read_bytes() == path.read_bytes()


def test_cli_export(run_dir, tmp_path, capsys):
    out = tmp_path / "sub" / "cli.mcap"
    assert main(["export", str(run_dir), "--mcap", str(out)]) == 0
    printed = capsys.readouterr().out
    assert out.is_file() and "/f1/camera/image:" in printed and "/tf:" in printed


def test_cli_refuses_a_run_without_recording(tmp_path, capsys):
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "summary.json").write_text("{}\n", encoding="utf-8")
    out = tmp_path / "x.mcap"
    assert main(["export", str(bare), "--mcap", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "record/" in err and "--record" in err
    assert not out.exists() and not list(tmp_path.glob(".*tmp*"))
    # an unfinished recording (no frames.csv yet) is refused as well
    (bare / "record").mkdir()
    assert main(["export", str(bare), "--mcap", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unfinished" in err and not out.exists()


def test_missing_packages_name_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "mcap_protobuf.schema", None)
    with pytest.raises(ConfigError, match=r"'viz'.*pip install vision-transport\[viz\]"):
        require_mcap()


# ---------------------------------------------------------------------------------------
# A drive-plant run: the odometry topics

PLANT_OVERRIDES = ["scenario.duration_s=1.0", "camera.width_px=160", "camera.height_px=120",
                   "plant.model=diff_drive"]


@pytest.fixture(scope="module")
def plant_export(tmp_path_factory):
    """(run directory, counts, channel -> schema name, topic -> [(log time, decoded)])."""
    sc = load_scenario("paper-experiment", PLANT_OVERRIDES)
    run = tmp_path_factory.mktemp("mcap_plant") / "run"
    run_scenario(sc, out_dir=run, plots=False, record=True, record_timing=False)
    path, counts = export_mcap(run, run.parent / "plant.mcap")
    messages: dict[str, list] = {}
    factory = DecoderFactory()
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id].name
                   for c in summary.channels.values()}
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            if channel.topic.endswith("/odom"):
                decode = factory.decoder_for(channel.message_encoding, schema)
                messages.setdefault(channel.topic, []).append((msg.log_time, decode(msg.data)))
    return run, counts, schemas, messages


def test_drive_plant_export_has_each_robots_odometry_topic(plant_export):
    run, counts, schemas, messages = plant_export
    log = read_log(run / "log.csv")
    odom = [f"/{r}/odom" for r in log.robots]
    assert [schemas[t] for t in odom] == ["foxglove.PoseInFrame"] * 3
    # after the scans, before /tf, in the printed order
    names = list(counts)
    assert names[names.index("/f2/scan") + 1: names.index("/tf")] == odom
    assert {t: counts[t] for t in odom} == {t: len(log.t_s) for t in odom}
    assert {t: len(messages[t]) for t in odom} == {t: len(log.t_s) for t in odom}


def test_odometry_poses_are_log_csvs(plant_export):
    run, _, _, messages = plant_export
    log = read_log(run / "log.csv")
    for r, robot in enumerate(log.robots):
        msgs = messages[f"/{robot}/odom"]
        assert [t for t, _ in msgs] == [round(t * 1e9) for t in log.t_s]
        for (t, msg), s in zip(msgs, range(len(log.t_s)), strict=True):
            assert msg.frame_id == "world" and _stamp_ns(msg.timestamp) == t
            p, q = msg.pose.position, msg.pose.orientation
            assert (p.x, p.y, p.z) == pytest.approx(
                (log["odom_x_m"][s, r], log["odom_y_m"][s, r], 0.0), abs=1e-12)
            R = _matrix(q)
            th = log["odom_theta_rad"][s, r]
            np.testing.assert_allclose(R[:2, 0], [math.cos(th), math.sin(th)], atol=1e-12)
        # the odometry is not the truth: a drive plant's pose estimate drifts from it
        last = msgs[-1][1].pose.position
        assert (last.x, last.y) != pytest.approx((log["x_m"][-1, r], log["y_m"][-1, r]),
                                                 abs=1e-6)


def test_people_are_on_their_own_topic(tmp_path):
    sc = load_scenario("paper-experiment", [*OVERRIDES[:4], "scenario.duration_s=0.5",
                                            "people=[{x0_m=2.0, y0_m=-2.0, x1_m=2.0, "
                                            "y1_m=2.0, speed_mps=1.0}]"])
    run = tmp_path / "run"
    run_scenario(sc, out_dir=run, plots=False, record=True, record_timing=False)
    path, counts = export_mcap(run, tmp_path / "run.mcap")
    log = read_log(run / "log.csv")
    assert counts["/scene/people"] == len(log.t_s)
    factory = DecoderFactory()
    with open(path, "rb") as fh:
        scenes = [factory.decoder_for(c.message_encoding, s)(m.data)
                  for s, c, m in make_reader(fh).iter_messages(topics=["/scene/people"])]
    for s in (0, len(log.t_s) - 1):
        (person,) = scenes[s].entities
        (cyl,) = person.cylinders
        assert person.id == "person1" and cyl.size.z == pytest.approx(1.7)
        assert (cyl.pose.position.x, cyl.pose.position.y) == pytest.approx(
            tuple(log.people[s, 0, :2]))
    assert log.people[-1, 0, 1] > log.people[0, 0, 1]  # walking toward y1
