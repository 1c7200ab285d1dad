"""The odometry pose of a drive-plant run, as the views read it from ``log.csv``.

With ``[plant] model = "diff_drive"`` every robot's row of ``log.csv`` carries its own
pose estimate beside the true pose (``odom_x_m``, ``odom_y_m``, ``odom_theta_rad``: the
leader's fused estimate, a follower's wheel odometry) and the wheels' cut of its command
(``cut_v_mps``, ``cut_omega_radps``;
:data:`~vision_transport.eval.rundir.schema.PLANT_LOG_COLUMNS`). With the ideal plant the
columns are absent, and every view draws exactly what it drew before: each asks
:func:`has_odometry` first.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vision_transport.eval.rundir.schema import PLANT_LOG_COLUMNS

#: The odometry pose's columns of ``log.csv`` (x, y in m, theta in rad).
ODOM_COLUMNS: tuple[str, ...] = ("odom_x_m", "odom_y_m", "odom_theta_rad")
#: The wheel-speed cut's columns (v in m/s, omega in rad/s).
CUT_COLUMNS: tuple[str, ...] = ("cut_v_mps", "cut_omega_radps")
assert set(ODOM_COLUMNS + CUT_COLUMNS) <= set(PLANT_LOG_COLUMNS)


def has_odometry(log: Any) -> bool:
    """Whether a :class:`~vision_transport.eval.rundir.read.RunLog` has the odometry pose
    (a drive-plant run)."""
    return all(c in log.columns for c in ODOM_COLUMNS)


def odometry_poses(log: Any) -> np.ndarray:
    """Every robot's odometry pose (x m, y m, theta rad), shape (T, n + 1, 3); NaN where
    a robot logged none."""
    return np.stack([log[c] for c in ODOM_COLUMNS], axis=-1)


def odometry_errors(log: Any) -> tuple[np.ndarray, np.ndarray]:
    """(position error |p_odom - p_true| in m, heading error wrap(theta_odom - theta) in
    rad in (-pi, pi]), each of shape (T, n + 1)."""
    odom = odometry_poses(log)
    pos = np.hypot(odom[..., 0] - log["x_m"], odom[..., 1] - log["y_m"])
    d = odom[..., 2] - log["theta_rad"]
    heading = np.pi - np.mod(np.pi - d, 2.0 * np.pi)
    return pos, heading


__all__ = ["CUT_COLUMNS", "ODOM_COLUMNS", "has_odometry", "odometry_errors",
           "odometry_poses"]
