"""The closed loop as a library: :class:`Simulation` steps the world, the sensors, the
network and the robots' software, and yields a typed record per step. It writes no files.

One step of ``dt_s`` at time t (the unicycle kinematics of Section II, integrated
exactly):

1. *Sense* (truth readable, :mod:`.sensing`): the bodies are placed at their true poses;
   every robot's lidar scans; every follower whose camera is due renders a frame (in
   ideal sensing, ``[sensing] mode = "ideal"``, gets its exact measurement instead).
2. *Control* (truth sealed, :mod:`.control_phase`: reading :class:`GroundTruth` raises
   :class:`~vision_transport.errors.TruthSealedError`, and no truth is in scope):
   messages due by t are delivered; the leader runs Algorithm 1 and broadcasts T_l(t);
   each follower detects the tag, solves PnP, updates its estimator, runs Algorithms 2
   and 3 and the camera law, and shares its position estimate.
3. *Collide* (truth readable again, :class:`~.collision.ContactMonitor`): with the
   bodies still where step 1 placed them (the control phase moves none), every robot's
   body is tested against the obstacles and the other robots; a contact that began at
   this step is a :class:`~vision_transport.records.CollisionEvent` of the step's record.
   Checking here rather than in step 1 keeps the result out of scope while the agents
   run; it is the same placement, so the same answer. With ``[world] collision =
   "stop"`` (default) a robot in contact stops for the rest of the run; its software is
   not told. With ``"pass"`` the contact is only logged.
4. *Act* (:mod:`.plant`): the robots and pan motors move by the commands over dt:
   exactly (``[plant] model = "ideal"``) or through each robot's differential drive,
   whose wheel odometry its software is given (``"diff_drive"``, :mod:`.drive`).

The run ends ``scenario.settle_s`` after the leader reaches the goal, or at
``scenario.duration_s``. Usage::

    with Simulation(load_scenario("paper-sim")) as sim:
        while not sim.done:
            record = sim.step()
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from vision_transport.config import Scenario
from vision_transport.config.control_params import initial_pan
from vision_transport.control.constraint_set import ScalableConstraint
from vision_transport.errors import VisionTransportError
from vision_transport.onboard.follower import FollowerAgent
from vision_transport.onboard.leader import LeaderAgent
from vision_transport.perception.camera_model import rot_z
from vision_transport.perception.pose import TagMount, tag_mount_from_link_pose
from vision_transport.perception.window import panels_from_mounts
from vision_transport.records import FaultEvent, FollowerStep, StepRecord
from vision_transport.sim.assets import panel_side_m
from vision_transport.sim.camera import (
    PanCamera,
    draw_lighting,
    follower_intrinsics,
    lighting_varies,
)
from vision_transport.sim.collision import CollisionChecker, ContactMonitor
from vision_transport.sim.control_phase import ControlPhase
from vision_transport.sim.faults import FaultInjector
from vision_transport.sim.lidar import Lidar
from vision_transport.sim.network import GilbertElliott, Network
from vision_transport.sim.people import People
from vision_transport.sim.plant import make_plant, plant_child_index
from vision_transport.sim.sensing import SensingPhase
from vision_transport.sim.tag_views import TagViewer
from vision_transport.sim.truth import (
    GroundTruth,
    draw_initial_conditions,
    initial_poses,
    truth_record,
)
from vision_transport.sim.world import World


class Simulation:
    """One scenario's closed loop (a context manager; one PyBullet client, ``p.DIRECT``).

    Args:
        scenario: the resolved scenario.
        constraints: extra scalable constraints (2g) from Python, for every follower.
        full_frames_every: keep the full image of every N-th exposure of every follower
            in ``FollowerStep.display_frame`` (0: none), so frames saved or shown
            (``run --frames N``, video) are whole images whatever ``camera.render_mode``
            says; detection and every result stay as without it.

    Attributes:
        scenario: the scenario. names: ("leader", "f1", ...).
        sensing_mode: ``scenario.sensing.mode``, "camera" or "ideal" (:mod:`.sensing`).
        dt_s: control period, s. n_steps: the last step index the duration allows.
        K: (3, 3) camera matrix the followers' perception uses. dist: (5,) its
            distortion: ``camera.calibration``'s, or the true lens's without one
            (:func:`follower_intrinsics`).
        tag_mounts: where each of the leader's tags sits on it, by tag id.
        truth: the sealed :class:`GroundTruth`.
    """

    def __init__(self, scenario: Scenario, constraints: Sequence[ScalableConstraint] = (),
                 full_frames_every: int = 0) -> None:
        sc = self.scenario = scenario
        self._constraints = tuple(constraints)
        self.sensing_mode = sc.sensing.mode
        self.n_followers = len(sc.followers)
        self.names = ("leader",) + tuple(f"f{k}" for k in range(1, self.n_followers + 1))
        self.dt_s = sc.scenario.dt_s
        self.n_steps = int(math.floor(sc.scenario.duration_s / self.dt_s + 1e-9))
        side_ids = (sc.tag.left_id, sc.tag.right_id) if sc.tag.side_panels else None
        self._world = World(camera=sc.camera, tag=sc.tag, followers=sc.followers,
                            obstacles=sc.obstacles, leader=sc.leader, lidar=sc.lidar,
                            formation=sc.formation, side_tag_ids=side_ids,
                            people=sc.people)
        self._world.open()
        try:
            body_ids = [self._world.body_id(n) for n in self.names]
            self._collider = CollisionChecker(self._world, self.names, sc.obstacles,
                                              sc.world.collision_margin_m)
            self.tag_mounts = self._calibrate_mounts(side_ids)
            self.panels = panels_from_mounts(self.tag_mounts.values(),
                                             panel_side_m(sc.tag.size_m))
            # what the followers' windows are cut around: the black square and
            # camera.window_quiet_modules of its white border
            self.window_panels = panels_from_mounts(
                self.tag_mounts.values(),
                panel_side_m(sc.tag.size_m, sc.camera.window_quiet_modules))
            lens = PanCamera(self._world, 1).model
            self._viewer = TagViewer(self._world, sc.camera, sc.tag.size_m, lens.K, lens.dist,
                                     self.tag_mounts, tuple(body_ids))
            self.K, self.dist = follower_intrinsics(sc.camera, lens)
            # One occluding board per follower, built only when the occlusion fault can
            # place one (a scene without faults renders as it always did).
            self._occluders: dict[int, int] = {}
            if sc.faults.occlusion_period_s or any(
                    iv.kind == "occlusion" for iv in sc.faults.intervals):
                self._occluders = {k: self._world.add_occluder(sc.faults.occluder_side_m)
                                   for k in range(1, self.n_followers + 1)}
            self._sensing = SensingPhase(sc, self._world, self.names, body_ids, self._viewer,
                                         self.panels, self.tag_mounts, self._occluders,
                                         full_frames_every)
            self.reset()
        except BaseException:
            self._world.close()
            raise

    # -- lifecycle ---------------------------------------------------------------------

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        self._world.close()

    def _calibrate_mounts(self, side_ids: tuple[int, int] | None) -> dict[int, TagMount]:
        """Tag placement on the leader, read once off the built robot (a calibration
        known before the run)."""
        tag = self.scenario.tag
        self._world.set_robot_pose("leader", 0.0, 0.0, 0.0)
        panels = {tag.id: "tag_back"}
        if side_ids is not None:
            panels.update({side_ids[0]: "tag_left", side_ids[1]: "tag_right"})
        return {tag_id: tag_mount_from_link_pose(rot_z(0.0), np.zeros(3),
                                                 *self._world.link_pose("leader", link))
                for tag_id, link in panels.items()}

    def reset(self, seed: int | None = None) -> None:
        """Start over at t = 0 with fresh sensors, network and agents.

        Args:
            seed: seed of every noise source and of ``[variation]``'s initial
                conditions (None: the scenario's seed). Independent streams per source,
                so adding a sensor does not shift the others.
        """
        sc, n_f = self.scenario, self.n_followers
        self.seed = sc.scenario.seed if seed is None else int(seed)
        # Children by index: lidars 0..n_f, cameras, the network, the noise of the full
        # frames rendered only to be shown (so saving frames changes no result), then
        # [variation]'s initial conditions, then [faults], the lighting, the [plant]. New
        # streams go at the end.
        seeds = np.random.SeedSequence(self.seed).spawn(plant_child_index(n_f) + 1)
        rngs = [np.random.default_rng(s) for s in seeds]
        # Ideal sensing scans without noise (its streams still spawned, so the others
        # keep their seeds).
        lidar_cfg = (dataclasses.replace(sc.lidar, noise_std_m=0.0)
                     if self.sensing_mode == "ideal" else sc.lidar)
        lidars = [Lidar(self._world, lidar_cfg, rngs[r]) for r in range(n_f + 1)]
        # Without faults none of the faults code runs (and no Generator is drawn from).
        self._faults = (FaultInjector(sc, seeds[3 * n_f + 3], self.names)
                        if sc.faults.active else None)
        self._net = self._network(rngs[2 * n_f + 1])
        self.initial = draw_initial_conditions(sc, rngs[3 * n_f + 2])
        self.lighting = (draw_lighting(sc.camera, rngs[3 * n_f + 4])
                         if lighting_varies(sc.camera) else None)
        cameras = [PanCamera(self._world, k, lighting=self.lighting) for k in range(1, n_f + 1)]
        self.truth = GroundTruth(initial_poses(sc, self.initial))
        self._leader = LeaderAgent(sc, self.initial.leader_heading_rad)
        self._followers = [FollowerAgent(sc, k, self.K, self.dist, self.tag_mounts,
                                         self._initial_pan(k), self._constraints,
                                         self.window_panels)
                           for k in range(1, n_f + 1)]
        self._plant = make_plant(sc, self.names, self.dt_s, self._leader, self._followers,
                                 self._faults, self.truth.poses, seeds[plant_child_index(n_f)])
        self._sensing.reset(lidars, cameras, rngs[n_f + 1: 2 * n_f + 1],
                            rngs[2 * n_f + 2: 3 * n_f + 2], self._followers, self._faults,
                            self._plant)
        self._control = ControlPhase(self.names, self.dt_s, self._net, self._leader,
                                     self._followers, self._sensing, self._faults)
        self._contacts = ContactMonitor(self._collider, sc.world.collision == "stop")
        self._people = People(sc.people)
        self._radii = np.array([sc.leader.body_radius_m]
                               + [f.body_radius_m for f in sc.followers])
        self._prev_xy = np.asarray(self.truth.poses)[:, :2].copy()
        if self._people.count:
            self._world.place_people(self._people.positions)
        self._index = 0
        self._goal_t: float | None = None
        self.done = False

    def _network(self, rng: np.random.Generator) -> Network:
        """The run's network: ``[comms]`` latency and drops, and ``[faults]``' bursty
        loss and jitter (their streams from the faults' seed)."""
        sc, burst, jitter_rng = self.scenario, None, None
        if self._faults is not None:
            burst_rng, jitter_rng = self._faults.comms_rngs
            if sc.faults.comms_loss_rate > 0.0:
                burst = GilbertElliott(sc.faults.comms_loss_rate, sc.faults.comms_burst_mean,
                                       burst_rng)
        return Network(sc.comms.latency_s, sc.comms.drop_rate, rng, burst=burst,
                       jitter_s=sc.faults.comms_jitter_s, jitter_rng=jitter_rng)

    def _initial_pan(self, number: int) -> float:
        """Follower ``number``'s pan angle at start: aimed at its leader slot, plus the
        drawn pan error (within the pan limits) when ``[variation]`` is on, rad."""
        pan = initial_pan(self.scenario, number)
        if not self.scenario.variation.enabled:
            return pan
        limit = self.scenario.camera.pan_max_rad
        return min(limit, max(-limit, pan + float(self.initial.pan_errors_rad[number - 1])))

    # -- the step --------------------------------------------------------------------------

    def step(self, pan_rates: Mapping[int, float] | None = None) -> StepRecord:
        """Advance one control period: sense, control (truth sealed), collide, act.

        Args:
            pan_rates: follower number -> pan rate, rad/s, that replaces the camera law's
                omega_i^c over this step (an outside agent driving the pan motor, e.g.
                :mod:`vision_transport.envs`); clipped to ``camera.pan_rate_max_radps``
                and recorded as the step's ``pan_rate_radps``. None: every camera runs
                its own law.
        """
        if self.done:
            raise VisionTransportError("the run is over: call reset() before step()")
        t = self._index * self.dt_s
        events = self._fault_transitions(t)
        sensors = self._sensing.sense(t, self.truth.poses, events)
        # Nothing true is in scope here: sensing keeps its poses to itself, and the truth
        # record is taken after the control phase (the poses only change in the plant).
        with self.truth.sealed():
            leader, followers = self._control.run(t, sensors)
        if pan_rates:
            followers = self._override_pan(followers, pan_rates)
        truth = truth_record(self.truth.poses, self._people_state())
        views = self._viewer.missed_views(followers, truth, self._sensing.exposure_poses)
        collisions = self._update_contacts(t, truth.poses)
        goal_reached, self.done = self._check_end(t, truth.poses)
        if not self.done:
            self.truth.poses = self._plant.act(truth.poses, t, leader, followers,
                                               self._contacts.stopped)
            self._walk(truth.poses)
        events += self._message_losses()
        record = StepRecord(self._index, t, sensors, leader, followers, truth, goal_reached,
                            self.done, collisions, self._contacts.stopped_names,
                            tuple(events), views, self._plant.drive_records(not self.done))
        self._index += 1
        return record

    def _people_state(self) -> np.ndarray | None:
        """(n_people, 4) where the people are, which way and how fast they walk; None
        without people."""
        if not self._people.count:
            return None
        speed = np.hypot(*self._people.velocities.T)
        return np.column_stack((self._people.positions, self._people.headings, speed))

    def _update_contacts(self, t: float, poses: np.ndarray) -> tuple:
        """The contacts that began at ``t``; with people, who closed on whom is told by
        each robot's velocity over the last step."""
        if not self._people.count:
            return self._contacts.update(t, poses)
        velocities = (np.asarray(poses)[:, :2] - self._prev_xy) / self.dt_s
        return self._contacts.update(t, poses, self._people.positions, velocities,
                                     self._people.velocities)

    def _walk(self, before: np.ndarray) -> None:
        """After the robots moved from ``before``: the people take their step (stopping
        for the robots where they stand now) and their bodies move with them."""
        self._prev_xy = np.asarray(before)[:, :2].copy()
        if not self._people.count:
            return
        self._people.advance(self.dt_s, np.asarray(self.truth.poses)[:, :2], self._radii)
        self._world.place_people(self._people.positions)

    def _fault_transitions(self, t: float) -> list[FaultEvent]:
        """The faults' interval starts and ends at ``t``."""
        if self._faults is None:
            return []
        return [FaultEvent(t, f, robot, ev) for f, robot, ev in self._faults.transitions(t)]

    def _message_losses(self) -> list[FaultEvent]:
        """The messages the network lost since the last call, as events."""
        lost = [FaultEvent(ts, "message_loss", f"{a}->{b}", "event")
                for ts, a, b in self._net.lost]
        self._net.lost.clear()
        return lost

    def _override_pan(self, followers: tuple[FollowerStep, ...],
                      pan_rates: Mapping[int, float]) -> tuple[FollowerStep, ...]:
        """``followers`` with the pan rates of ``pan_rates`` in place of the camera law's."""
        unknown = set(pan_rates) - {fs.number for fs in followers}
        if unknown:
            raise VisionTransportError(f"pan_rates names no follower: {sorted(unknown)}")
        limit = self.scenario.camera.pan_rate_max_radps
        return tuple(
            dataclasses.replace(fs, pan_rate_radps=min(limit, max(-limit, float(
                pan_rates[fs.number])))) if fs.number in pan_rates else fs
            for fs in followers)

    def _check_end(self, t: float, poses: np.ndarray) -> tuple[bool, bool]:
        """(goal reached by now, this is the last step)."""
        sc = self.scenario
        if self._goal_t is None and math.hypot(poses[0, 0] - sc.goal.x_m,
                                               poses[0, 1] - sc.goal.y_m) <= sc.goal.tolerance_m:
            self._goal_t = t
        settled = self._goal_t is not None and t >= self._goal_t + sc.scenario.settle_s - 1e-9
        return self._goal_t is not None, settled or self._index >= self.n_steps
