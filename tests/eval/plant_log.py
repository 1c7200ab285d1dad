"""Give a run directory's ideal-plant ``log.csv`` the drive plant's columns, with known
values: each robot's odometry pose is its true pose plus a fixed offset, and the
wheel-speed cut is what the caller says. The views then draw the odometry beside the
truth exactly where the offset puts it."""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path

from vision_transport.eval.rundir.schema import LOG_COLUMNS, PLANT_LOG_COLUMNS

#: The odometry pose minus the true pose of every row: (dx m, dy m, dtheta rad).
ODOM_OFFSET = (0.3, -0.2, 0.25)


def add_plant_columns(log_csv: Path, offset: tuple[float, float, float] = ODOM_OFFSET,
                      cut: Callable[[float, str], tuple[float, float]] | None = None) -> None:
    """Rewrite ``log_csv`` with :data:`PLANT_LOG_COLUMNS` after the others.

    Args:
        log_csv: an ideal-plant ``log.csv``.
        offset: odometry minus truth, (m, m, rad), the same on every row.
        cut: (t_s, robot) -> (cut_v_mps, cut_omega_radps); default no cut.
    """
    with open(log_csv, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert tuple(header) == LOG_COLUMNS
    ix, iy, ith = (header.index(c) for c in ("x_m", "y_m", "theta_rad"))
    out = [header + list(PLANT_LOG_COLUMNS)]
    for r in body:
        cv, cw = cut(float(r[0]), r[1]) if cut is not None else (0.0, 0.0)
        odom = (float(r[ix]) + offset[0], float(r[iy]) + offset[1],
                float(r[ith]) + offset[2])
        out.append(r + [f"{v:.6f}" for v in (*odom, cv, cw)])
    with open(log_csv, "w", encoding="utf-8", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows(out)
