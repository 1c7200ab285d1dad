"""How the leader knows where it is with a drive plant (``[plant] model = "diff_drive"``):
its wheel odometry, dead-reckoned, optionally fused with absolute pose fixes
(``plant.leader_fix = "absolute"``: AMCL on a map, UWB or motion capture).

:class:`PoseFusion` is a scalar Kalman filter per channel (position, heading) on the
odometry pose: the variance grows with the motion as the configured odometry error model
says (:class:`~vision_transport.perception.estimator.MotionNoise`: slip alpha1-alpha4 per
metre and radian, the calibration biases since the last fix, and the heading's share of
the position error), and a fix pulls the pose towards itself by the gain
P / (P + R). The robot's software knows its configured model, never the drawn errors.
"""

from __future__ import annotations

import math

import numpy as np

from vision_transport.config.plant import PlantConfig
from vision_transport.control.geometry import wrap_angle
from vision_transport.perception.estimator import MotionNoise


def motion_noise(plant: PlantConfig) -> MotionNoise:
    """``[plant]``'s odometry error model as the robots' software knows it: the configured
    slip and calibration spreads, never the drawn errors."""
    return MotionNoise(plant.alpha1, plant.alpha2, plant.alpha3, plant.alpha4,
                       plant.radius_spread, plant.track_spread, plant.track_m)


class PoseFusion:
    """The leader's pose variance and its fix update.

    Args:
        plant: ``[plant]`` (the odometry error model and the fix noise).

    Attributes:
        var_xy: variance of each position coordinate, m^2. var_theta: heading, rad^2.
    """

    def __init__(self, plant: PlantConfig) -> None:
        self._p = plant
        self._motion = motion_noise(plant)
        self.var_xy = 0.0
        self.var_theta = 0.0
        # distance and turn since the last fix (m, rad): the calibration biases grow
        # with them (:class:`~vision_transport.perception.estimator.MotionNoise`)
        self._since = [0.0, 0.0]

    def predict(self, distance_m: float, turn_rad: float) -> None:
        """Grow the variances by one odometry step of ``distance_m`` and ``turn_rad``: the
        step's own distance and turn variances (slip, and the calibration biases since
        the last fix), and the heading's share of the position, ``d^2 var_theta``."""
        d, a = abs(distance_m), abs(turn_rad)
        var_d, var_a = self._motion.increment_variance(d, a, *self._since)
        self._since = [self._since[0] + d, self._since[1] + a]
        self.var_xy += var_d + d * d * self.var_theta
        self.var_theta += var_a

    def correct(self, pose: np.ndarray, fix: np.ndarray) -> np.ndarray:
        """``pose`` (3,) fused with the absolute ``fix`` (3,) (x, y, theta); the
        variances shrink by the gains."""
        p = self._p
        r_xy, r_th = p.fix_noise_xy_m ** 2, p.fix_noise_theta_rad ** 2
        k_xy = self.var_xy / (self.var_xy + r_xy) if self.var_xy + r_xy > 0.0 else 1.0
        k_th = (self.var_theta / (self.var_theta + r_th)
                if self.var_theta + r_th > 0.0 else 1.0)
        out = np.array(pose, dtype=float)
        out[:2] += k_xy * (np.asarray(fix[:2], dtype=float) - out[:2])
        out[2] = wrap_angle(out[2] + k_th * wrap_angle(float(fix[2]) - out[2]))
        self.var_xy *= 1.0 - k_xy
        self.var_theta *= 1.0 - k_th
        self._since = [0.0, 0.0]
        return out

    @property
    def sigma_m(self) -> float:
        """1-sigma of the position, m."""
        return math.sqrt(max(self.var_xy, 0.0))

    @property
    def sigma_rad(self) -> float:
        """1-sigma of the heading, rad."""
        return math.sqrt(max(self.var_theta, 0.0))
