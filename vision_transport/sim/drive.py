"""The differential drive of ``[plant] model = "diff_drive"``, as pure numpy functions.

One robot's drive over one control step of dt (:func:`drive_step`):

1. the command (v, omega) becomes two wheel-speed targets with the *nominal* radius r
   and track b (:func:`wheel_targets`); targets beyond the wheels' speed limit are
   scaled down together, which keeps the commanded curvature and cuts v and omega
   (the cut is returned);
2. each wheel's speed follows its target through a first-order lag tau with the
   acceleration limit (:func:`wheel_step`, solved exactly over the step: a ramp at the
   limit while the lag would ask for more, then the exponential);
3. the true motion is the arc the wheel rotations give with the *true* radii and track
   (:func:`true_increment`), plus random slip (:func:`slip`, the alpha1-alpha4 structure
   of Thrun et al.'s odometry motion model with variances per metre travelled and per
   radian turned);
4. the encoders count whole ticks of the accumulated wheel angles, and the odometry turns
   the ticks of the step into (v, omega) with the nominal r and b
   (:func:`odometry_from_ticks`); with a gyro, omega is its reading instead.

The state of one robot is a :class:`DriveState`; the per-run calibration (true radii and
track, gyro bias) a :class:`Calibration`, drawn by :func:`draw_calibration`. No pybullet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vision_transport.config.plant import PlantConfig
from vision_transport.control.geometry import unicycle_integrate


@dataclass(frozen=True)
class Calibration:
    """One robot's true drive geometry for a run (drawn once, :func:`draw_calibration`).

    Attributes:
        radius_left_m, radius_right_m: the true wheel radii, m.
        track_m: the true track, m.
        gyro_bias_radps: the gyro's constant bias, rad/s.
    """

    radius_left_m: float
    radius_right_m: float
    track_m: float
    gyro_bias_radps: float = 0.0

    @property
    def e_d(self) -> float:
        """UMBmark's wheel-diameter ratio E_d = D_right / D_left."""
        return self.radius_right_m / self.radius_left_m

    def e_b(self, nominal_track_m: float) -> float:
        """UMBmark's track error E_b = b_true / b_nominal."""
        return self.track_m / nominal_track_m

    def scaled(self, left: float, right: float, track: float) -> Calibration:
        """This geometry with the radii and track multiplied by the factors (an
        ``odometry_drift`` fault: 1 + each error); the gyro bias kept."""
        return Calibration(self.radius_left_m * left, self.radius_right_m * right,
                           self.track_m * track, self.gyro_bias_radps)

    def as_dict(self) -> dict[str, float]:
        """For ``summary.json``'s ``plant`` block."""
        return {"radius_left_m": self.radius_left_m, "radius_right_m": self.radius_right_m,
                "track_m": self.track_m, "gyro_bias_radps": self.gyro_bias_radps}


@dataclass
class DriveState:
    """One robot's drive between steps.

    Attributes:
        speed: (2,) wheel angular speeds (left, right), rad/s.
        angle: (2,) accumulated true wheel angles, rad (the encoders' input).
        ticks: (2,) encoder counts at the last reading.
    """

    speed: np.ndarray = field(default_factory=lambda: np.zeros(2))
    angle: np.ndarray = field(default_factory=lambda: np.zeros(2))
    ticks: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=np.int64))


@dataclass(frozen=True)
class DriveLimits:
    """A wheel's limits in its own angular units (from the rim limits over the nominal r).

    Attributes:
        tau_s: first-order lag, s (0: none). accel_radps2: angular acceleration limit,
        rad/s^2 (inf: none). speed_radps: angular speed limit, rad/s.
    """

    tau_s: float
    accel_radps2: float
    speed_radps: float


def drive_limits(plant: PlantConfig, wheel_speed_mps: float) -> DriveLimits:
    """The wheel limits of ``plant`` with rim-speed limit ``wheel_speed_mps``."""
    r = plant.wheel_radius_m
    return DriveLimits(plant.motor_tau_s, plant.wheel_accel_max_mps2 / r,
                       wheel_speed_mps / r)


def draw_calibration(plant: PlantConfig, rng: np.random.Generator) -> Calibration:
    """True radii, track and gyro bias of one robot for a run: the nominal values times
    (1 + N(0, spread)), four draws in this order (left, right, track, bias)."""
    z = rng.standard_normal(4)
    r, b = plant.wheel_radius_m, plant.track_m
    return Calibration(r * (1.0 + plant.radius_spread * float(z[0])),
                       r * (1.0 + plant.radius_spread * float(z[1])),
                       b * (1.0 + plant.track_spread * float(z[2])),
                       plant.gyro_bias_std_radps * float(z[3]))


def nominal_calibration(plant: PlantConfig) -> Calibration:
    """The nominal geometry as a calibration (what the ideal plant's robots have)."""
    return Calibration(plant.wheel_radius_m, plant.wheel_radius_m, plant.track_m)


def wheel_targets(v_mps: float, omega_radps: float, radius_m: float, track_m: float,
                  speed_max_radps: float) -> tuple[np.ndarray, float, float]:
    """The wheel-speed targets (left, right), rad/s, of a command (v, omega) with the
    nominal radius and track, scaled down together to the speed limit.

    Returns:
        (targets (2,), cut of v, m/s, cut of omega, rad/s): the cuts are |commanded -
        achievable| (0 when the command fits).
    """
    half = 0.5 * omega_radps * track_m
    target = np.array([v_mps - half, v_mps + half]) / radius_m
    top = float(np.max(np.abs(target)))
    if top <= speed_max_radps or top == 0.0:
        return target, 0.0, 0.0
    scale = speed_max_radps / top
    return target * scale, abs(v_mps) * (1.0 - scale), abs(omega_radps) * (1.0 - scale)


def _lag_one(w0: float, target: float, tau: float, accel: float, dt: float
             ) -> tuple[float, float]:
    """One wheel's speed after dt and its angle increment over dt (exact)."""
    e0 = target - w0
    sign = 1.0 if e0 >= 0.0 else -1.0
    # While |error| > accel tau the lag asks for more than the limit: ramp at the limit.
    knee = accel * tau
    ramp_t = 0.0 if abs(e0) <= knee else (abs(e0) - knee) / accel
    if ramp_t >= dt:
        return w0 + sign * accel * dt, w0 * dt + 0.5 * sign * accel * dt * dt
    if ramp_t > 0.0:
        angle = w0 * ramp_t + 0.5 * sign * accel * ramp_t * ramp_t
        e1 = sign * knee
    else:
        angle, e1 = 0.0, e0
    rest = dt - ramp_t
    if tau <= 0.0:
        return target, angle + target * rest
    decay = math.exp(-rest / tau)
    return target - e1 * decay, angle + target * rest - e1 * tau * (1.0 - decay)


def wheel_step(speed: np.ndarray, target: np.ndarray, limits: DriveLimits, dt_s: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """Both wheels over one step: the first-order lag tau towards ``target`` with the
    acceleration limit, solved exactly (a ramp at the limit while tau would ask for more,
    then the exponential).

    Args:
        speed: (2,) wheel speeds now, rad/s. target: (2,) targets (within the speed
            limit), rad/s. limits: the wheels' limits. dt_s: the step, s.

    Returns:
        (speeds after dt (2,), rad/s; angle increments over dt (2,), rad).
    """
    out = [_lag_one(float(w), float(g), limits.tau_s, limits.accel_radps2, dt_s)
           for w, g in zip(speed, target, strict=True)]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


def true_increment(d_angle: np.ndarray, cal: Calibration) -> tuple[float, float]:
    """(distance travelled, m; heading change, rad) of wheel rotations (left, right) with
    the true radii and track."""
    left, right = cal.radius_left_m * d_angle[0], cal.radius_right_m * d_angle[1]
    return 0.5 * (left + right), (right - left) / cal.track_m


def ideal_true_motion(v_mps: float, omega_radps: float, plant: PlantConfig,
                      cal: Calibration, dt_s: float) -> tuple[float, float]:
    """(distance, m; turn, rad) over dt of a command (v, omega) turned into wheel speeds
    with the nominal radius r and track b, the wheels turning exactly at them (no lag,
    limit or slip: the ideal plant under an ``odometry_drift`` fault) and the true radii
    and track ``cal`` making the motion: v_true = (r_R w_R + r_L w_L) / 2, omega_true =
    (r_R w_R - r_L w_L) / b_true. With the nominal geometry it is (v dt, omega dt) up to
    rounding."""
    speeds = np.array([v_mps - 0.5 * omega_radps * plant.track_m,
                       v_mps + 0.5 * omega_radps * plant.track_m]) / plant.wheel_radius_m
    return true_increment(speeds * dt_s, cal)


def slip(distance_m: float, turn_rad: float, plant: PlantConfig, rng: np.random.Generator
         ) -> tuple[float, float]:
    """The slipped (distance, turn) of a step: Thrun et al.'s alpha1-alpha4 with variances
    per unit of motion (so the accumulated error does not depend on dt):
    var(turn) = alpha1 |turn| + alpha2 |distance|, var(distance) = alpha3 |distance| +
    alpha4 |turn|. Two draws per step, always (so the stream stays aligned)."""
    z = rng.standard_normal(2)
    d, a = abs(distance_m), abs(turn_rad)
    sd_turn = math.sqrt(plant.alpha1 * a + plant.alpha2 * d)
    sd_dist = math.sqrt(plant.alpha3 * d + plant.alpha4 * a)
    return distance_m + sd_dist * float(z[0]), turn_rad + sd_turn * float(z[1])


def arc(pose: np.ndarray, distance_m: float, turn_rad: float) -> np.ndarray:
    """``pose`` (x, y, theta) moved along the arc of ``distance_m`` and ``turn_rad``:
    eq. (1)'s exact unicycle step over a unit time, (3,)."""
    return np.array(unicycle_integrate(pose[0], pose[1], pose[2], distance_m, turn_rad, 1.0))


def read_encoders(state: DriveState, ticks_per_rev: int) -> np.ndarray:
    """Update ``state.ticks`` from the accumulated angles (floor of angle x N / 2 pi) and
    return the ticks counted since the last reading, (2,) int."""
    now = np.floor(state.angle * ticks_per_rev / (2.0 * math.pi)).astype(np.int64)
    counted = now - state.ticks
    state.ticks = now
    return counted


def odometry_from_ticks(ticks: np.ndarray, ticks_per_rev: int, radius_m: float,
                        track_m: float, dt_s: float) -> tuple[float, float]:
    """(v, omega) over a step from the ticks counted in it (left, right) with the nominal
    radius and track, m/s and rad/s."""
    d_angle = np.asarray(ticks, dtype=float) * (2.0 * math.pi / ticks_per_rev)
    left, right = radius_m * d_angle[0], radius_m * d_angle[1]
    return 0.5 * (left + right) / dt_s, (right - left) / (track_m * dt_s)


@dataclass(frozen=True)
class DriveOutput:
    """What one robot's drive did over a step.

    Attributes:
        distance_m, turn_rad: the true motion (slip included).
        odom_v_mps, odom_omega_radps: what its odometry measured (encoders, gyro).
        cut_v_mps, cut_omega_radps: how much of the command the speed limit cut.
    """

    distance_m: float
    turn_rad: float
    odom_v_mps: float
    odom_omega_radps: float
    cut_v_mps: float
    cut_omega_radps: float


def drive_step(state: DriveState, v_mps: float, omega_radps: float, plant: PlantConfig,
               limits: DriveLimits, cal: Calibration, dt_s: float,
               slip_rng: np.random.Generator | None, gyro_rng: np.random.Generator | None,
               stalled: bool = False) -> DriveOutput:
    """One robot's drive over one step (module docstring), ``state`` updated in place.

    Args:
        state: the robot's wheels. v_mps, omega_radps: its command. plant: ``[plant]``.
        limits: its wheel limits. cal: its calibration. dt_s: the step, s.
        slip_rng: the slip stream (None: no slip). gyro_rng: the gyro's noise stream
            (None: no gyro, omega from the wheels).
        stalled: the motors give no torque (``motor_stop``): the targets are 0 and the
            wheels stop within the lag; no cut is counted.
    """
    if stalled:
        target, cut_v, cut_w = np.zeros(2), 0.0, 0.0
    else:
        target, cut_v, cut_w = wheel_targets(v_mps, omega_radps, plant.wheel_radius_m,
                                             plant.track_m, limits.speed_radps)
    state.speed, d_angle = wheel_step(state.speed, target, limits, dt_s)
    state.angle = state.angle + d_angle
    distance, turn = true_increment(d_angle, cal)
    if slip_rng is not None:
        distance, turn = slip(distance, turn, plant, slip_rng)
    ticks = read_encoders(state, plant.encoder_ticks_per_rev)
    v, w = odometry_from_ticks(ticks, plant.encoder_ticks_per_rev, plant.wheel_radius_m,
                               plant.track_m, dt_s)
    if gyro_rng is not None:
        w = turn / dt_s + cal.gyro_bias_radps + plant.gyro_noise_std_radps * float(
            gyro_rng.standard_normal())
    return DriveOutput(distance, turn, v, w, cut_v, cut_w)
