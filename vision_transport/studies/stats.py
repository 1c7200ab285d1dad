"""Intervals over seeds: Student's t for means, Wilson's score for rates of yes/no
outcomes, and a percentile bootstrap (seeded) for anything else."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats


def t_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float, float]:
    """Mean and two-sided Student-t interval of the mean.

    NaN values are dropped. One value: (x, nan, nan); none: all nan.

    Returns:
        (mean, lower, upper), in the unit of ``values``.
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    if x.size == 1:
        return mean, math.nan, math.nan
    half = float(stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return mean, mean - half, mean + half


def wilson_interval(successes: int, n: int, level: float = 0.95
                    ) -> tuple[float, float, float]:
    """Rate and Wilson score interval of ``successes`` out of ``n`` (n = 0: all nan).

    Unlike a t interval it is not of zero width when every seed agrees: 3 of 3 gives
    (1.0, 0.44, 1.0) at 95 %.
    """
    if n <= 0:
        return math.nan, math.nan, math.nan
    z = float(stats.norm.ppf(0.5 + level / 2))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return p, max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_interval(values: Sequence[float], level: float = 0.95, n_boot: int = 2000,
                       seed: int = 0) -> tuple[float, float, float]:
    """Mean and percentile-bootstrap interval of the mean (``n_boot`` resamples drawn
    from ``numpy.random.default_rng(seed)``). NaN values are dropped."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    lo, hi = np.quantile(means, [0.5 - level / 2, 0.5 + level / 2])
    return float(x.mean()), float(lo), float(hi)
