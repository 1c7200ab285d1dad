"""Which robot bodies touch an obstacle or another robot, from PyBullet closest points.

The world is kinematic and never stepped, so Bullet's contact points stay empty; instead
``p.getClosestPoints(a, b, margin)`` is asked for every candidate pair after the bodies
have been placed at their true poses. A pair touches when its closest distance is at most
``world.collision_margin_m`` (negative: the bodies overlap by that much).

What counts as a robot's body: every link of its URDF that has a collision shape. Today
that is ``base_link``'s chassis cylinder (body radius, ground to
:data:`~vision_transport.sim.urdf.COLLISION_TOP_M`): the pan camera, lidar and tag links
are visual only, and belong to the robot (not a separate body) if they ever get a shape.
The payload has no collision shape and the cables are not bodies, so neither counts; the
ground is never asked about.

Accuracy: PyBullet loads a URDF cylinder as a faceted convex mesh and answers with its
convex distance algorithm, so distances are good to about 2 mm (measured: two 0.2 m
chassis 0.05 m apart report 0.048 m; 0.05 m overlap reports -0.0518 m).

Cost: ``getClosestPoints`` takes about 25 us per pair, so candidates are first cut with
bounding circles in the ground plane (exact geometry plus :data:`PREFILTER_SLACK_M`): a
pair whose circles are apart by more than the margin cannot touch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vision_transport.config import ObstacleConfig
from vision_transport.errors import VisionTransportError
from vision_transport.records import CollisionEvent
from vision_transport.sim._pybullet import p
from vision_transport.sim.world import World

#: added to the bounding circles of the prefilter, m: far above Bullet's distance error
#: and its collision margin, so the prefilter never drops a pair that touches.
PREFILTER_SLACK_M = 0.05


def obstacle_name(index: int) -> str:
    """The ``other`` of a contact with obstacle ``index`` (into the scenario's obstacles)."""
    return f"obstacle:{int(index)}"


def person_name(index: int) -> str:
    """The ``other`` of a contact with person ``index`` (0-based into ``[[people]]``):
    ``person1``, ``person2``, ..."""
    return f"person{int(index) + 1}"


#: Closing speed below which a body did not move into the other, m/s: a contact is the
#: person's (``by_person``) when the person closes on the robot at least this fast and
#: the robot on the person slower.
APPROACH_MIN_MPS = 0.02


def obstacle_reach_m(ob: ObstacleConfig) -> float:
    """Radius of the obstacle's bounding circle in the ground plane about (x_m, y_m), m."""
    if ob.shape == "cylinder":
        return float(ob.radius_m)
    return 0.5 * math.hypot(ob.size_x_m, ob.size_y_m)


class CollisionChecker:
    """Contacts of the robots in one :class:`World`.

    Args:
        world: the open world, its robots built.
        names: robot names in index order, ``("leader", "f1", ...)``.
        obstacles: the scenario's obstacles, in the order the world built them.
        margin_m: bodies at most this far apart touch, m (>= 0).

    Attributes:
        reach_m: (n_robots,) radius of each robot's bounding circle about its base origin,
            m (inf: a moving link has a collision shape, so the prefilter is off for it).
    """

    def __init__(self, world: World, names: Sequence[str], obstacles: Sequence[ObstacleConfig],
                 margin_m: float = 0.0) -> None:
        if margin_m < 0:
            raise VisionTransportError(f"collision margin {margin_m} m must be >= 0")
        self._client = world.client
        self.names = tuple(names)
        self.margin_m = float(margin_m)
        self._robots = [world.body_id(n) for n in self.names]
        self._obstacles = list(world.obstacle_body_ids)
        if len(self._obstacles) != len(obstacles):
            raise VisionTransportError(f"{len(obstacles)} obstacle configs for "
                                       f"{len(self._obstacles)} obstacle bodies")
        self._ob_xy = np.array([[ob.x_m, ob.y_m] for ob in obstacles]).reshape(-1, 2)
        self._ob_reach = np.array([obstacle_reach_m(ob) for ob in obstacles])
        self._people = list(world.person_body_ids)
        self._person_reach = np.array([c.radius_m for c in world.person_configs])
        self.reach_m = np.array([self._robot_reach(world, n) for n in self.names])

    def _robot_reach(self, world: World, name: str) -> float:
        """Bounding radius of a robot's collision shapes about its base origin, m: the
        farthest corner of the chassis' AABB in the ground plane (conservative)."""
        body, cid = world.body_id(name), self._client
        for j in range(p.getNumJoints(body, physicsClientId=cid)):
            if p.getCollisionShapeData(body, j, physicsClientId=cid):
                # a link that may move (the pan camera) with a shape: no cheap bound
                return math.inf
        x, y, _ = world.robot_pose(name)
        lo, hi = p.getAABB(body, -1, physicsClientId=cid)
        dx = max(abs(lo[0] - x), abs(hi[0] - x))
        dy = max(abs(lo[1] - y), abs(hi[1] - y))
        return math.hypot(dx, dy)

    def _distance(self, a: int, b: int) -> float | None:
        """Closest distance of bodies a and b if at most the margin, else None, m."""
        pts = p.getClosestPoints(a, b, self.margin_m, physicsClientId=self._client)
        if not pts:
            return None
        d = min(float(c[8]) for c in pts)
        return d if d <= self.margin_m else None

    def contacts(self, poses: np.ndarray, people_xy: np.ndarray | None = None
                 ) -> dict[tuple[str, str], float]:
        """The pairs in contact now, with their closest distance, m.

        Args:
            poses: (n_robots, 3) the poses the robots are placed at in the world (for
                the prefilter), m and rad.
            people_xy: (n_people, 2) where the people's bodies are placed, m (None:
                none, or not asked about).

        Returns:
            ``{(robot, other): distance_m}``, in a fixed order: robot by index, then its
            obstacles by index (``other`` = ``"obstacle:<k>"``), then the robots after it
            (``other`` = their name; a robot pair appears once, lower index first), then
            the people (``other`` = ``"person<k>"``).
        """
        xy = np.asarray(poses, dtype=float)[:, :2]
        reach = self.reach_m + self.margin_m + PREFILTER_SLACK_M
        out: dict[tuple[str, str], float] = {}
        for i, body in enumerate(self._robots):
            if self._ob_xy.size:
                gap = np.linalg.norm(self._ob_xy - xy[i], axis=1) - self._ob_reach
                for k in np.flatnonzero(gap <= reach[i]):
                    d = self._distance(body, self._obstacles[k])
                    if d is not None:
                        out[(self.names[i], obstacle_name(k))] = d
            for j in range(i + 1, len(self._robots)):
                if math.dist(xy[i], xy[j]) - self.reach_m[j] <= reach[i]:
                    d = self._distance(body, self._robots[j])
                    if d is not None:
                        out[(self.names[i], self.names[j])] = d
            if people_xy is not None and self._people:
                gap = np.linalg.norm(np.asarray(people_xy) - xy[i], axis=1) - self._person_reach
                for k in np.flatnonzero(gap <= reach[i]):
                    d = self._distance(body, self._people[k])
                    if d is not None:
                        out[(self.names[i], person_name(k))] = d
        return out


class ContactMonitor:
    """One run's contacts: which began at each step, and which robots they stopped.

    With ``stop`` (``[world] collision = "stop"``) a robot in contact stops for the rest
    of the run from the step of the onset (the plant applies v = omega = 0 to it); else
    the contact is only logged. A contact with a person that the person made (at its
    onset the person closed on the robot at :data:`APPROACH_MIN_MPS` or faster and the
    robot on the person slower: ``CollisionEvent.by_person``) stops no robot; if the
    robot then closes on the person while they touch, the contact becomes the robot's (a
    new event, ``by_person`` false) and stops it.

    Attributes:
        stopped: indices (into the checker's names) of the robots stopped so far.
    """

    def __init__(self, checker: CollisionChecker, stop: bool) -> None:
        self._checker, self._stop = checker, stop
        self._index = {n: r for r, n in enumerate(checker.names)}
        self._in_contact: dict[tuple[str, str], float] = {}
        self._by_person: dict[tuple[str, str], bool] = {}
        self.stopped: set[int] = set()

    @property
    def stopped_names(self) -> tuple[str, ...]:
        """The stopped robots' names, by index."""
        return tuple(self._checker.names[r] for r in sorted(self.stopped))

    def _toward(self, robot: str, other: str, poses: np.ndarray, people_xy: np.ndarray
                ) -> tuple[int, int, np.ndarray | None]:
        """The robot's and the person's indices and the unit vector from the robot to the
        person ``other`` (None where they stand on one point)."""
        r, k = self._index[robot], int(other[len("person"):]) - 1
        toward = np.asarray(people_xy[k], dtype=float) - np.asarray(poses[r, :2], dtype=float)
        norm = float(np.hypot(*toward))
        return r, k, (toward / norm if norm > 0.0 else None)

    def _persons_doing(self, robot: str, other: str, poses: np.ndarray,
                       people_xy: np.ndarray, velocities: np.ndarray | None,
                       people_velocities: np.ndarray | None) -> bool:
        """Whether the person ``other`` closes on ``robot`` and the robot does not."""
        if velocities is None or people_velocities is None:
            return False
        r, k, unit = self._toward(robot, other, poses, people_xy)
        if unit is None:
            return False
        robot_closing = float(np.asarray(velocities[r]) @ unit)
        person_closing = -float(np.asarray(people_velocities[k]) @ unit)
        return person_closing >= APPROACH_MIN_MPS and robot_closing < APPROACH_MIN_MPS

    def update(self, t: float, poses: np.ndarray, people_xy: np.ndarray | None = None,
               velocities: np.ndarray | None = None,
               people_velocities: np.ndarray | None = None) -> tuple[CollisionEvent, ...]:
        """The contacts that began at ``t``, the bodies placed at ``poses`` (n_robots, 3)
        and the people at ``people_xy`` (n_people, 2); ``velocities`` (n_robots, 2) and
        ``people_velocities`` (n_people, 2), m/s, over the last step tell who closed on
        whom at a contact with a person (None: the robot did)."""
        contacts = self._checker.contacts(poses, people_xy)
        events = []
        for (robot, other), d in contacts.items():
            pair = (robot, other)
            person = other.startswith("person")
            if pair in self._in_contact:
                if (person and self._by_person.get(pair)
                        and not self._persons_doing(robot, other, poses, people_xy,
                                                    velocities, people_velocities)
                        and self._robot_closes(robot, other, poses, people_xy, velocities)):
                    events.append(CollisionEvent(t, robot, other, d, False))
                    self._by_person[pair] = False
                continue
            by_person = person and self._persons_doing(robot, other, poses, people_xy,
                                                       velocities, people_velocities)
            events.append(CollisionEvent(t, robot, other, d, by_person))
            self._by_person[pair] = by_person
        self._in_contact = contacts
        self._by_person = {pair: self._by_person[pair] for pair in contacts
                           if pair in self._by_person}
        if self._stop:
            for robot, other in contacts:
                if self._by_person.get((robot, other), False):
                    continue
                self.stopped.add(self._index[robot])
                if other in self._index:
                    self.stopped.add(self._index[other])
        return tuple(events)


    def _robot_closes(self, robot: str, other: str, poses: np.ndarray,
                      people_xy: np.ndarray, velocities: np.ndarray | None) -> bool:
        """Whether ``robot`` closes on the person ``other`` (None velocities: it does)."""
        if velocities is None:
            return True
        r, _, unit = self._toward(robot, other, poses, people_xy)
        return unit is not None and float(np.asarray(velocities[r]) @ unit) >= APPROACH_MIN_MPS


__all__ = ["APPROACH_MIN_MPS", "PREFILTER_SLACK_M", "CollisionChecker", "ContactMonitor",
           "obstacle_name", "obstacle_reach_m", "person_name"]
