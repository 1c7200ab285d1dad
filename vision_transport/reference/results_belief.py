"""The ``belief`` part: how honest the followers' belief of the leader is, and what a
lost tag costs, pooled over ten seeds of paper-experiment, paper-sim and the harsh preset
(issue 30's calibration target: ``belief_coverage_90`` within 85-95 %)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vision_transport.reference.results_tables import (
    fmt_fixed,
    fmt_percent,
    load_json,
    make_table,
)

#: (key, CLI arguments before ``--seed``): the scenarios of the part.
BELIEF_SCENARIOS = (("paper-experiment", ("paper-experiment",)),
                    ("paper-sim", ("paper-sim",)),
                    ("harsh", ("paper-experiment", "--preset", "harsh")))
#: The run seeds of every scenario.
BELIEF_SEEDS = tuple(range(10))
#: The outage bins shown (``error_vs_outage``'s labels).
SHOWN_BINS = ("0", "0-0.5", "0.5-1", "1-2", "2-5", "5-10")


def belief_runs() -> tuple[tuple[str, tuple[str, ...]], ...]:
    """(key, CLI arguments) of every run of the part."""
    return tuple((f"{key}-seed{seed}", ("run", *args, "--seed", str(seed), "--no-plots",
                                        "--no-timing", "--out", "{out}"))
                 for key, args in BELIEF_SCENARIOS for seed in BELIEF_SEEDS)


def _pooled(followers: list[dict[str, Any]]) -> float | None:
    steps = sum(f["belief_coverage_steps"] or 0 for f in followers)
    if not steps:
        return None
    return sum((f["belief_coverage_90"] or 0.0) * (f["belief_coverage_steps"] or 0)
               for f in followers) / steps


def _bins(followers: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per outage bin, pooled over ``followers``: steps, coverage and mean errors."""
    out: dict[str, dict[str, Any]] = {}
    for label in SHOWN_BINS:
        cells = [f["error_vs_outage"][label] for f in followers
                 if f.get("error_vs_outage") and f["error_vs_outage"][label]["steps"]]
        n = sum(c["steps"] for c in cells)

        def mean(key: str, cells=cells, n=n) -> float | None:
            return sum(c[key] * c["steps"] for c in cells) / n if n else None

        out[label] = {"steps": n, "coverage": mean("belief_coverage_90"),
                      "belief_error_mean_m": mean("belief_error_mean_m"),
                      "tracking_error_mean_m": mean("tracking_error_mean_m")}
    return out


def _scenario_figures(work: Path, key: str) -> dict[str, Any]:
    runs = [load_json(work / f"{key}-seed{seed}" / "summary.json") for seed in BELIEF_SEEDS]
    followers = [f for s in runs for f in s["followers"].values()]
    per_run = [_pooled(list(s["followers"].values())) for s in runs]
    per_follower = [f["belief_coverage_90"] for f in followers
                    if f["belief_coverage_90"] is not None]
    smooth = [max(r["omega_sign_changes_per_s"] for r in s["smoothness"].values())
              for s in runs]
    return {"scenario": key, "runs": len(runs), "followers": len(followers),
            "goal": sum(bool(s["goal_reached"]) for s in runs),
            "violated_steps": sum(sum(s["constraint_violations"].values()) for s in runs),
            "coverage": _pooled(followers),
            "coverage_run_min": min(x for x in per_run if x is not None),
            "coverage_run_max": max(x for x in per_run if x is not None),
            "coverage_follower_min": min(per_follower), "coverage_follower_max": max(per_follower),
            "belief_error_rms_m_mean": sum(f["belief_error_rms_m"] for f in followers)
            / len(followers),
            "leader_final_belief_error_m_max": max(
                s["leader"]["final_belief_error_m"] for s in runs),
            "max_omega_sign_changes_per_s": max(smooth),
            "plant": runs[0]["plant"]["model"],
            "bins": _bins(followers)}


def build_belief(work: Path) -> dict[str, Any]:
    """The belief part's tables from its run directories."""
    figs = [_scenario_figures(work, key) for key, _ in BELIEF_SCENARIOS]
    rows = [[f["scenario"], f["plant"], f"{f['runs']} ({f['followers']} followers)",
             f"{f['goal']}/{f['runs']}", f["violated_steps"], fmt_percent(f["coverage"]),
             f"{fmt_percent(f['coverage_run_min'])} - {fmt_percent(f['coverage_run_max'])}",
             f"{fmt_percent(f['coverage_follower_min'])} - "
             f"{fmt_percent(f['coverage_follower_max'])}",
             fmt_fixed(100 * f["belief_error_rms_m_mean"], 2),
             fmt_fixed(100 * f["leader_final_belief_error_m_max"], 1),
             fmt_fixed(f["max_omega_sign_changes_per_s"], 2)] for f in figs]
    cols = ["scenario", "plant", "runs", "goal", "violated steps",
            "belief coverage (90 % ellipse), pooled", "per run", "per follower",
            "belief error RMS (cm)", "leader final belief error, worst (cm)",
            "max ω sign changes/s (worst robot)"]
    caption = ("Seeds 0-9 of each scenario with its own plant and camera. Coverage: the "
               "share of control steps at which the true error of a follower's belief of "
               "the leader lies inside the belief's 90 % ellipse (calibrated: 90 %), "
               "pooled over every follower and run, then its spread over runs and over "
               "followers.")
    bin_rows = [[f["scenario"], label, b["steps"], fmt_percent(b["coverage"]),
                 fmt_fixed(None if b["belief_error_mean_m"] is None
                           else 100 * b["belief_error_mean_m"], 2),
                 fmt_fixed(None if b["tracking_error_mean_m"] is None
                           else 100 * b["tracking_error_mean_m"], 2)]
                for f in figs for label, b in f["bins"].items() if b["steps"]]
    bin_caption = ("What a lost tag costs: by time since the last detection (s), pooled "
                   "over followers and seeds, the steps, the belief's coverage and the "
                   "mean belief and true tracking errors.")
    return {"tables": [make_table("belief", caption, cols, rows),
                       make_table("outage", bin_caption,
                                  ["scenario", "since detection (s)", "steps", "coverage",
                                   "belief error, mean (cm)", "tracking error, mean (cm)"],
                                  bin_rows)],
            "data": {"scenarios": figs}}
