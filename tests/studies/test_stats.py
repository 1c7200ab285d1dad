"""Intervals over seeds, against known answers."""

from __future__ import annotations

import math

import pytest

from vision_transport.studies.figures import aggregate
from vision_transport.studies.stats import bootstrap_interval, t_interval, wilson_interval


def test_t_interval_known_answer():
    # mean 2, s = 1, n = 3: half width t(0.975, 2) / sqrt(3) = 4.302653 / 1.732051.
    mean, lo, hi = t_interval([1.0, 2.0, 3.0])
    assert mean == 2.0
    assert hi - mean == pytest.approx(2.484138, abs=1e-6)
    assert mean - lo == pytest.approx(hi - mean)
    assert t_interval([5.0, 5.0])[1:] == (5.0, 5.0)
    one = t_interval([0.3, math.nan])
    assert one[0] == 0.3 and math.isnan(one[1]) and math.isnan(one[2])
    assert all(math.isnan(v) for v in t_interval([]))


def test_wilson_interval_known_answers():
    p, lo, hi = wilson_interval(3, 3)
    assert p == 1.0 and hi == 1.0 and lo == pytest.approx(0.438494, abs=1e-5)
    p, lo, hi = wilson_interval(5, 10)
    assert p == 0.5 and lo == pytest.approx(0.236590, abs=1e-5)
    assert hi == pytest.approx(0.763410, abs=1e-5)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_bootstrap_is_seeded_and_brackets_the_mean():
    x = [0.0, 0.1, 0.2, 0.3, 0.9]
    a, b = bootstrap_interval(x, seed=1), bootstrap_interval(x, seed=1)
    assert a == b and a[1] < a[0] < a[2]
    assert bootstrap_interval([1.0, 1.0])[1:] == (1.0, 1.0)


def test_aggregate_clips_rates_and_uses_wilson_for_goals():
    rows = [{"tag_loss_rate": 0.0, "worst_follower_tag_loss_rate": v, "longest_tag_loss_s": 0.1,
             "goal_reached": g, "time_to_goal_s": 10.0, "violations": 0.0,
             "final_tracking_error_m": 0.1, "pan_effort_rad": 1.0, "pan_reversals": 2.0,
             "worst_follower_tracking_error_rms_m": 0.05,
             "worst_follower_belief_error_rms_m": 0.02,
             "wall_time_s": 1.0} for v, g in ((0.0, 1.0), (0.4, 1.0))]
    agg = aggregate(rows)
    assert agg["worst_follower_tag_loss_rate_mean"] == pytest.approx(0.2)
    assert agg["worst_follower_tag_loss_rate_lo"] == 0.0  # t would go below 0
    assert agg["goal_reached_mean"] == 1.0 and agg["goal_reached_lo"] < 1.0
    assert agg["n_seeds"] == 2
