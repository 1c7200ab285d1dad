"""The PyBullet world: one ``p.DIRECT`` client with ground, obstacles, robots and payload.

Everything is kinematic: robots, pan joints and the payload are placed with
``resetBasePositionAndOrientation``/``resetJointState``; the world is never stepped.
Every pybullet call passes ``physicsClientId`` so several worlds can coexist.

Usage::

    with World(scenario_like_configs...) as world:
        world.set_robot_pose("leader", 1.0, 0.0, 0.0)
        world.set_robot_pose("f1", -1.0, 0.0, 0.0)
        world.set_pan("f1", 0.1)
        client = world.client          # for rayTestBatch in sim/lidar.py
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vision_transport.config import (
    CameraConfig,
    FollowerConfig,
    FormationConfig,
    LeaderConfig,
    LidarConfig,
    ObstacleConfig,
    PersonConfig,
    TagConfig,
)
from vision_transport.errors import VisionTransportError
from vision_transport.sim import assets
from vision_transport.sim._pybullet import p

#: index of ``pan_joint`` in the follower URDF.
PAN_JOINT_INDEX = 0
#: ground plane half extent, m.
GROUND_HALF_M = 100.0
_GROUND_RGBA = (0.55, 0.55, 0.55, 1.0)
_OBSTACLE_RGBA = (0.45, 0.35, 0.25, 1.0)
#: People (``[[people]]``): a muted blue, apart from the obstacles and the tags.
_PERSON_RGBA = (0.25, 0.35, 0.6, 1.0)
_OCCLUDER_RGBA = [0.35, 0.3, 0.25, 1.0]
#: Where an occluder waits while no occlusion is on: far below the ground, out of every
#: camera's view and every lidar's scan plane.
OCCLUDER_PARKING = (0.0, 0.0, -100.0)


def _quat_yaw(yaw_rad: float) -> list[float]:
    """Quaternion (x, y, z, w) of a rotation about z."""
    return [0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0)]


class World:
    """One kinematic PyBullet scene (a context manager; use ``with``).

    Args:
        camera: follower camera (mount position; pan limit).
        tag: the leader's back tag (id, size, centre height).
        followers: one config per follower; named ``f1``, ``f2``, ... in order. An int
            gives that many followers with default configs.
        obstacles: static obstacles (cylinders and boxes, visual + collision shapes).
        leader: leader config (body radius).
        lidar: lidar config (mount height of ``lidar_link``).
        formation: cable geometry (mast height, payload size).
        side_tag_ids: optional (left, right) tag ids of extra panels on the leader's sides.
        with_payload: add the payload body (visual only, no collision).
        with_ground: add the ground plane.

    Attributes:
        client: the pybullet physics client id (pass as ``physicsClientId``).
        geometry: the :class:`assets.RobotGeometry` of the leader (followers differ only
            in body radius).
    """

    def __init__(self, camera: CameraConfig | None = None, tag: TagConfig | None = None,
                 followers: Sequence[FollowerConfig] | int = 1,
                 obstacles: Sequence[ObstacleConfig] = (),
                 leader: LeaderConfig | None = None, lidar: LidarConfig | None = None,
                 formation: FormationConfig | None = None,
                 side_tag_ids: tuple[int, int] | None = None,
                 with_payload: bool = True, with_ground: bool = True,
                 people: Sequence[PersonConfig] = ()) -> None:
        self.camera = camera or CameraConfig()
        self.tag = tag or TagConfig()
        self.leader_config = leader or LeaderConfig()
        self.lidar = lidar or LidarConfig()
        self.formation = formation or FormationConfig()
        if isinstance(followers, int):
            followers = tuple(FollowerConfig() for _ in range(followers))
        self.follower_configs = tuple(followers)
        self.obstacle_configs = tuple(obstacles)
        self.person_configs = tuple(people)
        self.side_tag_ids = side_tag_ids
        self._with_payload = with_payload
        self._with_ground = with_ground
        self.client: int = -1
        self._tmp: tempfile.TemporaryDirectory | None = None
        self._robots: dict[str, int] = {}
        self._obstacles: list[int] = []
        self._people: list[int] = []
        self._extra: list[int] = []
        self._ground: int | None = None
        self._ground_mesh = True
        # ground colour per light (ground_colour): a one-pixel render on a miss
        self._ground_colours: dict[tuple[float, ...], np.ndarray] = {}
        self._payload: int | None = None
        self.geometry = assets.RobotGeometry.from_configs(
            self.camera, self.tag, self.lidar, self.formation,
            self.leader_config.body_radius_m)

    # -- lifetime ---------------------------------------------------------------------

    def __enter__(self) -> World:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self.client >= 0

    def open(self) -> None:
        """Connect a DIRECT client and build the scene (called by ``__enter__``)."""
        if self.is_open:
            raise VisionTransportError("World is already open")
        self.client = p.connect(p.DIRECT)
        if self.client < 0:
            raise VisionTransportError("pybullet could not connect a DIRECT client")
        try:
            self._tmp = tempfile.TemporaryDirectory(prefix="vision_transport_assets_")
            self._build(Path(self._tmp.name))
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Disconnect the client and remove the generated assets; safe to call twice."""
        if self.client >= 0:
            if p.isConnected(physicsClientId=self.client):
                p.disconnect(physicsClientId=self.client)
            self.client = -1
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        self._robots.clear()
        self._obstacles.clear()
        self._people.clear()
        self._extra.clear()
        self._ground = self._payload = None

    def _require_open(self) -> int:
        if not self.is_open:
            raise VisionTransportError("World is not open (use it inside `with World(...)`)")
        return self.client

    # -- building ---------------------------------------------------------------------

    def _build(self, tmp: Path) -> None:
        cid = self.client
        leader_urdf, _ = assets.write_robot_assets(
            tmp / "leader", self.geometry, self.tag.id, self.side_tag_ids,
            self.camera.pan_max_rad)
        for ob in self.obstacle_configs:
            self._obstacles.append(self._add_obstacle(ob))
        # Implicit cylinders: by default the URDF loader turns a cylinder into a faceted
        # convex mesh, which the lidar's rays hit up to millimetres off the body's circle.
        flags = p.URDF_USE_IMPLICIT_CYLINDER
        self._robots["leader"] = p.loadURDF(str(leader_urdf), useFixedBase=True, flags=flags,
                                            physicsClientId=cid)
        for k, fc in enumerate(self.follower_configs, start=1):
            g = assets.RobotGeometry(**{**self.geometry.__dict__,
                                        "body_radius_m": fc.body_radius_m})
            _, follower_urdf = assets.write_robot_assets(tmp / f"f{k}", g, self.tag.id, None,
                                                         self.camera.pan_max_rad)
            body = p.loadURDF(str(follower_urdf), useFixedBase=True, flags=flags,
                              physicsClientId=cid)
            self._robots[f"f{k}"] = body
        if self._with_payload:
            self._payload = self._add_payload(tmp / "leader")
        for person in self.person_configs:
            self._people.append(self._add_person(person))
        if self._with_ground:
            # Created last: TinyRenderer draws bodies in creation order, and with the
            # robots, payload and obstacles already in its depth buffer it rejects the
            # ground pixels they cover before shading them (measured: a paper-experiment
            # window 12.4 -> 10.1 ms, 0 pixels differ in 200 frames).
            col = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
            # One upward square of two triangles: TinyRenderer shades every face it is
            # given, and a thin box's hidden bottom face doubled the cost of every ground
            # pixel (measured: a 142x160 window of ground 24.7 -> 11.5 ms; the images are
            # identical to the box's, 0 pixels differ).
            h = GROUND_HALF_M
            vis = p.createVisualShape(p.GEOM_MESH, vertices=[[-h, -h, 0], [h, -h, 0], [h, h, 0],
                                                             [-h, h, 0]],
                                      indices=[0, 1, 2, 0, 2, 3], normals=[[0, 0, 1]] * 4,
                                      rgbaColor=_GROUND_RGBA, physicsClientId=cid)
            self._ground = p.createMultiBody(0, col, vis, physicsClientId=cid)
            # The cameras paint the ground in closed form (sim/ground.py); TinyRenderer
            # skips a zero-alpha visual entirely.
            self.set_ground_mesh(False)
        # park every robot apart so an unplaced robot does not overlap another
        for k, name in enumerate(self._robots):
            self.set_robot_pose(name, -10.0 * (k + 1), -50.0, 0.0)

    def _add_obstacle(self, ob: ObstacleConfig) -> int:
        cid = self.client
        if ob.shape == "cylinder":
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=ob.radius_m,
                                         height=ob.height_m, physicsClientId=cid)
            vis = p.createVisualShape(p.GEOM_CYLINDER, radius=ob.radius_m, length=ob.height_m,
                                      rgbaColor=_OBSTACLE_RGBA, physicsClientId=cid)
            yaw = 0.0
        elif ob.shape == "box":
            half = [ob.size_x_m / 2.0, ob.size_y_m / 2.0, ob.height_m / 2.0]
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=_OBSTACLE_RGBA,
                                      physicsClientId=cid)
            yaw = ob.yaw_rad
        else:
            raise VisionTransportError(f"unknown obstacle shape {ob.shape!r}")
        return p.createMultiBody(0, col, vis, basePosition=[ob.x_m, ob.y_m, ob.height_m / 2.0],
                                 baseOrientation=_quat_yaw(yaw), physicsClientId=cid)

    def _add_person(self, person: PersonConfig) -> int:
        """A person's cylinder (collision and visual shape), at the first end of its walk
        until :meth:`place_people` moves it."""
        cid = self.client
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=person.radius_m,
                                     height=person.height_m, physicsClientId=cid)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=person.radius_m,
                                  length=person.height_m, rgbaColor=_PERSON_RGBA,
                                  physicsClientId=cid)
        return p.createMultiBody(0, col, vis, basePosition=[person.x0_m, person.y0_m,
                                                            person.height_m / 2.0],
                                 physicsClientId=cid)

    def place_people(self, xy: np.ndarray) -> None:
        """Put the people's cylinders at ``xy`` (K, 2) in G, m, standing on the ground."""
        cid = self._require_open()
        for body, person, (x, y) in zip(self._people, self.person_configs, np.asarray(xy),
                                        strict=True):
            p.resetBasePositionAndOrientation(body, [float(x), float(y),
                                                     person.height_m / 2.0],
                                              [0.0, 0.0, 0.0, 1.0], physicsClientId=cid)

    @property
    def person_body_ids(self) -> tuple[int, ...]:
        """Body ids of the people, in config order."""
        return tuple(self._people)

    def add_occluder(self, side_m: float) -> int:
        """A thin square board (``side_m`` x ``side_m``, 1 cm thick) parked out of sight,
        for the occlusion fault (:mod:`vision_transport.sim.faults`): it has a collision
        shape, so ray casts (lidar, line-of-sight tests) see it, and the renderer draws it.
        Returns its body id; move it with :meth:`set_body_pose`."""
        cid = self._require_open()
        half = [0.005, side_m / 2.0, side_m / 2.0]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=_OCCLUDER_RGBA,
                                  physicsClientId=cid)
        return p.createMultiBody(0, col, vis, basePosition=list(OCCLUDER_PARKING),
                                 physicsClientId=cid)

    def _add_payload(self, mesh_dir: Path) -> int:
        cid = self.client
        r = self.formation.suspension_radius_m
        h = max(self.formation.payload_height_m, 0.01)
        vis = p.createVisualShape(p.GEOM_MESH, fileName=str(mesh_dir / "payload.obj"),
                                  meshScale=[r, r, h], physicsClientId=cid)
        return p.createMultiBody(0, -1, vis, basePosition=[0.0, 0.0, -10.0],
                                 physicsClientId=cid)

    def add_urdf(self, urdf_path: Path, position=(0.0, 0.0, 0.0),
                 orientation=(0.0, 0.0, 0.0, 1.0)) -> int:
        """Load an extra static URDF (e.g. :func:`assets.write_chessboard`); returns its id."""
        cid = self._require_open()
        body = p.loadURDF(str(urdf_path), basePosition=list(position),
                          baseOrientation=list(orientation), useFixedBase=True,
                          physicsClientId=cid)
        self._extra.append(body)
        return body

    # -- kinematic placement ----------------------------------------------------------

    @property
    def robot_names(self) -> tuple[str, ...]:
        """``("leader", "f1", "f2", ...)``."""
        return tuple(self._robots)

    def body_id(self, name: str) -> int:
        """Pybullet body id of robot ``name`` ("leader", "f1", ...)."""
        self._require_open()
        try:
            return self._robots[name]
        except KeyError:
            raise VisionTransportError(
                f"no robot {name!r} (robots: {', '.join(self._robots)})") from None

    @property
    def obstacle_body_ids(self) -> tuple[int, ...]:
        """Body ids of the obstacles, in config order."""
        return tuple(self._obstacles)

    @property
    def ground_body_id(self) -> int | None:
        """Body id of the ground plane (None without ground)."""
        return self._ground

    @property
    def ground_painted(self) -> bool:
        """True when the cameras paint the ground in closed form (its mesh hidden; the
        default, :mod:`vision_transport.sim.ground`), False when TinyRenderer draws its
        mesh, or without ground."""
        return self._ground is not None and not self._ground_mesh

    def set_ground_mesh(self, drawn: bool) -> None:
        """Let TinyRenderer draw the ground's mesh (True: the reference the closed form
        is tested against) or hide it for the cameras to paint (False)."""
        if self._ground is None:
            raise VisionTransportError("this world has no ground")
        rgba = list(_GROUND_RGBA[:3]) + [1.0 if drawn else 0.0]
        p.changeVisualShape(self._ground, -1, rgbaColor=rgba,
                            physicsClientId=self._require_open())
        self._ground_mesh = bool(drawn)

    def ground_colour(self, light: dict[str, Any]) -> np.ndarray:
        """The ground's colour under ``light`` (``getCameraImage``'s lightDirection,
        lightAmbientCoeff, lightDiffuseCoeff, lightSpecularCoeff), uint8 (3,).

        One colour over the whole plane (see :mod:`vision_transport.sim.ground`): read
        from a one-pixel render looking straight down at the ground's far corner, where
        nothing stands, with the mesh shown for that render only. Cached per light (the
        shading sees the light's vertical part and length only)."""
        if self._ground is None:
            raise VisionTransportError("this world has no ground")
        d = np.asarray(light["lightDirection"], dtype=float)
        key = (round(float(d[2]), 12), round(float(np.linalg.norm(d)), 12),
               float(light["lightAmbientCoeff"]), float(light["lightDiffuseCoeff"]),
               float(light["lightSpecularCoeff"]))
        colour = self._ground_colours.get(key)
        if colour is None:
            colour = self._probe_ground(light)
            self._ground_colours[key] = colour
        return colour

    def _probe_ground(self, light: dict[str, Any]) -> np.ndarray:
        cid = self._require_open()
        corner = GROUND_HALF_M - 0.5
        view = p.computeViewMatrix([corner, corner, 0.5], [corner, corner, 0.0], [0, 1, 0],
                                   physicsClientId=cid)
        projection = p.computeProjectionMatrixFOV(1.0, 1.0, 0.1, 1.0, physicsClientId=cid)
        was_drawn = self._ground_mesh
        self.set_ground_mesh(True)
        try:
            out = p.getCameraImage(1, 1, viewMatrix=view, projectionMatrix=projection,
                                   renderer=p.ER_TINY_RENDERER,
                                   flags=p.ER_NO_SEGMENTATION_MASK, shadow=0,
                                   physicsClientId=cid, **light)
        finally:
            self.set_ground_mesh(was_drawn)
        return np.asarray(out[2], dtype=np.uint8).reshape(-1)[:3].copy()

    @property
    def payload_body_id(self) -> int | None:
        """Body id of the payload (None without payload)."""
        return self._payload

    def set_robot_pose(self, name: str, x_m: float, y_m: float, theta_rad: float) -> None:
        """Place robot ``name`` at (x, y) in G with heading theta (its base on the ground)."""
        cid = self._require_open()
        p.resetBasePositionAndOrientation(self.body_id(name), [x_m, y_m, 0.0],
                                          _quat_yaw(theta_rad), physicsClientId=cid)

    def robot_pose(self, name: str) -> tuple[float, float, float]:
        """(x_m, y_m, theta_rad) of robot ``name`` as placed."""
        cid = self._require_open()
        pos, quat = p.getBasePositionAndOrientation(self.body_id(name), physicsClientId=cid)
        yaw = p.getEulerFromQuaternion(quat)[2]
        return float(pos[0]), float(pos[1]), float(yaw)

    def set_pan(self, name: str, psi_rad: float) -> None:
        """Set the pan angle of follower ``name``, rad (0 ahead, positive left)."""
        cid = self._require_open()
        if name == "leader":
            raise VisionTransportError("the leader has no pan camera")
        p.resetJointState(self.body_id(name), PAN_JOINT_INDEX, float(psi_rad),
                          physicsClientId=cid)

    def pan(self, name: str) -> float:
        """Current pan angle of follower ``name``, rad."""
        cid = self._require_open()
        return float(p.getJointState(self.body_id(name), PAN_JOINT_INDEX,
                                     physicsClientId=cid)[0])

    def set_payload_pose(self, x_m: float, y_m: float, z_m: float, yaw_rad: float = 0.0) -> None:
        """Place the payload's centre at (x, y, z) in G (z: centre height, m)."""
        cid = self._require_open()
        if self._payload is None:
            raise VisionTransportError("this World has no payload")
        p.resetBasePositionAndOrientation(self._payload, [x_m, y_m, z_m], _quat_yaw(yaw_rad),
                                          physicsClientId=cid)

    def set_body_pose(self, body_id: int, position, orientation=(0.0, 0.0, 0.0, 1.0)) -> None:
        """Place any body (e.g. one from :meth:`add_urdf`); quaternion (x, y, z, w)."""
        cid = self._require_open()
        p.resetBasePositionAndOrientation(body_id, list(map(float, position)),
                                          list(map(float, orientation)), physicsClientId=cid)

    def ray_test_batch(self, starts: list, ends: list) -> list[tuple[int, float]]:
        """Cast rays ``starts[i] -> ends[i]`` (points in G, m): per ray the body id hit
        first (-1 for none) and the hit fraction along the ray (1 for none)."""
        cid = self._require_open()
        return [(int(r[0]), float(r[2]))
                for r in p.rayTestBatch(starts, ends, physicsClientId=cid)]

    def link_pose(self, name: str, link_name: str) -> tuple[np.ndarray, np.ndarray]:
        """World pose of a named link of robot ``name`` (e.g. "tag_back", "camera_link").

        Returns:
            (R_wl, t_wl): rotation world <- link, shape (3, 3), and origin, shape (3,), m.
        """
        cid = self._require_open()
        body = self.body_id(name)
        for j in range(p.getNumJoints(body, physicsClientId=cid)):
            info = p.getJointInfo(body, j, physicsClientId=cid)
            if info[12].decode() == link_name:
                state = p.getLinkState(body, j, computeForwardKinematics=True,
                                       physicsClientId=cid)
                R = np.array(p.getMatrixFromQuaternion(state[5]), dtype=float).reshape(3, 3)
                return R, np.array(state[4], dtype=float)
        raise VisionTransportError(f"robot {name!r} has no link {link_name!r}")
