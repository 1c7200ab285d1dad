"""What a gain study minimises (``--objective`` of ``sweep`` and ``tune``), computed from
each run's ``summary.json`` alone, so a study resumed with another objective recomputes
every figure from its stored runs instead of running them again.

- ``tag-loss``: the worst follower's tag-loss rate (frames without a detection / frames,
  in [0, 1], shown in %): what the camera loop was first tuned on. It counts every lost
  frame the same, whether the loss costs the follower anything or not.
- ``tracking`` (the default): the worst follower's *true* tracking-error RMS, m
  (``true_tracking_error_rms_m`` of :mod:`vision_transport.eval.metrics.summary`:
  ``sqrt(xe^2 + ye^2)`` of the ground-truth errors from the follower's desired pose,
  the x_e, y_e of the paper's normal tracking process, Section IV-A). What the payload
  feels: a lost tag costs exactly as much as the follower drifts while it dead-reckons
  the leader, which the ideal plant makes cheap and the ``diff_drive`` plant does not.
- ``belief``: the worst follower's ``belief_error_rms_m``, m
  (:mod:`vision_transport.eval.metrics.belief`): how far the follower's estimate of the
  leader is from the truth, the estimator's share of the tracking error.

"Worst follower" is the largest per-follower value of one run; a run where a follower
has no value (null in ``summary.json``) has none (NaN). The feasibility rule of the
studies (goal reached on every seed, no constraint violated) is the same for every
objective.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from vision_transport.errors import ConfigError


def _worst(summary: Mapping[str, Any], key: str) -> float:
    """The largest of the followers' ``key`` in ``summary``; NaN when a follower has no
    value for it (or there is no follower)."""
    values = []
    for follower in summary.get("followers", {}).values():
        v = follower.get(key)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return math.nan
        values.append(float(v))
    return max(values) if values else math.nan


def worst_tag_loss(summary: Mapping[str, Any]) -> float:
    """The worst follower's tag-loss rate, in [0, 1] (NaN without camera frames)."""
    return _worst(summary, "tag_loss_rate")


def worst_true_tracking_error(summary: Mapping[str, Any]) -> float:
    """The worst follower's ground-truth tracking-error RMS, m."""
    return _worst(summary, "true_tracking_error_rms_m")


def worst_belief_error(summary: Mapping[str, Any]) -> float:
    """The worst follower's belief-error RMS (belief of the leader vs the truth), m."""
    return _worst(summary, "belief_error_rms_m")


@dataclass(frozen=True)
class Objective:
    """One ``--objective``: its per-run figure and how tables and plots show it.

    Attributes:
        name: the ``--objective`` value.
        metric: its per-run figure in :data:`~vision_transport.studies.figures.RUN_METRICS`
            (a point's objective is ``<metric>_mean``, the mean over seeds).
        summary_key: the per-follower key of ``summary.json`` it is computed from.
        label: what it is, for titles and axes. unit: "%" or "m".
        short: a table's column header.
        scale: multiplies the value for display (100: a rate in %). fmt: cell format.
        per_run: summary -> the figure (lower is better).
    """

    name: str
    metric: str
    summary_key: str
    label: str
    unit: str
    short: str
    scale: float
    fmt: str
    per_run: Callable[[Mapping[str, Any]], float]

    @property
    def axis(self) -> str:
        """``label (unit)``, for colour bars and axes."""
        return f"{self.label} ({self.unit})"

    def shown(self, value: float | None) -> str:
        """``value`` as the tables print it, with its unit (``-`` when undefined)."""
        if value is None or not math.isfinite(value):
            return "-"
        return (self.fmt.format(self.scale * value)
                + ("%" if self.unit == "%" else f" {self.unit}"))

    def stored_in(self, summary: Mapping[str, Any]) -> bool:
        """Whether a stored summary has this objective's key for every follower (a run
        written before the key existed must be run again to have it)."""
        followers = summary.get("followers", {})
        return bool(followers) and all(self.summary_key in f for f in followers.values())


OBJECTIVES: dict[str, Objective] = {o.name: o for o in (
    Objective("tag-loss", "worst_follower_tag_loss_rate", "tag_loss_rate",
              "worst-follower tag loss", "%", "worst f loss", 100.0, "{:.1f}",
              worst_tag_loss),
    Objective("tracking", "worst_follower_tracking_error_rms_m", "true_tracking_error_rms_m",
              "worst-follower true tracking-error RMS", "m", "worst f track m", 1.0,
              "{:.3f}", worst_true_tracking_error),
    Objective("belief", "worst_follower_belief_error_rms_m", "belief_error_rms_m",
              "worst-follower belief-error RMS", "m", "worst f belief m", 1.0, "{:.3f}",
              worst_belief_error),
)}

#: The objective of ``sweep`` and ``tune`` unless ``--objective`` says otherwise.
DEFAULT_OBJECTIVE = "tracking"

#: What a study folder written before ``--objective`` existed was tuned on.
LEGACY_OBJECTIVE = "tag-loss"


def get_objective(name: str) -> Objective:
    """The objective called ``name``.

    Raises:
        ConfigError: an unknown name (the valid ones listed).
    """
    try:
        return OBJECTIVES[name]
    except KeyError:
        raise ConfigError("<cli>", "objective", f"expected one of {', '.join(OBJECTIVES)}, "
                          f"got {name!r}") from None
