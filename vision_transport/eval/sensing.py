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
    CameraConfig,
    LidarConfig,
    ObstacleConfig,
    TagConfig,
)
from vision_transport.control.geometry import wrap_angle
from vision_transport.eval.rundir import atomic_write_bytes, atomic_write_text, json_safe
from vision_transport.perception.camera_model import project, write_camera_yaml
from vision_transport.perception.pose import (
    R_LINK_TAG,
    TagMount,
    estimate_leader_pose,
    tag_mount_from_link_pose,
    tag_object_points,
)
from vision_transport.perception.tags import DEFAULT_REFINEMENT, REFINEMENTS, TagDetector

#: obstacles of the check (G = follower frame): behind and beside the follower, never in
#: the camera's line of sight to a leader at <= 4 m (|pan| <= 1 rad + half FOV).
CHECK_OBSTACLES: tuple[ObstacleConfig, ...] = (
    ObstacleConfig(shape="cylinder", x_m=-2.5, y_m=1.5, radius_m=0.4),
    ObstacleConfig(shape="cylinder", x_m=-3.0, y_m=-2.2, radius_m=0.6),
    ObstacleConfig(shape="box", x_m=-2.0, y_m=-4.0, size_x_m=1.2, size_y_m=0.6, yaw_rad=0.4),
    ObstacleConfig(shape="box", x_m=-4.2, y_m=0.3, size_x_m=0.5, size_y_m=1.5, yaw_rad=-0.7),
)

#: targets of the check (issue 2).
TARGET_DETECTION_RATE = 0.99
TARGET_HEADING_RMS_DEG = 2.0

CSV_COLUMNS = ("pose", "range_m", "tilt_deg", "bearing_deg", "pan_rad", "true_x_m",
               "true_y_m", "true_theta_rad", "detected", "tag_id", "est_x_m", "est_y_m",
               "est_theta_rad", "position_error_m", "heading_error_deg", "corner_rms_px",
               "reprojection_px", "render_ms", "detect_ms", "pnp_ms")


# ---------------------------------------------------------------------------------------
# analytic lidar distances


def ray_distance_cylinder(origin: np.ndarray, dirs: np.ndarray, ob: ObstacleConfig
                          ) -> np.ndarray:
    """Distance along unit rays ``origin + s * dirs`` to a cylinder's circle, shape (N,), m.

    ``inf`` where the ray misses (or the origin is inside).
    """
    oc = np.asarray(origin, float) - np.array([ob.x_m, ob.y_m])
    b = dirs @ oc
    c = oc @ oc - ob.radius_m ** 2
    disc = b * b - c
    with np.errstate(invalid="ignore"):
        s = -b - np.sqrt(disc)
    return np.where((disc >= 0.0) & (s > 0.0), s, np.inf)


def ray_distance_box(origin: np.ndarray, dirs: np.ndarray, ob: ObstacleConfig) -> np.ndarray:
    """Distance along unit rays to a yawed box's rectangle (slab method), shape (N,), m."""
    c, s = math.cos(ob.yaw_rad), math.sin(ob.yaw_rad)
    R = np.array([[c, -s], [s, c]])
    o = R.T @ (np.asarray(origin, float) - np.array([ob.x_m, ob.y_m]))
    d = dirs @ R  # rows: R^T d
    half = np.array([ob.size_x_m / 2.0, ob.size_y_m / 2.0])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.where((t_near <= t_far) & (t_near > 0.0), t_near, np.inf)


def analytic_ranges(origin: np.ndarray, angles_world: np.ndarray,
                    obstacles: tuple[ObstacleConfig, ...] | list[ObstacleConfig]) -> np.ndarray:
    """Nearest obstacle along each ray from ``origin`` (2,), angles in G, shape (N,), m."""
    dirs = np.column_stack((np.cos(angles_world), np.sin(angles_world)))
    best = np.full(dirs.shape[0], np.inf)
    for ob in obstacles:
        f = ray_distance_cylinder if ob.shape == "cylinder" else ray_distance_box
        best = np.minimum(best, f(origin, dirs, ob))
    return best


# ---------------------------------------------------------------------------------------
# report


@dataclass
class SensingReport:
    """Result of :func:`run_sensing_check`.

    Attributes:
        out_dir: where the files went.
        metrics: the contents of ``sensing.json``.
    """

    out_dir: Path
    metrics: dict[str, Any] = field(default_factory=dict)

    def summary_lines(self) -> list[str]:
        """Human-readable summary, one figure per line."""
        m = self.metrics
        t = m["targets"]
        ok = {True: "ok", False: "MISSED"}
        lines = [
            f"sensing-check: {m['n_poses']} poses at {m['width_px']}x{m['height_px']}, "
            f"hfov {m['hfov_deg']:g} deg, tag {m['tag_size_m']:g} m, refinement "
            f"{m['refinement']}, seed {m['seed']} -> {self.out_dir}",
            f"detection rate {100 * m['detection_rate']:.1f} % (range <= 3 m & tilt <= 60 deg: "
            f"{100 * m['detection_rate_near']:.1f} %, target >= 99 %: "
            f"{ok[t['detection_rate_ok']]})",
            f"range <= 3 m & tilt <= 60 deg: position RMS "
            f"{1000 * m['position_rms_near_m']:.1f} mm, "
            f"{100 * m['position_within_bound_near']:.1f} % of poses within 1 % of range + 1 cm "
            f"(target all: {ok[t['position_ok']]}); heading RMS "
            f"{m['heading_rms_near_deg']:.2f} deg (target <= 2 deg: {ok[t['heading_ok']]})",
            f"all poses (0.8-4 m): position RMS {1000 * m['position_rms_m']:.1f} mm "
            f"({100 * m['position_rel_rms']:.2f} % of range, "
            f"{100 * m['position_within_bound']:.1f} % within), heading RMS "
            f"{m['heading_rms_deg']:.2f} deg; with a prior within "
            f"{m['prior_heading_std_deg']:g} deg: {m['heading_rms_with_prior_deg']:.2f} deg",
            f"false positives {m['false_positives']} in {m['false_positive_frames']} frames "
            f"without the tag (target 0: {ok[t['false_positives_ok']]})",
            f"render {m['render_ms']:.1f} ms, detect {m['detect_ms']:.2f} ms, "
            f"PnP {m['pnp_ms']:.3f} ms (means per frame)",
            f"lidar max range error {1000 * m['lidar_max_error_m']:.3f} mm over "
            f"{m['lidar_beams_compared']} beams (noise-free)",
        ]
        for name, r in m.get("refinement_comparison", {}).items():
            lines.append(
                f"  refinement {name:8s}: detected {100 * r['detection_rate']:.1f} %, corner RMS "
                f"{r['corner_rms_px']:.3f} px, position RMS {1000 * r['position_rms_m']:.1f} mm,"
                f" heading RMS {r['heading_rms_deg']:.2f} deg, detect {r['detect_ms']:.2f} ms")
        return lines


def _rms(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


def _png_bytes(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("cv2.imencode failed")
    return buf.tobytes()


@dataclass(frozen=True)
class _Placement:
    range_m: float
    bearing_rad: float
    tilt_rad: float
    pan_rad: float
    leader: tuple[float, float, float]  # (x, y, theta) in G = follower body frame


def _place(rng: np.random.Generator, cam_xy: np.ndarray, pan: float, range_m: float,
           bearing: float, tilt: float, mount: TagMount) -> _Placement:
    """Leader pose whose tag centre is at (range, bearing) from the camera, tilted by tilt."""
    ang = pan + bearing
    tag_xy = cam_xy + range_m * np.array([math.cos(ang), math.sin(ang)])
    # the tag normal (leader -x) points back at the camera, turned by the tilt
    normal = ang + math.pi + tilt
    heading = wrap_angle(normal + math.pi)
    c, s = math.cos(heading), math.sin(heading)
    off = mount.t_lt[:2]
    leader_xy = tag_xy - np.array([c * off[0] - s * off[1], s * off[0] + c * off[1]])
    return _Placement(range_m, bearing, tilt, pan, (float(leader_xy[0]), float(leader_xy[1]),
                                                    heading))


def run_sensing_check(out_dir: Path, n_poses: int = 200, seed: int = 0, width_px: int = 640,
                      height_px: int = 480, hfov_deg: float = 70.0,
                      tag: TagConfig | None = None, refinement: str = DEFAULT_REFINEMENT,
                      n_false_positive_frames: int = 200, save_frames: bool = True,
                      compare: bool = True, prior_heading_std_deg: float = 10.0
                      ) -> SensingReport:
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

    Returns:
        :class:`SensingReport`.
    """
    # pybullet is imported here so that importing this module stays light
    from vision_transport.sim.camera import PanCamera
    from vision_transport.sim.lidar import Lidar
    from vision_transport.sim.world import World

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if save_frames:
        (out_dir / "frames").mkdir(exist_ok=True)
    rng = np.random.default_rng(seed)
    tag = tag or TagConfig()
    cam_cfg = CameraConfig(width_px=int(width_px), height_px=int(height_px),
                           hfov_deg=float(hfov_deg))
    lidar_cfg = LidarConfig()
    half_fov = math.radians(hfov_deg) / 2.0
    methods = list(REFINEMENTS) if compare else [refinement]
    if refinement not in methods:
        methods.append(refinement)
    detectors = {m: TagDetector(tag.family, allowed_ids=[tag.id], refinement=m)
                 for m in methods}
    any_id = TagDetector(tag.family, allowed_ids=None, refinement=refinement)
    obj = tag_object_points(tag.size_m)

    rows: list[dict[str, Any]] = []
    per_method: dict[str, dict[str, list]] = {m: {"det": [], "corner": [], "pos": [],
                                                  "head": [], "ms": []} for m in methods}
    prior_head_err: list[float] = []
    render_ms: list[float] = []
    pnp_ms: list[float] = []
    with World(camera=cam_cfg, tag=tag, followers=1, obstacles=CHECK_OBSTACLES,
               lidar=lidar_cfg, with_payload=False) as world:
        camera = PanCamera(world, "f1")
        K = camera.K
        world.set_robot_pose("f1", 0.0, 0.0, 0.0)
        world.set_robot_pose("leader", 0.0, 0.0, 0.0)
        mount = tag_mount_from_link_pose(np.eye(3), np.zeros(3),
                                         *world.link_pose("leader", "tag_back"))
        mx, mz = cam_cfg.mount_x_m, cam_cfg.mount_z_m
        # bearing margin: the tag's half-width at the nearest range stays inside the FOV
        margin = math.atan2(0.6 * tag.size_m, 0.8)
        for i in range(n_poses):
            pan = float(rng.uniform(-1.0, 1.0))
            world.set_pan("f1", pan)
            cam_xy = np.array([mx, 0.0])
            pl = _place(rng, cam_xy, pan, float(rng.uniform(0.8, 4.0)),
                        float(rng.uniform(-half_fov + margin, half_fov - margin)),
                        float(rng.uniform(-math.radians(60.0), math.radians(60.0))), mount)
            world.set_robot_pose("leader", *pl.leader)
            frame = camera.render(t_s=float(i), rng=rng)
            render_ms.append(frame.render_ms)
            if save_frames:
                atomic_write_bytes(out_dir / "frames" / f"pose_{i:04d}.png",
                                   _png_bytes(frame.rgb))
            # truth: corners projected from the placed panel link
            R_wk, t_wk = world.link_pose("leader", "tag_back")
            corners_w = obj @ (R_wk @ R_LINK_TAG).T + t_wk
            R_cw, t_cw = camera.extrinsics()
            true_uv = project(K, R_cw, t_cw, corners_w)
            truth = np.array(pl.leader)
            prior = truth + np.array([0.0, 0.0, math.radians(
                rng.normal(0.0, prior_heading_std_deg))])
            row: dict[str, Any] = {}
            for m in methods:
                dets = detectors[m].detect(frame.rgb)
                d = dets[0] if dets else None
                rec = per_method[m]
                rec["det"].append(d is not None)
                rec["ms"].append(dets[0].detect_ms if dets else math.nan)
                est = (None if d is None else
                       estimate_leader_pose(d, K, None, tag.size_m, pan, mx, mz, mount,
                                            t_s=frame.t_s))
                if d is not None:
                    rec["corner"].extend(np.linalg.norm(d.corners_px - true_uv, axis=1))
                if est is not None:
                    rec["pos"].append(math.hypot(est.x_m - truth[0], est.y_m - truth[1]))
                    rec["head"].append(math.degrees(wrap_angle(est.theta_rad - truth[2])))
                if m != refinement:
                    continue
                if est is not None:
                    pnp_ms.append(est.pnp_ms)
                    withp = estimate_leader_pose(d, K, None, tag.size_m, pan, mx, mz, mount,
                                                 prediction=prior)
                    prior_head_err.append(math.degrees(wrap_angle(withp.theta_rad - truth[2])))
                row = {
                    "pose": i, "range_m": pl.range_m, "tilt_deg": math.degrees(pl.tilt_rad),
                    "bearing_deg": math.degrees(pl.bearing_rad), "pan_rad": pan,
                    "true_x_m": truth[0], "true_y_m": truth[1], "true_theta_rad": truth[2],
                    "detected": int(est is not None),
                    "tag_id": "" if d is None else d.tag_id,
                    "est_x_m": "" if est is None else est.x_m,
                    "est_y_m": "" if est is None else est.y_m,
                    "est_theta_rad": "" if est is None else est.theta_rad,
                    "position_error_m": "" if est is None else rec["pos"][-1],
                    "heading_error_deg": "" if est is None else rec["head"][-1],
                    "corner_rms_px": "" if d is None else _rms(
                        np.linalg.norm(d.corners_px - true_uv, axis=1)),
                    "reprojection_px": "" if est is None else est.reprojection_error_px,
                    "render_ms": frame.render_ms,
                    "detect_ms": rec["ms"][-1],
                    "pnp_ms": "" if est is None else est.pnp_ms,
                }
            rows.append(row)

        # false positives: the tag out of view (turned away, or outside the FOV)
        fp = fp_any = 0
        for k in range(n_false_positive_frames):
            pan = float(rng.uniform(-1.0, 1.0))
            world.set_pan("f1", pan)
            cam_xy = np.array([mx, 0.0])
            if k % 2 == 0:   # in the FOV, tag facing away (tilt 120..240 deg)
                pl = _place(rng, cam_xy, pan, float(rng.uniform(0.8, 4.0)),
                            float(rng.uniform(-half_fov, half_fov)),
                            float(rng.uniform(math.radians(120), math.radians(240))), mount)
            else:            # tag facing the camera but outside the FOV
                side = 1.0 if rng.uniform() < 0.5 else -1.0
                pl = _place(rng, cam_xy, pan, float(rng.uniform(0.8, 4.0)),
                            side * float(rng.uniform(half_fov + 0.35, half_fov + 1.2)),
                            float(rng.uniform(-1.0, 1.0)), mount)
            world.set_robot_pose("leader", *pl.leader)
            frame = camera.render(t_s=float(n_poses + k), rng=rng)
            fp += len(detectors[refinement].detect(frame.rgb))
            fp_any += len(any_id.detect(frame.rgb))

        # lidar: one noise-free scan against analytic distances (leader parked far away)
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

    # ---- metrics
    main = per_method[refinement]
    det = np.array(main["det"], dtype=bool)
    ranges = np.array([r["range_m"] for r in rows])
    tilts = np.abs(np.array([r["tilt_deg"] for r in rows]))
    near = (ranges <= 3.0) & (tilts <= 60.0)
    pos_err = np.array([r["position_error_m"] for r in rows if r["detected"]], dtype=float)
    head_err = np.array([r["heading_error_deg"] for r in rows if r["detected"]], dtype=float)
    rng_det = ranges[det]
    bound = 0.01 * rng_det + 0.01
    metrics: dict[str, Any] = {
        "n_poses": n_poses, "seed": seed, "width_px": width_px, "height_px": height_px,
        "hfov_deg": hfov_deg, "tag_size_m": tag.size_m, "tag_id": tag.id,
        "refinement": refinement, "pixel_noise_std": cam_cfg.pixel_noise_std,
        "detection_rate": float(det.mean()) if det.size else math.nan,
        "detection_rate_near": float(det[near].mean()) if near.any() else math.nan,
        "n_near": int(near.sum()),
        "position_rms_m": _rms(pos_err),
        "position_rel_rms": _rms(pos_err / rng_det) if pos_err.size else math.nan,
        "position_bound_rms_m": _rms(bound),
        "position_within_bound": float(np.mean(pos_err <= bound)) if pos_err.size else math.nan,
        "heading_rms_deg": _rms(head_err),
        "heading_rms_near_deg": _rms(head_err[near[det]]),
        "position_rms_near_m": _rms(pos_err[near[det]]),
        "position_within_bound_near": (float(np.mean(pos_err[near[det]] <= bound[near[det]]))
                                       if near[det].any() else math.nan),
        "heading_max_deg": float(np.max(np.abs(head_err))) if head_err.size else math.nan,
        "heading_rms_with_prior_deg": _rms(prior_head_err),
        "prior_heading_std_deg": prior_heading_std_deg,
        "false_positives": int(fp), "false_positives_any_id": int(fp_any),
        "false_positive_frames": int(n_false_positive_frames),
        "render_ms": float(np.mean(render_ms)) if render_ms else math.nan,
        "detect_ms": float(np.nanmean(main["ms"])) if det.any() else math.nan,
        "pnp_ms": float(np.mean(pnp_ms)) if pnp_ms else math.nan,
        "lidar_max_error_m": lidar_err, "lidar_beams_compared": int(both.sum()),
        "lidar_beams_mismatched": mismatched,
    }
    det_ok = bool(metrics["detection_rate_near"] >= TARGET_DETECTION_RATE)
    # The issue states the targets for range <= 3 m and tilt <= 60 deg; the figures over
    # all poses (0.8-4 m) are reported beside them. Position: every detected pose in that
    # scope within 1 % of its range + 1 cm.
    in_scope = near[det]
    pos_ok = bool(in_scope.any() and np.all(pos_err[in_scope] <= bound[in_scope]))
    head_ok = bool(metrics["heading_rms_near_deg"] <= TARGET_HEADING_RMS_DEG)
    fp_ok = bool(fp == 0)
    metrics["targets"] = {
        # the keys of the first version (position: RMS against the RMS of the bounds)
        "detection_rate_near": det_ok,
        "position": bool(pos_err.size and metrics["position_rms_m"]
                         <= metrics["position_bound_rms_m"]),
        "heading": head_ok,
        "false_positives": fp_ok,
        # explicit checks with their thresholds
        "detection_rate_ok": det_ok,
        "detection_rate_threshold": TARGET_DETECTION_RATE,
        "detection_rate_scope": "range <= 3 m and |tilt| <= 60 deg",
        "position_ok": pos_ok,
        "position_threshold": "per pose: error <= 0.01 * range_m + 0.01 m",
        "position_heading_scope": "range <= 3 m and |tilt| <= 60 deg",
        "position_within_bound": metrics["position_within_bound"],
        "heading_ok": head_ok,
        "heading_rms_threshold_deg": TARGET_HEADING_RMS_DEG,
        "false_positives_ok": fp_ok,
        "false_positives_threshold": 0,
    }
    if compare:
        metrics["refinement_comparison"] = {
            m: {"detection_rate": float(np.mean(r["det"])),
                "corner_rms_px": _rms(r["corner"]),
                "position_rms_m": _rms(r["pos"]),
                "heading_rms_deg": _rms(r["head"]),
                "detect_ms": float(np.nanmean(r["ms"])) if any(r["det"]) else math.nan}
            for m, r in per_method.items()}

    # ---- files
    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    wr.writeheader()
    for r in rows:
        wr.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v) for k, v in r.items()})
    atomic_write_text(out_dir / "sensing.csv", buf.getvalue())
    atomic_write_text(out_dir / "sensing.json",
                      json.dumps(json_safe(metrics), indent=2, sort_keys=True) + "\n")
    write_camera_yaml(out_dir / "camera.yaml", K, np.zeros(5), width_px, height_px,
                      tag.size_m)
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


__all__ = ["SensingReport", "analytic_ranges", "compare_refinements", "ray_distance_box",
           "ray_distance_cylinder", "run_sensing_check"]
