"""How each follower's camera saw the leader's tags on a frame without a detection (truth,
after sensing; never seen by the controller): the geometry of
:func:`~vision_transport.perception.visibility.tag_view`, with occlusion from ray tests in
the world and motion blur from the exposure path, for the loss causes of
:mod:`vision_transport.eval.metrics.loss_causes`; and :func:`tag_region`, the part of an image
where a leader tag can appear, which window mode renders in place of a full frame.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np

from vision_transport.config import CameraConfig
from vision_transport.control.geometry import relative, transform_points
from vision_transport.perception.camera_model import pan_camera_in_world
from vision_transport.perception.pose import TagMount, tag_object_points
from vision_transport.perception.visibility import TagView, tag_corners_px, tag_view
from vision_transport.perception.window import Panel, panel_pixels, window_around
from vision_transport.records import FollowerStep, TruthRecord
from vision_transport.sim.exposure import ExposureSample


def leader_points_in_g(leader_pose: np.ndarray, points_l: np.ndarray) -> np.ndarray:
    """Points (N, 3) of the leader's body frame in G (the leader at (x, y, theta)), m."""
    return np.column_stack([transform_points(leader_pose, points_l[:, :2]), points_l[:, 2]])


def eye_in_g(camera: CameraConfig, poses: np.ndarray, number: int, pan_rad: float
             ) -> np.ndarray:
    """Follower ``number``'s optical centre in G at pan ``pan_rad``, (3,), m."""
    return pan_camera_in_world(*poses[number], pan_rad, camera.mount_x_m, camera.mount_z_m)[1]


#: :func:`tag_region`'s answer when no tag can be in the image: render nothing.
NO_REGION = (0, 0, 0, 0)
#: growth (scale, px) of a culled full frame's region about the true panels (whole panels
#: with their quiet zone): what the followers' windows used before they were cut around
#: the belief; the region is truth, only the detector's context needs the margin.
CULL_MARGINS = (1.2, 8.0)


def tag_region(camera: CameraConfig, K: np.ndarray, dist: np.ndarray,
               panels: Sequence[Panel], instants: Sequence[tuple[np.ndarray, float]],
               number: int) -> tuple[int, int, int, int] | None:
    """Where follower ``number``'s image can show a leader tag over one exposure (truth).

    The true projection of every tag panel whose printed face is turned towards the
    camera (:func:`~vision_transport.perception.window.panel_pixels`, the true lens) at
    each instant of the exposure, bounded and grown by :data:`CULL_MARGINS`
    (:func:`~vision_transport.perception.window.window_around`) and clipped to the image.
    Outside it no pixel belongs to a face that carries a tag, so a detector run on this
    region (with the replicated border) finds what it finds in the full frame: the
    full-frame renders of window mode render only this (``camera.cull_full_frames``).

    Args:
        camera: the followers' camera config (image size, mount).
        K, dist: the true lens, (3, 3) and (5,).
        panels: the leader's panels in its body frame.
        instants: (true poses (n_robots, 3), follower's pan rad) at each instant the
            exposure integrates (one without motion blur).
        number: follower number, 1-based.

    Returns:
        (x0, y0, w, h) in full-frame pixels; :data:`NO_REGION` when no panel face turned
        towards the camera is in the image at any instant; None (render the full frame)
        when a panel straddles the camera plane (no bounded image).
    """
    points = []
    for poses, pan in instants:
        rel = relative(poses[number], poses[0])
        pix = panel_pixels(K, float(pan), camera.mount_x_m, camera.mount_z_m, rel, panels,
                           dist=dist)
        if pix is None:
            return None
        points.extend(pix)
    if not points:
        return NO_REGION
    uv = np.vstack(points)
    if not np.all(np.isfinite(uv)):
        return None
    box = window_around(uv, camera.width_px, camera.height_px, *CULL_MARGINS, clip=True)
    return NO_REGION if box is None else box


@dataclasses.dataclass(frozen=True)
class TagViewer:
    """The truth-side view of the leader's tags (one per simulation).

    Attributes:
        world: the open :class:`~vision_transport.sim.world.World` (for ray tests).
        camera: the followers' camera config. tag_size_m: the tags' black square, m.
        K, dist: the true lens (3, 3) and (5,).
        mounts: the leader's tag mounts by id.
        body_ids: every robot's body id, row 0 the leader.
    """

    world: object
    camera: CameraConfig
    tag_size_m: float
    K: np.ndarray
    dist: np.ndarray
    mounts: Mapping[int, TagMount]
    body_ids: tuple[int, ...]

    def missed_views(self, followers: Sequence[FollowerStep], truth: TruthRecord,
                     exposure: tuple[ExposureSample, ...] | None
                     ) -> tuple[tuple[TagView, ...], ...]:
        """How each follower's camera saw every leader tag on a frame without a
        detection (the bodies where sensing placed them at ``truth.poses``), for the
        tag-loss causes; () for a follower that detected or had no frame."""
        out = []
        for k, fs in enumerate(followers):
            frame = fs.frame
            if frame is None or fs.measurement is not None or frame.dropped or frame.frozen:
                out.append(())
                continue
            out.append(self.views(k, frame.pan_rad, truth.poses, truth.relative[k], exposure))
        return tuple(out)

    def views(self, k: int, pan_rad: float, poses: np.ndarray, rel: np.ndarray,
              exposure: tuple[ExposureSample, ...] | None) -> tuple[TagView, ...]:
        """Follower k (0-based) at ``pan_rad``: every tag as its frame showed it, with
        ``occluded`` and, with an exposure path, ``blur_px``.

        Args:
            poses: the true poses (n_robots, 3) where the bodies stand. rel: the
                leader's true pose in follower k's body frame, (3,).
            exposure: the frame's exposure path, or None (no motion blur).
        """
        cam = self.camera
        out = []
        for tag_id, mount in self.mounts.items():
            view = tag_view(self.K, cam.width_px, cam.height_px, pan_rad, cam.mount_x_m,
                            cam.mount_z_m, rel, mount, self.tag_size_m, tag_id, self.dist)
            view = self._with_occlusion(k, pan_rad, poses, view)
            out.append(self._with_blur(k, pan_rad, rel, view, exposure))
        return tuple(out)

    def _with_blur(self, k: int, pan_rad: float, rel_end: np.ndarray, view: TagView,
                   exposure: tuple[ExposureSample, ...] | None) -> TagView:
        """``view`` with ``blur_px``, the largest travel of a tag corner in follower k's
        image from the exposure's start to its end (unchanged without an exposure)."""
        if exposure is None:
            return view
        cam, mount = self.camera, self.mounts[view.tag_id]
        start = exposure[0]
        ends = [tag_corners_px(self.K, pan, cam.mount_x_m, cam.mount_z_m, rel, mount,
                               self.tag_size_m, self.dist)
                for pan, rel in ((start.pans[k], relative(start.poses[k + 1],
                                                          start.poses[0])),
                                 (pan_rad, rel_end))]
        if any(c is None or not np.all(np.isfinite(c)) for c in ends):
            return view
        blur = float(np.max(np.linalg.norm(ends[1] - ends[0], axis=1)))
        return dataclasses.replace(view, blur_px=blur)

    def _with_occlusion(self, k: int, pan_rad: float, poses: np.ndarray, view: TagView
                        ) -> TagView:
        """``view`` with ``occluded`` set by ray tests from follower k's optical centre to
        the tag's centre and corners (a hit on another body than the leader and the
        follower itself, before the tag)."""
        if not view.in_front:
            return view
        mount = self.mounts[view.tag_id]
        R_lt, t_lt = np.asarray(mount.R_lt, float), np.asarray(mount.t_lt, float)
        pts_l = np.vstack([t_lt, tag_object_points(self.tag_size_m) @ R_lt.T + t_lt])
        pts = leader_points_in_g(poses[0], pts_l)
        eye = eye_in_g(self.camera, poses, k + 1, pan_rad).tolist()
        hits = self.world.ray_test_batch([eye] * len(pts), pts.tolist())
        mine = {self.body_ids[0], self.body_ids[k + 1]}
        blocked = any(body >= 0 and body not in mine and frac < 1.0 - 1e-6
                      for body, frac in hits)
        return dataclasses.replace(view, occluded=blocked)


__all__ = ["NO_REGION", "TagViewer", "eye_in_g", "leader_points_in_g", "tag_region"]
