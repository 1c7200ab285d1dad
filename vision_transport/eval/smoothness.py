"""How much and how jerkily something moves: sign changes with a dead band, and the pan
motion of each follower's camera from a run's ``log.csv``.

:func:`sign_changes` is the one definition of a reversal in the package: the pan
reversals of the gain studies and the command sign changes of the robustness figures
both count with it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vision_transport.eval.logs import RunLog, read_log

#: Dead band of the pan-rate reversals counted by the studies, rad/s: a pan rate inside
#: +-band counts as no motion, so a reversal is a swing from above +band to below -band
#: (or back), however long it sits in between.
PAN_REVERSAL_BAND_RADPS = 0.05


def sign_changes(x: np.ndarray, band: float = 0.0) -> int:
    """Sign changes of ``x`` (shape (T,)) outside a dead band.

    Samples with ``|x| <= band`` (and NaN) are dropped; what remains is counted where
    consecutive samples have opposite signs. So with ``band = 0.05``, ``[0.1, 0.02,
    -0.1]`` has one change and ``[0.1, -0.04, 0.1]`` none.

    Args:
        x: the series (any unit). band: dead band, same unit, >= 0.

    Returns:
        the number of sign changes.
    """
    if band < 0:
        raise ValueError("band must be >= 0")
    a = np.asarray(x, dtype=float).ravel()
    a = a[np.abs(a) > band]  # NaN compares False: dropped too
    if a.size < 2:
        return 0
    return int(np.count_nonzero(np.signbit(a[1:]) != np.signbit(a[:-1])))


def pan_rates(log: RunLog) -> tuple[np.ndarray, np.ndarray]:
    """Per-step pan rates from the logged pan angles.

    Returns:
        (dt_s (T-1,), rates (T-1, n_f) rad/s): omega_c over each step, as the pan angle
        moved (the motor integrates its rate over the step, so this is the commanded
        rate unless the pan limit stopped it).
    """
    pan = np.asarray(log["pan_rad"], dtype=float)[:, 1:]
    dt = np.diff(np.asarray(log.t_s, dtype=float))
    with np.errstate(invalid="ignore", divide="ignore"):
        return dt, np.diff(pan, axis=0) / dt[:, None]


def pan_motion(log: RunLog, band: float = PAN_REVERSAL_BAND_RADPS
               ) -> dict[str, dict[str, float]]:
    """Each follower's pan effort and reversals.

    Returns:
        ``{"1": {"pan_effort_rad": integral of |omega_c| dt (rad), "pan_reversals": sign
        changes of omega_c outside +-``band`` rad/s}, ...}``.
    """
    dt, rates = pan_rates(log)
    out = {}
    for k in range(rates.shape[1]):
        r = rates[:, k]
        ok = np.isfinite(r)
        out[str(k + 1)] = {"pan_effort_rad": float(np.sum(np.abs(r[ok]) * dt[ok])),
                           "pan_reversals": float(sign_changes(r, band))}
    return out


def run_pan_motion(run_dir: Path | str, band: float = PAN_REVERSAL_BAND_RADPS
                   ) -> dict[str, dict[str, float]]:
    """:func:`pan_motion` of the run directory's ``log.csv``."""
    return pan_motion(read_log(Path(run_dir) / "log.csv"), band)
