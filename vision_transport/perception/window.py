"""Where to render: the image window around the leader's tag panels (numpy, no pybullet).

A follower that predicts the leader's pose can render and search only the part of the
image where the leader's tag panels will appear. :func:`predict_window` projects the
corners of every panel the camera may see, from the predicted leader pose, with the
camera model of :mod:`vision_transport.perception.camera_model` (ideal pinhole K, the pan
camera's pose from :func:`~vision_transport.perception.camera_model.pan_camera_in_body`,
:func:`~vision_transport.perception.camera_model.project`), and returns their bounding
box grown by a margin. The caller renders the window with an off-axis projection
(:func:`~vision_transport.perception.camera_model.gl_window_projection`), detects on it
with a replicated border (``TagDetector.detect(..., offset_px=, pad_px=)``) and falls back
to the full frame where this returns None or the window misses the tag.

Frames (as in :mod:`vision_transport.perception.pose`): leader body frame l, follower
body frame b (x forward, y left, z up, origin on the ground), camera optical frame c.
Window: ``(x0, y0, w, h)``, integer full-frame pixels, the sub-image
``image[y0:y0 + h, x0:x0 + w]``; pixel (u, v) centres in OpenCV's convention.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from vision_transport.perception.camera_model import camera_from_leader, project
from vision_transport.perception.pose import TagMount

#: default smallest window side, px: a window keeps some context around a far tag.
MIN_WINDOW_PX = 64
#: default largest incidence on a panel's printed face for it to count as visible, deg
#: (angle between the face normal and the line to the camera). Measured at 640x480: aruco
#: decodes a side panel seen at 83 deg incidence (11 px wide) at 1.2 m; the 5 deg past
#: edge-on are room for the prediction's heading error. A face turned away is not a tag.
MAX_INCIDENCE_DEG = 95.0


@dataclass(frozen=True)
class Panel:
    """A tag panel on the leader, in the leader body frame.

    Attributes:
        points_l: points whose image bounds the panel (its corners), shape (N, 3), m.
        centre_l: centre of the printed face, shape (3,), m.
        normal_l: unit normal out of the printed face, shape (3,).
    """

    points_l: np.ndarray
    centre_l: np.ndarray
    normal_l: np.ndarray


def panel_from_mount(mount: TagMount, panel_side_m: float, thickness_m: float = 0.0
                     ) -> Panel:
    """The square panel of edge ``panel_side_m`` centred on a tag mount.

    The panel is larger than the tag's black square: black square plus the white quiet
    zone (``vision_transport.sim.assets.panel_side_m(tag_size_m)``, 1.5 x the tag edge
    with the default 2-module quiet zone). With ``thickness_m > 0`` the corners of the
    backing (``thickness_m`` behind the printed face, ``sim.assets.PANEL_THICKNESS_M``)
    are included too.

    Args:
        mount: transform leader <- tag (printed x right, y up, z out of the face).
        panel_side_m: panel edge, m.
        thickness_m: panel thickness behind the printed face, m.

    Returns:
        A :class:`Panel` with 4 (or 8) points.
    """
    h = 0.5 * float(panel_side_m)
    face = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
    pts_t = face if thickness_m <= 0.0 else np.vstack((face, face - [0.0, 0.0, thickness_m]))
    R_lt = np.asarray(mount.R_lt, dtype=float)
    t_lt = np.asarray(mount.t_lt, dtype=float)
    return Panel(points_l=pts_t @ R_lt.T + t_lt, centre_l=t_lt.copy(), normal_l=R_lt[:, 2].copy())


def panels_from_mounts(mounts: Iterable[TagMount], panel_side_m: float,
                       thickness_m: float = 0.0) -> list[Panel]:
    """:func:`panel_from_mount` of every mount (e.g. ``mounts.values()`` of a follower)."""
    return [panel_from_mount(m, panel_side_m, thickness_m) for m in mounts]


def panel_pixels(K: np.ndarray, pan_rad: float, mount_x_m: float, mount_z_m: float,
                 leader_pose_body, panels: Iterable[Panel],
                 max_incidence_deg: float = MAX_INCIDENCE_DEG, dist=None
                 ) -> list[np.ndarray] | None:
    """Image points of the panels the camera may see, from a leader pose.

    A panel counts when its printed face is turned towards the camera by less than
    ``max_incidence_deg`` (angle between the face normal and the line to the camera);
    of those, a panel entirely behind the camera is skipped.

    Args:
        K: camera matrix, shape (3, 3).
        pan_rad: pan angle psi, rad.
        mount_x_m, mount_z_m: pan axis ahead of the body centre and optical-centre height, m.
        leader_pose_body: leader (x, y, theta) in the follower body frame, (m, m, rad),
            shape (3,).
        panels: the leader's panels (:func:`panels_from_mounts`).
        max_incidence_deg: visibility limit, deg.
        dist: the lens's distortion (None: an ideal pinhole), :func:`.camera_model.project`.

    Returns:
        One array (N_k, 2) of pixels per counted panel, or None if a counted panel has
        points on both sides of the camera plane (no bounded image).
    """
    R_cl, t_cl = camera_from_leader(leader_pose_body, pan_rad, mount_x_m, mount_z_m)
    cos_max = math.cos(math.radians(max_incidence_deg))
    out = []
    for panel in panels:
        centre_c = R_cl @ panel.centre_l + t_cl
        normal_c = R_cl @ panel.normal_l
        range_m = float(np.linalg.norm(centre_c))
        if range_m <= 0.0 or float(-normal_c @ centre_c) / range_m < cos_max:
            continue  # seen edge-on or from behind its printed face
        z = panel.points_l @ R_cl[2] + t_cl[2]
        if np.all(z <= 0.0):
            continue
        if np.any(z <= 0.0):
            return None
        out.append(project(K, R_cl, t_cl, panel.points_l, dist))
    return out


def belief_margin_px(K: np.ndarray, leader_pose_body, mount_x_m: float, sigma_m: float,
                     sigma_rad: float, reach_m: float) -> float:
    """The belief's 1-sigma as an image distance at the leader's panels, px.

    A position error of ``sigma_m`` and a heading error of ``sigma_rad`` move a panel
    point up to ``reach_m`` from the leader's centre by ``sigma_m + sigma_rad * reach_m``;
    seen from the pan axis at the nearest such point's range (at least 0.1 m) that is
    ``fx * (sigma_m + sigma_rad * reach_m) / range`` pixels.

    Args:
        K: camera matrix, shape (3, 3).
        leader_pose_body: believed leader (x, y, theta) in the follower body frame,
            (m, m, rad), shape (3,).
        mount_x_m: pan axis ahead of the body centre, m.
        sigma_m, sigma_rad: the belief's 1-sigma position radius (m) and heading (rad).
        reach_m: farthest panel point from the leader's centre, m.

    Returns:
        px, >= 0.
    """
    x, y = float(leader_pose_body[0]) - mount_x_m, float(leader_pose_body[1])
    range_m = max(math.hypot(x, y) - reach_m, 0.1)
    return float(K[0, 0]) * (sigma_m + sigma_rad * reach_m) / range_m


def panel_reach_m(panels: Iterable[Panel]) -> float:
    """Largest horizontal distance of a panel point from the leader's centre, m (0 for
    no panels)."""
    return max((float(np.max(np.hypot(pn.points_l[:, 0], pn.points_l[:, 1])))
                for pn in panels), default=0.0)


def predict_window(K: np.ndarray, width: int, height: int, pan_rad: float, mount_x_m: float,
                   mount_z_m: float, leader_pose_body, panels: Iterable[Panel],
                   margin_scale: float = 1.4, margin_px: float = 16.0,
                   min_px: int = MIN_WINDOW_PX, max_incidence_deg: float = MAX_INCIDENCE_DEG,
                   clip: bool = False, dist=None) -> tuple[int, int, int, int] | None:
    """The window to render around the leader's tag panels, or None (render in full).

    The bounding box (size ``(bw, bh)``) of the projected corners of every visible panel
    (:func:`panel_pixels`) is grown about its centre by ``(margin_scale - 1) * max(bw, bh)``
    plus ``2 * margin_px`` in each direction, then to at least ``min_px`` per side, and
    rounded outwards to whole pixels. For a panel seen face-on this is ``margin_scale``
    times the box plus ``margin_px`` per side; the larger side sets the growth so that a
    panel foreshortened by the leader's yaw (narrow in u) keeps the margin its range
    needs (measured: with growth by ``margin_scale * bw`` alone, 5 cm / 3 deg prediction
    errors pushed a true corner out of the window of a panel yawed by 40 deg).

    Args:
        K: camera matrix of the full image, shape (3, 3).
        width, height: full image size, px.
        pan_rad: pan angle psi at the exposure, rad.
        mount_x_m, mount_z_m: camera mount (``CameraConfig``), m.
        leader_pose_body: predicted leader (x, y, theta) in the follower body frame,
            (m, m, rad), shape (3,) (e.g. ``LeaderEstimator.pose()``).
        panels: the leader's panels in the leader frame (:func:`panels_from_mounts`).
        margin_scale: growth factor of the box about its centre (>= 1).
        margin_px: extra margin on each side, px.
        min_px: smallest window side, px.
        max_incidence_deg: see :func:`panel_pixels`.
        clip: False: None where the grown box leaves the image. True: clip it to the
            image instead (None only if nothing is left).
        dist: the lens's distortion (None: an ideal pinhole).

    Returns:
        (x0, y0, w, h) in integer full-frame pixels, inside the image; or None where no
        panel is visible in front of the camera, a panel straddles the camera plane, or
        the window would leave the image (``clip=False``).
    """
    pix = panel_pixels(K, pan_rad, mount_x_m, mount_z_m, leader_pose_body, panels,
                       max_incidence_deg, dist)
    if not pix:
        return None
    return window_around(np.vstack(pix), width, height, margin_scale, margin_px, min_px, clip)


def window_around(uv: np.ndarray, width: int, height: int, margin_scale: float = 1.4,
                  margin_px: float = 16.0, min_px: int = MIN_WINDOW_PX, clip: bool = False
                  ) -> tuple[int, int, int, int] | None:
    """The bounding box of the image points ``uv`` grown as :func:`predict_window` grows
    it (about its centre by ``(margin_scale - 1) * max(bw, bh) + 2 * margin_px``, to at
    least ``min_px`` per side, rounded outwards to whole pixels).

    Args:
        uv: image points, shape (N, 2), px; N >= 1.
        width, height: full image size, px.
        margin_scale, margin_px, min_px, clip: as in :func:`predict_window`.

    Returns:
        (x0, y0, w, h) inside the image, or None: a point is not finite, the box leaves
        the image (``clip=False``) or nothing of it is left in the image (``clip=True``).
    """
    uv = np.asarray(uv, dtype=float)
    if not np.all(np.isfinite(uv)):
        return None
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    centre = 0.5 * (lo + hi)
    size = hi - lo
    half = 0.5 * size + 0.5 * (margin_scale - 1.0) * float(size.max()) + margin_px
    half = np.maximum(half, 0.5 * min_px)
    # pixel k covers [k - 0.5, k + 0.5]: keep every pixel the grown box touches
    x0, y0 = (int(math.floor(v + 0.5)) for v in centre - half)
    x1, y1 = (int(math.ceil(v - 0.5)) for v in centre + half)  # inclusive
    if clip:
        x0, y0 = max(x0, 0), max(y0, 0)
        x1, y1 = min(x1, int(width) - 1), min(y1, int(height) - 1)
        if x1 < x0 or y1 < y0:
            return None
    elif x0 < 0 or y0 < 0 or x1 >= width or y1 >= height:
        return None
    return x0, y0, x1 - x0 + 1, y1 - y0 + 1
