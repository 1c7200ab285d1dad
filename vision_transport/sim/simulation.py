"""The closed loop as a library: :class:`Simulation` steps the world, the sensors, the
network and the robots' software, and yields a typed record per step. It writes no files.

One step of ``dt_s`` at time t (the unicycle kinematics of Section II, integrated
exactly):

1. *Sense* (truth readable): the bodies are placed at their true poses; every robot's
   lidar scans; every follower whose camera is due renders a frame.
2. *Control* (truth sealed: reading :class:`GroundTruth` raises
   :class:`~vision_transport.errors.TruthSealedError`, and no truth is in scope):
   messages due by t are delivered; the leader runs Algorithm 1 and broadcasts T_l(t);
   each follower detects the tag, solves PnP, updates its estimator, runs Algorithms 2
   and 3 and the camera law, and shares its position estimate.
3. *Collide* (truth readable again): with the bodies still where step 1 placed them (the
   control phase moves none), every robot's body is tested against the obstacles and the
   other robots (:class:`~vision_transport.sim.collision.CollisionChecker`); a contact
   that began at this step is a :class:`~vision_transport.records.CollisionEvent` of the
   step's record. Checking here rather than in step 1 keeps the result out of scope while
   the agents run; it is the same placement, so the same answer.
4. *Act*: the robots and pan motors move by the commands over dt.

Collisions (``[world] collision``): with ``"stop"`` (default) a robot in contact stops
for the rest of the run, from the step of the onset: ``_act`` applies v = omega = 0 to it
(its pan motor still turns). Its software still runs and is not told: the leader's
odometry dead-reckons the commands it sent, so only what its sensors see (lidar, the
camera, the others' shared positions) can reveal it. With ``"pass"`` the contact is
logged and the robots go on through each other or the obstacle.

Ideal sensing (``[sensing] mode = "ideal"``, for diagnosis: which misbehaviour is the
controller's own and which is perception's): nothing is rendered or detected. On every
step where a camera frame would be due, :meth:`Simulation._sense` (truth readable) builds
each follower's measurement with :func:`ideal_relative_pose`, the leader's exact pose in
its body frame and the exact bearing of the back tag's centre in its camera at its
current pan angle, whatever the field of view or occlusion; it travels in
:attr:`SensorRecords.ideal_poses` and the follower takes it in place of a PnP result.
Every lidar scan is noise-free (``lidar.noise_std_m`` taken as 0; the noise streams are
still spawned, so the other streams keep their seeds). Everything else (network latency
and drops, the estimator, the controllers) runs as in camera mode; with no frames there
are no display frames either (``full_frames_every`` keeps none). The camera path
(``"camera"``, the default) never reaches the ideal code.

The run ends ``scenario.settle_s`` after the leader reaches the goal, or at
``scenario.duration_s``. Usage::

    with Simulation(load_scenario("paper-sim")) as sim:
        while not sim.done:
            record = sim.step()
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence

import numpy as np

from vision_transport.config import Scenario
from vision_transport.control.constraint_set import ScalableConstraint
from vision_transport.control.geometry import (
    relative,
    unicycle_integrate,
)
from vision_transport.errors import VisionTransportError
from vision_transport.onboard.follower import FollowerAgent
from vision_transport.onboard.leader import LeaderAgent
from vision_transport.onboard.params import initial_pan
from vision_transport.perception.camera_model import (
    rot_z,
)
from vision_transport.perception.pose import (
    TagMount,
    tag_mount_from_link_pose,
)
from vision_transport.perception.visibility import TagView
from vision_transport.perception.window import panels_from_mounts
from vision_transport.records import (
    CollisionEvent,
    FaultEvent,
    FollowerStep,
    Frame,
    LeaderStep,
    RelativePose,
    SensorRecords,
    StepRecord,
    TruthRecord,
)
from vision_transport.sim.assets import panel_side_m
from vision_transport.sim.camera import (
    PanCamera,
    draw_lighting,
    follower_intrinsics,
    lighting_varies,
)
from vision_transport.sim.collision import CollisionChecker
from vision_transport.sim.exposure import ExposureSample, exposure_path, sample_at
from vision_transport.sim.faults import FaultInjector, occluder_pose
from vision_transport.sim.lidar import Lidar, scan_all
from vision_transport.sim.network import GilbertElliott, Network
from vision_transport.sim.tag_views import (
    TagViewer,
    eye_in_g,
    leader_points_in_g,
    tag_region,
)
from vision_transport.sim.truth import (
    GroundTruth,
    draw_initial_conditions,
    ideal_relative_pose,
    initial_poses,
    payload_pose,
    read_only,
)
from vision_transport.sim.world import OCCLUDER_PARKING, World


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
        sensing_mode: ``scenario.sensing.mode``, "camera" or "ideal" (module docstring).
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
        self._full_every = int(full_frames_every)
        self.sensing_mode = sc.sensing.mode
        self._ideal = self.sensing_mode == "ideal"
        self.n_followers = len(sc.followers)
        self.names = ("leader",) + tuple(f"f{k}" for k in range(1, self.n_followers + 1))
        self.dt_s = sc.scenario.dt_s
        self.n_steps = int(math.floor(sc.scenario.duration_s / self.dt_s + 1e-9))
        self._period_s = 1.0 / sc.camera.rate_hz
        side_ids = (sc.tag.left_id, sc.tag.right_id) if sc.tag.side_panels else None
        self._world = World(camera=sc.camera, tag=sc.tag, followers=sc.followers,
                            obstacles=sc.obstacles, leader=sc.leader, lidar=sc.lidar,
                            formation=sc.formation, side_tag_ids=side_ids)
        self._world.open()
        try:
            self._body_ids = [self._world.body_id(n) for n in self.names]
            self._collider = CollisionChecker(self._world, self.names, sc.obstacles,
                                              sc.world.collision_margin_m)
            self.tag_mounts = self._calibrate_mounts(side_ids)
            self.panels = panels_from_mounts(self.tag_mounts.values(),
                                             panel_side_m(sc.tag.size_m))
            lens = PanCamera(self._world, 1).model
            self._viewer = TagViewer(self._world, sc.camera, sc.tag.size_m, lens.K, lens.dist,
                                     self.tag_mounts, tuple(self._body_ids))
            self.K, self.dist = follower_intrinsics(sc.camera, lens)
            # One occluding board per follower, built only when the occlusion fault can
            # place one (a scene without faults renders as it always did).
            self._occluders: dict[int, int] = {}
            if sc.faults.occlusion_period_s or any(
                    iv.kind == "occlusion" for iv in sc.faults.intervals):
                self._occluders = {k: self._world.add_occluder(sc.faults.occluder_side_m)
                                   for k in range(1, self.n_followers + 1)}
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
        # [variation]'s initial conditions, then [faults], the lighting. New streams go at
        # the end.
        seeds = np.random.SeedSequence(self.seed).spawn(3 * n_f + 5)
        lidar_cfg = (dataclasses.replace(sc.lidar, noise_std_m=0.0) if self._ideal
                     else sc.lidar)
        self._lidars = [Lidar(self._world, lidar_cfg, np.random.default_rng(seeds[r]))
                        for r in range(n_f + 1)]
        self._camera_rng = [np.random.default_rng(s) for s in seeds[n_f + 1: 2 * n_f + 1]]
        # Without faults none of the faults code runs (and no Generator is drawn from).
        self._faults = (FaultInjector(sc, seeds[3 * n_f + 3], self.names)
                        if sc.faults.active else None)
        burst, jitter_rng = None, None
        if self._faults is not None:
            burst_rng, jitter_rng = self._faults.comms_rngs
            if sc.faults.comms_loss_rate > 0.0:
                burst = GilbertElliott(sc.faults.comms_loss_rate, sc.faults.comms_burst_mean,
                                       burst_rng)
        self._net = Network(sc.comms.latency_s, sc.comms.drop_rate,
                            np.random.default_rng(seeds[2 * n_f + 1]), burst=burst,
                            jitter_s=sc.faults.comms_jitter_s, jitter_rng=jitter_rng)
        self._fault_events: list[FaultEvent] = []
        for body in self._occluders.values():
            self._world.set_body_pose(body, OCCLUDER_PARKING)
        self._display_rng = [np.random.default_rng(s) for s in seeds[2 * n_f + 2: 3 * n_f + 2]]
        self.initial = draw_initial_conditions(sc, np.random.default_rng(seeds[3 * n_f + 2]))
        self.lighting = (draw_lighting(sc.camera, np.random.default_rng(seeds[3 * n_f + 4]))
                         if lighting_varies(sc.camera) else None)
        self._cams = [PanCamera(self._world, k, lighting=self.lighting)
                      for k in range(1, n_f + 1)]
        self.truth = GroundTruth(initial_poses(sc, self.initial))
        self._leader = LeaderAgent(sc, self.initial.leader_heading_rad)
        self._followers = [FollowerAgent(sc, k, self.K, self.dist, self.tag_mounts,
                                         self._initial_pan(k), self._constraints, self.panels)
                           for k in range(1, n_f + 1)]
        self._index = 0
        self._frames_taken = 0
        # The velocities and pan rates applied over the last step (motion blur).
        self._applied = np.zeros((n_f + 1, 2))
        self._pan_rates = np.zeros(n_f)
        self._exposure_poses: tuple[ExposureSample, ...] | None = None
        # The true poses and the followers' pans of this exposure (window mode's culled
        # full frames find their region from them only when one is asked for).
        self._sensed: tuple[np.ndarray, np.ndarray] | None = None
        self._goal_t: float | None = None
        self._in_contact: dict[tuple[str, str], float] = {}
        self._stopped: set[int] = set()
        self.done = False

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
        """Advance one control period: sense, control (truth sealed), act.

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
        self._fault_events = []
        if self._faults is not None:
            self._fault_events += [FaultEvent(t, f, robot, ev)
                                   for f, robot, ev in self._faults.transitions(t)]
            if self._index == 0:
                self._fault_events += [FaultEvent(t, "odometry_drift", n, "start")
                                       for n in sorted(self._faults.drifting)]
        sensors = self._sense(t)
        # Nothing true is in scope here: _sense keeps its poses to itself, and the truth
        # record is taken after the control phase (the poses only change in _act).
        with self.truth.sealed():
            leader, followers = self._control(t, sensors)
        if pan_rates:
            followers = self._override_pan(followers, pan_rates)
        truth = self._truth_record()
        views = self._tag_views(truth, followers)
        collisions = self._collide(t, truth.poses)
        goal_reached, self.done = self._check_end(t, truth.poses)
        if not self.done:
            self._act(leader, followers)
        if self._net.lost:
            self._fault_events += [FaultEvent(ts, "message_loss", f"{a}->{b}", "event")
                                   for ts, a, b in self._net.lost]
            self._net.lost.clear()
        record = StepRecord(self._index, t, sensors, leader, followers, truth,
                            goal_reached, self.done, collisions,
                            tuple(self.names[r] for r in sorted(self._stopped)),
                            tuple(self._fault_events), views)
        self._index += 1
        return record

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

    def _truth_record(self) -> TruthRecord:
        """The true poses and the leader's true pose in each follower's frame."""
        poses = self.truth.poses
        rel = [relative(poses[k], poses[0]) for k in range(1, self.n_followers + 1)]
        return TruthRecord(poses, read_only(np.reshape(rel, (-1, 3))))

    def _sense(self, t: float) -> SensorRecords:
        """Place the bodies at the truth, scan every lidar, render the cameras due (in
        ideal mode: build the exact measurements instead, rendering nothing)."""
        poses = self.truth.poses
        world = self._world
        for r, name in enumerate(self.names):
            world.set_robot_pose(name, *poses[r])
        for agent in self._followers:
            world.set_pan(f"f{agent.number}", agent.pan_rad)
        world.set_payload_pose(*payload_pose(self.scenario, poses))
        if self._occluders:
            self._place_occluders(t, poses)
        t0 = time.perf_counter()
        scans = tuple(scan_all(self._lidars, poses, t, self._body_ids, num_threads=0))
        lidar_ms = (time.perf_counter() - t0) * 1e3
        if self._faults is not None:
            scans, counts = self._faults.scans(t, scans)
            self._fault_events += [FaultEvent(t, f, robot, "event", n)
                                   for f, robot, n in counts]
        frames: tuple = (None,) * self.n_followers
        ideal: tuple | None = None
        due = t + 1e-9 >= self._frames_taken * self._period_s
        if self._ideal:
            ideal = (tuple(self._ideal_pose(k, t, poses) for k in range(self.n_followers))
                     if due else (None,) * self.n_followers)
        elif due:
            self._exposure_poses = self._exposure_path(poses)
            if self._culling:
                self._sensed = (poses, np.array([a.pan_rad for a in self._followers]))
            frames = tuple(self._expose(k, t) for k in range(self.n_followers))
        if due:
            self._frames_taken += 1
        return SensorRecords(scans, frames, lidar_ms, ideal)

    @property
    def _culling(self) -> bool:
        cam = self.scenario.camera
        return cam.render_mode == "window" and cam.cull_full_frames

    def _tag_region(self, k: int) -> tuple[int, int, int, int] | None:
        """Where follower k's current exposure can show a leader tag: the
        :func:`~vision_transport.sim.tag_views.tag_region` over the exposure's instants
        (the motion-blur path, or the poses and pans sensed)."""
        if self._exposure_poses is None:
            poses, pans = self._sensed
            instants = [(poses, pans[k])]
        else:
            instants = [(s.poses, s.pans[k]) for s in self._exposure_poses]
        return tag_region(self.scenario.camera, self._viewer.K, self._viewer.dist,
                          self.panels, instants, k + 1)

    def _ideal_pose(self, k: int, t: float, poses: np.ndarray) -> RelativePose:
        """Follower k's exact measurement at ``t`` (ideal sensing; truth readable)."""
        cam, tag_id = self.scenario.camera, self.scenario.tag.id
        return ideal_relative_pose(poses[k + 1], poses[0], self._followers[k].pan_rad,
                                   cam.mount_x_m, cam.mount_z_m, self.tag_mounts[tag_id],
                                   tag_id, t)

    def _place_occluders(self, t: float, poses: np.ndarray) -> None:
        """Stand each follower's board on its line of sight to the leader's back tag while
        its occlusion is on, else park it (truth readable)."""
        t_lt = np.asarray(self.tag_mounts[self.scenario.tag.id].t_lt, dtype=float)
        tag = leader_points_in_g(poses[0], t_lt[None, :])[0]
        for number, body in self._occluders.items():
            if not self._faults.active("occlusion", f"f{number}", t):
                self._world.set_body_pose(body, OCCLUDER_PARKING)
                continue
            eye = eye_in_g(self.scenario.camera, poses, number,
                           self._followers[number - 1].pan_rad)
            xyz, yaw = occluder_pose(eye, tag, self.scenario.faults.occluder_fraction)
            self._world.set_body_pose(body, xyz, (0.0, 0.0, math.sin(yaw / 2.0),
                                                  math.cos(yaw / 2.0)))

    def _exposure_path(self, poses: np.ndarray) -> tuple[ExposureSample, ...] | None:
        """The exposure ending now for motion blur (:func:`.exposure.exposure_path`;
        None with ``camera.exposure_ms`` 0), from the velocities and pan rates applied
        over the last step."""
        cam = self.scenario.camera
        if cam.exposure_ms <= 0.0:
            return None
        pans = np.array([a.pan_rad for a in self._followers])
        return exposure_path(poses, self._applied, pans, self._pan_rates, cam.exposure_ms,
                             cam.blur_samples)

    def _place_exposure(self, tau: float) -> None:
        """Put the bodies where :meth:`_exposure_path` had them at ``tau`` (<= 0) s."""
        at = sample_at(self._exposure_poses, tau)
        world = self._world
        for r, name in enumerate(self.names):
            world.set_robot_pose(name, *at.poses[r])
        for k, pan in enumerate(at.pans):
            world.set_pan(f"f{k + 1}", float(pan))
        world.set_payload_pose(*payload_pose(self.scenario, at.poses))

    def _motion(self):
        """The ``motion`` argument of :meth:`PanCamera.render`: None without blur."""
        return self._place_exposure if self._exposure_poses is not None else None

    def _expose(self, k: int, t: float) -> Frame:
        """Follower k's new exposure: the window its software asks for, or in full (or,
        with faults, a dropped exposure or the frozen camera's last frame)."""
        if self._faults is not None:
            fault = self._faults.camera_fault(k + 1, t)
            if fault == "drop":
                self._fault_events.append(FaultEvent(t, "camera_drop", f"f{k + 1}", "event"))
                return self._cams[k].drop(t)
            if fault == "freeze":
                return self._cams[k].repeat(self._faults.last_frame(k + 1), t)
        window = self._followers[k].window_request(t)
        if window is None:
            return self._full_exposure(k, t)
        return self._cams[k].render(t, self._camera_rng[k], window=window,
                                    motion=self._motion())

    def _full_exposure(self, k: int, t: float, same_exposure: bool = False) -> Frame:
        """Follower k's exposure in full; with culling, only the part of it that can show
        a tag (``Frame.culled``; from the true poses of the exposure)."""
        region = self._tag_region(k) if self._culling else None
        return self._cams[k].render(t, self._camera_rng[k], window=region,
                                    same_exposure=same_exposure, motion=self._motion(),
                                    culled=region is not None)

    def _display_frame(self, k: int, frame: Frame) -> Frame | None:
        """The full image of ``frame``'s exposure when one is to be shown
        (``full_frames_every``), else None. A window's own noisy pixels are pasted into a
        full render whose other pixels get noise from a separate stream, so what the
        detector saw is what is shown and the camera's noise stream is untouched."""
        if not self._full_every or frame.index % self._full_every or frame.dropped:
            return None
        if frame.window_px is None:
            return frame
        if frame.frozen:
            return None
        full = self._cams[k].render(frame.t_s, self._display_rng[k], same_exposure=True,
                                    motion=self._motion())
        x0, y0, w, h = frame.window_px
        full.rgb[y0:y0 + h, x0:x0 + w] = frame.rgb
        return full

    def _perceive(self, k: int, frame: Frame | None
                  ) -> tuple[Frame | None, RelativePose | None, float, bool]:
        """Follower k's detection and PnP on this step's exposure; a window that missed
        is followed by the full frame of the same exposure, so a window never loses a tag
        the full frame shows. Returns (frame used, measurement, detect ms, fallback)."""
        if frame is None:
            return None, None, math.nan, False
        if frame.dropped:
            return frame, None, math.nan, False
        agent = self._followers[k]
        meas, detect_ms = agent.perceive(frame)
        # A frozen camera has only its old image to give.
        if meas is not None or frame.window_px is None or frame.frozen or frame.culled:
            if self._faults is not None:
                self._faults.delivered(frame)
            return frame, meas, detect_ms, False
        full = self._full_exposure(k, frame.t_s, same_exposure=True)
        meas, more_ms = agent.perceive(full)
        if self._faults is not None:
            self._faults.delivered(full)
        return full, meas, detect_ms + more_ms, True

    def _control(self, t: float, sensors: SensorRecords
                 ) -> tuple[LeaderStep, tuple[FollowerStep, ...]]:
        """The robots' software on sensor records and messages only (truth sealed)."""
        net, names = self._net, self.names
        inbox = net.deliver(t)
        self._leader.receive(inbox.pop("leader", []))
        lcmd, broadcast = self._leader.step(t, sensors.scans[0])
        if broadcast is not None:
            net.send(t, list(names[1:]), broadcast, sender="leader")
        # What the followers shared last step, then (zero latency) T_l(t).
        for dst, msgs in net.deliver(t).items():
            inbox.setdefault(dst, []).extend(msgs)
        steps = []
        for k, agent in enumerate(self._followers):
            agent.receive(inbox.get(f"f{agent.number}", []))
            steps.append(self._follower_step(k, t, sensors))
        for agent in self._followers:
            share = agent.share(t)
            if share is not None:
                net.send(t, [n for n in names if n != f"f{agent.number}"], share,
                         sender=f"f{agent.number}")
        return LeaderStep(lcmd, broadcast is not None, self._leader.step_us), tuple(steps)

    def _follower_step(self, k: int, t: float, sensors: SensorRecords) -> FollowerStep:
        """Follower k's perception, Algorithms 2-3 and camera law on this step's records."""
        agent, first = self._followers[k], sensors.frames[k]
        if sensors.ideal_poses is None:
            frame, meas, detect_ms, fallback = self._perceive(k, first)
        else:
            frame, meas, detect_ms, fallback = None, sensors.ideal_poses[k], math.nan, False
        out = agent.step(t, meas, sensors.scans[k + 1], self.dt_s)
        renders = [f for f in (first, frame if fallback else None) if f is not None]
        # A culled full frame is a full frame to the follower: no window was asked for.
        window = first.window_px if first is not None and not first.culled else None
        return FollowerStep(agent.number, frame, meas, detect_ms, out.command, agent.v,
                            agent.omega, agent.pan_rad, out.pan_rate_radps, out.delta_rad,
                            out.step_us, window, fallback,
                            sum((f.render_ms for f in renders), 0.0),
                            sum((f.noise_ms for f in renders), 0.0),
                            self._display_frame(k, frame) if frame else None,
                            out.searching, out.sigma_m, out.trusted,
                            sum(0 if f.frozen else f.rgb.shape[0] * f.rgb.shape[1]
                                for f in renders))

    def _tag_views(self, truth: TruthRecord, followers: tuple[FollowerStep, ...]
                   ) -> tuple[tuple[TagView, ...], ...]:
        """How each follower's camera saw every tag of the leader on a frame without a
        detection (truth readable; the bodies are where :meth:`_sense` placed them), for
        the tag-loss causes (:class:`~vision_transport.sim.tag_views.TagViewer`); () for
        a follower that detected or had no frame."""
        out = []
        for k, fs in enumerate(followers):
            frame = fs.frame
            if frame is None or fs.measurement is not None or frame.dropped or frame.frozen:
                out.append(())
                continue
            out.append(self._viewer.views(k, frame.pan_rad, truth.poses, truth.relative[k],
                                          self._exposure_poses))
        return tuple(out)

    def _collide(self, t: float, poses: np.ndarray) -> tuple[CollisionEvent, ...]:
        """The contacts that began at ``t`` (bodies as :meth:`_sense` placed them at
        ``poses``); with ``world.collision = "stop"`` every robot in contact is halted."""
        contacts = self._collider.contacts(poses)
        events = tuple(CollisionEvent(t, robot, other, d)
                       for (robot, other), d in contacts.items()
                       if (robot, other) not in self._in_contact)
        self._in_contact = contacts
        if self.scenario.world.collision == "stop":
            index = {n: r for r, n in enumerate(self.names)}
            for robot, other in contacts:
                self._stopped.add(index[robot])
                if other in index:
                    self._stopped.add(index[other])
        return events

    def _check_end(self, t: float, poses: np.ndarray) -> tuple[bool, bool]:
        """(goal reached by now, this is the last step)."""
        sc = self.scenario
        if self._goal_t is None and math.hypot(poses[0, 0] - sc.goal.x_m,
                                               poses[0, 1] - sc.goal.y_m) <= sc.goal.tolerance_m:
            self._goal_t = t
        settled = self._goal_t is not None and t >= self._goal_t + sc.scenario.settle_s - 1e-9
        return self._goal_t is not None, settled or self._index >= self.n_steps

    def _act(self, leader: LeaderStep, followers: tuple[FollowerStep, ...]) -> None:
        """Move the robots and pan motors by the commands over dt (exact unicycle); a
        robot stopped by a collision keeps its pose (v = omega = 0 applied)."""
        dt, stopped = self.dt_s, self._stopped
        new = np.array(self.truth.poses)
        cmd = leader.command
        self._applied[:] = 0.0
        if 0 not in stopped:
            new[0] = unicycle_integrate(*new[0], cmd.v_mps, cmd.omega_radps, dt)
            self._applied[0] = cmd.v_mps, cmd.omega_radps
        faults, t = self._faults, self._index * dt
        for k, (agent, fs) in enumerate(zip(self._followers, followers, strict=True)):
            name = self.names[k + 1]
            stalled = faults is not None and faults.stalled(name, t)
            if k + 1 not in stopped and not stalled:
                new[k + 1] = unicycle_integrate(*new[k + 1], fs.v_mps, fs.omega_radps, dt)
                self._applied[k + 1] = fs.v_mps, fs.omega_radps
            if faults is not None:
                odom = faults.odometry(name, t, fs.v_mps, fs.omega_radps)
                if odom is not None:
                    agent.odometry(*odom)
            pan = agent.pan_rad
            agent.integrate(fs.pan_rate_radps, dt)
            self._pan_rates[k] = (agent.pan_rad - pan) / dt
        self._leader.integrate(dt)
        self.truth.poses = new
