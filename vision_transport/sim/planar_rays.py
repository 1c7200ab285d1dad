"""The lidar's rays in the scan plane, cast in closed form (``lidar.method = "planar"``).

Every collision shape the simulator builds that a horizontal lidar ray can hit is a
vertical cylinder (obstacles, robot bodies, people) or an upright box (obstacles, the
occlusion fault's board): in the scan plane ``z = h`` a circle or a yawed rectangle. A ray
from the robot centre o along a unit direction d, from ``r0`` to the range d_r, first meets

* a circle (c, r) at t = -b - sqrt(b^2 - |o - c|^2 + r^2), b = d . (o - c) (the formula
  :mod:`vision_transport.sim.lidar` already snaps Bullet's faceted cylinder hits to);
* a rectangle (centre, half sides, yaw) at the slab method's entry t = max over the two
  axes of the near slab distance, if it is below the far one's minimum.

What Bullet's ``rayTestBatch`` does at the edges was measured and is kept: a ray that
starts inside a shape does not hit it (t_enter < r0), a ray along a rectangle's side or
tangent to a circle misses, a shape counts where the plane lies strictly between its
bottom and top. Bullet remains the reference (``lidar.method = "bullet"``) and handles
every other shape (planes, tilted boxes, meshes) for the rays that may reach one.
``tests/sim/test_planar_rays.py`` holds the two methods' scans to each other: equal to
1e-9 m but where a ray grazes a shape, which Bullet meets up to about a millimetre
outside it (0.2 % of the beams of random worlds).

Why: a scan was about half of paper-sim's control step (4.1 of 7.9 ms per step), most of
it ``rayTestBatch`` building a Python tuple per ray; these are a few numpy calls per
robot.

The geometry (:func:`first_hits`) is numpy only; :class:`PlanarShapes` reads the shapes
from the physics client.
"""

from __future__ import annotations

import numpy as np

from vision_transport.sim._pybullet import p

#: A shape is upright when its z axis is within this of the world's (1 - cos).
_UPRIGHT_TOL = 1e-9


def first_hits(origins: np.ndarray, dirs: np.ndarray, r0: np.ndarray, range_m: np.ndarray,
               circles: np.ndarray, rects: np.ndarray, circle_skip: np.ndarray | None = None,
               rect_skip: np.ndarray | None = None) -> np.ndarray:
    """The distance from its origin at which each ray first meets a circle or a rectangle.

    Args:
        origins: each ray's origin (its robot's centre), (N, 2), m.
        dirs: unit directions, (N, 2).
        r0: where each ray starts along its direction, (N,) or scalar, m (>= 0).
        range_m: where each ends, (N,) or scalar, m.
        circles: (C, 3) rows (cx, cy, radius), m.
        rects: (B, 5) rows (cx, cy, half x, half y, yaw), m, m, m, m, rad.
        circle_skip, rect_skip: (N, C) and (N, B) bool, the shapes a ray does not see
            (its robot's own body), or None.

    Returns:
        (N,) distances in [r0, range_m], m; inf where a ray meets nothing. A shape whose
        entry lies before r0 (the ray starts inside it or past it) is not met, as Bullet.
    """
    n = dirs.shape[0]
    r0 = np.broadcast_to(np.asarray(r0, dtype=float), (n,))[:, None]
    best = np.full(n, np.inf)
    if circles.shape[0]:
        ocx = origins[:, :1] - circles[None, :, 0]  # (N, C)
        ocy = origins[:, 1:] - circles[None, :, 1]
        b = dirs[:, :1] * ocx + dirs[:, 1:] * ocy
        disc = b * b - (ocx * ocx + ocy * ocy - circles[None, :, 2] ** 2)
        with np.errstate(invalid="ignore"):
            t = -b - np.sqrt(disc)
        ok = (disc > 0.0) & (t >= r0)
        if circle_skip is not None:
            ok &= ~circle_skip
        best = np.minimum(best, np.where(ok, t, np.inf).min(axis=1))
    if rects.shape[0]:
        c, s = np.cos(rects[:, 4])[None, :], np.sin(rects[:, 4])[None, :]
        rx = origins[:, :1] - rects[None, :, 0]  # (N, B)
        ry = origins[:, 1:] - rects[None, :, 1]
        # origins and directions in each rectangle's frame
        t_in, t_out = _slab(c * rx + s * ry, dirs[:, :1] * c + dirs[:, 1:] * s,
                            rects[None, :, 2])
        u_in, u_out = _slab(-s * rx + c * ry, -dirs[:, :1] * s + dirs[:, 1:] * c,
                            rects[None, :, 3])
        enter = np.maximum(t_in, u_in)
        ok = (enter < np.minimum(t_out, u_out)) & (enter >= r0)
        if rect_skip is not None:
            ok &= ~rect_skip
        best = np.minimum(best, np.where(ok, enter, np.inf).min(axis=1))
    best[best > np.broadcast_to(np.asarray(range_m, dtype=float), (n,))] = np.inf
    return best


def _slab(o: np.ndarray, d: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Entry and exit distances of the line o + t d through the open slab |x| < half;
    a line parallel to it is inside for all t (-inf, inf) or for none (inf, -inf)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    t_in, t_out = np.minimum(t1, t2), np.maximum(t1, t2)
    parallel = d == 0.0
    if np.any(parallel):
        inside = np.broadcast_to(np.abs(o) < half, d.shape)
        t_in = np.where(parallel, np.where(inside, -np.inf, np.inf), t_in)
        t_out = np.where(parallel, np.where(inside, np.inf, -np.inf), t_out)
    return t_in, t_out


def body_ids(client: int) -> tuple[int, ...]:
    """The unique ids of every body in physics client ``client``, in order."""
    return tuple(p.getBodyUniqueId(i, physicsClientId=client)
                 for i in range(p.getNumBodies(physicsClientId=client)))


def _level_off(normal: np.ndarray, z_m: float, height_m: float) -> bool:
    """Whether a plane through height ``z_m`` with world normal ``normal`` (3,) is level
    and off the scan plane by more than the Bullet path's culling tolerance (1e-12 on the
    product of a ray's two end offsets), so that no horizontal ray at ``height_m`` can
    meet it (the ground, for every lidar above it)."""
    level = normal[0] == 0.0 and normal[1] == 0.0 and normal[2] != 0.0
    return bool(level and (height_m - z_m) ** 2 * normal[2] ** 2 > 1e-12)


class PlanarShapes:
    """The collision shapes of one physics client as circles and rectangles in a scan
    plane, and which (body, link) pairs have other shapes (Bullet casts for those).

    Shapes are read per (body, link) once (re-read when bodies are added), poses on every
    :meth:`section`.
    """

    def __init__(self, client: int) -> None:
        self.client = client
        self._bodies: tuple[int, ...] = ()
        # (body, link, [(kind, dims, local pos (3,), local R (3, 3))])
        self._parts: list[tuple[int, int, list]] = []

    def _refresh(self) -> None:
        cid = self.client
        bodies = body_ids(cid)
        if bodies == self._bodies:
            return
        self._bodies, self._parts = bodies, []
        for body in bodies:
            for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
                shapes = [(sh[2], tuple(sh[3]), np.asarray(sh[5], dtype=float),
                           np.array(p.getMatrixFromQuaternion(sh[6])).reshape(3, 3))
                          for sh in p.getCollisionShapeData(body, link, physicsClientId=cid)]
                if shapes:
                    self._parts.append((body, link, shapes))

    def section(self, height_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                np.ndarray, frozenset]:
        """The shapes cut by the plane ``z = height_m`` now.

        Returns:
            (circles (C, 3), their bodies (C,), rectangles (B, 5), their bodies (B,), the
            (body, link) pairs with any other shape (a tilted box, a mesh, a sphere, a
            plane the scan plane may cross...), for whose rays the caller casts through
            Bullet; empty, no ray needs Bullet).
        """
        self._refresh()
        cid = self.client
        circles, c_body, rects, r_body = [], [], [], []
        other = set()
        for body, link, shapes in self._parts:
            if link < 0:
                pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            else:
                pos, orn = p.getLinkState(body, link, physicsClientId=cid)[:2]
            R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            pos = np.asarray(pos, dtype=float)
            for kind, dims, p_loc, R_loc in shapes:
                Rw = R @ R_loc
                centre = pos + R @ p_loc
                upright = Rw[2, 2] > 1.0 - _UPRIGHT_TOL
                if kind == p.GEOM_CYLINDER and upright:
                    half_h = 0.5 * dims[0]
                    if centre[2] - half_h < height_m < centre[2] + half_h:
                        circles.append((centre[0], centre[1], dims[1]))
                        c_body.append(body)
                elif kind == p.GEOM_BOX and upright:
                    half_h = 0.5 * dims[2]
                    if centre[2] - half_h < height_m < centre[2] + half_h:
                        rects.append((centre[0], centre[1], 0.5 * dims[0], 0.5 * dims[1],
                                      float(np.arctan2(Rw[1, 0], Rw[0, 0]))))
                        r_body.append(body)
                elif kind == p.GEOM_PLANE and _level_off(R @ np.asarray(dims, float),
                                                          centre[2], height_m):
                    pass  # the ground: a horizontal ray off it never meets it
                else:
                    other.add((body, link))
        return (np.array(circles, dtype=float).reshape(-1, 3), np.array(c_body, dtype=int),
                np.array(rects, dtype=float).reshape(-1, 5), np.array(r_body, dtype=int),
                frozenset(other))
