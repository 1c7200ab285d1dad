"""``plots/odometry_error.png``: how far each robot's own pose estimate drifted from the
truth, with a drive plant (``[plant] model = "diff_drive"``; an ideal-plant run has no
odometry and no such figure).

Panels, against t (s): every robot's odometry position error |p_odom - p_true| (m); its
heading error wrap(theta_odom - theta_true) (rad); and, only where the wheels' speed
limit cut a command somewhere in the run, the cut of v (m/s) and of omega (rad/s)
(``cut_v_mps``, ``cut_omega_radps``). The leader's estimate is fused with its absolute
fixes where ``plant.leader_fix`` says, so its error may stay bounded while a
follower's wheel odometry drifts.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vision_transport.eval.views.figure import (
    new_figure,
    robot_colour,
    robot_label,
    save_figure,
)
from vision_transport.eval.views.odometry import CUT_COLUMNS, odometry_errors

#: The file name under ``plots/``.
ODOMETRY_ERROR_PNG = "odometry_error.png"


def _any_cut(log: Any) -> bool:
    """Whether the wheels cut any command of the run (a nonzero, finite cut cell)."""
    for c in CUT_COLUMNS:
        if c in log.columns:
            v = np.asarray(log[c], dtype=float)
            if np.any(np.isfinite(v) & (np.abs(v) > 0.0)):
                return True
    return False


def plot_odometry_error(path: Path, log: Any, sensing: str) -> Path:
    """Write the figure (module docstring) of a drive-plant log to ``path``.

    Args:
        path: the PNG to write.
        log: a :class:`~vision_transport.eval.rundir.read.RunLog` with the odometry
            columns (:func:`~vision_transport.eval.views.odometry.has_odometry`).
        sensing: the run's sensing mode, for the suptitle.
    """
    cut = _any_cut(log)
    fig, axes = new_figure(4 if cut else 2, 1, 2.0, width=8.0)
    t, R = log.t_s, len(log.robots)
    pos, heading = odometry_errors(log)
    for k in range(R):
        axes[0, 0].plot(t, pos[:, k], color=robot_colour(k), lw=1.1, label=robot_label(k))
        axes[1, 0].plot(t, heading[:, k], color=robot_colour(k), lw=1.0)
    axes[0, 0].set_ylim(bottom=0.0)
    axes[0, 0].set_ylabel("position error (m)")
    axes[1, 0].axhline(0.0, color="0.5", lw=0.6)
    axes[1, 0].set_ylabel("heading error (rad)")
    axes[0, 0].set_title("Odometry pose minus true pose"
                         + ("" if cut else " (the wheels' limit cut no command)"))
    axes[0, 0].legend(loc="upper left", fontsize=8, ncol=R)
    if cut:
        for ax, col, label in zip(axes[2:, 0], CUT_COLUMNS,
                                  ("cut of v (m/s)", r"cut of $\omega$ (rad/s)"), strict=True):
            for k in range(R):
                ax.plot(t, log[col][:, k], color=robot_colour(k), lw=1.0)
            ax.set_ylim(bottom=0.0)
            ax.set_ylabel(label)
        axes[2, 0].set_title("Wheel-speed cut |commanded - achievable|", fontsize=10)
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    return save_figure(fig, path, sensing)


__all__ = ["ODOMETRY_ERROR_PNG", "plot_odometry_error"]
