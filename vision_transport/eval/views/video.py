"""``run --video`` and ``vision-transport video RUN_DIR``: an MP4 of a recorded run.

One video frame per camera frame (frame rate = ``camera.rate_hz``), side by side:

- each follower's camera view (the recorded full frame, :mod:`.recording`) with the
  detected tag's outline and id (green), the leader's tag where this frame's estimate puts
  it (cyan) and where it truly was (yellow), projected with camera.yaml's intrinsics; a
  red border and the loss cause on a frame without a detection;
- a top-down map in G: obstacles, the goal, the leader's broadcast path (its samples at
  every change of its velocities, as T_l(t) is sampled), the robots with headings, each
  follower's camera field-of-view wedge (green while it sees the tag, red while lost),
  the formation polygon, the payload over the robots' centroid, the time and each
  follower's process; with a drive plant (log.csv's odometry columns), each robot's
  odometry pose as a hollow outline with its heading and its odometry trail dashed in a
  lighter shade, and a legend entry "odometry".

Everything drawn comes from the run directory (scenario.toml, camera.yaml, log.csv,
camera.csv, record/), never from a live simulation. H.264 through imageio-ffmpeg (the
optional extra ``viz``), written to a temporary name and renamed.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vision_transport.errors import ConfigError
from vision_transport.eval.rundir.recording import RecordedRun, record_dir
from vision_transport.eval.rundir.writer import VIDEO_NAME
from vision_transport.eval.views.odometry import has_odometry, odometry_poses

EXTRA_HINT = "pip install vision-transport[viz]"

#: BGR colours of the overlays.
GREEN, CYAN, YELLOW, RED = (60, 200, 60), (230, 200, 0), (0, 220, 255), (40, 40, 230)
WHITE, GREY, DARK = (255, 255, 255), (170, 170, 170), (40, 40, 40)
#: The people on the map (BGR of the simulation's muted blue).
PERSON_BGR = (153, 89, 64)
#: Colours of the robots on the map (leader, f1, f2, ...), BGR.
ROBOT_COLOURS = ((40, 40, 200), (200, 120, 30), (40, 160, 40), (160, 60, 160), (0, 140, 200))
#: Length of a follower's field-of-view wedge on the map, m.
WEDGE_M = 3.0
#: Smallest width of the map's view, m.
MAP_SPAN_M = 10.0
#: Length of a dash (and of the gap after it) of an odometry trail, map pixels.
DASH_PX = 5.0


def require_viz() -> Any:
    """imageio with its ffmpeg plugin, or a one-line error naming the extra ``viz``.

    Raises:
        ConfigError: imageio or imageio-ffmpeg is missing.
    """
    import importlib

    try:
        importlib.import_module("imageio_ffmpeg")
        return importlib.import_module("imageio.v2")
    except ImportError:
        raise ConfigError("<environment>", "", "video needs the optional extra 'viz' "
                          f"(imageio, imageio-ffmpeg): {EXTRA_HINT}") from None


@dataclass(frozen=True)
class _Map:
    """World (m) -> map pixels: u = (x - x0) * scale, v = (y1 - y) * scale."""

    x0: float
    y1: float
    scale: float

    def px(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, float)
        return np.stack(((xy[..., 0] - self.x0) * self.scale,
                         (self.y1 - xy[..., 1]) * self.scale), axis=-1)

    def ipx(self, xy: np.ndarray) -> np.ndarray:
        return np.round(self.px(xy)).astype(np.int32)


def _text(img: np.ndarray, text: str, org: tuple[int, int], colour: tuple[int, int, int],
          scale: float = 0.45, thick: int = 1) -> int:
    """Put ``text`` at ``org`` (its baseline's left end) on a dark box; returns its width."""
    import cv2

    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thick)
    x, y = int(org[0]), int(org[1])
    cv2.rectangle(img, (x - 2, y - h - 3), (x + w + 2, y + base + 1), (20, 20, 20), -1)
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, thick, cv2.LINE_AA)
    return w + 4


def _even16(n: int) -> int:
    """``n`` rounded up to a multiple of 16 (H.264 macroblocks)."""
    return int(math.ceil(n / 16.0) * 16)


class _RunView(RecordedRun):
    """A recorded run (:class:`~.recording.RecordedRun`; its summary not needed, since
    ``run --video`` encodes before writing it) with what the video adds: the camera
    times of the video frames and the leader's broadcast path."""

    def __init__(self, run_dir: Path) -> None:
        super().__init__(run_dir, need_summary=False)
        self.times = self.frames["t_s"][self.frames["follower"] == 1]
        if not len(self.times):
            raise ConfigError(str(run_dir), "", "record/frames.csv holds no camera frame "
                              "(sensing.mode = 'ideal' renders none): nothing to show")
        self._broadcast = self._broadcast_samples()
        #: Every robot's odometry pose, (T, n + 1, 3), or None with the ideal plant.
        self.odom = odometry_poses(self.log) if has_odometry(self.log) else None

    def _broadcast_samples(self) -> np.ndarray:
        """(t, x, y) of the leader at every change of its commanded velocities."""
        v, w = self.log["v_mps"][:, 0], self.log["omega_radps"][:, 0]
        changed = np.ones(v.shape[0], dtype=bool)
        changed[1:] = (np.abs(np.diff(v)) > 1e-12) | (np.abs(np.diff(w)) > 1e-12)
        return np.column_stack((self.log.t_s, self.log["x_m"][:, 0],
                                self.log["y_m"][:, 0]))[changed]

    def step_at(self, t: float) -> int:
        """Index of the log step at time ``t`` (the last one at or before it)."""
        return max(0, int(np.searchsorted(self.log.t_s, t + 1e-9)) - 1)

    def map_transform(self, size_px: int, t: float) -> _Map:
        """A square view that follows the formation: centred on the robots' centroid at
        ``t``, at least :data:`MAP_SPAN_M` wide and 3 m wider than the formation."""
        now = self.log.xy[self.step_at(t)]
        now = now[np.all(np.isfinite(now), axis=1)]
        if not len(now):
            now = np.zeros((1, 2))
        centre = now.mean(axis=0)
        span = max(MAP_SPAN_M, float(np.max(np.ptp(now, axis=0))) + 3.0)
        return _Map(x0=float(centre[0] - span / 2), y1=float(centre[1] + span / 2),
                    scale=size_px / span)

    def broadcast_path(self, t: float) -> np.ndarray:
        return self._broadcast[self._broadcast[:, 0] <= t + 1e-9, 1:]


def _camera_panel(view: _RunView, follower: int, t: float, width: int, height: int
                  ) -> tuple[np.ndarray, bool | None]:
    """Follower ``follower``'s annotated view at ``t`` (BGR, (height, width, 3)) and whether
    it detected the tag (None: no frame)."""
    import cv2

    from vision_transport.perception.visibility import tag_corners_px

    row = view.frame_at(follower, t)
    img = np.zeros((height, width, 3), np.uint8)
    if row is None:
        return img, None
    path = view.frames["file"][row]
    if path:
        loaded = cv2.imread(str(record_dir(view.dir) / path), cv2.IMREAD_COLOR)
        if loaded is not None and loaded.shape[:2] == (height, width):
            img = loaded
    else:
        cv2.putText(img, "no image (dropped or frozen)", (10, height // 2),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, WHITE, 1, cv2.LINE_AA)
    detected = bool(view.frames["detected"][row])
    frame_index = int(view.frames["frame"][row])
    c = view.camera_row(follower, frame_index)
    cam = view.camera
    back = view.sc.tag.id
    mount_id = int(view.frames["tag_id"][row]) if detected else back
    mount = view.mounts.get(mount_id, view.mounts[back])
    pan = float(cam["pan_rad"][c]) if c is not None else 0.0

    def outline(pose: np.ndarray, colour: tuple[int, int, int], thick: int) -> None:
        if not np.all(np.isfinite(pose)):
            return
        uv = tag_corners_px(view.cam.K, pan, view.mount_x_m, view.mount_z_m, pose, mount,
                            view.tag_size_m, view.cam.dist)
        if uv is None or not np.all(np.isfinite(uv)) or np.abs(uv).max() > 1e5:
            return
        cv2.polylines(img, [np.round(uv).astype(np.int32)], True, colour, thick, cv2.LINE_AA)

    if c is not None:
        outline(np.array([cam["true_x_m"][c], cam["true_y_m"][c], cam["true_theta_rad"][c]]),
                YELLOW, 1)
        if detected:
            outline(np.array([cam["est_x_m"][c], cam["est_y_m"][c], cam["est_theta_rad"][c]]),
                    CYAN, 1)
    corners = view.frames["corners"][row]
    if detected and np.all(np.isfinite(corners)):
        quad = np.round(corners).astype(np.int32)
        cv2.polylines(img, [quad], True, GREEN, 2, cv2.LINE_AA)
        cv2.putText(img, f"id {int(view.frames['tag_id'][row])}", tuple(quad[0] + [0, -6]),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, GREEN, 1, cv2.LINE_AA)
    fs = 0.4 if width < 480 else 0.5
    if not detected:
        cv2.rectangle(img, (0, 0), (width - 1, height - 1), RED, 6)
        _text(img, f"LOST {view.loss_cause(follower, frame_index)}".strip(),
              (12, height - 14), RED, fs + 0.1, 2)
    _text(img, f"f{follower}  frame {frame_index}  pan {math.degrees(pan):+.0f} deg", (10, 20),
          WHITE, fs)
    x = 10
    for word, colour in (("detected", GREEN), ("estimate", CYAN), ("truth", YELLOW)):
        x += _text(img, word, (x, 22 + int(40 * fs)), colour, fs - 0.05) + 4
    return img, detected


def _map_panel(view: _RunView, tf: _Map, t: float, size: int,
               seen: dict[int, bool | None]) -> np.ndarray:
    """The top-down map at ``t`` (BGR, (size, size, 3))."""
    img = np.full((size, size, 3), 250, np.uint8)
    s = view.step_at(t)
    _draw_obstacles_and_goal(img, view.sc, tf, size)
    _draw_paths_and_payload(img, view, tf, t, s)
    poses = [(view.log["x_m"][s, r], view.log["y_m"][s, r], view.log["theta_rad"][s, r])
             for r in range(view.n_followers + 1)]
    if view.odom is not None:
        _draw_odometry_trails(img, view, tf, s)
    img = _draw_camera_wedges(img, view, tf, s, poses, seen)
    _draw_people(img, view, tf, s)
    _draw_robots(img, view, tf, poses)
    if view.odom is not None:
        _draw_odometry_poses(img, view, tf, s)
    _draw_legend(img, view, tf, s, size)
    return img


def _draw_people(img: np.ndarray, view: _RunView, tf: _Map, s: int) -> None:
    """The people (``[[people]]``) at step ``s``: blue discs of their radius."""
    import cv2

    for k, cfg in enumerate(view.sc.people[:view.log.people.shape[1]]):
        x, y = view.log.people[s, k, :2]
        if np.isfinite(x) and np.isfinite(y):
            cv2.circle(img, tuple(tf.ipx([x, y])), max(2, int(cfg.radius_m * tf.scale)),
                       PERSON_BGR, -1, cv2.LINE_AA)


def _draw_obstacles_and_goal(img: np.ndarray, sc: Any, tf: _Map, size: int) -> None:
    """Obstacles in grey; the goal as a star, or an arrow at the border towards it."""
    import cv2

    for ob in sc.obstacles:
        if ob.shape == "cylinder":
            cv2.circle(img, tuple(tf.ipx([ob.x_m, ob.y_m])), max(1, int(ob.radius_m * tf.scale)),
                       GREY, -1, cv2.LINE_AA)
        else:
            c, sn = math.cos(ob.yaw_rad), math.sin(ob.yaw_rad)
            hx, hy = ob.size_x_m / 2, ob.size_y_m / 2
            box = np.array([[ob.x_m + c * a - sn * b, ob.y_m + sn * a + c * b]
                            for a, b in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))])
            cv2.fillPoly(img, [tf.ipx(box)], GREY, cv2.LINE_AA)
    goal = tf.px([sc.goal.x_m, sc.goal.y_m])
    if np.all((goal >= 0) & (goal < size)):
        cv2.drawMarker(img, tuple(np.round(goal).astype(int)), (0, 120, 0), cv2.MARKER_STAR,
                       16, 2)
    else:
        c0 = np.array([size / 2, size / 2])
        d = (goal - c0) / np.linalg.norm(goal - c0)
        tip = c0 + d * (size / 2 - 8) / max(abs(d[0]), abs(d[1]))
        cv2.arrowedLine(img, tuple(np.round(tip - 24 * d).astype(int)),
                        tuple(np.round(tip).astype(int)), (0, 120, 0), 2, cv2.LINE_AA,
                        tipLength=0.4)


def _draw_paths_and_payload(img: np.ndarray, view: _RunView, tf: _Map, t: float,
                            s: int) -> None:
    """The leader's broadcast path, the followers' trails, the formation polygon and the
    payload at its centroid, at step ``s``."""
    import cv2

    log = view.log
    path = view.broadcast_path(t)
    if len(path) >= 1:
        pts = np.vstack((path, [[log["x_m"][s, 0], log["y_m"][s, 0]]]))
        cv2.polylines(img, [tf.ipx(pts)], False, (120, 120, 255), 1, cv2.LINE_AA)
    xy = log.xy
    for r in range(1, view.n_followers + 1):
        trail = xy[: s + 1, r]
        trail = trail[np.all(np.isfinite(trail), axis=1)]
        if len(trail) > 1:
            cv2.polylines(img, [tf.ipx(trail)], False, (215, 215, 215), 1, cv2.LINE_AA)
    now = xy[s]
    if np.all(np.isfinite(now)):
        cv2.polylines(img, [tf.ipx(now)], True, (200, 160, 90), 1, cv2.LINE_AA)
        centroid = now.mean(axis=0)
        half = 0.15
        sq = centroid + np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
        cv2.fillPoly(img, [tf.ipx(sq)], (90, 60, 20), cv2.LINE_AA)


def _draw_camera_wedges(img: np.ndarray, view: _RunView, tf: _Map, s: int, poses: list,
                        seen: dict[int, bool | None]) -> np.ndarray:
    """Each follower's field of view, green where it sees the tag, red where it lost it."""
    import cv2

    hfov = math.radians(view.sc.camera.hfov_deg)
    # The wedges first, translucent, so that no robot is tinted by one.
    for r in range(1, view.n_followers + 1):
        (x, y, th), pan = poses[r], view.log["pan_rad"][s, r]
        if not (np.isfinite(x) and np.isfinite(pan)):
            continue
        a = th + pan
        wedge = np.array([[x, y]] + [[x + WEDGE_M * math.cos(a + d),
                                      y + WEDGE_M * math.sin(a + d)]
                                     for d in np.linspace(-hfov / 2, hfov / 2, 9)])
        state = seen.get(r)
        overlay = img.copy()
        cv2.fillPoly(overlay, [tf.ipx(wedge)],
                     GREEN if state else (RED if state is False else GREY), cv2.LINE_AA)
        img = cv2.addWeighted(overlay, 0.25, img, 0.75, 0.0)
    return img


def _draw_robots(img: np.ndarray, view: _RunView, tf: _Map, poses: list) -> None:
    """Every robot as a disc of its body radius with a heading tick and its name."""
    import cv2

    sc = view.sc
    for r, (x, y, th) in enumerate(poses):
        if not np.isfinite(x):
            continue
        radius = (sc.leader.body_radius_m if r == 0 else sc.followers[r - 1].body_radius_m)
        centre = tf.ipx([x, y])
        cv2.circle(img, tuple(centre), max(2, int(radius * tf.scale)),
                   ROBOT_COLOURS[r % len(ROBOT_COLOURS)], -1, cv2.LINE_AA)
        tip = tf.ipx([x + 2.5 * radius * math.cos(th), y + 2.5 * radius * math.sin(th)])
        cv2.line(img, tuple(centre), tuple(tip), DARK, 2, cv2.LINE_AA)
        cv2.putText(img, view.log.robots[r], tuple(centre + [6, -6]),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, DARK, 1, cv2.LINE_AA)


def _dashed_polyline(img: np.ndarray, pts_px: np.ndarray, colour: tuple[int, int, int],
                     dash_px: float = DASH_PX) -> None:
    """``pts_px`` (N, 2), float map pixels, as a dashed line: ``dash_px`` drawn, then
    ``dash_px`` left out, along the line's length (OpenCV draws no dashes itself)."""
    import cv2

    pts = np.asarray(pts_px, dtype=float)
    step = np.hypot(*np.diff(pts, axis=0).T)
    pts = pts[np.concatenate(([True], step > 1e-9))]  # np.interp wants rising lengths
    if len(pts) < 2:
        return
    along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    s = np.arange(0.0, along[-1] + dash_px, dash_px)
    q = np.column_stack((np.interp(s, along, pts[:, 0]), np.interp(s, along, pts[:, 1])))
    q = np.round(q).astype(np.int32)
    dashes = [q[i:i + 2] for i in range(0, len(q) - 1, 2)]
    if dashes:
        cv2.polylines(img, dashes, False, colour, 1, cv2.LINE_AA)


def _draw_odometry_trails(img: np.ndarray, view: _RunView, tf: _Map, s: int) -> None:
    """Every robot's odometry path up to step ``s``, dashed, a lighter shade of its
    colour."""
    assert view.odom is not None
    for r in range(view.n_followers + 1):
        trail = view.odom[: s + 1, r, :2]
        trail = trail[np.all(np.isfinite(trail), axis=1)]
        if len(trail) > 1:
            _dashed_polyline(img, tf.px(trail), _light(ROBOT_COLOURS[r % len(ROBOT_COLOURS)]))


def _draw_odometry_poses(img: np.ndarray, view: _RunView, tf: _Map, s: int) -> None:
    """Every robot's odometry pose at step ``s``: a ring in its colour, 2 px wider than
    its body (so that it shows around the disc where odometry agrees with the truth),
    with a heading tick."""
    import cv2

    assert view.odom is not None
    sc = view.sc
    for r in range(view.n_followers + 1):
        x, y, th = view.odom[s, r]
        if not (np.isfinite(x) and np.isfinite(y) and np.isfinite(th)):
            continue
        radius = sc.leader.body_radius_m if r == 0 else sc.followers[r - 1].body_radius_m
        colour = ROBOT_COLOURS[r % len(ROBOT_COLOURS)]
        centre = tf.ipx([x, y])
        cv2.circle(img, tuple(centre), max(2, int(radius * tf.scale)) + 2, colour, 1,
                   cv2.LINE_AA)
        tip = tf.ipx([x + 2.0 * radius * math.cos(th), y + 2.0 * radius * math.sin(th)])
        cv2.line(img, tuple(centre), tuple(tip), colour, 1, cv2.LINE_AA)


def _draw_odometry_key(img: np.ndarray, size: int, fs: float) -> None:
    """The legend entry of the odometry drawing, bottom left: a hollow disc, a dash,
    "odometry"."""
    import cv2

    y = size - 12
    cv2.circle(img, (14, y - 4), 6, DARK, 1, cv2.LINE_AA)
    _dashed_polyline(img, np.array([[22.0, y - 4.0], [46.0, y - 4.0]]), DARK, 4.0)
    _text(img, "odometry", (52, y), WHITE, fs)


def _draw_legend(img: np.ndarray, view: _RunView, tf: _Map, s: int, size: int) -> None:
    """The time and each follower's process (top left), a scale bar (bottom right) and,
    with a drive plant, the odometry's legend entry (bottom left)."""
    import cv2

    log = view.log
    fs = 0.4 if size < 400 else 0.5
    step_px = int(34 * fs) + 4
    _text(img, f"t = {log.t_s[s]:.1f} s", (8, step_px), WHITE, fs)
    for r in range(1, view.n_followers + 1):
        _text(img, f"f{r}: {log['process'][s, r]}", (8, step_px * (r + 1)),
              _light(ROBOT_COLOURS[r % len(ROBOT_COLOURS)]), fs)
    span_m = size / tf.scale
    bar_m = 1.0 if span_m < 15 else 5.0
    y = size - 10
    cv2.line(img, (size - 10 - int(bar_m * tf.scale), y), (size - 10, y), DARK, 2)
    cv2.putText(img, f"{bar_m:.0f} m", (size - 10 - int(bar_m * tf.scale), y - 5),
                cv2.FONT_HERSHEY_SIMPLEX, 0.4, DARK, 1, cv2.LINE_AA)
    if view.odom is not None:
        _draw_odometry_key(img, size, fs)


def _light(colour: tuple[int, int, int]) -> tuple[int, int, int]:
    """A lighter shade of ``colour``, readable on the dark text box."""
    return tuple(int(c + 0.5 * (255 - c)) for c in colour)


def compose_frame(view: _RunView, t: float, map_size: int) -> np.ndarray:
    """One video frame at camera time ``t``: the followers' views then the map, RGB."""
    import cv2

    w, h = view.cam.width, view.cam.height
    panels, seen = [], {}
    for k in range(1, view.n_followers + 1):
        img, detected = _camera_panel(view, k, t, w, h)
        panels.append(img)
        seen[k] = detected
    panels.append(_map_panel(view, view.map_transform(map_size, t), t, map_size, seen))
    H = max(p.shape[0] for p in panels)
    row = np.concatenate([np.pad(p, ((0, H - p.shape[0]), (0, 0), (0, 0))) for p in panels],
                         axis=1)
    out = np.zeros((_even16(row.shape[0]), _even16(row.shape[1]), 3), np.uint8)
    out[: row.shape[0], : row.shape[1]] = row
    return cv2.cvtColor(out, cv2.COLOR_BGR2RGB)


def make_video(run_dir: Path | str, out: Path | str | None = None,
               progress: bool = False) -> Path:
    """Write the MP4 of a recorded run (module docstring).

    Args:
        run_dir: a finished run directory with ``record/`` (``run --record``).
        out: the video file (default ``run_dir/video.mp4``).
        progress: a progress bar on stderr.

    Returns:
        the video's path.

    Raises:
        ConfigError: the extra ``viz`` is missing.
        ConfigError: also when ``run_dir`` is not a finished recorded run.
    """
    iio = require_viz()
    run_dir = Path(run_dir)
    view = _RunView(run_dir)
    target = Path(out) if out is not None else run_dir / VIDEO_NAME
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.stem}.tmp{target.suffix}")
    map_size = view.cam.height
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(view.times), unit="frame", desc="video", leave=False)
    writer = iio.get_writer(str(tmp), fps=view.sc.camera.rate_hz, codec="libx264",
                            quality=7, macro_block_size=16, ffmpeg_log_level="error",
                            pixelformat="yuv420p")
    try:
        for t in view.times:
            writer.append_data(compose_frame(view, float(t), map_size))
            if bar is not None:
                bar.update(1)
        writer.close()
        os.replace(tmp, target)
    except BaseException:
        writer.close()
        tmp.unlink(missing_ok=True)
        raise
    finally:
        if bar is not None:
            bar.close()
    return target
