"""``vision-transport export RUN_DIR --mcap OUT.mcap``: a recorded run as an MCAP file for
Foxglove.

Everything comes from the run directory (scenario.toml, camera.yaml, summary.json,
log.csv, camera.csv and ``record/`` of ``run --record``, :mod:`.recording`), never from a
live simulation. Messages are Foxglove's well-known protobuf schemas
(``foxglove_schemas_protobuf``), except the two log tables, which are JSON:

- ``/f<i>/camera/image``, ``foxglove.CompressedImage``: one per recorded frame with an
  image, the JPEG bytes as they are on disk, frame ``f<i>_camera``;
- ``/f<i>/camera/calibration``, ``foxglove.CameraCalibration``: one per image message
  (camera.yaml's K and D, ``plumb_bob``, R = I, P = [K | 0]);
- ``/f<i>/camera/annotations``, ``foxglove.ImageAnnotations``: one per row of
  ``record/frames.csv``: the detected tag's outline (green LINE_LOOP) and id, or
  ``lost: <loss_cause>`` (red) on a frame without a detection;
- ``/<robot>/scan``, ``foxglove.LaserScan``: every robot's scan of every control step;
- ``/<robot>/odom``, ``foxglove.PoseInFrame``: with a drive plant only, every robot's
  odometry pose of every step (:mod:`.mcap_odometry`);
- ``/tf``, ``foxglove.FrameTransforms``: one per control step (frames below);
- ``/scene``, ``foxglove.SceneUpdate``: once at t = 0, the obstacles (entities
  ``obstacle:<k>``, k as in collisions.csv) and the goal (``goal``), lifetime 0 (forever);
- ``/scene/payload``, ``foxglove.SceneUpdate``: one per control step, entity ``payload``;
- ``/scene/people``: with ``[[people]]`` only, per step, ``person<k>`` (:mod:`.mcap_people`);
- ``/log``, JSON ``vision_transport.LogRow``: one per row of log.csv;
- ``/camera_rows``, JSON ``vision_transport.CameraRow``: one per row of camera.csv.

Time: every message's log time, publish time and (protobuf) ``timestamp`` is the sample's
**simulation time** in ns, t = 0 at the run's start (an epoch offset of 0, so Foxglove
shows 1970-01-01 00:00:00 as the start; switch its clock to "elapsed" or "seconds").

Frames (Foxglove's 3D panel): ``world`` (the scenario's frame G, z up) -> each robot
(``leader``, ``f1``, ...; x, y, yaw from log.csv, z = 0 on the ground) -> ``f<i>_camera``,
the follower's camera optical frame (OpenCV: x right, y down, z forward, as Foxglove's
images want it), from :func:`~vision_transport.perception.camera_model.pan_camera_in_body`
with that step's ``pan_rad`` and the camera mount of ``record/meta.json``. A lidar scan is
in its robot's frame, its origin at ``lidar.height_m``.

Choices worth knowing:

- The payload is on its own topic (``/scene/payload``), not on ``/scene``: when Foxglove
  seeks, it replays the last message of each topic before the new time, so obstacles
  sent once on a topic that also carries a per-step payload would vanish after a seek.
- Lidar beams without a return stay ``inf`` (REP-117's "out of range"; ``scans.npz`` has
  them so). ``foxglove.LaserScan`` has no ``range_min``/``range_max``: Foxglove's 3D
  panel takes (-inf, inf), so it does not skip such a beam, but its vertex is not finite
  and WebGL clips it (not drawn; a large finite stand-in would be drawn far away). The
  beams' angles are ``start_angle + k (end_angle - start_angle) / (N - 1)``, which is why
  ``end_angle`` is the last beam's bearing, ``angle_min + (N - 1) angle_increment``.
- Annotation points are in Foxglove's image coordinates, whose origin is the *corner* of
  the top-left pixel; frames.csv's corners are OpenCV's (origin at that pixel's *centre*),
  so the exported points are frames.csv's + 0.5 px in u and v
  (:data:`PIXEL_CORNER_OFFSET_PX`). CameraCalibration's K is camera.yaml's as it is
  (ROS/OpenCV convention, which Foxglove follows for K).
- JSON rows: every column of the CSV row in its order; text columns as strings,
  ``follower``/``frame``/``tag_id``/``detected``/... as integers, the rest as numbers;
  empty or NaN cells are ``null``, infinite ones the strings ``"inf"``/``"-inf"`` (JSON
  has no infinity).

Chunks (:data:`CHUNK_SIZE`) are compressed with zstd where ``zstandard`` imports (the
``mcap`` package depends on it and on ``lz4``), else lz4, else not at all. The file is written to
a temporary name in the target folder and renamed, so a failed export leaves no file. The
packages are the optional extra ``viz`` (:func:`require_mcap`).
"""

from __future__ import annotations

import heapq
import importlib
import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from vision_transport.errors import ConfigError
from vision_transport.eval.rundir.read import read_csv_columns
from vision_transport.eval.rundir.recording import RecordedRun, record_dir
from vision_transport.eval.rundir.schema import LOG_NAME
from vision_transport.eval.views.mcap_encoding import (
    column_kinds,
    json_rows,
    json_schema,
    quaternion_from_matrix,
    t_ns,
    yaw_quaternion,
)
from vision_transport.eval.views.mcap_odometry import (
    ODOM_SCHEMA,
    odometry_events,
    odometry_robots,
    odometry_topic,
)
from vision_transport.eval.views.mcap_people import PEOPLE_TOPIC, people_events

EXTRA_HINT = "pip install vision-transport[viz]"
#: Foxglove image coordinates minus OpenCV's, px (u, v): Foxglove's origin is the top-left
#: pixel's corner, OpenCV's that pixel's centre.
PIXEL_CORNER_OFFSET_PX = 0.5
WORLD_FRAME = "world"
#: Diameter of the goal's sphere, m.
GOAL_DIAMETER_M = 0.2
#: Colours (r, g, b, a), each in [0, 1].
_GREEN = (0.24, 0.78, 0.24, 1.0)
_RED = (0.9, 0.16, 0.16, 1.0)
_TEXT_BG = (0.0, 0.0, 0.0, 0.6)
_OBSTACLE = (0.55, 0.55, 0.55, 0.9)
_GOAL = (0.0, 0.6, 0.0, 0.8)
_PAYLOAD = (0.45, 0.3, 0.12, 1.0)
#: Annotation text size, px.
FONT_SIZE_PX = 14.0
#: Chunk size of the MCAP writer, bytes.
CHUNK_SIZE = 1024 * 1024

_PROTO_TYPES = ("CompressedImage", "CameraCalibration", "ImageAnnotations", "PointsAnnotation",
                "TextAnnotation", "Point2", "Color", "LaserScan", "Pose", "Vector3",
                "Quaternion", "FrameTransform", "FrameTransforms", "SceneUpdate", "SceneEntity",
                "CylinderPrimitive", "CubePrimitive", "SpherePrimitive", "PoseInFrame")


def require_mcap() -> SimpleNamespace:
    """The MCAP writer and the Foxglove protobuf classes, or a one-line error naming the
    extra ``viz``.

    Returns:
        a namespace: ``writer`` (module ``mcap.writer``), ``register_schema``
        (``mcap_protobuf.schema.register_schema``), ``Timestamp``, ``Duration`` and one
        attribute per Foxglove message class used here (``CompressedImage``, ...).

    Raises:
        ConfigError: mcap, mcap-protobuf-support or foxglove-schemas-protobuf is missing.
    """
    try:
        ns = SimpleNamespace(
            writer=importlib.import_module("mcap.writer"),
            register_schema=importlib.import_module("mcap_protobuf.schema").register_schema,
            Timestamp=importlib.import_module("google.protobuf.timestamp_pb2").Timestamp,
            Duration=importlib.import_module("google.protobuf.duration_pb2").Duration,
        )
        for name in _PROTO_TYPES:
            module = importlib.import_module(f"foxglove_schemas_protobuf.{name}_pb2")
            setattr(ns, name, getattr(module, name))
    except ImportError:
        raise ConfigError("<environment>", "", "export needs the optional extra 'viz' (mcap, "
                          "mcap-protobuf-support, foxglove-schemas-protobuf): "
                          f"{EXTRA_HINT}") from None
    return ns


def compression_type(writer_module: Any) -> Any:
    """``CompressionType.ZSTD`` where ``zstandard`` imports, else ``LZ4`` where ``lz4``
    does, else ``NONE``."""
    ct = writer_module.CompressionType
    for module, kind in (("zstandard", ct.ZSTD), ("lz4.frame", ct.LZ4)):
        try:
            importlib.import_module(module)
        except ImportError:
            continue
        return kind
    return ct.NONE


# ---------------------------------------------------------------------------------------
# The messages of each topic


@dataclass(frozen=True)
class _Topic:
    """A channel to register: topic, schema name, and the JSON schema (None: protobuf)."""

    topic: str
    schema: str
    json_schema: dict[str, Any] | None = None
    proto: Any = None


#: one message: (log time ns, topic, serialised bytes)
_Event = tuple[int, str, bytes]


class _Builder:
    """Makes the messages of a run; one generator per stream, each in time order."""

    def __init__(self, run: RecordedRun, fx: SimpleNamespace) -> None:
        self.run, self.fx = run, fx
        self.scan_arrays = run.scans()  # record/scans.npz

    # -- helpers ---------------------------------------------------------------------
    def stamp(self, t: int) -> Any:
        return self.fx.Timestamp(seconds=t // 1_000_000_000, nanos=t % 1_000_000_000)

    def color(self, rgba: tuple[float, float, float, float]) -> Any:
        r, g, b, a = rgba
        return self.fx.Color(r=r, g=g, b=b, a=a)

    def pose(self, xyz: tuple[float, float, float],
             q: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)) -> Any:
        fx = self.fx
        return fx.Pose(position=fx.Vector3(x=xyz[0], y=xyz[1], z=xyz[2]),
                       orientation=fx.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))

    # -- camera ------------------------------------------------------------------------
    def calibration(self, follower: int, t: int) -> Any:
        cam = self.run.cam
        K = np.asarray(cam.K, dtype=float).reshape(3, 3)
        d = [float(v) for v in np.asarray(cam.dist, dtype=float).ravel()]
        model = "rational_polynomial" if len(d) == 8 else "plumb_bob"
        if model == "plumb_bob":
            d = (d + [0.0] * 5)[:5]
        P = np.hstack((K, np.zeros((3, 1))))
        return self.fx.CameraCalibration(
            timestamp=self.stamp(t), frame_id=f"f{follower}_camera", width=int(cam.width),
            height=int(cam.height), distortion_model=model, D=d,
            K=[float(v) for v in K.ravel()], R=[float(v) for v in np.eye(3).ravel()],
            P=[float(v) for v in P.ravel()])

    def camera_streams(self, follower: int) -> tuple[Iterator[_Event], Iterator[_Event]]:
        """(images and their calibrations, annotations) of one follower."""
        fr = self.run.frames
        rows = np.flatnonzero(fr["follower"] == follower)
        return self._images(follower, rows), self._annotations(follower, rows)

    def _images(self, follower: int, rows: np.ndarray) -> Iterator[_Event]:
        fx, fr = self.fx, self.run.frames
        rec = record_dir(self.run.dir)
        for r in rows:
            name = str(fr["file"][r])
            if not name:
                continue
            t = t_ns(fr["t_s"][r])
            img = fx.CompressedImage(timestamp=self.stamp(t), frame_id=f"f{follower}_camera",
                                     data=(rec / name).read_bytes(), format="jpeg")
            yield t, f"/f{follower}/camera/image", img.SerializeToString()
            yield (t, f"/f{follower}/camera/calibration",
                   self.calibration(follower, t).SerializeToString())

    def _annotations(self, follower: int, rows: np.ndarray) -> Iterator[_Event]:
        fx, fr = self.fx, self.run.frames
        off = PIXEL_CORNER_OFFSET_PX
        for r in rows:
            t = t_ns(fr["t_s"][r])
            corners = fr["corners"][r]
            msg = fx.ImageAnnotations()
            if fr["detected"][r] and np.all(np.isfinite(corners)):
                msg.points.append(fx.PointsAnnotation(
                    timestamp=self.stamp(t), type=fx.PointsAnnotation.LINE_LOOP,
                    points=[fx.Point2(x=float(u) + off, y=float(v) + off) for u, v in corners],
                    outline_color=self.color(_GREEN), thickness=2.0))
                msg.texts.append(fx.TextAnnotation(
                    timestamp=self.stamp(t),
                    position=fx.Point2(x=float(corners[0, 0]) + off,
                                       y=float(corners[0, 1]) + off - 6.0),
                    text=f"id {int(fr['tag_id'][r])}", font_size=FONT_SIZE_PX,
                    text_color=self.color(_GREEN), background_color=self.color(_TEXT_BG)))
            else:
                cause = self.run.loss_cause(follower, int(fr["frame"][r]))
                msg.texts.append(fx.TextAnnotation(
                    timestamp=self.stamp(t),
                    position=fx.Point2(x=8.0, y=float(self.run.cam.height) - 8.0),
                    text=f"lost: {cause}" if cause else "lost", font_size=FONT_SIZE_PX,
                    text_color=self.color(_RED), background_color=self.color(_TEXT_BG)))
            yield t, f"/f{follower}/camera/annotations", msg.SerializeToString()

    # -- lidar -------------------------------------------------------------------------
    def scans(self) -> Iterator[_Event]:
        """Every robot's scan of every step (robots in scans.npz's order within a step)."""
        fx, sc = self.fx, self.scan_arrays
        robots = [str(r) for r in sc["robots"]]
        ranges = np.asarray(sc["ranges"], dtype=np.float32)
        origin = self.pose((0.0, 0.0, float(self.run.sc.lidar.height_m)))
        for s, t_s in enumerate(sc["t_s"]):
            t = t_ns(t_s)
            for r, robot in enumerate(robots):
                n = ranges.shape[2]
                a0, inc = float(sc["angle_min"][r]), float(sc["angle_increment"][r])
                msg = fx.LaserScan(timestamp=self.stamp(t), frame_id=robot, pose=origin,
                                   start_angle=a0, end_angle=a0 + (n - 1) * inc,
                                   ranges=ranges[s, r].tolist())
                yield t, f"/{robot}/scan", msg.SerializeToString()

    # -- transforms --------------------------------------------------------------------
    def transforms(self) -> Iterator[_Event]:
        """One FrameTransforms per step: world -> robots, followers -> their cameras."""
        from vision_transport.perception.camera_model import pan_camera_in_body

        fx, log = self.fx, self.run.log
        mx, mz = float(self.run.meta["mount_x_m"]), float(self.run.meta["mount_z_m"])
        x, y, th, pan = log["x_m"], log["y_m"], log["theta_rad"], log["pan_rad"]
        for s, t_s in enumerate(log.t_s):
            t = t_ns(t_s)
            msg = fx.FrameTransforms()
            for r, robot in enumerate(log.robots):
                if not (np.isfinite(x[s, r]) and np.isfinite(y[s, r]) and np.isfinite(th[s, r])):
                    continue
                msg.transforms.append(self._transform(
                    t, WORLD_FRAME, robot, (float(x[s, r]), float(y[s, r]), 0.0),
                    yaw_quaternion(float(th[s, r]))))
                if r > 0 and np.isfinite(pan[s, r]):
                    R_bc, t_bc = pan_camera_in_body(float(pan[s, r]), mx, mz)
                    msg.transforms.append(self._transform(
                        t, robot, f"{robot}_camera", tuple(float(v) for v in t_bc),
                        quaternion_from_matrix(R_bc)))
            yield t, "/tf", msg.SerializeToString()

    def _transform(self, t: int, parent: str, child: str, xyz: tuple[float, ...],
                   q: tuple[float, float, float, float]) -> Any:
        fx = self.fx
        return fx.FrameTransform(
            timestamp=self.stamp(t), parent_frame_id=parent, child_frame_id=child,
            translation=fx.Vector3(x=xyz[0], y=xyz[1], z=xyz[2]),
            rotation=fx.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))

    # -- scene -------------------------------------------------------------------------
    def _entity(self, t: int, entity_id: str, **primitives: Any) -> Any:
        return self.fx.SceneEntity(timestamp=self.stamp(t), frame_id=WORLD_FRAME, id=entity_id,
                                   lifetime=self.fx.Duration(seconds=0, nanos=0),
                                   frame_locked=False, **primitives)

    def static_scene(self) -> Iterator[_Event]:
        """The obstacles (``obstacle:<k>``, k as in collisions.csv) and the goal, at t = 0."""
        fx, sc = self.fx, self.run.sc
        msg = fx.SceneUpdate()
        for k, ob in enumerate(sc.obstacles):
            h = float(ob.height_m)
            if ob.shape == "cylinder":
                d = 2.0 * float(ob.radius_m)
                prim = fx.CylinderPrimitive(pose=self.pose((ob.x_m, ob.y_m, h / 2)),
                                            size=fx.Vector3(x=d, y=d, z=h), bottom_scale=1.0,
                                            top_scale=1.0, color=self.color(_OBSTACLE))
                msg.entities.append(self._entity(0, f"obstacle:{k}", cylinders=[prim]))
            else:
                prim = fx.CubePrimitive(
                    pose=self.pose((ob.x_m, ob.y_m, h / 2), yaw_quaternion(ob.yaw_rad)),
                    size=fx.Vector3(x=ob.size_x_m, y=ob.size_y_m, z=h),
                    color=self.color(_OBSTACLE))
                msg.entities.append(self._entity(0, f"obstacle:{k}", cubes=[prim]))
        g = GOAL_DIAMETER_M
        goal = fx.SpherePrimitive(pose=self.pose((sc.goal.x_m, sc.goal.y_m, g / 2)),
                                  size=fx.Vector3(x=g, y=g, z=g), color=self.color(_GOAL))
        msg.entities.append(self._entity(0, "goal", spheres=[goal]))
        yield 0, "/scene", msg.SerializeToString()

    def payload(self) -> Iterator[_Event]:
        """The payload (a cylinder of radius R_s and height h_0 over the robots' centroid at
        the height of Section II-B, as the simulation draws it) at every step."""
        from vision_transport.sim.truth import payload_pose

        fx, sc, log = self.fx, self.run.sc, self.run.log
        poses = np.stack((log["x_m"], log["y_m"], log["theta_rad"]), axis=-1)
        d = 2.0 * float(sc.formation.suspension_radius_m)
        h = max(float(sc.formation.payload_height_m), 0.01)
        for s, t_s in enumerate(log.t_s):
            ok = np.all(np.isfinite(poses[s]), axis=1)
            if not ok[0]:
                continue  # payload_pose takes its yaw from the leader
            t = t_ns(t_s)
            px, py, pz, yaw = payload_pose(sc, poses[s][ok])
            prim = fx.CylinderPrimitive(pose=self.pose((px, py, pz), yaw_quaternion(yaw)),
                                        size=fx.Vector3(x=d, y=d, z=h), bottom_scale=1.0,
                                        top_scale=1.0, color=self.color(_PAYLOAD))
            msg = fx.SceneUpdate(entities=[self._entity(t, "payload", cylinders=[prim])])
            yield t, "/scene/payload", msg.SerializeToString()

    # -- tables ------------------------------------------------------------------------
    def table(self, topic: str, cols: dict[str, np.ndarray], kinds: dict[str, str]
              ) -> Iterator[_Event]:
        for t_s, row in json_rows(cols, kinds):
            data = json.dumps(row, separators=(",", ":"), allow_nan=False).encode("utf-8")
            yield t_ns(t_s), topic, data


def _topics(run: RecordedRun, robots: list[str], fx: SimpleNamespace,
            log_kinds: dict[str, str], camera_kinds: dict[str, str]) -> list[_Topic]:
    """Every channel, in the order of the returned counts."""
    out: list[_Topic] = []
    for k in range(1, run.n_followers + 1):
        out += [_Topic(f"/f{k}/camera/image", "foxglove.CompressedImage",
                       proto=fx.CompressedImage),
                _Topic(f"/f{k}/camera/calibration", "foxglove.CameraCalibration",
                       proto=fx.CameraCalibration),
                _Topic(f"/f{k}/camera/annotations", "foxglove.ImageAnnotations",
                       proto=fx.ImageAnnotations)]
    out += [_Topic(f"/{r}/scan", "foxglove.LaserScan", proto=fx.LaserScan)
            for r in robots]
    out += [_Topic(odometry_topic(r), ODOM_SCHEMA, proto=fx.PoseInFrame)
            for r in odometry_robots(run.log)]
    out += [_Topic("/tf", "foxglove.FrameTransforms", proto=fx.FrameTransforms),
            _Topic("/scene", "foxglove.SceneUpdate", proto=fx.SceneUpdate),
            _Topic("/scene/payload", "foxglove.SceneUpdate", proto=fx.SceneUpdate),
            *([_Topic(PEOPLE_TOPIC, "foxglove.SceneUpdate", proto=fx.SceneUpdate)]
              if run.log.people.shape[1] else []),
            _Topic("/log", "vision_transport.LogRow", json_schema(
                "vision_transport.LogRow", "one row of log.csv: one robot at one control "
                "step (units in the column names)", log_kinds)),
            _Topic("/camera_rows", "vision_transport.CameraRow", json_schema(
                "vision_transport.CameraRow", "one row of camera.csv: one follower's camera "
                "frame (units in the column names)", camera_kinds))]
    return out


def export_mcap(run_dir: Path | str, out: Path | str) -> tuple[Path, dict[str, int]]:
    """Write the MCAP file of a recorded run (module docstring: topics, schemas, frames).

    Log time = publish time = the sample's simulation time in ns (t = 0 at the run's
    start, epoch offset 0); positions in m, angles in rad, image points in px.

    Args:
        run_dir: a finished run directory made with ``run --record``.
        out: the ``.mcap`` file to write (its folder is created; an existing file is
            replaced only once the new one is complete).

    Returns:
        (the file's path, topic -> message count), topics in the order: each follower's
        image, calibration, annotations; each robot's scan; each robot's odometry
        (drive plant only); ``/tf``; ``/scene``; ``/scene/payload``; ``/log``;
        ``/camera_rows``.

    Raises:
        ConfigError: the extra ``viz`` is missing; ``run_dir`` has no ``record/``, or it
            or its recording is unfinished; ``out`` is a directory.
    """
    fx = require_mcap()
    run_dir, target = Path(run_dir), Path(out)
    run = RecordedRun(run_dir)
    if target.is_dir():
        raise ConfigError("<cli>", "mcap", f"{target} is a directory, not an .mcap file")
    log_cols = read_csv_columns(run_dir / LOG_NAME)  # row by row, for /log
    log_kinds, camera_kinds = column_kinds(log_cols), column_kinds(run.camera)
    b = _Builder(run, fx)
    topics = _topics(run, [str(r) for r in b.scan_arrays["robots"]], fx, log_kinds, camera_kinds)
    streams: list[Iterator[_Event]] = []
    for k in range(1, run.n_followers + 1):
        streams += list(b.camera_streams(k))
    streams += [b.scans(), odometry_events(run.log, fx, b.stamp, WORLD_FRAME),
                b.transforms(), b.static_scene(), b.payload(),
                people_events(run.log, run.sc, fx, b.stamp, WORLD_FRAME),
                b.table("/log", log_cols, log_kinds),
                b.table("/camera_rows", run.camera, camera_kinds)]
    # Merge in log-time order; ties keep the streams' order (stable: key includes rank).
    ranked = [((t, rank, i, topic, data) for i, (t, topic, data) in enumerate(stream))
              for rank, stream in enumerate(streams)]
    merged = heapq.merge(*ranked)

    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp")
    try:
        with open(tmp, "wb") as fh:
            counts = _write(fh, fx, run, topics, ((t, topic, d) for t, _, _, topic, d in merged))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target, counts


def _write(fh: Any, fx: SimpleNamespace, run: RecordedRun, topics: list[_Topic],
           events: Iterator[_Event]) -> dict[str, int]:
    """Write the MCAP records to ``fh``; returns topic -> message count."""
    from vision_transport import __version__

    w = fx.writer.Writer(fh, chunk_size=CHUNK_SIZE, compression=compression_type(fx.writer))
    w.start(profile="", library=f"vision_transport {__version__} ({fx.writer.LIBRARY_IDENTIFIER})")
    channel: dict[str, int] = {}
    proto_schema: dict[str, int] = {}
    for tp in topics:
        if tp.json_schema is None:
            if tp.schema not in proto_schema:
                proto_schema[tp.schema] = fx.register_schema(w, tp.proto)
            schema_id = proto_schema[tp.schema]
            encoding = "protobuf"
        else:
            schema_id = w.register_schema(
                name=tp.schema, encoding="jsonschema",
                data=json.dumps(tp.json_schema, separators=(",", ":")).encode("utf-8"))
            encoding = "json"
        channel[tp.topic] = w.register_channel(topic=tp.topic, message_encoding=encoding,
                                               schema_id=schema_id)
    summary = run.summary()
    w.add_metadata("vision_transport", {
        "scenario": str(summary.get("scenario", "")),
        "seed": str(summary.get("seed", "")),
        "sensing_mode": str(summary.get("sensing_mode", "")),
        "sim_time_s": str(summary.get("sim_time_s", "")),
        "time_base": "simulation time, ns since the run's start (epoch offset 0)",
        "run_dir": run.dir.name})
    counts = {tp.topic: 0 for tp in topics}
    for t, topic, data in events:
        w.add_message(channel_id=channel[topic], log_time=t, publish_time=t, data=data,
                      sequence=counts[topic])
        counts[topic] += 1
    w.finish()
    return counts


__all__ = ["export_mcap", "quaternion_from_matrix", "require_mcap", "t_ns"]
