"""What goes wrong (``[faults]``): the sensors', the links' and the robots' faults, seeded.

:class:`FaultInjector` sits between the simulated hardware and the robots' software, so
the controllers see a fault only as a real robot's software would (a scan with holes, a
frame that never comes, a stale message): nothing tells them a fault is on.

- Lidar: per beam, a dropout (no return, ``inf``) or a spurious short return (uniform in
  [range_min, the true range]); an outage repeats the driver's last scan (stale ranges,
  its old stamp) for the interval.
- Camera (followers): a dropped exposure never arrives (:meth:`PanCamera.drop`: the row
  stays in camera.csv, cause ``dropped``); a freeze repeats the last frame delivered
  (new stamp, old pixels, :meth:`PanCamera.repeat`), nothing rendered meanwhile.
- Occlusion (followers): a square board (``occluder_side_m``) stands on the follower's
  line of sight from its camera to the leader's back tag, ``occluder_fraction`` of the
  way, facing the camera, moved there on every step of the interval. It is a body in the
  world: every camera and lidar that can see it sees it (at the built-ins' heights, the
  board spans the sight line above the lidar plane).
- Messages: a bursty channel per link (:class:`~vision_transport.sim.network.GilbertElliott`)
  and latency jitter, in :class:`~vision_transport.sim.network.Network`.
- Robots (leader or followers): a stalled drive (``motor_stop``, :meth:`FaultInjector.
  stalled`: the ideal plant applies v = omega = 0 and the odometry reads 0, the drive
  plant zeroes the wheels' torque) and a drive whose true wheel radii and track change
  (``odometry_drift``, :meth:`FaultInjector.geometry_scale`: the plant moves the robot
  with the scaled geometry while its odometry keeps the nominal one, so it drifts as a
  real robot's does when a wheel wears or picks up debris). Both act in the plant
  (:mod:`vision_transport.sim.plant`); the robot's software meets them only through what
  its odometry reads.

Random intervals are drawn once at reset for the whole run (:func:`draw_intervals`).
Every fault has its own streams (one per robot), children of the run's faults stream in
the fixed order of :data:`STREAMS`, so turning one fault on moves no other's events.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vision_transport.config import FaultsConfig, Scenario
from vision_transport.records import Frame, LaserScan

#: The faults' random streams, in spawn order (append only: an index is a seed).
STREAMS = ("lidar_dropout", "lidar_spurious", "lidar_outage", "camera_drop",
           "camera_freeze", "occlusion", "comms_burst", "comms_jitter")

#: Faults that act over intervals (start and end events).
INTERVAL_FAULTS = ("lidar_outage", "camera_freeze", "occlusion", "motor_stop",
                   "odometry_drift")


def draw_intervals(rng: np.random.Generator, mean_gap_s: float, mean_length_s: float,
                   duration_s: float) -> list[tuple[float, float]]:
    """Random fault intervals over [0, duration_s): a renewal process whose gaps (from one
    interval's end to the next start, and from t = 0 to the first) are exponential with
    mean ``mean_gap_s`` and whose lengths are uniform in [0.5, 1.5] x ``mean_length_s``.

    Returns:
        (start_s, end_s) pairs in time order, non-overlapping.
    """
    out: list[tuple[float, float]] = []
    if not mean_gap_s > 0.0:
        return out
    t = 0.0
    while True:
        t += float(rng.exponential(mean_gap_s))
        if t >= duration_s:
            return out
        length = float(rng.uniform(0.5, 1.5)) * mean_length_s
        out.append((t, t + length))
        t += length


def _active(intervals: Sequence[tuple[float, float]], t_s: float) -> bool:
    return any(a - 1e-9 <= t_s < b - 1e-9 for a, b in intervals)


class FaultInjector:
    """The faults of one run.

    Args:
        sc: the scenario (its ``[faults]`` table, robots, camera and tag).
        seed: the run's faults seed (a child of the run's SeedSequence).
        names: robot names, ("leader", "f1", ...).

    Attributes:
        intervals: fault -> robot name -> [(start_s, end_s), ...] (explicit and drawn).
    """

    def __init__(self, sc: Scenario, seed: np.random.SeedSequence,
                 names: Sequence[str]) -> None:
        self.config: FaultsConfig = sc.faults
        self.names = tuple(names)
        fa, n_r = self.config, len(self.names)
        children = seed.spawn(len(STREAMS))
        self._rngs = {name: [np.random.default_rng(s) for s in child.spawn(n_r)]
                      for name, child in zip(STREAMS, children, strict=True)}
        self.comms_rngs = (self._rngs["comms_burst"][0], self._rngs["comms_jitter"][0])
        duration = sc.scenario.duration_s
        self.intervals: dict[str, dict[str, list[tuple[float, float]]]] = {
            f: {n: [] for n in self.names} for f in INTERVAL_FAULTS}
        # Drift intervals with their factors (left radius, right radius, track).
        self._drifts: dict[str, list[tuple[float, float, tuple[float, float, float]]]] = {
            n: [] for n in self.names}
        for iv in fa.intervals:
            robots = self.names[1:] if iv.robot == "all" else (iv.robot,)
            for robot in robots:
                self.intervals[iv.kind][robot].append((iv.start_s, iv.end_s))
                if iv.kind == "odometry_drift":
                    self._drifts[robot].append((iv.start_s, iv.end_s, (
                        1.0 + iv.left_radius_error, 1.0 + iv.right_radius_error,
                        1.0 + iv.track_error)))
        for r, name in enumerate(self.names):
            self.intervals["lidar_outage"][name] += draw_intervals(
                self._rngs["lidar_outage"][r],
                1.0 / fa.lidar_outage_rate_hz if fa.lidar_outage_rate_hz else 0.0,
                fa.lidar_outage_mean_s, duration)
            if r == 0:
                continue
            self.intervals["camera_freeze"][name] += draw_intervals(
                self._rngs["camera_freeze"][r],
                1.0 / fa.camera_freeze_rate_hz if fa.camera_freeze_rate_hz else 0.0,
                fa.camera_freeze_mean_s, duration)
            self.intervals["occlusion"][name] += draw_intervals(
                self._rngs["occlusion"][r],
                fa.occlusion_period_s - fa.occlusion_mean_s if fa.occlusion_period_s else 0.0,
                fa.occlusion_mean_s, duration)
        for f in INTERVAL_FAULTS:
            for name in self.names:
                self.intervals[f][name].sort()
        self._was: dict[tuple[str, str], bool] = {}
        self._last_scans: list[LaserScan | None] = [None] * n_r
        self._last_frames: dict[int, Frame] = {}

    # -- interval bookkeeping ----------------------------------------------------------

    def active(self, fault: str, robot: str, t_s: float) -> bool:
        """Whether the interval fault ``fault`` acts on ``robot`` at ``t_s``."""
        return _active(self.intervals[fault][robot], t_s)

    def transitions(self, t_s: float) -> list[tuple[str, str, str]]:
        """(fault, robot, "start" | "end") of every interval fault that began or ended at
        this step (called once per step, in time order)."""
        out = []
        for fault in INTERVAL_FAULTS:
            for robot in self.names:
                if not self.intervals[fault][robot]:
                    continue
                now = self.active(fault, robot, t_s)
                if now != self._was.get((fault, robot), False):
                    out.append((fault, robot, "start" if now else "end"))
                self._was[(fault, robot)] = now
        return out

    # -- lidar ---------------------------------------------------------------------------

    def scans(self, t_s: float, scans: Sequence[LaserScan]
              ) -> tuple[tuple[LaserScan, ...], list[tuple[str, str, int]]]:
        """The scans the robots' software receives, and (fault, robot, beams) counts.

        An outage repeats the last scan delivered (the first scan when there is none
        yet); otherwise dropouts, then spurious returns, per beam.
        """
        fa = self.config
        out, counts = [], []
        for r, (name, scan) in enumerate(zip(self.names, scans, strict=True)):
            last = self._last_scans[r]
            if last is not None and self.active("lidar_outage", name, t_s):
                out.append(last)
                continue
            ranges = scan.ranges
            if fa.lidar_dropout_rate > 0.0:
                hit = self._rngs["lidar_dropout"][r].random(ranges.shape[0]) < fa.lidar_dropout_rate
                if hit.any():
                    ranges = ranges.copy()
                    ranges[hit] = math.inf
                    counts.append(("lidar_dropout", name, int(hit.sum())))
            if fa.lidar_spurious_rate > 0.0:
                rng = self._rngs["lidar_spurious"][r]
                hit = rng.random(ranges.shape[0]) < fa.lidar_spurious_rate
                top = np.minimum(scan.ranges, scan.range_max)
                short = rng.uniform(scan.range_min, np.maximum(top, scan.range_min))
                if hit.any():
                    ranges = ranges.copy()
                    ranges[hit] = short[hit]
                    counts.append(("lidar_spurious", name, int(hit.sum())))
            if ranges is not scan.ranges:
                ranges.flags.writeable = False
                scan = LaserScan(scan.t_s, scan.angle_min, scan.angle_max,
                                 scan.angle_increment, scan.range_min, scan.range_max, ranges)
            self._last_scans[r] = scan
            out.append(scan)
        return tuple(out), counts

    # -- camera --------------------------------------------------------------------------

    def camera_fault(self, number: int, t_s: float) -> str | None:
        """What happens to follower ``number``'s exposure due at ``t_s``: ``"freeze"``
        (repeat the last frame: only once there is one), ``"drop"`` or None. The drop is
        drawn on every due exposure (one uniform), so freezes do not shift it."""
        fa = self.config
        dropped = (fa.camera_drop_rate > 0.0
                   and self._rngs["camera_drop"][number].random() < fa.camera_drop_rate)
        if number in self._last_frames and self.active("camera_freeze", f"f{number}", t_s):
            return "freeze"
        return "drop" if dropped else None

    def delivered(self, frame: Frame) -> None:
        """Remember ``frame`` (an image that reached the software) for a freeze."""
        if not frame.dropped:
            self._last_frames[frame.follower] = frame

    def last_frame(self, number: int) -> Frame:
        return self._last_frames[number]

    # -- robots --------------------------------------------------------------------------

    def stalled(self, name: str, t_s: float) -> bool:
        """Robot ``name``'s drive is stalled at ``t_s`` (``motor_stop``)."""
        return self.active("motor_stop", name, t_s)

    def geometry_scale(self, name: str, t_s: float) -> tuple[float, float, float] | None:
        """The factors on robot ``name``'s true (left radius, right radius, track) over the
        step from ``t_s`` (``odometry_drift``: 1 + each error, the product over the
        intervals that act), or None when no drift acts on it then."""
        acting = [f for a, b, f in self._drifts[name] if _active(((a, b),), t_s)]
        if not acting:
            return None
        return (math.prod(f[0] for f in acting), math.prod(f[1] for f in acting),
                math.prod(f[2] for f in acting))


def occluder_pose(camera_xyz: np.ndarray, tag_xyz: np.ndarray, fraction: float
                  ) -> tuple[tuple[float, float, float], float]:
    """Where the occluding board stands: ``fraction`` of the way from the camera's optical
    centre to the tag centre (both in G, m, shape (3,)), its face towards the camera.

    Returns:
        (x_m, y_m, z_m) of the board's centre, and its yaw (its thin axis along the line
        of sight), rad.
    """
    c, g = np.asarray(camera_xyz, float), np.asarray(tag_xyz, float)
    p = c + fraction * (g - c)
    yaw = math.atan2(g[1] - c[1], g[0] - c[0])
    return (float(p[0]), float(p[1]), float(p[2])), yaw
