"""``vision-transport sensing-check``: tag detection, PnP and lidar measured against truth.

One follower sits at the origin of G facing +x with a random pan angle; the leader is
placed at N random poses in front of its camera (range 0.8-4 m from the optical centre to
the tag centre, the tag centre's bearing inside the FOV, the tag tilted by up to +-60 deg
from facing the camera), with a few obstacles around (behind and beside the follower,
never in the line of sight). Each pose is rendered (PyBullet TinyRenderer, Gaussian pixel
noise from the run's Generator), detected (``perception.tags``), and solved
(``perception.pose``: IPPE_SQUARE starts, ground-plane constrained refinement, single
frame, no prior). Then 200 frames without the tag in view
(the leader turned away, or outside the FOV) count false positives, and one noise-free
lidar scan is compared with analytic distances to the obstacles.

Files (all written atomically): ``sensing.csv`` (one row per pose), ``sensing.json``
(metrics), ``camera.yaml`` (intrinsics + tag_size_m), ``frames/pose_0000.png``...

Corner-refinement comparison (every method on the same rendered frames; corner error
against the projected true corners; ``refinement`` block of sensing.json): see
:func:`compare_refinements` and the report of the run for the numbers that set
``perception.tags.DEFAULT_REFINEMENT``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vision_transport.config import (
    RENDER_MODES,
    CameraConfig,
    LidarConfig,
    ObstacleConfig,
    TagConfig,
)
from vision_transport.control.geometry import wrap_angle
from vision_transport.errors import VisionTransportError
from vision_transport.eval.metrics.geometry import analytic_ranges
from vision_transport.eval.rundir.schema import (
    CAMERA_YAML_NAME,
    SENSING_COLUMNS,
    SENSING_CSV_NAME,
    SENSING_JSON_NAME,
)
from vision_transport.eval.rundir.writer import atomic_write_bytes, atomic_write_text, json_safe
from vision_transport.eval.sensing.poses import (
    Placement,
    in_view_placement,
    out_of_view_placement,
)
from vision_transport.eval.sensing.report import WINDOW_PREDICTION_ERROR, SensingReport
from vision_transport.eval.sensing.stats import (
    SensingRecords,
    mean_times,
    pose_errors,
    pose_statistics,
    refinement_comparison,
    rms,
    targets,
)
from vision_transport.perception.camera_model import project, write_camera_yaml
from vision_transport.perception.pose import (
    R_LINK_TAG,
    TagMount,
    estimate_leader_pose,
    tag_mount_from_link_pose,
    tag_object_points,
)
from vision_transport.perception.tags import (
    DEFAULT_REFINEMENT,
    DETECT_PAD_PX,
    REFINEMENTS,
    TagDetector,
)
from vision_transport.perception.window import panels_from_mounts, predict_window
from vision_transport.sim.assets import panel_side_m

#: growth (scale, px) of the check's windows about the whole panel: the windows of the
#: fixed prediction error WINDOW_PREDICTION_ERROR (5 cm, 3 deg), not a run's belief.
CHECK_WINDOW_MARGINS = (1.2, 8.0)
#: obstacles of the check (G = follower frame): behind and beside the follower, never in
#: the camera's line of sight to a leader at <= 4 m (|pan| <= 1 rad + half FOV).
CHECK_OBSTACLES: tuple[ObstacleConfig, ...] = (
    ObstacleConfig(shape="cylinder", x_m=-2.5, y_m=1.5, radius_m=0.4),
    ObstacleConfig(shape="cylinder", x_m=-3.0, y_m=-2.2, radius_m=0.6),
    ObstacleConfig(shape="box", x_m=-2.0, y_m=-4.0, size_x_m=1.2, size_y_m=0.6, yaw_rad=0.4),
    ObstacleConfig(shape="box", x_m=-4.2, y_m=0.3, size_x_m=0.5, size_y_m=1.5, yaw_rad=-0.7),
)


def _png_bytes(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("cv2.imencode failed")
    return buf.tobytes()


# ---------------------------------------------------------------------------------------
# the check, step by step


@dataclass
class _Check:
    """What the check runs with: configs, detectors, and (once the world is up) the rig.

    ``methods`` are the corner refinements run on every frame (``refinement`` among
    them); ``any_id`` accepts every tag id (false positives of any id).
    """

    out_dir: Path
    tag: TagConfig
    cam_cfg: CameraConfig
    lidar_cfg: LidarConfig
    refinement: str
    methods: list[str]
    detectors: dict[str, TagDetector]
    any_id: TagDetector
    obj: np.ndarray
    half_fov: float
    save_frames: bool
    prior_heading_std_deg: float
    render_mode: str = "full"
    noise_rng: Any = None
    window_rng: Any = None
    panels: tuple = ()
    windows: list = field(default_factory=list)
    fallbacks: int = 0
    world: Any = None
    camera: Any = None
    mount: TagMount | None = None


def _setup(out_dir: Path, tag: TagConfig, width_px: int, height_px: int, hfov_deg: float,
           refinement: str, compare: bool, save_frames: bool,
           prior_heading_std_deg: float, distortion=(0.0,) * 5) -> _Check:
    """Configs and detectors (the main refinement plus, with ``compare``, every other)."""
    methods = list(REFINEMENTS) if compare else [refinement]
    if refinement not in methods:
        methods.append(refinement)
    return _Check(
        out_dir=out_dir, tag=tag,
        cam_cfg=CameraConfig(width_px=int(width_px), height_px=int(height_px),
                             hfov_deg=float(hfov_deg),
                             distortion=tuple(float(v) for v in distortion)),
        lidar_cfg=LidarConfig(), refinement=refinement, methods=methods,
        detectors={m: TagDetector(tag.family, allowed_ids=[tag.id], refinement=m)
                   for m in methods},
        any_id=TagDetector(tag.family, allowed_ids=None, refinement=refinement),
        obj=tag_object_points(tag.size_m), half_fov=math.radians(hfov_deg) / 2.0,
        save_frames=save_frames, prior_heading_std_deg=prior_heading_std_deg)


def _mount_rig(check: _Check, world: Any) -> None:
    """Follower at the origin of G facing +x; its camera; the leader's tag mount."""
    from vision_transport.sim.camera import PanCamera

    check.world = world
    check.camera = PanCamera(world, "f1")
    world.set_robot_pose("f1", 0.0, 0.0, 0.0)
    world.set_robot_pose("leader", 0.0, 0.0, 0.0)
    check.mount = tag_mount_from_link_pose(np.eye(3), np.zeros(3),
                                           *world.link_pose("leader", "tag_back"))
    check.panels = panels_from_mounts([check.mount], panel_side_m(check.tag.size_m))


def _true_corners_px(check: _Check) -> np.ndarray:
    """The tag's corners projected from the placed panel link (truth), (4, 2) px."""
    R_wk, t_wk = check.world.link_pose("leader", "tag_back")
    corners_w = check.obj @ (R_wk @ R_LINK_TAG).T + t_wk
    R_cw, t_cw = check.camera.extrinsics()
    return project(check.camera.K, R_cw, t_cw, corners_w, check.camera.model.dist)


def _estimate(check: _Check, d: Any, pan: float, **kwargs: Any) -> Any:
    """Single-frame PnP of a detection (with the lens's true distortion), or None."""
    cam = check.cam_cfg
    return estimate_leader_pose(d, check.camera.K, check.camera.model.dist, check.tag.size_m,
                                pan, cam.mount_x_m, cam.mount_z_m, check.mount, **kwargs)


def _pose_row(i: int, pl: Placement, truth: np.ndarray, d: Any, est: Any,
              true_uv: np.ndarray, render_ms: float, rec: dict[str, list]) -> dict[str, Any]:
    """One ``sensing.csv`` row: placement, truth, the main refinement's results."""
    return {
        "pose": i, "range_m": pl.range_m, "tilt_deg": math.degrees(pl.tilt_rad),
        "bearing_deg": math.degrees(pl.bearing_rad), "pan_rad": pl.pan_rad,
        "true_x_m": truth[0], "true_y_m": truth[1], "true_theta_rad": truth[2],
        "detected": int(est is not None),
        "tag_id": "" if d is None else d.tag_id,
        "est_x_m": "" if est is None else est.x_m,
        "est_y_m": "" if est is None else est.y_m,
        "est_theta_rad": "" if est is None else est.theta_rad,
        "position_error_m": "" if est is None else rec["pos"][-1],
        "heading_error_deg": "" if est is None else rec["head"][-1],
        "corner_rms_px": "" if d is None else rms(
            np.linalg.norm(d.corners_px - true_uv, axis=1)),
        "reprojection_px": "" if est is None else est.reprojection_error_px,
        "render_ms": render_ms,
        "detect_ms": rec["ms"][-1],
        "pnp_ms": "" if est is None else est.pnp_ms,
    }


def _detect_and_solve(check: _Check, method: str, frame: Any, pan: float,
                      truth: np.ndarray, true_uv: np.ndarray, rec: dict[str, list],
                      dets: list | None = None) -> tuple[Any, Any]:
    """Detect with one refinement (unless ``dets`` already holds its detections in
    ``frame``) and solve PnP; record its errors; (detection, estimate)."""
    if dets is None:
        dets = check.detectors[method].detect(frame.rgb, offset_px=_offset(frame),
                                              pad_px=DETECT_PAD_PX)
    d = dets[0] if dets else None
    rec["det"].append(d is not None)
    rec["ms"].append(dets[0].detect_ms if dets else math.nan)
    est = None if d is None else _estimate(check, d, pan, t_s=frame.t_s)
    if d is not None:
        rec["corner"].extend(np.linalg.norm(d.corners_px - true_uv, axis=1))
    if est is not None:
        rec["pos"].append(math.hypot(est.x_m - truth[0], est.y_m - truth[1]))
        rec["head"].append(math.degrees(wrap_angle(est.theta_rad - truth[2])))
    return d, est


def _offset(frame: Any) -> tuple[int, int]:
    return (0, 0) if frame.window_px is None else frame.window_px[:2]


def _expose(check: _Check, pl: Placement, i: int) -> tuple[Any, float, list | None]:
    """Render pose i as a run would: in full, or (window mode) the window around the
    leader's panel predicted from the true pose perturbed by a typical prediction error
    (:data:`WINDOW_PREDICTION_ERROR`), with the full frame of the same exposure when the
    window misses. Returns (the frame detected on, render ms of the exposure, the main
    refinement's detections in that frame where the window probe already made them, else
    None)."""
    cam = check.camera
    if check.render_mode == "full":
        frame = cam.render(t_s=float(i), rng=check.noise_rng)
        return frame, frame.render_ms, None
    err_m, err_deg = WINDOW_PREDICTION_ERROR
    ang = check.window_rng.uniform(-math.pi, math.pi)
    sign = 1.0 if check.window_rng.uniform() < 0.5 else -1.0
    predicted = np.array(pl.leader) + np.array([err_m * math.cos(ang), err_m * math.sin(ang),
                                                sign * math.radians(err_deg)])
    cfg = check.cam_cfg
    window = predict_window(cam.K, cfg.width_px, cfg.height_px, pl.pan_rad, cfg.mount_x_m,
                            cfg.mount_z_m, predicted, check.panels,
                            margin_scale=CHECK_WINDOW_MARGINS[0],
                            margin_px=CHECK_WINDOW_MARGINS[1], clip=True,
                            dist=cam.model.dist)
    frame = cam.render(t_s=float(i), rng=check.noise_rng, window=window)
    render_ms = frame.render_ms
    if window is None:
        return frame, render_ms, None
    check.windows.append(window[2] * window[3])
    probe = check.detectors[check.refinement].detect(frame.rgb, offset_px=window[:2],
                                                     pad_px=DETECT_PAD_PX)
    if probe:
        return frame, render_ms, probe
    check.fallbacks += 1
    frame = cam.render(t_s=float(i), rng=check.noise_rng, same_exposure=True)
    return frame, render_ms + frame.render_ms, None


def _measure_pose(rng: np.random.Generator, check: _Check, records: SensingRecords, i: int
                  ) -> None:
    """Place the leader in view, render, then detect and solve with every refinement."""
    pl = in_view_placement(rng, check)
    check.world.set_robot_pose("leader", *pl.leader)
    frame, render_ms, probe = _expose(check, pl, i)
    records.render_ms.append(render_ms)
    if check.save_frames:
        atomic_write_bytes(check.out_dir / "frames" / f"pose_{i:04d}.png",
                           _png_bytes(frame.rgb))
    true_uv = _true_corners_px(check)
    truth = np.array(pl.leader)
    prior = truth + np.array([0.0, 0.0, math.radians(
        rng.normal(0.0, check.prior_heading_std_deg))])
    row: dict[str, Any] = {}
    for m in check.methods:
        rec = records.per_method[m]
        d, est = _detect_and_solve(check, m, frame, pl.pan_rad, truth, true_uv, rec,
                                   probe if m == check.refinement else None)
        if m != check.refinement:
            continue
        if est is not None:
            records.pnp_ms.append(est.pnp_ms)
            withp = _estimate(check, d, pl.pan_rad, prediction=prior)
            records.prior_head_err.append(math.degrees(wrap_angle(withp.theta_rad - truth[2])))
        row = _pose_row(i, pl, truth, d, est, true_uv, render_ms, rec)
    records.rows.append(row)


def _false_positives(rng: np.random.Generator, check: _Check, first_t: int,
                     n_frames: int) -> tuple[int, int]:
    """Detections in frames without the tag in view: (of the leader's id, of any id)."""
    fp = fp_any = 0
    for k in range(n_frames):
        pl = out_of_view_placement(rng, check, k)
        check.world.set_robot_pose("leader", *pl.leader)
        frame = check.camera.render(t_s=float(first_t + k), rng=check.noise_rng)
        fp += len(check.detectors[check.refinement].detect(frame.rgb, pad_px=DETECT_PAD_PX))
        fp_any += len(check.any_id.detect(frame.rgb, pad_px=DETECT_PAD_PX))
    return fp, fp_any


def _lidar_check(check: _Check) -> dict[str, Any]:
    """One noise-free scan against analytic distances (leader parked far away)."""
    from vision_transport.sim.lidar import Lidar

    world, lidar_cfg = check.world, check.lidar_cfg
    world.set_robot_pose("leader", 0.0, -60.0, 0.0)
    lidar = Lidar(world, dataclasses.replace(lidar_cfg, noise_std_m=0.0), rng=None,
                  start_radius_m=world.follower_configs[0].body_radius_m)
    fpose = (0.3, -0.2, 0.35)
    world.set_robot_pose("f1", *fpose)
    scan = lidar.scan(fpose, exclude_body=world.body_id("f1"))
    truth_r = analytic_ranges(np.array(fpose[:2]), scan.angles + fpose[2], CHECK_OBSTACLES)
    truth_r[truth_r > lidar_cfg.range_m] = np.inf
    both = np.isfinite(truth_r) & np.isfinite(scan.ranges)
    mismatched = int(np.sum(np.isfinite(truth_r) != np.isfinite(scan.ranges)))
    lidar_err = float(np.max(np.abs(scan.ranges[both] - truth_r[both]))) if both.any() \
        else math.nan
    return {"lidar_max_error_m": lidar_err, "lidar_beams_compared": int(both.sum()),
            "lidar_beams_mismatched": mismatched}


def _write_outputs(check: _Check, records: SensingRecords, metrics: dict[str, Any]) -> None:
    """``sensing.csv``, ``sensing.json`` and ``camera.yaml``, each atomically."""
    out_dir = check.out_dir
    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=SENSING_COLUMNS, lineterminator="\n")
    wr.writeheader()
    for r in records.rows:
        wr.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v) for k, v in r.items()})
    atomic_write_text(out_dir / SENSING_CSV_NAME, buf.getvalue())
    atomic_write_text(out_dir / SENSING_JSON_NAME,
                      json.dumps(json_safe(metrics), indent=2, sort_keys=True) + "\n")
    # the sizes as the caller gave them (they are in sensing.json too)
    write_camera_yaml(out_dir / CAMERA_YAML_NAME, check.camera.K, check.camera.model.dist,
                      metrics["width_px"], metrics["height_px"], check.tag.size_m)


def run_sensing_check(out_dir: Path, n_poses: int = 200, seed: int = 0, width_px: int = 640,
                      height_px: int = 480, hfov_deg: float = 70.0,
                      tag: TagConfig | None = None, refinement: str = DEFAULT_REFINEMENT,
                      n_false_positive_frames: int = 200, save_frames: bool = True,
                      compare: bool = True, prior_heading_std_deg: float = 10.0,
                      render_mode: str = "full", distortion=(0.0,) * 5) -> SensingReport:
    """Measure detection, PnP and lidar against truth and write the check's files.

    Args:
        out_dir: output folder (created).
        n_poses: leader poses in view.
        seed: seed of the numpy Generator (poses, pixel noise, prior noise).
        width_px, height_px, hfov_deg: camera.
        tag: tag config (id, size, centre height); default TagConfig().
        refinement: corner refinement of the main figures.
        n_false_positive_frames: frames without the tag in view.
        save_frames: write ``frames/pose_XXXX.png``.
        compare: also run every corner refinement on the same frames.
        prior_heading_std_deg: std of the heading error of the prior handed to the IPPE
            disambiguation for the "with prior" figure (the estimator's belief in a run).
        render_mode: "full", or "window": each pose rendered in the window predicted
            from the true pose perturbed by :data:`WINDOW_PREDICTION_ERROR` (falling back
            to the full frame when it misses), as a run renders it. The poses are the same
            in both modes (placements, pixel noise and perturbations draw from separate
            streams of the seed).
        distortion: the lens's (k1, k2, p1, p2, k3) (``camera.distortion``): rendered
            through, and PnP told (as a calibrated camera would be).

    Returns:
        :class:`SensingReport`.
    """
    # pybullet is imported here so that importing this module stays light
    from vision_transport.sim.world import World

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if save_frames:
        (out_dir / "frames").mkdir(exist_ok=True)
    if render_mode not in RENDER_MODES:
        raise VisionTransportError(f"unknown render mode {render_mode!r}; valid: "
                                   f"{', '.join(RENDER_MODES)}")
    rng, noise_rng, window_rng = (np.random.default_rng(s)
                                  for s in np.random.SeedSequence(seed).spawn(3))
    tag = tag or TagConfig()
    check = _setup(out_dir, tag, width_px, height_px, hfov_deg, refinement, compare,
                   save_frames, prior_heading_std_deg, distortion)
    check.render_mode, check.noise_rng, check.window_rng = render_mode, noise_rng, window_rng
    records = SensingRecords.for_methods(check.methods)
    with World(camera=check.cam_cfg, tag=tag, followers=1, obstacles=CHECK_OBSTACLES,
               lidar=check.lidar_cfg, with_payload=False) as world:
        _mount_rig(check, world)
        for i in range(n_poses):
            _measure_pose(rng, check, records, i)
        fp, fp_any = _false_positives(rng, check, n_poses, n_false_positive_frames)
        lidar = _lidar_check(check)

    errors = pose_errors(records, refinement)
    metrics: dict[str, Any] = {
        "n_poses": n_poses, "seed": seed, "width_px": width_px, "height_px": height_px,
        "hfov_deg": hfov_deg, "tag_size_m": tag.size_m, "tag_id": tag.id,
        "refinement": refinement, "pixel_noise_std": check.cam_cfg.pixel_noise_std,
        "render_mode": render_mode, "distortion": list(check.cam_cfg.distortion),
        "windows": len(check.windows),
        "median_window_px": float(np.median(check.windows)) if check.windows else 0.0,
        "window_fallbacks": check.fallbacks,
        **pose_statistics(errors, records, prior_heading_std_deg),
        "false_positives": int(fp), "false_positives_any_id": int(fp_any),
        "false_positive_frames": int(n_false_positive_frames),
        **mean_times(records, refinement), **lidar,
    }
    metrics["targets"] = targets(errors, metrics)
    if compare:
        metrics["refinement_comparison"] = refinement_comparison(records.per_method)
    _write_outputs(check, records, metrics)
    return SensingReport(out_dir=out_dir, metrics=metrics)


def compare_refinements(out_dir: Path, n_poses: int = 200, seed: int = 0,
                        width_px: int = 640, height_px: int = 480) -> dict[str, Any]:
    """Corner refinement comparison: every method on the same frames (no files but JSON).

    Returns:
        ``{method: {detection_rate, corner_rms_px, position_rms_m, heading_rms_deg,
        detect_ms}}``.
    """
    t0 = time.perf_counter()
    rep = run_sensing_check(out_dir, n_poses=n_poses, seed=seed, width_px=width_px,
                            height_px=height_px, n_false_positive_frames=0,
                            save_frames=False, compare=True)
    out = dict(rep.metrics["refinement_comparison"])
    out["_wall_s"] = time.perf_counter() - t0
    return out


__all__ = ["CHECK_OBSTACLES", "SensingReport", "compare_refinements", "run_sensing_check"]
