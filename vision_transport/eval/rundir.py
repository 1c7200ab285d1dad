"""Run directories: atomic files, streamed CSV logs, frames and the final summary.

A run directory (DESIGN.md, "A run directory") holds ``scenario.toml``, ``camera.yaml``,
``log.csv``, ``camera.csv``, ``frames/``, ``plots/`` and, written last, ``summary.json``,
whose presence means the run finished. :class:`RunWriter` keeps that promise:

- every file is written atomically (a temporary file in the same folder, then
  :func:`os.replace`), so nothing half-written ever appears under a final name;
- ``log.csv``, ``camera.csv`` and ``timing.csv`` are streamed to ``<name>.partial`` and
  renamed to their final names only by :meth:`RunWriter.finish`;
- when a run starts in a folder that holds an earlier run, the earlier ``summary.json``
  is removed first (so the folder never claims to be finished while it is being
  rewritten), then the earlier run's logs, frames and plots;
- when the ``with`` block raises, the partial files, any log this writer already renamed
  and any summary it wrote are removed, so a failed run never leaves ``summary.json``
  or a final CSV behind.

Number formatting is fixed (``.6f`` for poses, velocities and distances, ``.3f`` for
wall-clock timings, ``inf``/``-inf`` for infinities, the empty string for a missing value
or NaN, no negative zero), so the same rows always give the same bytes.

Determinism and wall-clock timing (an extension of DESIGN.md):
    ``camera.csv`` carries the DESIGN columns ``render_ms`` and ``detect_ms``, but wall
    time differs from one run to the next, so a file holding it cannot be byte-identical
    across two runs with the same seed. Every frame's timings are therefore *always*
    written to a separate ``timing.csv`` (:data:`TIMING_COLUMNS`, which is explicitly
    outside the determinism contract), and the two timing columns of ``camera.csv`` are
    filled only when ``record_timing=True`` (the default, so a user reading
    ``camera.csv`` sees them). With ``record_timing=False`` those two columns are left
    empty and ``log.csv`` and ``camera.csv`` are byte-identical for the same scenario and
    seed; the determinism test runs that way. The summary's ``perception_ms`` comes from
    ``timing.csv``, so it does not depend on the switch.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import tempfile
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any, TextIO

import numpy as np

DESIGN_LOG_COLUMNS: tuple[str, ...] = (
    "t_s", "robot", "x_m", "y_m", "theta_rad", "v_mps", "omega_radps", "process", "beta",
    "rho_o_m", "rho_l_m", "xe_m", "ye_m", "thetae_rad", "pan_rad",
)
"""The columns DESIGN.md requires of ``log.csv``, in order."""

EXTRA_LOG_COLUMNS: tuple[str, ...] = (
    "v_o_mps", "omega_o_radps", "true_xe_m", "true_ye_m", "true_thetae_rad",
)
"""Extension columns after the DESIGN ones: Algorithm 3's constraint velocities v_i^o and
omega_i^o (the paper's Fig. 5), and the tracking errors computed from ground truth (the
leader's true path and the true relative pose), beside ``xe_m``/``ye_m``/``thetae_rad``,
which are the follower's own errors from what it sensed."""

LOG_COLUMNS: tuple[str, ...] = DESIGN_LOG_COLUMNS + EXTRA_LOG_COLUMNS
"""Columns of ``log.csv``, in order."""

CAMERA_COLUMNS: tuple[str, ...] = (
    "t_s", "follower", "frame", "detected", "tag_id", "est_x_m", "est_y_m", "est_theta_rad",
    "true_x_m", "true_y_m", "true_theta_rad", "pan_rad", "delta_rad", "omega_cam_radps",
    "render_ms", "detect_ms",
)
"""Columns of ``camera.csv``, in order (DESIGN.md)."""

CAMERA_TIMING_COLUMNS: tuple[str, ...] = ("render_ms", "detect_ms")
"""The wall-clock columns of ``camera.csv``; empty when ``record_timing=False``."""

TIMING_COLUMNS: tuple[str, ...] = ("t_s", "follower", "frame", "render_ms", "detect_ms",
                                   "pnp_ms")
"""Columns of ``timing.csv`` (extension): per-frame wall times, ms; never deterministic."""

PROCESSES: tuple[str, ...] = ("normal", "transition", "preservation", "leader")
"""Valid values of the ``process`` column of ``log.csv``."""

LOG_NAME = "log.csv"
CAMERA_NAME = "camera.csv"
TIMING_NAME = "timing.csv"
SUMMARY_NAME = "summary.json"
SCENARIO_NAME = "scenario.toml"
CAMERA_YAML_NAME = "camera.yaml"
PARTIAL_SUFFIX = ".partial"

# Columns written with fewer digits because they are wall-clock milliseconds.
_MS_COLUMNS = frozenset({"render_ms", "detect_ms", "pnp_ms"})
# Columns holding integers (1-based follower number, frame counter, tag id, 0/1 flag).
_INT_COLUMNS = frozenset({"follower", "frame", "tag_id", "detected"})
# Columns holding text.
_TEXT_COLUMNS = frozenset({"robot", "process"})
_FRAME_RE = re.compile(r"^f\d+_\d+\.png$")


# ---------------------------------------------------------------------------------------
# Atomic files


def atomic_write_bytes(path: Path | str, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically.

    The bytes go to a temporary file in the same folder (same file system, so the rename
    is atomic), are flushed and fsynced, and the file is renamed over ``path`` with
    :func:`os.replace`. A reader sees either the old file, no file, or the whole new one.

    Returns:
        ``path`` as a :class:`Path`.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: Path | str, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends kept as given) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


# ---------------------------------------------------------------------------------------
# Formatting


def format_float(value: Any, digits: int = 6) -> str:
    """Fixed-point text of a number: ``""`` for None/NaN, ``inf``/``-inf``, no ``-0``."""
    if value is None:
        return ""
    x = float(value)
    if math.isnan(x):
        return ""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    text = f"{x:.{digits}f}"
    # -0.000000 and 0.000000 must be the same bytes: the sign of a rounded zero is noise.
    if text.startswith("-") and not text.strip("-0."):
        text = text[1:]
    return text


def format_cell(column: str, value: Any) -> str:
    """Text of one CSV cell of ``column`` (see the module docstring for the rules)."""
    if value is None:
        return ""
    if column in _TEXT_COLUMNS:
        return str(value)
    if column in _INT_COLUMNS:
        if isinstance(value, bool | np.bool_):
            return "1" if value else "0"
        if isinstance(value, float) and math.isnan(value):
            return ""
        return str(int(value))
    if column in _MS_COLUMNS:
        return format_float(value, 3)
    return format_float(value, 6)


def _format_row(columns: tuple[str, ...], values: Mapping[str, Any], what: str) -> str:
    unknown = set(values) - set(columns)
    if unknown:
        raise ValueError(f"{what}: unknown column(s) {sorted(unknown)}; valid: {list(columns)}")
    return ",".join(format_cell(c, values.get(c)) for c in columns) + "\n"


def format_log_row(values: Mapping[str, Any]) -> str:
    """One ``log.csv`` line (with ``\\n``); missing columns are empty.

    Raises:
        ValueError: an unknown column, a missing ``t_s``/``robot``, or a bad ``process``.
    """
    if values.get("t_s") is None or not values.get("robot"):
        raise ValueError("log row: t_s and robot are required")
    process = values.get("process")
    if process is not None and process not in PROCESSES:
        raise ValueError(f"log row: process {process!r} is not one of {PROCESSES}")
    return _format_row(LOG_COLUMNS, values, "log row")


def format_camera_row(values: Mapping[str, Any], record_timing: bool = True) -> str:
    """One ``camera.csv`` line; the timing columns are blanked unless ``record_timing``."""
    if values.get("t_s") is None or values.get("follower") is None:
        raise ValueError("camera row: t_s and follower are required")
    if not record_timing:
        values = {k: v for k, v in values.items() if k not in CAMERA_TIMING_COLUMNS}
    return _format_row(CAMERA_COLUMNS, values, "camera row")


# ---------------------------------------------------------------------------------------
# The run directory writer


class RunWriter:
    """Writes one run directory; use as a context manager.

    Typical use by the runner::

        with RunWriter(out_dir, record_timing=True) as rw:
            rw.write_scenario(dump_toml(scenario))
            rw.write_text("camera.yaml", yaml_text)
            for each step: rw.log_row(t_s=..., robot="leader", x_m=..., ...)
            for each frame: rw.camera_row(t_s=..., follower=1, frame=k, detected=True, ...,
                                          render_ms=..., detect_ms=..., pnp_ms=...)
                            rw.save_frame(1, k, rgb)      # when asked for
            rw.finish()                                   # logs get their final names
            summary = summarize(rw.run_dir, scenario, extra)
            make_plots(rw.run_dir, scenario)
            rw.write_summary(summary)                     # last

    Args:
        run_dir: the run directory; created (with parents) if missing.
        record_timing: fill ``camera.csv``'s ``render_ms``/``detect_ms`` with the measured
            wall times (True) or leave them empty so the file is byte-identical for the
            same seed (False). ``timing.csv`` is written either way.
        clean: remove a previous run's files (summary first, then logs, ``scenario.toml``,
            ``camera.yaml``, ``frames/f*_*.png``, ``plots/*.png``) on entry. Only files
            with these names are touched; anything else in the folder is left alone.
    """

    def __init__(self, run_dir: Path | str, *, record_timing: bool = True,
                 clean: bool = True) -> None:
        self.run_dir = Path(run_dir)
        self.record_timing = record_timing
        self.clean = clean
        self.frames_dir = self.run_dir / "frames"
        self.plots_dir = self.run_dir / "plots"
        self._files: dict[str, TextIO] = {}
        self._finished = False
        self._summary_written = False
        self._entered = False

    # -- lifecycle ----------------------------------------------------------------------

    def __enter__(self) -> RunWriter:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        # The stale summary goes first: from here on the folder does not claim to hold a
        # finished run, whatever happens next.
        self._unlink(self.run_dir / SUMMARY_NAME)
        if self.clean:
            self._remove_previous_run()
        for name, header in ((LOG_NAME, LOG_COLUMNS), (CAMERA_NAME, CAMERA_COLUMNS),
                             (TIMING_NAME, TIMING_COLUMNS)):
            fh = open(self._partial(name), "w", encoding="utf-8", newline="")  # noqa: SIM115
            fh.write(",".join(header) + "\n")
            self._files[name] = fh
        self._entered = True
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            if not self._finished:
                self.finish()
            return
        self._abort()

    def finish(self) -> None:
        """Close the streamed logs and give them their final names (idempotent)."""
        self._require_open()
        if self._finished:
            return
        for name, fh in self._files.items():
            fh.flush()
            os.fsync(fh.fileno())
            fh.close()
            os.replace(self._partial(name), self.run_dir / name)
        self._files.clear()
        self._finished = True

    def write_summary(self, summary: Mapping[str, Any]) -> Path:
        """Write ``summary.json`` atomically; call it last. Calls :meth:`finish` if needed.

        Non-finite floats become ``null`` (strict JSON has no NaN/Infinity); keys keep the
        order given, indent 2, trailing newline.
        """
        self._require_open()
        if not self._finished:
            self.finish()
        text = json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n"
        path = atomic_write_text(self.run_dir / SUMMARY_NAME, text)
        self._summary_written = True
        return path

    # -- rows -----------------------------------------------------------------------------

    def log_row(self, **values: Any) -> None:
        """Append one ``log.csv`` row (columns :data:`LOG_COLUMNS`; missing ones empty).

        ``robot`` is ``"leader"`` or ``"f1"``, ``"f2"``, ...; ``process`` one of
        :data:`PROCESSES`. Floats in SI units as named by the column.
        """
        self._stream(LOG_NAME).write(format_log_row(values))

    def camera_row(self, **values: Any) -> None:
        """Append one ``camera.csv`` row, and its wall times to ``timing.csv``.

        Columns :data:`CAMERA_COLUMNS` plus the optional ``pnp_ms`` (timing.csv only).
        ``follower`` is the 1-based follower number (int), ``frame`` that follower's frame
        counter, ``detected`` a bool (written 1/0); ``tag_id`` and the ``est_*`` values
        are None when nothing was detected.
        """
        pnp_ms = values.pop("pnp_ms", None)
        self._stream(CAMERA_NAME).write(format_camera_row(values, self.record_timing))
        timing = {"t_s": values["t_s"], "follower": values["follower"],
                  "frame": values.get("frame"), "render_ms": values.get("render_ms"),
                  "detect_ms": values.get("detect_ms"), "pnp_ms": pnp_ms}
        self._stream(TIMING_NAME).write(_format_row(TIMING_COLUMNS, timing, "timing row"))

    # -- other files ----------------------------------------------------------------------

    def write_text(self, name: str, text: str) -> Path:
        """Write ``run_dir/name`` atomically (e.g. ``camera.yaml``)."""
        self._require_open()
        target = self.run_dir / name
        target.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write_text(target, text)

    def write_scenario(self, toml_text: str) -> Path:
        """Write ``scenario.toml`` (the fully resolved scenario text) atomically."""
        return self.write_text(SCENARIO_NAME, toml_text)

    def frame_path(self, follower: int, frame: int) -> Path:
        """``frames/f<follower>_<frame:06d>.png``."""
        return self.frames_dir / f"f{int(follower)}_{int(frame):06d}.png"

    def save_frame(self, follower: int, frame: int, rgb: np.ndarray) -> Path:
        """Save a raw RGB frame (uint8, shape (H, W, 3)) as PNG, atomically.

        Raises:
            ValueError: wrong shape or dtype, or the PNG encoder failed.
        """
        self._require_open()
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"frame must be uint8 (H, W, 3), got {rgb.dtype} {rgb.shape}")
        import cv2  # imported here: the writer is usable for logs without OpenCV

        ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[:, :, ::-1]))
        if not ok:
            raise ValueError("cv2.imencode failed to encode the frame as PNG")
        self.frames_dir.mkdir(parents=True, exist_ok=True)
        return atomic_write_bytes(self.frame_path(follower, frame), buf.tobytes())

    # -- internals --------------------------------------------------------------------------

    def _partial(self, name: str) -> Path:
        return self.run_dir / (name + PARTIAL_SUFFIX)

    def _require_open(self) -> None:
        if not self._entered:
            raise RuntimeError("RunWriter must be used as a context manager")

    def _stream(self, name: str) -> TextIO:
        self._require_open()
        if self._finished:
            raise RuntimeError("RunWriter.finish() was called; no more rows can be written")
        return self._files[name]

    @staticmethod
    def _unlink(path: Path) -> None:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()

    def _remove_previous_run(self) -> None:
        for name in (LOG_NAME, CAMERA_NAME, TIMING_NAME):
            self._unlink(self.run_dir / name)
            self._unlink(self._partial(name))
        self._unlink(self.run_dir / SCENARIO_NAME)
        self._unlink(self.run_dir / CAMERA_YAML_NAME)
        if self.frames_dir.is_dir():
            for p in self.frames_dir.iterdir():
                if _FRAME_RE.match(p.name):
                    self._unlink(p)
        if self.plots_dir.is_dir():
            for p in self.plots_dir.glob("*.png"):
                self._unlink(p)

    def _abort(self) -> None:
        """Undo a failed run: no partial or final logs, no summary."""
        for fh in self._files.values():
            with contextlib.suppress(OSError):
                fh.close()
        self._files.clear()
        for name in (LOG_NAME, CAMERA_NAME, TIMING_NAME):
            self._unlink(self._partial(name))
            if self._finished:
                self._unlink(self.run_dir / name)
        if self._summary_written:
            self._unlink(self.run_dir / SUMMARY_NAME)
        self._finished = True  # nothing more may be written


def json_safe(obj: Any) -> Any:
    """Plain JSON data: numpy scalars/arrays to Python, non-finite floats to None."""
    if isinstance(obj, Mapping):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | np.ndarray):
        return [json_safe(v) for v in obj]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


__all__ = [
    "CAMERA_COLUMNS", "CAMERA_TIMING_COLUMNS", "DESIGN_LOG_COLUMNS", "EXTRA_LOG_COLUMNS",
    "LOG_COLUMNS", "PROCESSES", "TIMING_COLUMNS",
    "RunWriter", "atomic_write_bytes", "atomic_write_text", "format_camera_row",
    "format_cell", "format_float", "format_log_row", "json_safe",
]
