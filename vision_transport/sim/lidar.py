"""A planar 2D lidar: closed-form rays in the scan plane, or one ``p.rayTestBatch`` per scan.

``lidar.method = "planar"`` (the default) meets the rays with the scan plane's circles and
rectangles in closed form (:mod:`vision_transport.sim.planar_rays`) and casts through
Bullet only the rays that may reach another shape; ``"bullet"``, the reference, casts every
ray as below.

Beam k of N points at ``angle_min + k * 2 pi / N`` in the body frame (angle_min = -pi, so
the beams cover [-pi, pi)), in the plane ``z = LidarConfig.height_m``. Rays start
``start_radius_m`` from the robot centre (outside its own collision cylinder, so the
robot's own body is never the first hit) and end at ``range_m`` from the centre; ranges
are measured from the centre. A beam that hits nothing is ``inf``. If a ray still hits
``exclude_body`` (a part of the robot sticking out past ``start_radius_m``), that beam is
cast again from just past the hit, in a second batch (only then). :func:`scan_all` casts
the rays of all robots' lidars in one batch (and their recasts in a second one), with the
same results as one :meth:`Lidar.scan` per robot.

Cylinders: Bullet ray-tests GEOM_CYLINDER as a faceted solid (measured: range errors up
to 3.5 mm on a 0.5 m radius cylinder, growing with incidence and resetting per facet).
A beam whose hit body is a single vertical cylinder (obstacles, robot bodies) gets its
range replaced by the exact ray-circle intersection, when that lies within
``_CYLINDER_SNAP_M`` of Bullet's hit; everything else keeps Bullet's range (boxes are exact).

Noise: Gaussian range noise with std ``LidarConfig.noise_std_m`` from the run's numpy
Generator, added to every finite return.

Culling: before a batch is cast, every ray is tested against the bounding circle (in the
ground plane) and the height range of every collision shape's axis-aligned box
(``p.getAABB``, grown by :data:`_AABB_SLACK_M`) and against every plane (the ground), and
only rays that reach one of them are handed to ``rayTestBatch``; the others hit
nothing, which is what Bullet returns for them. A ray's result does not depend on the
other rays of its batch, so the scans are the same, array for array (a test holds the
two to each other), at a fraction of the casts: most beams of a scan pass between the
few bodies in range.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vision_transport.config import LidarConfig
from vision_transport.errors import VisionTransportError
from vision_transport.records import LaserScan
from vision_transport.sim._pybullet import p
from vision_transport.sim.planar_rays import PlanarShapes, body_ids, first_hits

#: pybullet's limit on rays per rayTestBatch call.
MAX_BATCH = int(getattr(p, "MAX_RAY_INTERSECTION_BATCH_SIZE", 16384))
#: a recast starts this far past the hit on the excluded body, m.
_RECAST_EPS_M = 1e-4
#: a cylinder correction further than this from Bullet's hit is not applied, m.
_CYLINDER_SNAP_M = 0.02
#: growth of every bounding circle and height range a ray is culled against, m
#: (Bullet's boxes are tight).
_AABB_SLACK_M = 1e-3


class _CollisionParts:
    """The collision shapes of one physics client, for ray culling: which (body, link)
    pairs have shapes (re-read when bodies are added), their boxes now, and the planes."""

    def __init__(self, client: int) -> None:
        self.client = client
        self._bodies: tuple[int, ...] = ()
        self._boxed: list[tuple[int, int]] = []
        self._planes: list[tuple[int, int, np.ndarray, np.ndarray]] = []

    def _refresh(self) -> None:
        cid = self.client
        bodies = body_ids(cid)
        if bodies == self._bodies:
            return
        self._bodies, self._boxed, self._planes = bodies, [], []
        for body in bodies:
            for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
                shapes = p.getCollisionShapeData(body, link, physicsClientId=cid)
                planes = [sh for sh in shapes if sh[2] == p.GEOM_PLANE]
                if len(planes) < len(shapes):
                    self._boxed.append((body, link))
                for sh in planes:  # (normal, point) in the link frame
                    self._planes.append((body, link, np.asarray(sh[3], dtype=float),
                                         np.asarray(sh[5], dtype=float)))

    def reached(self, starts: np.ndarray, ends: np.ndarray,
                own: np.ndarray | None = None, only: frozenset | None = None) -> np.ndarray:
        """Which segments ``starts[k] -> ends[k]`` (N, 3) may reach a collision shape,
        bool (N,): those whose ground-plane track passes within the bounding circle of a
        shape's box (its half diagonal, plus slack) at heights the box spans, and those
        that cross a plane. A necessary condition for a hit, so a segment left out hits
        nothing. ``own`` (N,): per segment a body whose shapes do not count (the robot's
        own, whose returns the lidar discards), or -1. ``only``: the (body, link) pairs
        whose boxes count (None: all; the planes count either way)."""
        self._refresh()
        cid = self.client
        hit = np.zeros(starts.shape[0], dtype=bool)
        boxed = self._boxed if only is None else [bl for bl in self._boxed if bl in only]
        if boxed:
            boxes = np.array([p.getAABB(b, link, physicsClientId=cid)
                              for b, link in boxed], dtype=float)  # (B, 2, 3)
            lo, hi = boxes[:, 0, :], boxes[:, 1, :]
            centre = 0.5 * (lo[:, :2] + hi[:, :2])
            rho = 0.5 * np.hypot(hi[:, 0] - lo[:, 0], hi[:, 1] - lo[:, 1]) + _AABB_SLACK_M
            s2, d2 = starts[:, :2], ends[:, :2] - starts[:, :2]
            dd = np.einsum("ij,ij->i", d2, d2)
            rel = centre[None, :, :] - s2[:, None, :]  # (N, B, 2)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.einsum("nbj,nj->nb", rel, d2) / dd[:, None]
            t = np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0)
            q = rel - t[:, :, None] * d2[:, None, :]
            near = np.einsum("nbj,nbj->nb", q, q) <= rho[None, :] ** 2
            z0 = np.minimum(starts[:, 2], ends[:, 2])[:, None]
            z1 = np.maximum(starts[:, 2], ends[:, 2])[:, None]
            near &= (z1 >= lo[None, :, 2] - _AABB_SLACK_M) & (z0 <= hi[None, :, 2] + _AABB_SLACK_M)
            if own is not None:
                bodies = np.array([b for b, _ in boxed])
                near &= bodies[None, :] != np.asarray(own)[:, None]
            hit |= near.any(axis=1)
        for body, link, n_loc, p_loc in self._planes:
            if link < 0:
                pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            else:
                pos, orn = p.getLinkState(body, link, physicsClientId=cid)[4:6]
            R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            n_w, p_w = R @ n_loc, np.asarray(pos) + R @ p_loc
            a, b = (starts - p_w) @ n_w, (ends - p_w) @ n_w
            hit |= a * b <= 1e-12
        return hit


class Lidar:
    """The lidar of one robot.

    Args:
        world_or_client_id: a :class:`vision_transport.sim.world.World` (its ``client``)
            or a pybullet physics client id.
        lidar_cfg: beams, range d_r, scan height, noise.
        rng: the run's Generator (noise source); None: no noise.
        start_radius_m: where rays start, from the robot centre, m (use the robot's body
            radius; 0 starts at the centre).
    """

    def __init__(self, world_or_client_id, lidar_cfg: LidarConfig | None = None,
                 rng: np.random.Generator | None = None, start_radius_m: float = 0.0) -> None:
        cid = getattr(world_or_client_id, "client", world_or_client_id)
        self.client = int(cid)
        self.config = lidar_cfg or LidarConfig()
        self.rng = rng
        if not 0.0 <= start_radius_m < self.config.range_m:
            raise VisionTransportError(f"lidar start radius {start_radius_m} m must be in "
                                       f"[0, range {self.config.range_m})")
        self.start_radius_m = float(start_radius_m)
        n = int(self.config.beams)
        self.angle_min = -math.pi
        self.angle_increment = 2.0 * math.pi / n
        self._angles = self.angle_min + self.angle_increment * np.arange(n)
        self._dirs = np.column_stack((np.cos(self._angles), np.sin(self._angles)))
        self._shape_cache: dict[int, tuple | None] = {}
        self._parts = _CollisionParts(self.client)
        self.method = self.config.method
        self._shapes = PlanarShapes(self.client)

    def _cylinder_of(self, body: int) -> tuple[np.ndarray, float] | None:
        """(centre xy in G, radius) if ``body``'s only collision shape is a vertical cylinder."""
        if body not in self._shape_cache:
            shapes = p.getCollisionShapeData(body, -1, physicsClientId=self.client)
            info = None
            if len(shapes) == 1 and shapes[0][2] == p.GEOM_CYLINDER:
                R_loc = np.array(p.getMatrixFromQuaternion(shapes[0][6])).reshape(3, 3)
                if abs(R_loc[2, 2]) > 1.0 - 1e-9:
                    info = (np.array(shapes[0][5], dtype=float), float(shapes[0][3][1]))
            self._shape_cache[body] = info
        info = self._shape_cache[body]
        if info is None:
            return None
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
        R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        if abs(R[2, 2]) < 1.0 - 1e-9:
            return None
        centre = np.asarray(pos, dtype=float) + R @ info[0]
        return centre[:2], info[1]

    def _snap_cylinders(self, origin: np.ndarray, d_world: np.ndarray, ids: np.ndarray,
                        ranges: np.ndarray) -> None:
        """Replace ranges on vertical cylinders by the exact ray-circle distance (in place)."""
        for body in np.unique(ids[np.isfinite(ranges) & (ids >= 0)]):
            cyl = self._cylinder_of(int(body))
            if cyl is None:
                continue
            k = np.flatnonzero(ids == body)
            oc = origin - cyl[0]
            b = d_world[k] @ oc
            disc = b * b - (oc @ oc - cyl[1] ** 2)
            with np.errstate(invalid="ignore"):
                exact = -b - np.sqrt(disc)
            ok = (disc >= 0.0) & (np.abs(exact - ranges[k]) < _CYLINDER_SNAP_M)
            ranges[k[ok]] = exact[ok]

    def _cast(self, starts: np.ndarray, ends: np.ndarray, num_threads: int = 1,
              cull: bool = True, own: np.ndarray | None = None,
              only: frozenset | None = None) -> tuple[np.ndarray, np.ndarray]:
        """rayTestBatch in chunks of MAX_BATCH; returns (hit body ids (N,), fractions (N,)).

        ``num_threads`` is rayTestBatch's ``numThreads`` (1, its default: single core; 0:
        Bullet decides); each ray's result is the same either way. With ``cull`` only the
        rays that reach a collision shape's box or a plane are cast (module docstring);
        the rest get Bullet's answer for a ray that hits nothing (-1, fraction 1).
        ``own`` (N,): per ray the body whose returns the caller discards (-1: none); it
        does not make a ray worth casting, since a ray that reaches nothing else ends
        without a return either way (a return on the own body is cast again from past
        it, along a part of the same ray). ``only``: as :meth:`_CollisionParts.reached`
        (the planar method casts only for the shapes it does not solve itself).
        """
        ids = np.full(starts.shape[0], -1, dtype=np.int64)
        fr = np.ones(starts.shape[0], dtype=float)
        todo = (np.flatnonzero(self._parts.reached(starts, ends, own, only)) if cull
                else np.arange(starts.shape[0]))
        extra = {} if num_threads == 1 else {"numThreads": int(num_threads)}
        for k0 in range(0, todo.size, MAX_BATCH):
            rows = todo[k0:k0 + MAX_BATCH]
            res = p.rayTestBatch(starts[rows], ends[rows], physicsClientId=self.client,
                                 **extra)
            ids[rows] = [r[0] for r in res]
            fr[rows] = [r[2] for r in res]
        return ids, fr

    def _rays(self, pose_xy_theta) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                            np.ndarray]:
        """Rays of a scan from ``(x, y, theta)``: (origin (2,), d_world (N, 2), z (N, 1),
        starts (N, 3), ends (N, 3))."""
        x, y, th = (float(v) for v in pose_xy_theta)
        cfg = self.config
        c, s = math.cos(th), math.sin(th)
        d_world = self._dirs @ np.array([[c, s], [-s, c]])  # rotate body dirs by theta
        n = d_world.shape[0]
        z = np.full((n, 1), cfg.height_m)
        origin = np.array([x, y])
        r0 = self.start_radius_m
        starts = np.hstack((origin + r0 * d_world, z))
        ends = np.hstack((origin + cfg.range_m * d_world, z))
        return origin, d_world, z, starts, ends

    def _finish(self, origin: np.ndarray, d_world: np.ndarray, ids: np.ndarray,
                ranges: np.ndarray, t_s: float) -> LaserScan:
        """Cylinder correction, noise (drawn from ``self.rng``) and the record."""
        cfg = self.config
        self._snap_cylinders(origin, d_world, ids, ranges)
        if self.rng is not None and cfg.noise_std_m > 0.0:
            finite = np.isfinite(ranges)
            ranges[finite] += self.rng.normal(0.0, cfg.noise_std_m, int(finite.sum()))
            ranges[finite] = np.maximum(ranges[finite], 0.0)
        return LaserScan(t_s=float(t_s), angle_min=self.angle_min,
                         angle_max=float(self._angles[-1]),
                         angle_increment=self.angle_increment,
                         range_min=self.start_radius_m,
                         range_max=float(cfg.range_m), ranges=ranges)

    def scan(self, pose_xy_theta, t_s: float = 0.0, exclude_body: int | None = None
             ) -> LaserScan:
        """One scan from pose ``(x, y, theta)`` in G.

        Args:
            pose_xy_theta: the robot pose in the world, (m, m, rad).
            t_s: scan time, s.
            exclude_body: pybullet id of the robot's own body (a robot knows its own
                body); returns on it are ignored.

        Returns:
            :class:`LaserScan` with ``ranges`` shape (beams,), m, ``inf`` for no return.
        """
        if self.method == "planar":
            return scan_all([self], [pose_xy_theta], t_s, [exclude_body])[0]
        cfg = self.config
        origin, d_world, z, starts, ends = self._rays(pose_xy_theta)
        r0 = self.start_radius_m
        own_rows = None if exclude_body is None else np.full(starts.shape[0], exclude_body)
        ids, fr = self._cast(starts, ends, own=own_rows)
        ranges = np.where(ids >= 0, r0 + fr * (cfg.range_m - r0), np.inf)
        if exclude_body is not None:
            own = np.flatnonzero(ids == exclude_body)
            if own.size:
                r_own = ranges[own] + _RECAST_EPS_M
                st = np.hstack((origin + r_own[:, None] * d_world[own], z[own]))
                ids2, fr2 = self._cast(st, ends[own], own=own_rows[own])
                ranges[own] = np.where(ids2 >= 0, r_own + fr2 * (cfg.range_m - r_own), np.inf)
                # a second hit on the own body (a concave part) is dropped rather than
                # cast again: a robot filters its own silhouette
                ranges[own[ids2 == exclude_body]] = np.inf
                ids = ids.copy()
                ids[own] = ids2
        return self._finish(origin, d_world, ids, ranges, t_s)


def scan_all(lidars: Sequence[Lidar], poses, t_s: float = 0.0,
             exclude_bodies: Sequence[int | None] | None = None,
             num_threads: int = 1) -> list[LaserScan]:
    """The scans of several robots' lidars with one ``rayTestBatch`` per pass.

    Equal to ``[lid.scan(pose, t_s, exclude_body=b) for lid, pose, b in ...]``, array for
    array: the rays are the same, each ray's result does not depend on the other rays of
    its batch, the own-body recasts of all robots go in one second batch (only if there
    are any), and the cylinder correction and the noise follow per robot, in robot order,
    from each lidar's own Generator (so a Generator shared by lidars also gives the same
    draws). Batches longer than :data:`MAX_BATCH` are split.

    Args:
        lidars: one :class:`Lidar` per robot, all in the same physics client.
        poses: robot poses (x, y, theta) in G, shape (R, 3) or a sequence of triples.
        t_s: scan time, s.
        exclude_bodies: per robot, the pybullet id of its own body or None; None: no
            exclusions.
        num_threads: rayTestBatch's ``numThreads``: 1 (default) single core, 0 lets
            Bullet use every core (measured: same results, 1.8x faster ray casts on 2
            cores).

    Returns:
        One :class:`LaserScan` per lidar, in order.

    Raises:
        VisionTransportError: lengths differ or the lidars are in different clients.
    """
    lidars = list(lidars)
    poses = list(poses)
    bodies = [None] * len(lidars) if exclude_bodies is None else list(exclude_bodies)
    if not (len(poses) == len(bodies) == len(lidars)):
        raise VisionTransportError(f"scan_all: {len(lidars)} lidars, {len(poses)} poses, "
                                   f"{len(bodies)} exclude bodies")
    if not lidars:
        return []
    if len({lid.client for lid in lidars}) != 1:
        raise VisionTransportError("scan_all: the lidars are in different physics clients")
    if len({lid.method for lid in lidars}) != 1:
        raise VisionTransportError("scan_all: the lidars use different lidar.method")
    rays = [lid._rays(pose) for lid, pose in zip(lidars, poses, strict=True)]
    if lidars[0].method == "planar":
        return _scan_planar(lidars, rays, bodies, t_s, num_threads)
    ids, ranges = _bullet_ranges(lidars, rays, bodies, num_threads)
    return [lid._finish(r[0], r[1], ids[k], ranges[k], t_s)
            for k, (lid, r) in enumerate(zip(lidars, rays, strict=True))]


def _scan_planar(lidars: list[Lidar], rays: list[tuple], bodies: list[int | None],
                 t_s: float, num_threads: int) -> list[LaserScan]:
    """:func:`scan_all` with ``lidar.method = "planar"``: each robot's rays against the
    circles and rectangles of the scan plane in closed form
    (:func:`~vision_transport.sim.planar_rays.first_hits`, the robot's own body left out),
    and through Bullet only those that may reach another shape (:func:`scan_all`'s casts
    and recasts, culled to those shapes); the nearer of the two per ray."""
    heights = {lid.config.height_m for lid in lidars}
    sections = {h: lidars[0]._shapes.section(h) for h in heights}
    sizes = [r[3].shape[0] for r in rays]
    bounds = np.concatenate(([0], np.cumsum(sizes)))
    own_rows = np.concatenate([np.full(n, -1 if b is None else b)
                               for n, b in zip(sizes, bodies, strict=True)])
    flat = np.empty(int(bounds[-1]))
    origins = np.vstack([np.broadcast_to(r[0], r[1].shape) for r in rays])
    dirs = np.vstack([r[1] for r in rays])
    r0 = np.repeat([lid.start_radius_m for lid in lidars], sizes)
    rng_m = np.repeat([lid.config.range_m for lid in lidars], sizes)
    for h, (circles, c_body, rects, r_body, _) in sections.items():
        # every robot's rays in one call: a few numpy calls per scan, not per robot
        rows = np.concatenate([np.arange(bounds[k], bounds[k + 1])
                               for k, lid in enumerate(lidars) if lid.config.height_m == h])
        own = own_rows[rows][:, None]
        flat[rows] = first_hits(origins[rows], dirs[rows], r0[rows], rng_m[rows], circles,
                                rects, c_body[None, :] == own, r_body[None, :] == own)
    ranges = [flat[bounds[k]:bounds[k + 1]].copy() for k in range(len(lidars))]
    ids = [np.full(n, -1, dtype=np.int64) for n in sizes]
    other = frozenset().union(*(sec[4] for sec in sections.values()))
    if other:  # else Bullet has nothing to meet: no casts, no reads of its shapes
        b_ids, b_ranges = _bullet_ranges(lidars, rays, bodies, num_threads, other)
        for k in range(len(lidars)):
            nearer = b_ranges[k] < ranges[k]
            ranges[k] = np.where(nearer, b_ranges[k], ranges[k])
            ids[k] = np.where(nearer, b_ids[k], ids[k])
    return [lid._finish(r[0], r[1], ids[k], ranges[k], t_s)
            for k, (lid, r) in enumerate(zip(lidars, rays, strict=True))]


def _bullet_ranges(lidars: list[Lidar], rays: list[tuple], bodies: list[int | None],
                   num_threads: int, only: frozenset | None = None
                   ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Every robot's rays through ``rayTestBatch`` in one batch, and the own-body recasts
    in a second (:func:`scan_all`): per robot (hit body ids (N,), ranges (N,) m, inf for
    none). ``only``: as :meth:`Lidar._cast`."""
    sizes = [r[3].shape[0] for r in rays]
    bounds = np.concatenate(([0], np.cumsum(sizes)))
    own_rows = np.concatenate([np.full(n, -1 if b is None else b)
                               for n, b in zip(sizes, bodies, strict=True)])
    ids_all, fr_all = lidars[0]._cast(np.vstack([r[3] for r in rays]),
                                      np.vstack([r[4] for r in rays]), num_threads,
                                      own=own_rows, only=only)
    ids = [ids_all[bounds[k]:bounds[k + 1]] for k in range(len(lidars))]
    ranges = []
    for k, lid in enumerate(lidars):
        fr = fr_all[bounds[k]:bounds[k + 1]]
        r0, rng_m = lid.start_radius_m, lid.config.range_m
        ranges.append(np.where(ids[k] >= 0, r0 + fr * (rng_m - r0), np.inf))
    _recast_own(lidars, rays, bodies, ids, ranges, num_threads, only)
    return ids, ranges


def _recast_own(lidars: list[Lidar], rays: list[tuple], bodies: list[int | None],
                ids: list[np.ndarray], ranges: list[np.ndarray], num_threads: int = 1,
                only: frozenset | None = None) -> None:
    """The own-body recasts of :meth:`Lidar.scan` for all robots in one batch (in place);
    ``only`` as :meth:`Lidar._cast`."""
    own = []
    for k, body in enumerate(bodies):
        own.append(np.flatnonzero(ids[k] == body) if body is not None
                   else np.empty(0, dtype=np.int64))
    if not any(o.size for o in own):
        return
    r_own, st, en, who = [], [], [], []
    for k, o in enumerate(own):
        origin, d_world, z, _starts, ends = rays[k]
        r = ranges[k][o] + _RECAST_EPS_M
        r_own.append(r)
        st.append(np.hstack((origin + r[:, None] * d_world[o], z[o])))
        en.append(ends[o])
        who.append(np.full(o.size, -1 if bodies[k] is None else bodies[k]))
    ids2_all, fr2_all = lidars[0]._cast(np.vstack(st), np.vstack(en), num_threads,
                                        own=np.concatenate(who), only=only)
    pos = 0
    for k, o in enumerate(own):
        if not o.size:
            continue
        ids2, fr2 = ids2_all[pos:pos + o.size], fr2_all[pos:pos + o.size]
        pos += o.size
        rng_m = lidars[k].config.range_m
        ranges[k][o] = np.where(ids2 >= 0, r_own[k] + fr2 * (rng_m - r_own[k]), np.inf)
        ranges[k][o[ids2 == bodies[k]]] = np.inf
        ids[k] = ids[k].copy()
        ids[k][o] = ids2
