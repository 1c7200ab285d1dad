"""The ``belief`` results part: its runs and its tables, on made-up summaries with known
answers."""

from __future__ import annotations

import json

import pytest

from vision_transport.reference import results_parts as rs
from vision_transport.reference.results_belief import (
    BELIEF_SCENARIOS,
    BELIEF_SEEDS,
    SHOWN_BINS,
    belief_runs,
    build_belief,
)


def _follower(coverage: float, steps: int) -> dict:
    bins = {label: {"steps": 0, "belief_coverage_90": None, "belief_error_mean_m": None,
                    "tracking_error_mean_m": None} for label in SHOWN_BINS}
    bins["0"] = {"steps": steps, "belief_coverage_90": coverage, "belief_error_mean_m": 0.002,
                 "tracking_error_mean_m": 0.02}
    return {"belief_coverage_90": coverage, "belief_coverage_steps": steps,
            "belief_error_rms_m": 0.003, "error_vs_outage": bins}


def _summary(seed: int) -> dict:
    # follower 1 covers 80 % of 100 steps, follower 2 100 % of 300: pooled 95 %
    return {"followers": {"1": _follower(0.8, 100), "2": _follower(1.0, 300)},
            "goal_reached": seed != 3, "constraint_violations": {"link_distance": seed % 2},
            "smoothness": {"leader": {"omega_sign_changes_per_s": 0.01 * seed},
                           "1": {"omega_sign_changes_per_s": 0.0}},
            "leader": {"final_belief_error_m": 0.001 * seed},
            "plant": {"model": "diff_drive"}}


@pytest.fixture
def work(tmp_path):
    for key, _ in BELIEF_SCENARIOS:
        for seed in BELIEF_SEEDS:
            run = tmp_path / f"{key}-seed{seed}"
            run.mkdir()
            (run / "summary.json").write_text(json.dumps(_summary(seed)))
    return tmp_path


def test_the_part_runs_every_scenario_on_every_seed():
    runs = belief_runs()
    assert len(runs) == len(BELIEF_SCENARIOS) * len(BELIEF_SEEDS) == 30
    key, args = runs[-1]
    assert key == "harsh-seed9"
    assert args[:4] == ("run", "paper-experiment", "--preset", "harsh")
    assert "--no-plots" in args and args[-1] == "{out}"
    assert rs.PARTS["belief"].steps[0].key == "paper-experiment-seed0"


def test_the_tables_pool_over_followers_and_runs(work):
    built = build_belief(work)
    rows, bins = (t["rows"] for t in built["tables"])
    assert [r[0] for r in rows] == ["paper-experiment", "paper-sim", "harsh"]
    row = rows[0]
    assert row[1] == "diff_drive" and row[2] == "10 (20 followers)" and row[3] == "9/10"
    assert row[4] == 5                          # seeds 1, 3, 5, 7, 9 broke a constraint once
    assert row[5] == "95.0 %" and row[6] == "95.0 % - 95.0 %" and row[7] == "80.0 % - 100.0 %"
    assert row[9] == "0.9" and row[10] == "0.09"  # the worst seed's (9) leader and robot
    assert bins[0][:4] == ["paper-experiment", "0", 4000, "95.0 %"]
    assert len(bins) == 3                       # the empty bins are left out
