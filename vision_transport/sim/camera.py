"""Renders a follower's pan camera with PyBullet's TinyRenderer.

The camera pose comes from the follower's placed base pose and pan joint in the
:class:`~vision_transport.sim.world.World` (the same geometry as
:func:`vision_transport.perception.camera_model.pan_camera_in_world`), and the projection
matrix from the analytic K (:class:`~vision_transport.perception.camera_model.CameraModel`),
so a world point lands where ``camera_model.project`` puts it.

Windows: :meth:`PanCamera.render_window` renders only a sub-image ``(x0, y0, w, h)`` of the
same exposure through the off-axis projection of
:func:`~vision_transport.perception.camera_model.gl_window_projection` (same view matrix,
same lighting); it equals the crop of the full frame (measured: 0 of 2.9e6 pixels differ at
320x240, 2 of 8.9e6 at 640x480, single pixels on a triangle edge). Pixel noise is drawn
for the rendered pixels only (:func:`add_pixel_noise`, float32), from the camera's own
Generator.

Lighting: shadows off and a light from above and behind the camera, with strong ambient
and diffuse terms and no specular highlight, so a tag facing the camera is evenly lit
and contrasty from any follower position. ``camera.light_*_spread`` keys vary it by seed
(:func:`draw_lighting`: ambient and diffuse terms, and the light's direction turned in
azimuth and elevation), one draw per run for every camera; with every spread 0 (the
default) nothing is drawn and the images are the historical ones.

Lens: with ``camera.distortion`` not all 0 every image (full frame or window) is the
ideal render of the bounding box of where its pixels look, remapped through
:func:`~vision_transport.perception.camera_model.undistortion_map` (a barrel lens sees
more than the pinhole of the same K: the webcam preset's ideal canvas for 640x480 is
about 780x585). Without distortion this path is never taken.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import cv2
import numpy as np

from vision_transport.config import CameraConfig
from vision_transport.errors import ConfigError, VisionTransportError
from vision_transport.perception.camera_model import (
    CameraModel,
    check_window,
    gl_view_matrix,
    gl_window_projection,
    has_distortion,
    invert_pose,
    k_from_gl_projection,
    pan_camera_in_world,
    read_camera_yaml,
    undistortion_map,
)
from vision_transport.records import Frame
from vision_transport.sim._pybullet import p
from vision_transport.sim.ground import ground_mask
from vision_transport.sim.world import GROUND_HALF_M, World

#: TinyRenderer lighting terms (ambient, diffuse, specular coefficients).
LIGHT_AMBIENT = 0.6
LIGHT_DIFFUSE = 0.45
LIGHT_SPECULAR = 0.0


@dataclasses.dataclass(frozen=True)
class Lighting:
    """TinyRenderer's light for a run.

    Attributes:
        ambient, diffuse: the ambient and diffuse coefficients (-).
        azimuth_rad, elevation_rad: the turn of the light's direction from "above and
            behind the camera", about the world z axis and in elevation, rad.
    """

    ambient: float = LIGHT_AMBIENT
    diffuse: float = LIGHT_DIFFUSE
    azimuth_rad: float = 0.0
    elevation_rad: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    def direction(self, base: np.ndarray) -> np.ndarray:
        """``base`` (3,) turned by the azimuth and elevation (elevation kept within
        [-80, 85] deg), unit length; ``base`` itself when both are 0."""
        if self.azimuth_rad == 0.0 and self.elevation_rad == 0.0:
            return base
        b = np.asarray(base, dtype=float)
        az = math.atan2(b[1], b[0]) + self.azimuth_rad
        el = math.atan2(b[2], math.hypot(b[0], b[1])) + self.elevation_rad
        el = min(max(el, math.radians(-80.0)), math.radians(85.0))
        return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az),
                         math.sin(el)])


def lighting_varies(cfg: CameraConfig) -> bool:
    """Whether any ``camera.light_*_spread`` is set."""
    return (cfg.light_ambient_spread > 0.0 or cfg.light_diffuse_spread > 0.0
            or cfg.light_direction_spread_rad > 0.0)


def draw_lighting(cfg: CameraConfig, rng: np.random.Generator) -> Lighting:
    """A run's lighting: ambient and diffuse uniform within +-their spread of the
    defaults (clipped to [0.05, 1]), azimuth and elevation uniform in +-the direction
    spread (four draws from ``rng``, in that order)."""
    u = rng.uniform(-1.0, 1.0, 4)
    return Lighting(
        ambient=min(1.0, max(0.05, LIGHT_AMBIENT + cfg.light_ambient_spread * u[0])),
        diffuse=min(1.0, max(0.05, LIGHT_DIFFUSE + cfg.light_diffuse_spread * u[1])),
        azimuth_rad=cfg.light_direction_spread_rad * float(u[2]),
        elevation_rad=cfg.light_direction_spread_rad * float(u[3]))


class PanCamera:
    """The pan camera of one follower in a :class:`World`.

    Args:
        world: an open world.
        follower: follower name ("f1", ...) or 1-based number.
        camera: intrinsics, clip planes and noise level; defaults to ``world.camera``.
        lighting: the run's light (:func:`draw_lighting`); None: the default light.
    """

    def __init__(self, world: World, follower: str | int,
                 camera: CameraConfig | None = None, lighting: Lighting | None = None
                 ) -> None:
        self.lighting = lighting if lighting is not None else Lighting()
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
        # With a lens, where each distorted pixel looks in the ideal image (one map per
        # camera: 0.3 s at 640x480).
        self._lens = (undistortion_map(self.model.K, self.model.dist, self.model.width_px,
                                       self.model.height_px)
                      if has_distortion(self.model.dist) else None)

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

    def _get_image(self, w: int, h: int, projection: list[float]) -> tuple[np.ndarray, float]:
        """getCameraImage of w x h px with ``projection`` from the current camera pose.

        Returns:
            (rgb uint8 (h, w, 3) with row 0 at the top, render wall time in ms).
        """
        cid = self.world._require_open()
        R_wc, t_wc = self.pose_world()
        view = gl_view_matrix(R_wc, t_wc)
        # light from above/behind the camera: a tag that faces the camera faces the light
        light = self.lighting
        light_dir = light.direction(-R_wc[:, 2] + np.array([0.0, 0.0, 1.0])).tolist()
        lights = {"lightDirection": light_dir, "lightAmbientCoeff": light.ambient,
                  "lightDiffuseCoeff": light.diffuse, "lightSpecularCoeff": LIGHT_SPECULAR}
        world = self.world
        t0 = time.perf_counter()
        out = p.getCameraImage(w, h, viewMatrix=view, projectionMatrix=projection,
                               renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
                               shadow=0, physicsClientId=cid, **lights)
        rgba = np.asarray(out[2], dtype=np.uint8).reshape(h, w, 4)
        rgb = np.ascontiguousarray(rgba[:, :, :3])
        if world.ground_painted:
            depth = np.asarray(out[3], dtype=np.float32).reshape(h, w)
            mask = ground_mask(k_from_gl_projection(projection, w, h), w, h, R_wc, t_wc,
                               depth, self.model.near_m, self.model.far_m, GROUND_HALF_M)
            rgb[mask] = world.ground_colour(lights)
        render_ms = (time.perf_counter() - t0) * 1e3
        return rgb, render_ms

    def render_rgb(self) -> tuple[np.ndarray, float]:
        """Render the full frame without noise (through the lens, if it distorts).

        Returns:
            (rgb uint8 (H, W, 3) with row 0 at the top, render wall time in ms).
        """
        if self._lens is not None:
            return self._through_lens((0, 0, self.model.width_px, self.model.height_px))
        return self._get_image(self.model.width_px, self.model.height_px, self._projection)

    def _through_lens(self, window) -> tuple[np.ndarray, float]:
        """``window = (x0, y0, w, h)`` of the distorted image: the ideal image is rendered
        over the bounding box of where the window's pixels look (wider than the window
        for a barrel lens, so the view is wider than the pinhole's) and remapped
        (bilinear) through :func:`undistortion_map`. Render time includes the remap."""
        x0, y0, w, h = window
        mu = self._lens[0][y0:y0 + h, x0:x0 + w]
        mv = self._lens[1][y0:y0 + h, x0:x0 + w]
        bx0, by0 = math.floor(float(mu.min())) - 1, math.floor(float(mv.min())) - 1
        bw = math.ceil(float(mu.max())) + 2 - bx0
        bh = math.ceil(float(mv.max())) + 2 - by0
        ideal, ms = self._get_image(bw, bh, gl_window_projection(
            self.model.K, (bx0, by0, bw, bh), self.model.near_m, self.model.far_m))
        t0 = time.perf_counter()
        rgb = cv2.remap(ideal, mu - np.float32(bx0), mv - np.float32(by0), cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
        return rgb, ms + (time.perf_counter() - t0) * 1e3

    def render_window(self, window) -> tuple[np.ndarray, float]:
        """Render only ``window = (x0, y0, w, h)`` of the full frame, without noise.

        Same camera pose, lighting and K as :meth:`render_rgb`; the projection is the
        off-axis frustum of the window
        (:func:`~vision_transport.perception.camera_model.gl_window_projection`), so the
        result equals ``render_rgb()[0][y0:y0 + h, x0:x0 + w]`` (measured in
        ``tests/sim/test_window_render.py``).

        Args:
            window: (x0, y0, w, h), integer full-frame pixels, inside the image.

        Returns:
            (rgb uint8 (h, w, 3) with row 0 at the top, render wall time in ms).

        Raises:
            VisionTransportError: the window is not 4 integers or leaves the image.
        """
        x0, y0, w, h = check_window(window, self.model.width_px, self.model.height_px)
        if self._lens is not None:
            return self._through_lens((x0, y0, w, h))
        return self._get_image(w, h, self.model.window_projection_matrix((x0, y0, w, h)))

    def render(self, t_s: float = 0.0, rng: np.random.Generator | None = None, *,
               window=None, same_exposure: bool = False, motion=None,
               culled: bool = False) -> Frame:
        """Render one frame (the full frame, or a window of it).

        With the defaults this is the historical path, byte for byte.

        Args:
            t_s: simulation time of the exposure, s.
            rng: source of Gaussian pixel noise (std ``config.pixel_noise_std``); None or a
                zero std gives a noise-free image.
            window: None for the full frame, or (x0, y0, w, h) in integer full-frame pixels
                (:meth:`render_window`); ``Frame.window_px`` records it.
            same_exposure: False: a new exposure, the frame counter advances by one.
                True: render the exposure of the previous call again (e.g. the full-frame
                fallback after a window that missed the tag): the frame gets the previous
                call's index and the counter does not advance.
            motion: None (an instantaneous exposure), or ``place(tau_s)`` that puts every
                body where it was ``tau_s`` (<= 0) before the exposure's end: the image
                then averages ``config.blur_samples`` renders at tau from
                ``-config.exposure_ms`` to 0 (motion blur; :meth:`_blurred`).
            culled: this is a full-frame exposure of which only ``window`` is rendered,
                the part that can show a tag (``Frame.culled``); an empty window
                ``(0, 0, 0, 0)`` then renders nothing (``rgb`` of shape (0, 0, 3)).

        Returns:
            A :class:`Frame` (rgb uint8 (H, W, 3) or (h, w, 3) for a window, row 0 at the
            top).

        Raises:
            VisionTransportError: unknown ``noise``, a bad window, or ``same_exposure``
                before any exposure.
        """
        if same_exposure and self._index == 0:
            raise VisionTransportError("same_exposure=True before the first exposure")
        if culled and window is not None and tuple(window)[2:] == (0, 0):
            rgb, render_ms = np.zeros((0, 0, 3), np.uint8), 0.0
        elif motion is not None and self.config.exposure_ms > 0.0:
            rgb, render_ms = self._blurred(window, motion)
        elif window is None:
            rgb, render_ms = self.render_rgb()
        else:
            rgb, render_ms = self.render_window(window)
        window_px = None if window is None else tuple(int(v) for v in window)
        std = self.config.pixel_noise_std
        noise_ms = 0.0
        if rng is not None and std > 0.0 and rgb.size:
            t0 = time.perf_counter()
            rgb = add_pixel_noise(rgb, std, rng)
            noise_ms = (time.perf_counter() - t0) * 1e3
        index = self._index - 1 if same_exposure else self._index
        frame = Frame(t_s=float(t_s), follower=self.number, index=index, rgb=rgb,
                      pan_rad=self.world.pan(self.name), render_ms=render_ms,
                      window_px=window_px, noise_ms=noise_ms,
                      culled=bool(culled and window_px is not None))
        if not same_exposure:
            self._index += 1
        return frame


    def _blurred(self, window, place) -> tuple[np.ndarray, float]:
        """Motion blur: the mean of ``config.blur_samples`` renders (the full frame or
        ``window``) with the bodies placed by ``place(tau)`` at tau evenly from
        ``-config.exposure_ms`` to 0 s, rounded to uint8; ``place(0.0)`` last, so the
        scene is left as it was. The camera's own motion (its base and pan) and every
        other body's are in it, not a blur kernel. Returns (rgb, total render ms)."""
        n = int(self.config.blur_samples)
        acc, total = None, 0.0
        for tau in np.linspace(-self.config.exposure_ms * 1e-3, 0.0, n):
            place(float(tau))
            rgb, ms = self.render_rgb() if window is None else self.render_window(window)
            total += ms
            acc = rgb.astype(np.float32) if acc is None else acc + rgb
        place(0.0)
        acc /= np.float32(n)
        np.rint(acc, out=acc)
        return acc.astype(np.uint8), total

    def drop(self, t_s: float) -> Frame:
        """An exposure that never arrives (camera drop fault): nothing is rendered, the
        counter advances, the :class:`Frame` has no pixels and ``dropped`` set."""
        frame = Frame(t_s=float(t_s), follower=self.number, index=self._index,
                      rgb=np.zeros((0, 0, 3), np.uint8), pan_rad=self.world.pan(self.name),
                      render_ms=0.0, dropped=True)
        self._index += 1
        return frame

    def repeat(self, last: Frame, t_s: float) -> Frame:
        """The previous frame ``last`` delivered again as this exposure (camera freeze
        fault): its pixels and window, a new stamp and index, nothing rendered."""
        frame = dataclasses.replace(last, t_s=float(t_s), index=self._index, render_ms=0.0,
                                    noise_ms=0.0, frozen=True)
        self._index += 1
        return frame


def follower_intrinsics(camera, lens) -> tuple[np.ndarray, np.ndarray]:
    """The K (3, 3) and distortion (5,) the followers' PnP and window prediction use: those
    of the camera YAML ``camera.calibration`` names (as ``calibrate`` writes it), or the
    true ones of ``lens`` (a :class:`~vision_transport.perception.camera_model.CameraModel`)
    without one.

    Raises:
        ConfigError: the file is missing or unreadable, or its image size is not the
            camera's (key ``camera.calibration``).
    """
    if not camera.calibration:
        return lens.K, lens.dist
    path = Path(camera.calibration)
    try:
        cal = read_camera_yaml(path)
    except (VisionTransportError, cv2.error) as exc:
        raise ConfigError(str(path), "camera.calibration", str(exc)) from None
    if (cal.width, cal.height) != (camera.width_px, camera.height_px):
        raise ConfigError(str(path), "camera.calibration",
                          f"calibrated at {cal.width}x{cal.height}, the camera is "
                          f"{camera.width_px}x{camera.height_px}")
    dist = np.zeros(5)
    dist[:min(5, cal.dist.size)] = cal.dist[:5]
    return np.asarray(cal.K, dtype=float), dist


def add_pixel_noise(rgb: np.ndarray, std: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian pixel noise drawn in float32 for the given pixels only.

    Each channel value gets ``std * N(0, 1)`` (``rng.standard_normal(..., float32)``,
    one draw per value in C order), is rounded to the nearest integer and clipped to
    [0, 255]. Same ``rng`` state, same bytes.

    Args:
        rgb: uint8 image (a window or a full frame), any shape.
        std: noise std, grey levels (0-255 scale), >= 0.
        rng: noise source; draws ``rgb.size`` float32 normals.

    Returns:
        A new uint8 array of ``rgb``'s shape.
    """
    buf = rng.standard_normal(rgb.shape, dtype=np.float32)
    buf *= np.float32(std)
    buf += rgb
    np.rint(buf, out=buf)
    np.clip(buf, 0.0, 255.0, out=buf)
    return buf.astype(np.uint8)
