"""The figures of a gain study: one row per run (from summary.json and the logs), and per
point the mean and 95 % interval over seeds. Sweeps and tunes share them.

Per run (``RUN_METRICS``):

- ``tag_loss_rate``: all followers' frames without a detection / all frames;
- ``worst_follower_tag_loss_rate``: the largest follower tag-loss rate;
- ``worst_follower_tracking_error_rms_m``: the largest follower true tracking-error RMS, m;
- ``worst_follower_belief_error_rms_m``: the largest follower belief-error RMS, m (the
  last three are the ``--objective`` choices, :mod:`vision_transport.studies.objectives`);
- ``longest_tag_loss_s``: the longest loss of any follower, s;
- ``goal_reached``: 1 or 0; ``time_to_goal_s`` (NaN if missed);
- ``violations``: control steps violating any constraint, summed over constraints;
- ``final_tracking_error_m``: the largest follower's final (sensed) tracking error, m;
- ``pan_effort_rad``: integral of |omega_c| dt, mean over followers, rad;
- ``pan_reversals``: sign changes of omega_c outside +-0.05 rad/s
  (:func:`~vision_transport.eval.metrics.smoothness.sign_changes`), mean over followers;
- ``wall_time_s``.

Per point every metric gets ``_mean``, ``_lo``, ``_hi``: Student's t over seeds, except
the goal rate (Wilson's score interval of the goals reached), the bounds clipped to the
metric's range (rates to [0, 1], the others to >= 0). One seed: no interval (NaN).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vision_transport.eval.metrics.smoothness import PAN_REVERSAL_BAND_RADPS, run_pan_motion
from vision_transport.studies.batch import RunResult
from vision_transport.studies.objectives import (
    worst_belief_error,
    worst_tag_loss,
    worst_true_tracking_error,
)
from vision_transport.studies.stats import t_interval, wilson_interval

RUN_METRICS = ("tag_loss_rate", "worst_follower_tag_loss_rate",
               "worst_follower_tracking_error_rms_m", "worst_follower_belief_error_rms_m",
               "longest_tag_loss_s",
               "goal_reached", "time_to_goal_s", "violations", "final_tracking_error_m",
               "pan_effort_rad", "pan_reversals", "wall_time_s")


def _f(x: Any) -> float:
    return math.nan if x is None else float(x)


def pan_measure(summary: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    """The batch measure of gain studies: each follower's pan effort and reversals from
    the run's log.csv, and their means over followers."""
    per = run_pan_motion(run_dir, PAN_REVERSAL_BAND_RADPS)
    n = max(len(per), 1)
    return {"followers": per,
            "pan_effort_rad": sum(v["pan_effort_rad"] for v in per.values()) / n,
            "pan_reversals": sum(v["pan_reversals"] for v in per.values()) / n}


def run_metrics(result: RunResult) -> dict[str, float]:
    """The ``RUN_METRICS`` of one run (NaN where undefined)."""
    s, extra = result.summary, result.extra
    followers = list(s["followers"].values())
    return {
        "tag_loss_rate": _f(s["tag_loss_rate"]),
        "worst_follower_tag_loss_rate": worst_tag_loss(s),
        "worst_follower_tracking_error_rms_m": worst_true_tracking_error(s),
        "worst_follower_belief_error_rms_m": worst_belief_error(s),
        "longest_tag_loss_s": max(_f(f["longest_tag_loss_s"]) for f in followers),
        "goal_reached": 1.0 if s["goal_reached"] else 0.0,
        "time_to_goal_s": _f(s["time_to_goal_s"]),
        "violations": float(sum(s["constraint_violations"].values())),
        "final_tracking_error_m": max(_f(f["final_tracking_error_m"]) for f in followers),
        "pan_effort_rad": _f(extra.get("pan_effort_rad")),
        "pan_reversals": _f(extra.get("pan_reversals")),
        "wall_time_s": _f(s["wall_time_s"]),
    }


#: Physical range of each metric; interval bounds are clipped to it.
_RANGE = {m: (0.0, math.inf) for m in RUN_METRICS}
_RANGE.update({"tag_loss_rate": (0.0, 1.0), "worst_follower_tag_loss_rate": (0.0, 1.0),
               "goal_reached": (0.0, 1.0)})


def aggregate(rows: Sequence[dict[str, float]]) -> dict[str, float]:
    """Per-point mean, lower and upper 95 % bounds of every metric over ``rows`` (one
    per seed): keys ``<metric>_mean``, ``<metric>_lo``, ``<metric>_hi``, and ``n_seeds``."""
    out: dict[str, float] = {"n_seeds": float(len(rows))}
    for m in RUN_METRICS:
        values = [r[m] for r in rows]
        if m == "goal_reached":
            mean, lo, hi = wilson_interval(int(sum(values)), len(values))
        else:
            mean, lo, hi = t_interval(values)
            low, high = _RANGE[m]
            lo, hi = max(lo, low), min(hi, high)  # NaN stays NaN
        out[f"{m}_mean"], out[f"{m}_lo"], out[f"{m}_hi"] = mean, lo, hi
    return out


def feasible(point: dict[str, float]) -> bool:
    """Every seed reached the goal and no seed broke a constraint."""
    return point["goal_reached_mean"] >= 1.0 and point["violations_mean"] <= 0.0
