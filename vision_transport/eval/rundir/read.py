"""Reading a run directory's CSV logs back (csv + numpy), by the columns of
:mod:`vision_transport.eval.rundir.schema`: the reader of what
:class:`~vision_transport.eval.rundir.writer.RunWriter` wrote.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vision_transport.eval.rundir.schema import (
    LEADER_ROBOT,
    PERSON_ROBOT_PREFIX,
    follower_number,
    read_as_text,
    robot_name,
)


def read_csv_columns(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV file written by :class:`~vision_transport.eval.rundir.writer.RunWriter`.

    Text columns (``robot``, ``process``, ``follower``: see
    :func:`~vision_transport.eval.rundir.schema.read_as_text`) come back as ``str`` arrays, all
    others as float64 with NaN for empty cells (``inf`` parses as infinity).

    Returns:
        column name -> array of shape (rows,).
    """
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise ValueError(f"{path}: empty file (no header)")
        rows = [r for r in reader if r]
    out: dict[str, np.ndarray] = {}
    for k, name in enumerate(header):
        cells = [r[k] if k < len(r) else "" for r in rows]
        if read_as_text(name):
            out[name] = np.array(cells, dtype=str)
        else:
            out[name] = np.array([float(c) if c else math.nan for c in cells], dtype=float)
    return out


@dataclass(frozen=True)
class RunLog:
    """``log.csv`` arranged per step and robot.

    Robot index 0 is the leader, index k the follower ``fk``. Every array has shape
    (T, n + 1) (T logged steps); cells a robot did not log are NaN (``""`` for process).

    Attributes:
        t_s: step times, s, shape (T,), in log order.
        robots: robot names, ``("leader", "f1", ...)``.
        columns: column name -> (T, n + 1) array (float, or str for ``process``).
        people: (T, K, 4) the people's x, y, heading and speed (``[[people]]``; K = 0
            without), m, rad, m/s.
    """

    t_s: np.ndarray
    robots: tuple[str, ...]
    columns: dict[str, np.ndarray]
    people: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0, 4)))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def xy(self) -> np.ndarray:
        """Truth positions, m, shape (T, n + 1, 2)."""
        return np.stack((self.columns["x_m"], self.columns["y_m"]), axis=-1)


def read_log(path: Path, n_followers: int | None = None) -> RunLog:
    """Read ``log.csv`` into a :class:`RunLog` (rows grouped by their ``t_s`` text).

    Args:
        path: the ``log.csv`` file.
        n_followers: followers to expect; default: the highest ``fk`` in the file.
    """
    cols = read_csv_columns(path)
    robot = cols["robot"]
    person = np.array([str(r).startswith(PERSON_ROBOT_PREFIX) for r in robot], dtype=bool)
    numbers = np.array([-1 if is_person else 0 if r == LEADER_ROBOT else follower_number(r)
                        for r, is_person in zip(robot, person, strict=True)], dtype=int)
    n = int(numbers.max(initial=0)) if n_followers is None else int(n_followers)
    # Group by time value; the writer formats t_s with fixed digits, so equal times are
    # equal floats after parsing.
    t_all = cols["t_s"]
    times, step = np.unique(t_all, return_inverse=True)
    T, R = times.shape[0], n + 1
    keep = (numbers <= n) & (numbers >= 0)
    out: dict[str, np.ndarray] = {}
    for name, values in cols.items():
        if name in ("t_s", "robot"):
            continue
        if read_as_text(name):
            arr = np.full((T, R), "", dtype=values.dtype if values.size else "<U12")
        else:
            arr = np.full((T, R), math.nan)
        arr[step[keep], numbers[keep]] = values[keep]
        out[name] = arr
    names = tuple(robot_name(k) for k in range(n + 1))
    return RunLog(t_s=times, robots=names, columns=out,
                  people=_people(cols, person, step, T))


def _people(cols: dict[str, np.ndarray], person: np.ndarray, step: np.ndarray, T: int
            ) -> np.ndarray:
    """(T, K, 4) the people's rows of log.csv: x, y, heading, speed (NaN where absent)."""
    numbers = [int(str(r)[len(PERSON_ROBOT_PREFIX):]) for r in cols["robot"][person]]
    out = np.full((T, max(numbers, default=0), 4), math.nan)
    for row, number in zip(np.flatnonzero(person), numbers, strict=True):
        k = number - 1  # person<k> is column k - 1, whether or not the others logged
        out[step[row], k] = [cols[c][row] for c in ("x_m", "y_m", "theta_rad", "v_mps")]
    return out


def read_camera(path: Path) -> dict[str, np.ndarray]:
    """Read ``camera.csv``; ``follower`` becomes an int array (1-based), others float."""
    cols = read_csv_columns(path)
    cols["follower"] = np.array([follower_number(f) for f in cols["follower"]], dtype=int)
    return cols


def read_belief(path: Path) -> dict[str, np.ndarray]:
    """Read ``belief.csv`` (:data:`~vision_transport.eval.rundir.schema.BELIEF_CSV_COLUMNS`);
    ``follower`` becomes an int array (1-based), the others float (NaN for empty, ``inf``
    for a ``lost_for_s`` before the first measurement)."""
    return read_camera(path)


__all__ = ["RunLog", "read_belief", "read_camera", "read_csv_columns", "read_log"]
