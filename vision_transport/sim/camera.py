"""Renders a follower's pan camera with PyBullet's TinyRenderer.

The camera pose comes from the follower's placed base pose and pan joint in the
:class:`~vision_transport.sim.world.World` (the same geometry as
:func:`vision_transport.perception.camera_model.pan_camera_in_world`), and the projection
matrix from the analytic K (:class:`~vision_transport.perception.camera_model.CameraModel`),
so a world point lands where ``camera_model.project`` puts it.

Lighting: shadows off and a light from above and behind the camera, with strong ambient
and diffuse terms and no specular highlight, so a tag facing the camera is evenly lit
and contrasty from any follower position.
"""

from __future__ import annotations

import time

import numpy as np

from vision_transport.config import CameraConfig
from vision_transport.errors import VisionTransportError
from vision_transport.perception.camera_model import (
    CameraModel,
    gl_view_matrix,
    invert_pose,
    pan_camera_in_world,
)
from vision_transport.records import Frame
from vision_transport.sim._pybullet import p
from vision_transport.sim.world import World

#: TinyRenderer lighting terms (ambient, diffuse, specular coefficients).
LIGHT_AMBIENT = 0.6
LIGHT_DIFFUSE = 0.45
LIGHT_SPECULAR = 0.0


class PanCamera:
    """The pan camera of one follower in a :class:`World`.

    Args:
        world: an open world.
        follower: follower name ("f1", ...) or 1-based number.
        camera: intrinsics, clip planes and noise level; defaults to ``world.camera``.
    """

    def __init__(self, world: World, follower: str | int,
                 camera: CameraConfig | None = None) -> None:
        self.world = world
        self.name = f"f{follower}" if isinstance(follower, int) else str(follower)
        if not self.name.startswith("f") or not self.name[1:].isdigit():
            raise VisionTransportError(f"not a follower name: {self.name!r}")
        self.number = int(self.name[1:])
        world.body_id(self.name)  # fail early on an unknown follower
        self.config = camera or world.camera
        self.model = CameraModel.from_config(self.config)
        self._projection = self.model.projection_matrix()
        self._index = 0

    @property
    def K(self) -> np.ndarray:  # noqa: N802 (K is the standard name)
        """Analytic camera matrix, shape (3, 3)."""
        return self.model.K

    def pose_world(self) -> tuple[np.ndarray, np.ndarray]:
        """Current camera pose world <- optical frame (R_wc (3, 3), t_wc (3,) m)."""
        x, y, theta = self.world.robot_pose(self.name)
        psi = self.world.pan(self.name)
        return pan_camera_in_world(x, y, theta, psi, self.config.mount_x_m,
                                   self.config.mount_z_m)

    def extrinsics(self) -> tuple[np.ndarray, np.ndarray]:
        """Current extrinsics camera <- world (R_cw, t_cw), for ``camera_model.project``."""
        return invert_pose(*self.pose_world())

    def render_rgb(self) -> tuple[np.ndarray, float]:
        """Render without noise.

        Returns:
            (rgb uint8 (H, W, 3) with row 0 at the top, render wall time in ms).
        """
        cid = self.world._require_open()
        w, h = self.model.width_px, self.model.height_px
        R_wc, t_wc = self.pose_world()
        view = gl_view_matrix(R_wc, t_wc)
        # light from above/behind the camera: a tag that faces the camera faces the light
        light_dir = (-R_wc[:, 2] + np.array([0.0, 0.0, 1.0])).tolist()
        t0 = time.perf_counter()
        out = p.getCameraImage(w, h, viewMatrix=view, projectionMatrix=self._projection,
                               renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
                               shadow=0, lightDirection=light_dir,
                               lightAmbientCoeff=LIGHT_AMBIENT,
                               lightDiffuseCoeff=LIGHT_DIFFUSE,
                               lightSpecularCoeff=LIGHT_SPECULAR, physicsClientId=cid)
        rgba = np.asarray(out[2], dtype=np.uint8).reshape(h, w, 4)
        rgb = np.ascontiguousarray(rgba[:, :, :3])
        render_ms = (time.perf_counter() - t0) * 1e3
        return rgb, render_ms

    def render(self, t_s: float = 0.0, rng: np.random.Generator | None = None) -> Frame:
        """Render one frame; the frame counter advances by one.

        Args:
            t_s: simulation time of the exposure, s.
            rng: source of Gaussian pixel noise (std ``config.pixel_noise_std``); None or a
                zero std gives a noise-free image.

        Returns:
            A :class:`Frame` (rgb uint8 (H, W, 3), row 0 at the top).
        """
        rgb, render_ms = self.render_rgb()
        std = self.config.pixel_noise_std
        if rng is not None and std > 0.0:
            noisy = rgb.astype(np.float32) + rng.normal(0.0, std, rgb.shape).astype(np.float32)
            rgb = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        frame = Frame(t_s=float(t_s), follower=self.number, index=self._index, rgb=rgb,
                      pan_rad=self.world.pan(self.name), render_ms=render_ms)
        self._index += 1
        return frame
