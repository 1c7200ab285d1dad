"""People walking through the world (``[[people]]``): where they are, when they stop.

Person k walks back and forth between the ends ``p0`` and ``p1`` of its walk at
``speed_mps`` and stands ``dwell_s`` at each end: its progress s (starting at ``phase_s`` x
speed) maps, with u = s mod (2L + 2D) (L = |p1 - p0|, D = dwell x speed, d the unit vector
from p0 to p1), to ``p0 + u d`` for u below L (out), p1 up to L + D (standing there), ``p1 -
(u - L - D) d`` up to 2L + D (back) and p0 beyond (standing). A step of dt adds ``speed x
dt`` to s unless the person is *blocked*: a robot's body is within ``stop_distance_m`` of
the person's (surface to surface) in the half plane ahead of it (the robot's centre has a
positive component along the direction the person walks). A blocked person stands until
no robot is, or until it has stood ``patience_s``: then it turns back where it stands (u
becomes 2L + D - u, the same point on the other leg) and walks on. A person standing at
an end is not blocked. Without the turn, a leader whose eq. (5) stops it within d_o of a
person who stopped for it would wait for ever, and so would the person (the first
crossing runs did exactly that).

The bodies are PyBullet cylinders the world builds (:meth:`vision_transport.sim.world.
World.place_people` puts them where :attr:`People.positions` says), so the lidars hit them,
the cameras render them and the tag-visibility ray tests count them as occluders; the
collision checker asks about robot-person contacts (:mod:`vision_transport.sim.collision`).
Pure numpy here: the state and the rule.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vision_transport.config import PersonConfig

__all__ = ["People"]


class People:
    """The walkers of one run.

    Args:
        people: the ``[[people]]`` of the scenario.

    Attributes:
        count: how many. radius_m, height_m: (K,) their cylinders, m.
        walking: (K,) whether each moved at the last :meth:`advance` (True before the
            first).
    """

    def __init__(self, people: Sequence[PersonConfig]) -> None:
        self.count = len(people)
        self._p0 = np.array([[c.x0_m, c.y0_m] for c in people], dtype=float).reshape(-1, 2)
        p1 = np.array([[c.x1_m, c.y1_m] for c in people], dtype=float).reshape(-1, 2)
        span = p1 - self._p0
        self._length = np.hypot(span[:, 0], span[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            self._dir = np.where(self._length[:, None] > 0, span / self._length[:, None], 0.0)
        self._speed = np.array([c.speed_mps for c in people], dtype=float)
        self._stop = np.array([c.stop_distance_m for c in people], dtype=float)
        self.radius_m = np.array([c.radius_m for c in people], dtype=float)
        self.height_m = np.array([c.height_m for c in people], dtype=float)
        self._s0 = np.array([c.phase_s * c.speed_mps for c in people], dtype=float)
        self._dwell = np.array([c.dwell_s * c.speed_mps for c in people], dtype=float)
        self._patience = np.array([c.patience_s for c in people], dtype=float)
        self.reset()

    def reset(self) -> None:
        """Back to the start of the run (walked distance ``phase_s`` x speed)."""
        self._s = self._s0.copy()
        self.walking = np.ones(self.count, dtype=bool)
        self._stood = np.zeros(self.count)

    def _phase(self) -> tuple[np.ndarray, np.ndarray]:
        """Where in the cycle (u in [0, 2L + 2D)) and which way (+1 toward p1, -1 back;
        the way it last walked while it stands at an end)."""
        cycle = 2.0 * (self._length + self._dwell)
        u = np.where(cycle > 0, np.mod(self._s, np.where(cycle > 0, cycle, 1.0)), 0.0)
        return u, np.where(u < self._length + self._dwell, 1.0, -1.0)

    def _along(self) -> np.ndarray:
        """(K,) how far from p0 along the walk each person is, m."""
        u, _ = self._phase()
        length, dwell = self._length, self._dwell
        back = np.clip(2.0 * length + dwell - u, 0.0, length)
        return np.where(u < length, u, np.where(u < length + dwell, length, back))

    @property
    def dwelling(self) -> np.ndarray:
        """(K,) whether each person stands at an end of its walk (``dwell_s``)."""
        u, _ = self._phase()
        length, dwell = self._length, self._dwell
        return ((u >= length) & (u < length + dwell)) | (u >= 2.0 * length + dwell)

    @property
    def positions(self) -> np.ndarray:
        """(K, 2) where each person is in G, m."""
        return self._p0 + self._along()[:, None] * self._dir

    @property
    def headings(self) -> np.ndarray:
        """(K,) the direction each walks in G, rad."""
        _, way = self._phase()
        d = way[:, None] * self._dir
        return np.arctan2(d[:, 1], d[:, 0])

    @property
    def velocities(self) -> np.ndarray:
        """(K, 2) each person's velocity over the last :meth:`advance`, m/s."""
        _, way = self._phase()
        moving = self.walking & ~self.dwelling
        return (moving * self._speed)[:, None] * way[:, None] * self._dir

    def blocked(self, robot_xy: np.ndarray, robot_radius_m: np.ndarray) -> np.ndarray:
        """(K,) whether a robot is within each person's stop distance ahead of it (never
        for a person standing at an end of its walk: it is off the walk's middle).

        Args:
            robot_xy: (R, 2) the robots' positions in G, m.
            robot_radius_m: (R,) their body radii, m.
        """
        if self.count == 0 or len(robot_xy) == 0:
            return np.zeros(self.count, dtype=bool)
        _, way = self._phase()
        ahead_dir = way[:, None] * self._dir  # (K, 2)
        rel = np.asarray(robot_xy, dtype=float)[None, :, :] - self.positions[:, None, :]
        gap = (np.hypot(rel[..., 0], rel[..., 1]) - self.radius_m[:, None]
               - np.asarray(robot_radius_m, dtype=float)[None, :])
        ahead = np.einsum("krj,kj->kr", rel, ahead_dir) > 0.0
        return np.any(ahead & (gap < self._stop[:, None]), axis=1) & ~self.dwelling

    def advance(self, dt_s: float, robot_xy: np.ndarray, robot_radius_m: np.ndarray) -> None:
        """One step of ``dt_s``: every person not :meth:`blocked` walks on; one that has
        stood ``patience_s`` turns back first (module docstring)."""
        blocked = self.blocked(robot_xy, robot_radius_m)
        self._stood = np.where(blocked, self._stood + dt_s, 0.0)
        turn = blocked & (self._stood >= self._patience - 1e-9)
        if turn.any():
            u, _ = self._phase()
            # The same point on the other leg: u -> 2L + D - u (mod the cycle).
            self._s = np.where(turn, self._s + 2.0 * self._length + self._dwell - 2.0 * u,
                               self._s)
            self._stood = np.where(turn, 0.0, self._stood)
            blocked = self.blocked(robot_xy, robot_radius_m)
        self.walking = ~blocked
        self._s = self._s + np.where(self.walking, self._speed * dt_s, 0.0)
