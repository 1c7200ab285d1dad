"""The act phase of a step: the robots and pan motors move by their commands over dt.

``[plant] model = "ideal"`` (:class:`Plant`): every robot moves by the exact unicycle
step of its commanded (v, omega) (Section II, eq. (1) kinematics), the pan motors by
their commanded rates. A robot stopped by a collision (``[world] collision = "stop"``)
or stalled by a ``motor_stop`` fault keeps its pose (v = omega = 0 applied; its pan
motor still turns; a stalled robot's odometry reads 0). Under an ``odometry_drift``
fault the command becomes nominal wheel speeds and the robot moves by what its true
(scaled) radii and track make of them
(:func:`~vision_transport.sim.drive.ideal_true_motion`), while its odometry is still its
command. The robots' software is not told: it integrates its own odometry and pan angle.

``"diff_drive"`` (:class:`DiffDrivePlant`): every robot's command goes through its drive
(:func:`~vision_transport.sim.drive.drive_step`: wheel targets, lag and limits, true radii
and track, slip, encoders, gyro); the robots' software is given the measured odometry
every step (the leader integrates it, fusing absolute fixes where ``plant.leader_fix``
says; the followers' estimators predict with it). A ``motor_stop`` fault zeroes the
wheels' torque (they stop within the lag); an ``odometry_drift`` fault scales the true
radii and track of the robot's drawn calibration on the steps it acts (the encoders still
integrate the nominal ones). A robot stopped by a collision keeps its pose, its wheels
blocked. Both faults act on the leader as on a follower.

Random numbers (:func:`plant_streams`): a child of the run's SeedSequence for the plant,
one grandchild per robot, each split into calibration, slip, gyro and fix streams.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import numpy as np

from vision_transport.config import PlantConfig, Scenario
from vision_transport.control.geometry import unicycle_integrate
from vision_transport.onboard.follower import FollowerAgent
from vision_transport.onboard.leader import LeaderAgent
from vision_transport.records import DriveRecord, FollowerStep, LeaderStep
from vision_transport.sim.drive import (
    Calibration,
    DriveState,
    arc,
    draw_calibration,
    drive_limits,
    drive_step,
    ideal_true_motion,
    nominal_calibration,
)
from vision_transport.sim.faults import FaultInjector

#: A robot's plant streams, in spawn order (append only: an index is a seed).
PLANT_STREAMS = ("calibration", "slip", "gyro", "fix")


def turn_pan_motors(agents: Sequence[FollowerAgent], followers: Sequence[FollowerStep],
                    dt_s: float, rates: np.ndarray) -> None:
    """Turn every follower's pan motor by its commanded rate over ``dt_s`` (rate- and
    angle-limited by the agent) and write the rates achieved into ``rates`` (n_f,), rad/s."""
    for k, (agent, fs) in enumerate(zip(agents, followers, strict=True)):
        pan = agent.pan_rad
        agent.integrate(fs.pan_rate_radps, dt_s)
        rates[k] = (agent.pan_rad - pan) / dt_s


class Plant:
    """Commands -> motion for one run.

    Args:
        names: ("leader", "f1", ...). dt_s: control period, s. leader, followers: the
            robots' software, told its odometry and pan motion. faults: the run's faults
            (None: none). plant: ``[plant]``, whose nominal radius and track an
            ``odometry_drift`` fault scales (default: the default geometry).

    Attributes:
        applied: (n_robots, 2) the (v, omega) applied over the last step, m/s and rad/s
            (0 for a robot that did not move); motion blur reads it.
        pan_rates: (n_followers,) each pan motor's rate over the last step, rad/s.
    """

    def __init__(self, names: Sequence[str], dt_s: float, leader: LeaderAgent,
                 followers: Sequence[FollowerAgent], faults: FaultInjector | None,
                 plant: PlantConfig | None = None) -> None:
        self._names, self._dt = tuple(names), dt_s
        self._leader, self._followers, self._faults = leader, list(followers), faults
        self._cfg = PlantConfig() if plant is None else plant
        self._nominal = nominal_calibration(self._cfg)
        self.applied = np.zeros((len(self._names), 2))
        self.pan_rates = np.zeros(len(self._followers))

    def act(self, poses: np.ndarray, t: float, leader: LeaderStep,
            followers: Sequence[FollowerStep], stopped: Collection[int]) -> np.ndarray:
        """The true poses (n_robots, 3) after this step's commands from ``poses`` at ``t``;
        robots whose index is in ``stopped`` keep their pose."""
        dt, faults = self._dt, self._faults
        new = np.array(poses)
        cmds = [(leader.command.v_mps, leader.command.omega_radps)] + [
            (fs.v_mps, fs.omega_radps) for fs in followers]
        self.applied[:] = 0.0
        stalls = [faults is not None and faults.stalled(n, t) for n in self._names]
        for r, (v, w) in enumerate(cmds):
            if r not in stopped and not stalls[r]:
                new[r] = self._move(r, new[r], v, w, t)
            if stalls[r] and r > 0:  # the stalled wheels' odometry reads no motion
                self._followers[r - 1].odometry(0.0, 0.0)
        turn_pan_motors(self._followers, followers, dt, self.pan_rates)
        if stalls[0]:
            self._leader.integrate_odometry(0.0, 0.0, dt)
        else:
            self._leader.integrate(dt)
        return new

    def _move(self, r: int, pose: np.ndarray, v: float, w: float, t: float) -> np.ndarray:
        """Robot r's true pose after the step of (v, omega) from ``pose``: the exact
        unicycle step, of the drifted motion while an ``odometry_drift`` acts on it."""
        scale = None if self._faults is None else self._faults.geometry_scale(
            self._names[r], t)
        if scale is None:
            self.applied[r] = v, w
            return np.array(unicycle_integrate(*pose, v, w, self._dt))
        distance, turn = ideal_true_motion(v, w, self._cfg, self._nominal.scaled(*scale),
                                           self._dt)
        self.applied[r] = distance / self._dt, turn / self._dt
        return arc(pose, distance, turn)

    def drive_records(self, acted: bool = True) -> tuple[DriveRecord, ...]:
        """The ideal plant logs no drive: empty."""
        return ()


def plant_child_index(n_followers: int) -> int:
    """Index of the plant's child in the run's ``SeedSequence(seed).spawn(...)`` (after
    the lidars, cameras, network, display noise, variation, faults and lighting)."""
    return 3 * n_followers + 5


def plant_streams(seed: np.random.SeedSequence, n_robots: int
                  ) -> list[dict[str, np.random.Generator]]:
    """Per robot (leader first), its plant streams by :data:`PLANT_STREAMS` name."""
    return [{name: np.random.default_rng(s)
             for name, s in zip(PLANT_STREAMS, child.spawn(len(PLANT_STREAMS)), strict=True)}
            for child in seed.spawn(n_robots)]


def run_calibrations(sc: Scenario, seed: int | None = None) -> list[Calibration]:
    """The true drive geometry each robot (leader first) of a run of ``sc`` with ``seed``
    (default: the scenario's) draws: the same draws :class:`DiffDrivePlant` makes, for
    the summary."""
    n_f = len(sc.followers)
    seed = sc.scenario.seed if seed is None else int(seed)
    child = np.random.SeedSequence(seed).spawn(plant_child_index(n_f) + 1)[-1]
    return [draw_calibration(sc.plant, rngs["calibration"])
            for rngs in plant_streams(child, n_f + 1)]


class DiffDrivePlant:
    """Commands -> wheels -> motion, and wheel odometry, for one run (``[plant] model =
    "diff_drive"``; module docstring).

    Args:
        sc: the scenario. names: ("leader", "f1", ...). dt_s: control period, s.
        leader, followers: the robots' software. faults: the run's faults (None: none).
        poses: (n_robots, 3) true start poses (the followers' odometry starts there).
        seed: the plant's child of the run's SeedSequence.

    Attributes:
        applied, pan_rates: as :class:`Plant`'s (the true mean velocities over the step).
        calibrations: each robot's drawn true radii and track, leader first.
        odom_poses: (n_robots, 3) each robot's odometry pose (the leader's: its estimate).
    """

    def __init__(self, sc: Scenario, names: Sequence[str], dt_s: float, leader: LeaderAgent,
                 followers: Sequence[FollowerAgent], faults: FaultInjector | None,
                 poses: np.ndarray, seed: np.random.SeedSequence) -> None:
        from vision_transport.config.plant import wheel_speed_limit

        self._names, self._dt, self._cfg = tuple(names), dt_s, sc.plant
        self._leader, self._followers, self._faults = leader, list(followers), faults
        n = len(self._names)
        self.applied = np.zeros((n, 2))
        self.pan_rates = np.zeros(len(self._followers))
        self._rngs = plant_streams(seed, n)
        self.calibrations = [draw_calibration(sc.plant, r["calibration"]) for r in self._rngs]
        self._limits = drive_limits(sc.plant, wheel_speed_limit(
            sc.plant, sc.limits.v_bar_mps, sc.limits.omega_bar_radps))
        self._states = [DriveState() for _ in range(n)]
        self.odom_poses = np.array(poses, dtype=float)
        self.odom_poses[0] = leader.odom
        self._cuts = np.zeros((n, 2))
        self._before = self.odom_poses.copy()
        fix = sc.plant.leader_fix == "absolute"
        self._fix_every = max(1, round(1.0 / (sc.plant.fix_rate_hz * dt_s))) if fix else 0

    def act(self, poses: np.ndarray, t: float, leader: LeaderStep,
            followers: Sequence[FollowerStep], stopped: Collection[int]) -> np.ndarray:
        """The true poses (n_robots, 3) after this step's commands from ``poses`` at ``t``."""
        self.odom_poses[0] = self._leader.odom
        self._before = self.odom_poses.copy()
        cmds = [(leader.command.v_mps, leader.command.omega_radps)] + [
            (fs.v_mps, fs.omega_radps) for fs in followers]
        new = np.array(poses, dtype=float)
        odom = []
        for r, (v, w) in enumerate(cmds):
            new[r], reading = self._drive(r, poses[r], v, w, t, r in stopped)
            odom.append(reading)
        for k, agent in enumerate(self._followers):
            v, w = odom[k + 1]
            agent.odometry(v, w)
            self.odom_poses[k + 1] = unicycle_integrate(*self.odom_poses[k + 1], v, w, self._dt)
        turn_pan_motors(self._followers, followers, self._dt, self.pan_rates)
        self._leader.integrate_odometry(*odom[0], self._dt)
        step = int(round(t / self._dt))
        if self._fix_every and (step + 1) % self._fix_every == 0:
            self._leader.absolute_fix(self._fix(new[0]))
        self.odom_poses[0] = self._leader.odom
        return new

    def _drive(self, r: int, pose: np.ndarray, v: float, w: float, t: float, blocked: bool
               ) -> tuple[np.ndarray, tuple[float, float]]:
        """Robot r's true pose after the step and its odometry reading (v, omega)."""
        state, rngs = self._states[r], self._rngs[r]
        if blocked:  # stopped by a collision: the body stays, the wheels cannot turn
            state.speed[:] = 0.0
            self.applied[r] = 0.0
            self._cuts[r] = 0.0
            return np.array(pose, dtype=float), (0.0, 0.0)
        cal, stalled = self.calibrations[r], False
        if self._faults is not None:
            stalled = self._faults.stalled(self._names[r], t)
            scale = self._faults.geometry_scale(self._names[r], t)
            cal = cal if scale is None else cal.scaled(*scale)
        out = drive_step(state, v, w, self._cfg, self._limits, cal, self._dt, rngs["slip"],
                         rngs["gyro"] if self._cfg.gyro else None, stalled=stalled)
        self.applied[r] = out.distance_m / self._dt, out.turn_rad / self._dt
        self._cuts[r] = out.cut_v_mps, out.cut_omega_radps
        return arc(pose, out.distance_m, out.turn_rad), (out.odom_v_mps, out.odom_omega_radps)

    def _fix(self, true_pose: np.ndarray) -> np.ndarray:
        """An absolute fix of the leader's true pose: Gaussian noise on x, y and theta."""
        cfg, z = self._cfg, self._rngs[0]["fix"].standard_normal(3)
        return np.array([true_pose[0] + cfg.fix_noise_xy_m * z[0],
                         true_pose[1] + cfg.fix_noise_xy_m * z[1],
                         true_pose[2] + cfg.fix_noise_theta_rad * z[2]])

    def drive_records(self, acted: bool = True) -> tuple[DriveRecord, ...]:
        """Each robot's odometry pose at the step's time and the cut of its command (no
        cut on a step the plant did not act)."""
        poses = self._before if acted else self.odom_poses
        cuts = self._cuts if acted else np.zeros_like(self._cuts)
        return tuple(DriveRecord((float(p[0]), float(p[1]), float(p[2])), float(c[0]),
                                 float(c[1])) for p, c in zip(poses, cuts, strict=True))


def make_plant(sc: Scenario, names: Sequence[str], dt_s: float, leader: LeaderAgent,
               followers: Sequence[FollowerAgent], faults: FaultInjector | None,
               poses: np.ndarray, seed: np.random.SeedSequence) -> Plant | DiffDrivePlant:
    """The run's plant as ``[plant] model`` says."""
    if sc.plant.ideal:
        return Plant(names, dt_s, leader, followers, faults, sc.plant)
    return DiffDrivePlant(sc, names, dt_s, leader, followers, faults, poses, seed)
