"""The schema of a run directory's logs: file names, column orders, cell formats.

One module names the columns of ``log.csv``, ``camera.csv`` and ``timing.csv`` (DESIGN.md,
"A run directory" and "Extensions already in the code"), and how each column's cells
are written and read back. The writer (:mod:`vision_transport.eval.rundir.writer`), the reader
(:mod:`vision_transport.eval.rundir.read`), the metrics and the plots all take them from here.

Cell formats (:func:`column_format`):

- :data:`TEXT`: written as given, read back as text (``robot``, ``process``);
- :data:`INT`: integers, bools as ``1``/``0`` (``follower``, ``frame``, ``tag_id``,
  ``detected``);
- :data:`MS`: wall-clock milliseconds, :data:`MS_DIGITS` decimals;
- :data:`COV`: covariances (``belief.csv``), :data:`COV_DIGITS` decimals;
- :data:`FLOAT`: everything else, :data:`FLOAT_DIGITS` decimals.

The columns that name a robot (:data:`ROBOT_COLUMNS`: ``robot`` holds ``leader``/``f1``...,
``follower`` the 1-based follower number) are read back as text and turned into numbers
with :func:`follower_number`.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from vision_transport.control.leader import PROCESS_LEADER
from vision_transport.control.preservation import PROCESSES

# ---------------------------------------------------------------------------------------
# File names

LOG_NAME = "log.csv"
CAMERA_NAME = "camera.csv"
TIMING_NAME = "timing.csv"
COLLISIONS_NAME = "collisions.csv"
FAULTS_NAME = "faults.csv"
SUMMARY_NAME = "summary.json"
SCENARIO_NAME = "scenario.toml"
CAMERA_YAML_NAME = "camera.yaml"
SENSING_CSV_NAME = "sensing.csv"
SENSING_JSON_NAME = "sensing.json"

# ---------------------------------------------------------------------------------------
# log.csv

DESIGN_LOG_COLUMNS: tuple[str, ...] = (
    "t_s", "robot", "x_m", "y_m", "theta_rad", "v_mps", "omega_radps", "process", "beta",
    "rho_o_m", "rho_l_m", "xe_m", "ye_m", "thetae_rad", "pan_rad",
)
"""The columns DESIGN.md requires of ``log.csv``, in order."""

TRACKING_ERROR_COLUMNS: tuple[str, ...] = ("xe_m", "ye_m", "thetae_rad")
"""The follower's own tracking errors (from what it sensed), among the DESIGN columns."""

CONSTRAINT_VELOCITY_COLUMNS: tuple[str, ...] = ("v_o_mps", "omega_o_radps")
"""Extension: Algorithm 3's constraint velocities v_i^o and omega_i^o (the paper's Fig. 5)."""

TRUE_TRACKING_ERROR_COLUMNS: tuple[str, ...] = tuple(
    f"true_{c}" for c in TRACKING_ERROR_COLUMNS)
"""Extension: the tracking errors computed from ground truth (the leader's true path and
the true relative pose), beside :data:`TRACKING_ERROR_COLUMNS`."""

BELIEF_COLUMNS: tuple[str, ...] = ("belief_sigma_m", "searching", "trusted")
"""Extension: the follower's belief of the leader: its 1-sigma position uncertainty (m),
whether the camera was searching for a lost tag, and whether the belief was trusted
(``[estimator]``); empty on the leader's rows."""

LEADER_WAIT_COLUMNS: tuple[str, ...] = ("leader_wait",)
"""Extension: the factor w in [0, 1] the leader scaled Algorithm 1's velocities by to
wait for a lagging follower (1: no wait; :func:`vision_transport.control.formation_wait.
formation_wait`), times ``estimator.untrusted_scale`` while a follower's share says it is
unsure of the leader (``leader.slow_with_followers``); empty on the followers' rows."""

EXTRA_LOG_COLUMNS: tuple[str, ...] = (CONSTRAINT_VELOCITY_COLUMNS + TRUE_TRACKING_ERROR_COLUMNS
                                      + BELIEF_COLUMNS + LEADER_WAIT_COLUMNS)
"""Extension columns of ``log.csv``, after the DESIGN ones."""

LOG_COLUMNS: tuple[str, ...] = DESIGN_LOG_COLUMNS + EXTRA_LOG_COLUMNS
"""Columns of ``log.csv``, in order (with the ideal plant)."""

PLANT_LOG_COLUMNS: tuple[str, ...] = ("odom_x_m", "odom_y_m", "odom_theta_rad", "cut_v_mps",
                                      "cut_omega_radps")
"""Extension, with a drive plant only (``[plant] model = "diff_drive"``), after every other
column: the robot's own pose estimate in G (the leader's, fused with its absolute fixes
where ``plant.leader_fix`` says; a follower's wheel odometry dead-reckoned from its true
start pose), m and rad, and how much of its command the wheels' speed limit cut,
|commanded - achievable| in v (m/s) and omega (rad/s). With the ideal plant these columns
are absent, so its logs keep their bytes."""

PLANT_LOG_FILE_COLUMNS: tuple[str, ...] = LOG_COLUMNS + PLANT_LOG_COLUMNS
"""Columns of ``log.csv`` with a drive plant, in order."""


def log_columns(drive_plant: bool) -> tuple[str, ...]:
    """``log.csv``'s columns: :data:`LOG_COLUMNS`, plus :data:`PLANT_LOG_COLUMNS` with a
    drive plant."""
    return PLANT_LOG_FILE_COLUMNS if drive_plant else LOG_COLUMNS

LEADER_ROBOT = "leader"
"""The ``robot`` value of the leader's rows; follower k's rows say :func:`robot_name` (k)."""

LOG_PROCESSES: tuple[str, ...] = (*PROCESSES, PROCESS_LEADER)
"""Valid values of the ``process`` column: a follower's Algorithm 3 process, or the
leader's; the names are the control package's."""

# ---------------------------------------------------------------------------------------
# camera.csv and timing.csv

CAMERA_COLUMNS: tuple[str, ...] = (
    "t_s", "follower", "frame", "detected", "tag_id", "est_x_m", "est_y_m", "est_theta_rad",
    "true_x_m", "true_y_m", "true_theta_rad", "pan_rad", "delta_rad", "omega_cam_radps",
    "render_ms", "detect_ms", "window_px", "fallback", "loss_cause",
)
"""Columns of ``camera.csv``, in order: DESIGN.md's, then the extension ``window_px``
(pixels of the window rendered first, w x h; 0 for a full frame) and ``fallback`` (1 when
that window missed and the same exposure was rendered and detected in full) and
``loss_cause`` (why a frame without a detection lost the tag, from ground truth:
:data:`vision_transport.eval.metrics.loss_causes.LOSS_CAUSES`; empty where the tag was
detected)."""

CAMERA_TIMING_COLUMNS: tuple[str, ...] = ("render_ms", "detect_ms")
"""The wall-clock columns of ``camera.csv``; empty when the writer does not record timing."""

TIMING_COLUMNS: tuple[str, ...] = ("t_s", "follower", "frame", "render_ms", "detect_ms",
                                   "pnp_ms", "noise_ms", "window_px", "fallback",
                                   "rendered_px")
"""Columns of ``timing.csv`` (extension): per-frame wall times, ms, never deterministic;
``window_px`` and ``fallback`` as in camera.csv, and ``rendered_px``, the pixels this
exposure's renders drew (a full frame culled to where a tag can appear,
``Frame.culled``, counts only what was drawn)."""

# ---------------------------------------------------------------------------------------
# collisions.csv

COLLISION_COLUMNS: tuple[str, ...] = ("t_s", "robot", "other", "distance_m", "by_person")
"""Columns of ``collisions.csv`` (extension), one row per collision event (the onset of a
contact, :class:`~vision_transport.records.CollisionEvent`): ``robot`` ``leader``/``f1``...
(of a robot pair, the lower index), ``other`` ``obstacle:<k>`` (k indexes the scenario's
obstacles), a robot name or ``person<k>`` (``[[people]]``, 1-based), ``distance_m`` the
closest distance at the onset (negative: overlap), ``by_person`` 1 where a person walked
into a robot that was not closing on it (not the robot's collision)."""

PERSON_ROBOT_PREFIX = "person"
"""``log.csv`` rows of the people (``[[people]]``) say ``robot = person1``, ``person2``,
...: ``x_m``, ``y_m``, ``theta_rad`` (the way they walk) and ``v_mps`` (0 while they stand),
the other columns empty. :func:`~vision_transport.eval.rundir.read.read_log` keeps them
apart from the robots' (``RunLog.people``)."""

# ---------------------------------------------------------------------------------------
# faults.csv

FAULT_COLUMNS: tuple[str, ...] = ("t_s", "fault", "target", "event", "count")
"""Columns of ``faults.csv`` (extension), one row per :class:`~vision_transport.records.
FaultEvent`: ``fault`` its name, ``target`` the robot (or ``sender->receiver`` link of a
lost message), ``event`` ``start``/``end`` of an interval fault or ``event``, ``count``
beams, frames or messages affected. Header only when ``[faults]`` did nothing."""

# ---------------------------------------------------------------------------------------
# belief.csv

BELIEF_NAME = "belief.csv"

BELIEF_CSV_COLUMNS: tuple[str, ...] = (
    "t_s", "follower", "belief_x_m", "belief_y_m", "P_xx_m2", "P_xy_m2", "P_yy_m2",
    "true_x_m", "true_y_m", "lost_for_s", "trusted", "searching", "leader_sigma_m")
"""Columns of ``belief.csv`` (extension), one row per control step per follower: the
mean of its belief of the leader's position in its body frame (m, after the step's
estimator update; empty without a belief), the position block of the belief's covariance
(m^2, :data:`COV` cells), the true leader position in that frame (m), the time since the
estimator's last fused measurement (s, ``inf`` before the first), whether the belief was
trusted, whether the camera was searching, and the leader's own position 1-sigma as its
newest broadcast heard said (m; 0 with the ideal plant)."""

STREAMED_FILES: Mapping[str, tuple[str, ...]] = MappingProxyType({
    LOG_NAME: LOG_COLUMNS, CAMERA_NAME: CAMERA_COLUMNS, TIMING_NAME: TIMING_COLUMNS,
    COLLISIONS_NAME: COLLISION_COLUMNS, FAULTS_NAME: FAULT_COLUMNS,
    BELIEF_NAME: BELIEF_CSV_COLUMNS})
"""The CSV logs a run streams, file name -> columns, in the order they are opened."""

# ---------------------------------------------------------------------------------------
# sensing.csv (``vision-transport sensing-check``)

SENSING_COLUMNS: tuple[str, ...] = (
    "pose", "range_m", "tilt_deg", "bearing_deg", "pan_rad", "true_x_m", "true_y_m",
    "true_theta_rad", "detected", "tag_id", "est_x_m", "est_y_m", "est_theta_rad",
    "position_error_m", "heading_error_deg", "corner_rms_px", "reprojection_px",
    "render_ms", "detect_ms", "pnp_ms",
)
"""Columns of the sensing check's ``sensing.csv``, one row per leader pose, in order."""

# ---------------------------------------------------------------------------------------
# Cell formats

TEXT = "text"
INT = "int"
MS = "ms"
FLOAT = "float"
FLOAT_DIGITS = 6
"""Decimals of a :data:`FLOAT` cell (poses, velocities, distances)."""
MS_DIGITS = 3
"""Decimals of an :data:`MS` cell (wall-clock milliseconds)."""
COV = "cov"
COV_DIGITS = 10
"""Decimals of a :data:`COV` cell (a covariance, m^2: 1e-4 m^2 keeps six digits)."""

COLUMN_FORMATS: Mapping[str, str] = MappingProxyType({
    "robot": TEXT, "process": TEXT, "other": TEXT, "loss_cause": TEXT, "fault": TEXT,
    "target": TEXT, "event": TEXT, "count": INT, "by_person": INT,
    "follower": INT, "frame": INT, "tag_id": INT, "detected": INT, "window_px": INT,
    "rendered_px": INT,
    "fallback": INT, "searching": INT, "trusted": INT, "render_ms": MS, "detect_ms": MS,
    "pnp_ms": MS, "noise_ms": MS,
    "P_xx_m2": COV, "P_xy_m2": COV, "P_yy_m2": COV,
})
"""Format of every run-log column that is not :data:`FLOAT`."""

ROBOT_COLUMNS = frozenset({"robot", "follower"})
"""Columns that name a robot; read back as text (``leader``, ``f2`` or ``2``)."""


#: ``run --record``'s folder inside a run directory, and its files.
RECORD_DIR = "record"
FRAMES_CSV = "frames.csv"
SCANS_NAME = "scans.npz"
META_NAME = "meta.json"
#: A recorded frame's file name (``record/frames/f<i>_<frame:06d>.jpg``).
RECORD_FRAME_RE = r"^f\d+_\d{6}\.jpg$"


def column_format(column: str) -> str:
    """:data:`TEXT`, :data:`INT`, :data:`MS` or :data:`FLOAT` (the default) for a column."""
    return COLUMN_FORMATS.get(column, FLOAT)


def read_as_text(column: str) -> bool:
    """Whether a reader keeps ``column``'s cells as text (else float, NaN for empty)."""
    return column in ROBOT_COLUMNS or column_format(column) == TEXT


def robot_name(index: int) -> str:
    """``robot`` value of robot index ``index``: 0 -> ``leader``, k -> ``fk``."""
    return LEADER_ROBOT if index == 0 else f"f{int(index)}"


def follower_number(text: str) -> int:
    """``"f2"`` or ``"2"`` -> 2."""
    return int(text[1:]) if text[:1] in ("f", "F") else int(float(text))


__all__ = [
    "BELIEF_CSV_COLUMNS", "BELIEF_NAME", "COV", "COV_DIGITS",
    "COLLISIONS_NAME", "COLLISION_COLUMNS", "FAULTS_NAME", "FAULT_COLUMNS",
    "CAMERA_COLUMNS", "CAMERA_NAME", "CAMERA_TIMING_COLUMNS", "CAMERA_YAML_NAME",
    "COLUMN_FORMATS", "CONSTRAINT_VELOCITY_COLUMNS", "DESIGN_LOG_COLUMNS",
    "EXTRA_LOG_COLUMNS", "FLOAT", "FLOAT_DIGITS", "INT", "LEADER_ROBOT", "LOG_COLUMNS",
    "LOG_NAME", "LOG_PROCESSES", "MS", "MS_DIGITS", "PERSON_ROBOT_PREFIX", "PLANT_LOG_COLUMNS",
    "PLANT_LOG_FILE_COLUMNS", "ROBOT_COLUMNS", "SCENARIO_NAME",
    "SENSING_COLUMNS", "SENSING_CSV_NAME", "SENSING_JSON_NAME", "STREAMED_FILES",
    "SUMMARY_NAME", "TEXT",
    "TIMING_COLUMNS", "TIMING_NAME", "TRACKING_ERROR_COLUMNS",
    "TRUE_TRACKING_ERROR_COLUMNS", "column_format", "follower_number", "log_columns",
    "read_as_text", "robot_name",
]
