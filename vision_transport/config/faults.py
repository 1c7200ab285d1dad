"""Scenario table ``[faults]`` and its ``[[faults.intervals]]``: what goes wrong."""

from __future__ import annotations

from dataclasses import dataclass, field

from vision_transport.config.fields import spec as _f

#: ``faults.intervals[].kind`` values: the faults that can be given as explicit intervals.
FAULT_INTERVAL_KINDS = ("lidar_outage", "camera_freeze", "occlusion", "motor_stop",
                        "odometry_drift")

#: The ``[[faults.intervals]]`` keys that only ``kind = "odometry_drift"`` reads.
DRIFT_KEYS = ("left_radius_error", "right_radius_error", "track_error")

_DRIFT_INSTEAD = ('use [[faults.intervals]] kind = "odometry_drift" with left_radius_error '
                  '/ right_radius_error / track_error')
#: Keys that ``[faults]`` no longer has: dotted key -> (the value that did nothing, what
#: to use instead). The loader drops a removed key at that value (a stored scenario.toml
#: of an older run writes it so) and rejects any other value naming the replacement.
REMOVED_FAULT_KEYS: dict[str, tuple[object, str]] = {
    "faults.odometry_robot": ("none", _DRIFT_INSTEAD),
    "faults.odometry_scale_error": (0.0, _DRIFT_INSTEAD),
    "faults.odometry_heading_bias_radps": (0.0, _DRIFT_INSTEAD),
}


@dataclass(frozen=True)
class FaultInterval:
    """``[[faults.intervals]]``: one fault over an explicit time interval.

    ``lidar_outage``: the robot's lidar driver repeats its last scan; ``camera_freeze``:
    the follower's camera repeats its last frame (new stamp, old pixels);
    ``occlusion``: a board stands in the follower's line of sight to the leader's tag;
    ``motor_stop``: the robot's drive stalls (the ideal plant applies v = omega = 0, the
    drive plant zeroes the wheels' torque; its wheel odometry reads what the wheels do);
    ``odometry_drift``: the robot's true wheel radii and track become its calibration
    times (1 + ``left_radius_error``), (1 + ``right_radius_error``), (1 +
    ``track_error``) (a wheel worn or picking up debris) while its odometry keeps the
    nominal geometry, so its dead reckoning drifts from the truth (the ideal plant's
    calibration is the nominal geometry). Overlapping drift intervals of one robot
    multiply their factors."""

    kind: str = _f("occlusion", "", "which fault", choices=FAULT_INTERVAL_KINDS)
    robot: str = _f("f1", "", "the robot it acts on: 'f1', 'f2', ..., or 'leader' "
                    "(lidar_outage, motor_stop, odometry_drift); odometry_drift also "
                    "takes 'all' (every follower)")
    start_s: float = _f(0.0, "s", "start time", lo=0.0, hi=1e6)
    end_s: float = _f(1.0, "s", "end time (exclusive)", lo=0.0, hi=1e6)
    left_radius_error: float = _f(0.0, "", "odometry_drift only: the true left wheel "
                                  "radius is (1 + e) x its calibration (0.02: 2 % larger)",
                                  lo=-0.5, hi=0.5)
    right_radius_error: float = _f(0.0, "", "odometry_drift only: the true right wheel "
                                   "radius is (1 + e) x its calibration", lo=-0.5, hi=0.5)
    track_error: float = _f(0.0, "", "odometry_drift only: the true track is (1 + e) x "
                            "its calibration", lo=-0.5, hi=0.5)


@dataclass(frozen=True)
class FaultsConfig:
    """``[faults]``: what goes wrong, all off by default; every random fault is drawn from
    the run's seed (its own streams: turning one fault on moves no other's events).

    Random intervals (lidar outages, camera freezes, occlusions) follow a renewal process
    per robot: the gap from one interval's end to the next start is exponential (mean
    ``1/rate`` or the period less the mean length), each length uniform in [0.5, 1.5] x
    its mean. Message loss in bursts is a Gilbert-Elliott channel per link (sender,
    receiver): the bad state drops every message, the good state none; ``comms_loss_rate``
    is its stationary loss and ``comms_burst_mean`` the mean number of messages lost in a
    row. It acts beside ``comms.drop_rate``. Motor stops and odometry drift are given as
    intervals only (:class:`FaultInterval`)."""

    lidar_dropout_rate: float = _f(0.0, "", "probability a beam returns nothing (inf)",
                                   lo=0.0, hi=1.0)
    lidar_spurious_rate: float = _f(0.0, "", "probability a beam returns a spurious short "
                                    "range, uniform in [range_min, its true range]",
                                    lo=0.0, hi=1.0)
    lidar_outage_rate_hz: float = _f(0.0, "1/s", "lidar outages per second per robot "
                                     "(the driver repeats its last scan)", lo=0.0, hi=10.0)
    lidar_outage_mean_s: float = _f(1.0, "s", "mean lidar outage length", lo=0.01, hi=100.0)
    camera_drop_rate: float = _f(0.0, "", "probability a follower's camera frame never "
                                 "arrives", lo=0.0, hi=1.0)
    camera_freeze_rate_hz: float = _f(0.0, "1/s", "camera freezes per second per follower "
                                      "(the last frame repeats)", lo=0.0, hi=10.0)
    camera_freeze_mean_s: float = _f(0.5, "s", "mean camera freeze length", lo=0.01,
                                     hi=100.0)
    occlusion_period_s: float = _f(0.0, "s", "mean time from one occlusion's start to the "
                                   "next, per follower (0: none)", lo=0.0, hi=1e4)
    occlusion_mean_s: float = _f(2.0, "s", "mean occlusion length", lo=0.01, hi=100.0)
    occluder_side_m: float = _f(0.3, "m", "side of the square board that occludes",
                                lo=0.01, hi=5.0)
    occluder_fraction: float = _f(0.4, "", "where the board stands on the line of sight, "
                                  "from the camera (0) to the tag (1)", lo=0.05, hi=0.95)
    comms_loss_rate: float = _f(0.0, "", "stationary message loss of the bursty channel",
                                lo=0.0, hi=0.99)
    comms_burst_mean: float = _f(1.0, "messages", "mean burst length (messages lost in a "
                                 "row)", lo=1.0, hi=1000.0)
    comms_jitter_s: float = _f(0.0, "s", "extra latency per message, uniform in [0, jitter] "
                               "(messages may arrive out of order)", lo=0.0, hi=10.0)
    intervals: tuple[FaultInterval, ...] = field(default_factory=tuple)

    @property
    def active(self) -> bool:
        """Whether any fault is on (a run with none takes none of the faults code)."""
        return bool(self.lidar_dropout_rate or self.lidar_spurious_rate
                    or self.lidar_outage_rate_hz or self.camera_drop_rate
                    or self.camera_freeze_rate_hz or self.occlusion_period_s
                    or self.comms_loss_rate or self.comms_jitter_s or self.intervals)
