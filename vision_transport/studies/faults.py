"""The fault table: what the system survives, one fault at a time and all together.

``run_faults`` runs a scenario with no fault (the reference), with each fault of
:data:`FAULT_CASES` alone (``fault_seeds`` seeds each) and with a preset's faults
combined (``seeds`` seeds; default the ``harsh`` preset,
:mod:`vision_transport.config.presets`) through the studies service (any backend,
resume), classifies every run (:func:`~vision_transport.eval.metrics.outcome.classify_run`), names
the faults that were on when a failed run began to fail
(:func:`~vision_transport.eval.metrics.fault_log.faults_near`) and writes::

    OUT/study.toml                 what was asked (first)
    OUT/runs/<case>/seed<k>/       ordinary run directories (faults.csv among their logs)
    OUT/results.csv                one row per run (:data:`CSV_COLUMNS`)
    OUT/summary.json               per case: success count and rate with its 95 % Wilson
                                   interval, violated steps by constraint, tag loss (mean
                                   and worst of the runs' worst follower), longest loss,
                                   final tracking error (true, worst follower), the
                                   smallest margin of each constraint; every run row

(the last two atomically, when every run has finished). Success is the layout
benchmark's: goal reached, no step breaking a constraint, no collision. As in every study
``[variation]`` is on by default, so seeds differ in their initial conditions as well as
in their noise and fault draws. The ``odometry_drift`` case changes every follower's true
wheel radii for the whole run (an ``odometry_drift`` interval, ``robot = "all"``), as a
worn or dirty wheel does, while its odometry keeps the nominal geometry.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vision_transport.config import load_scenario
from vision_transport.config.presets import (
    data_overrides,
    preset_description,
    preset_overrides,
)
from vision_transport.errors import ConfigError
from vision_transport.eval.metrics.fault_log import faults_near
from vision_transport.eval.metrics.outcome import CLASS_LABELS, classify_run
from vision_transport.eval.metrics.summary import CONSTRAINT_KEYS
from vision_transport.eval.rundir.writer import atomic_write_text, json_safe
from vision_transport.studies.batch import (
    Backend,
    RunResult,
    RunTask,
    check_tasks,
    require_new_study,
    run_batch,
)
from vision_transport.studies.layouts import csv_cell
from vision_transport.studies.stats import wilson_interval
from vision_transport.studies.sweep import seed_list, study_overrides, write_study_toml

#: Each fault alone: name -> (what it is, the partial scenario that turns it on). The
#: severities are the harsh preset's where it has the fault; the others are of the same
#: order (a few per cent of samples, a second or so of outage). ``odometry_drift`` makes
#: every follower's true motion 5 % longer than its odometry says and turn it by
#: (0.06 - 0.04) v / b (0.035 rad/s at 0.5 m/s with b = 0.287 m) on a straight: the size
#: of the reading bias it replaced (odometry v x 1.05, omega + 0.02 rad/s), now in the
#: drive's true geometry.
FAULT_CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "none": ("no fault (reference)", {}),
    "lidar_noise": ("lidar noise 2 cm", {"lidar": {"noise_std_m": 0.02}}),
    "lidar_dropout": ("10 % of beams return nothing", {"faults": {"lidar_dropout_rate": 0.1}}),
    "lidar_spurious": ("1 % of beams return a spurious short range",
                       {"faults": {"lidar_spurious_rate": 0.01}}),
    "lidar_outage": ("lidar outages of ~1 s every ~20 s per robot (last scan repeated)",
                     {"faults": {"lidar_outage_rate_hz": 0.05, "lidar_outage_mean_s": 1.0}}),
    "camera_drop": ("5 % of camera frames never arrive", {"faults": {"camera_drop_rate": 0.05}}),
    "camera_freeze": ("camera freezes of ~0.5 s every ~20 s per follower",
                      {"faults": {"camera_freeze_rate_hz": 0.05,
                                  "camera_freeze_mean_s": 0.5}}),
    "occlusion": ("a ~2 s occlusion every ~20 s per follower",
                  {"faults": {"occlusion_period_s": 20.0, "occlusion_mean_s": 2.0}}),
    "message_bursts": ("20 % message loss in bursts of 5",
                       {"faults": {"comms_loss_rate": 0.2, "comms_burst_mean": 5.0}}),
    "latency": ("100 ms latency + up to 50 ms jitter",
                {"comms": {"latency_s": 0.1}, "faults": {"comms_jitter_s": 0.05}}),
    "motor_stop": ("f1's drive stalls for 3 s from t = 10 s",
                   {"faults": {"intervals": [{"kind": "motor_stop", "robot": "f1",
                                              "start_s": 10.0, "end_s": 13.0}]}}),
    "odometry_drift": ("every follower's true wheel radii 4 % (left) and 6 % (right) "
                       "larger than its odometry assumes, the whole run",
                       {"faults": {"intervals": [{"kind": "odometry_drift", "robot": "all",
                                                  "start_s": 0.0, "end_s": 1e6,
                                                  "left_radius_error": 0.04,
                                                  "right_radius_error": 0.06}]}}),
}

CSV_COLUMNS = (
    "case", "seed", "success", "failure_class", "failure_detail", "faults_at_failure",
    "also", "goal_reached", "time_to_goal_s", "collisions", "violations",
    *(f"violated_{k}" for k in CONSTRAINT_KEYS), "worst_follower_tag_loss_rate",
    "longest_tag_loss_s", "final_tracking_error_m", "margin_obstacle_m", "margin_link_m",
    "margin_robot_m", "margin_scale", "margin_sensor_m", "fault_events", "wall_time_s",
    "run_dir")

_MARGINS = (("margin_obstacle_m", "obstacle_distance", "margin_m"),
            ("margin_link_m", "link_distance", "margin_m"),
            ("margin_robot_m", "robot_distance", "margin_m"),
            ("margin_scale", "formation_scale", "margin"),
            ("margin_sensor_m", "sensor_range", "margin_m"))


def case_overrides(case: str, preset: str) -> list[str]:
    """The ``KEY=VALUE`` overrides of one case (a :data:`FAULT_CASES` name or
    ``preset:<name>``)."""
    if case.startswith("preset:"):
        return preset_overrides(case.split(":", 1)[1])
    if case not in FAULT_CASES:
        raise ConfigError("<cli>", "case", f"unknown fault case {case!r}")
    return data_overrides(FAULT_CASES[case][1])


def _onset(o: dict[str, Any], summary: dict[str, Any]) -> float:
    """When the run's failure (of its class) began, s (nan when not known)."""
    cls = o["failure_class"]
    if cls == "collision":
        first = (summary.get("collisions") or {}).get("first_t_s")
        return math.nan if first is None else float(first)
    if cls == "formation_broken":
        return float(o["formation_onset_s"])
    if cls == "estimator_diverged":
        return float(o["estimate_diverged_onset_s"])
    return math.nan


def fault_measure(summary: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    """The batch measure: the run's class (:func:`classify_run`), the faults on at its
    failure's onset, its margins and worst final tracking error (JSON-safe)."""
    run_dir = Path(run_dir)
    sc = load_scenario(str(run_dir / "scenario.toml"))
    o = classify_run(summary, run_dir, sc)
    onset = _onset(o, summary)
    margins = summary.get("constraint_margins", {})
    finals = [f.get("true_final_tracking_error_m") for f in summary.get("followers", {}).values()]
    finals = [x for x in finals if x is not None and math.isfinite(x)]
    return json_safe({
        **o, "failure_onset_s": onset,
        "faults_at_failure": faults_near(run_dir, onset) if not o["success"] else "",
        "final_tracking_error_m": max(finals) if finals else math.nan,
        **{col: (margins.get(key) or {}).get(field, math.nan) for col, key, field in _MARGINS},
        "fault_events": int((summary.get("faults") or {}).get("events", 0)),
    })


@dataclass(frozen=True)
class FaultsResult:
    """A finished fault table: run rows (case order, then seed), per-case aggregates,
    and how many runs were read back."""

    runs: list[dict[str, Any]]
    cases: dict[str, dict[str, Any]]
    resumed: int


def aggregate_case(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One case over its seeds (module docstring)."""
    n = len(rows)
    ok = sum(bool(r["success"]) for r in rows)
    rate, lo, hi = wilson_interval(ok, n)

    def vals(key: str) -> list[float]:
        return [float(r[key]) for r in rows
                if r.get(key) is not None and math.isfinite(float(r[key]))]

    loss, longest, final = (vals("worst_follower_tag_loss_rate"), vals("longest_tag_loss_s"),
                            vals("final_tracking_error_m"))
    return {
        "runs": n, "successes": ok, "success_rate": rate, "success_rate_lo": lo,
        "success_rate_hi": hi,
        "violated_steps": {k: int(sum(r[f"violated_{k}"] for r in rows))
                           for k in CONSTRAINT_KEYS},
        "mean_worst_follower_tag_loss_rate": sum(loss) / len(loss) if loss else math.nan,
        "worst_follower_tag_loss_rate": max(loss) if loss else math.nan,
        "longest_tag_loss_s": max(longest) if longest else math.nan,
        "mean_final_tracking_error_m": sum(final) / len(final) if final else math.nan,
        "worst_final_tracking_error_m": max(final) if final else math.nan,
        "min_margins": {col: min(vals(col)) if vals(col) else math.nan
                        for col, _, _ in _MARGINS},
        "failures": [{"seed": r["seed"], "class": r["failure_class"],
                      "detail": r["failure_detail"], "faults": r["faults_at_failure"]}
                     for r in rows if not r["success"]],
    }


def run_faults(spec: str, out_dir: Path, seeds: int | Sequence[int] = 20,
               fault_seeds: int | Sequence[int] = 5, preset: str = "harsh",
               cases: Sequence[str] | None = None, overrides: Sequence[str] = (),
               backend: Backend | None = None, variation: bool = True,
               resume: bool = False, progress: bool = False) -> FaultsResult:
    """Run the fault table of ``spec``; write the study folder (module docstring).

    Args:
        spec: built-in scenario name or .toml path.
        out_dir: the study folder.
        seeds: the preset's seeds: N (scenario.seed + 0..N-1) or a list.
        fault_seeds: each single fault's (and the reference's) seeds, likewise (0: none,
            only the preset).
        preset: the combined case (a preset name; "" for none).
        cases: the single-fault cases to run (default: all of :data:`FAULT_CASES`).
        overrides: ``KEY=VALUE`` strings for every run (before the faults' own).
        backend: where runs execute (default: local, one process).
        variation: turn ``[variation]`` on (the study default).
        resume: continue a study already in ``out_dir``.
        progress: a progress bar on stderr.

    Raises:
        ConfigError: bad scenario, override, case, preset or seeds, or ``out_dir``
            already holds a study and ``resume`` is False (before anything runs).
    """
    out_dir = Path(out_dir)
    require_new_study(out_dir, resume)
    backend = (backend or Backend()).check()
    base = study_overrides(overrides, variation)
    sc = load_scenario(spec, base)
    names = list(FAULT_CASES) if cases is None else list(dict.fromkeys(cases))
    # The combined preset first: a study stopped half-way has its headline rows.
    plan = [(f"preset:{preset}", seed_list(seeds, sc.scenario.seed))] if preset else []
    # fault_seeds = 0: the preset alone (a later --resume with more seeds adds the rest).
    if fault_seeds != 0:
        plan += [(c, seed_list(fault_seeds, sc.scenario.seed)) for c in names]
    if not plan:
        raise ConfigError("<cli>", "seeds", "nothing to run: no preset and no fault seeds")
    tasks, keys = [], []
    for case, case_seeds in plan:
        extra = case_overrides(case, preset)
        folder = case.replace("preset:", "preset_")
        for seed in case_seeds:
            tasks.append(RunTask(spec, (*base, *extra, f"scenario.seed={seed}"),
                                 str(out_dir / "runs" / folder / f"seed{seed}"),
                                 f"{folder}/seed{seed}"))
            keys.append((case, seed))
    check_tasks(tasks)  # every run's input is checked before the folder is made
    out_dir.mkdir(parents=True, exist_ok=True)
    write_study_toml(out_dir / "study.toml", {
        "kind": "faults", "scenario": spec, "overrides": list(overrides),
        "variation": variation, "preset": preset, "cases": names,
        "seeds": seed_list(seeds, sc.scenario.seed),
        "fault_seeds": seed_list(fault_seeds, sc.scenario.seed)}, sc)
    results = run_batch(tasks, backend, fault_measure, progress=progress, desc="faults")
    runs = [_run_row(case, seed, res) for (case, seed), res in zip(keys, results, strict=True)]
    agg = {case: aggregate_case([r for r in runs if r["case"] == case]) for case, _ in plan}
    result = FaultsResult(runs, agg, sum(r.resumed for r in results))
    _write_files(out_dir, spec, list(overrides), preset, result)
    return result


def _run_row(case: str, seed: int, res: RunResult) -> dict[str, Any]:
    s, o = res.summary, res.extra
    return {
        "case": case, "seed": seed, "success": o["success"],
        "failure_class": o["failure_class"], "failure_detail": o["failure_detail"],
        "faults_at_failure": o["faults_at_failure"], "also": o["also"],
        "goal_reached": bool(s["goal_reached"]), "time_to_goal_s": s.get("time_to_goal_s"),
        "collisions": o["collisions"], "violations": o["violations"],
        **{f"violated_{k}": int((s.get("constraint_violations") or {}).get(k, 0) or 0)
           for k in CONSTRAINT_KEYS},
        "worst_follower_tag_loss_rate": o["worst_follower_tag_loss_rate"],
        "longest_tag_loss_s": o["longest_tag_loss_s"],
        "final_tracking_error_m": o["final_tracking_error_m"],
        **{col: o[col] for col, _, _ in _MARGINS},
        "fault_events": o["fault_events"], "wall_time_s": s.get("wall_time_s"),
        "run_dir": res.task.run_dir,
    }


def results_csv(result: FaultsResult) -> str:
    """results.csv: one row per run, :data:`CSV_COLUMNS`."""
    lines = [",".join(CSV_COLUMNS)]
    lines += [",".join(csv_cell(r.get(c)) for c in CSV_COLUMNS) for r in result.runs]
    return "\n".join(lines) + "\n"


def _write_files(out_dir: Path, spec: str, overrides: list[str], preset: str,
                 result: FaultsResult) -> None:
    atomic_write_text(out_dir / "results.csv", results_csv(result))
    described = {c: FAULT_CASES[c][0] if c in FAULT_CASES else preset_description(preset)
                 for c in result.cases}
    atomic_write_text(out_dir / "summary.json", json.dumps(json_safe({
        "scenario": spec, "overrides": overrides, "preset": preset,
        "descriptions": described, "cases": result.cases, "resumed": result.resumed,
        "runs": result.runs}), indent=2) + "\n")


#: Short column labels of :data:`CONSTRAINT_KEYS` for the printed table.
_SHORT = {"obstacle_distance": "2b", "link_distance": "2d", "robot_distance": "2c",
          "formation_scale": "2a", "sensor_range": "2f", "velocity": "2e", "scalable": "2g"}


def format_faults(result: FaultsResult) -> list[str]:
    """The table: one line per case, then one per failed run."""
    def num(v: Any, fmt: str) -> str:
        return "-" if v is None or not math.isfinite(v) else format(v, fmt)

    head = (f"{'case':<22} {'runs':>4} {'success [95% CI]':>18} {'violated steps':>22} "
            f"{'loss mean/worst':>15} {'longest':>7} {'final err':>9} "
            f"{'min margin 2b/2d/2c/2a':>26}")
    out = [head]
    for case, a in result.cases.items():
        rate = (f"{a['successes']}/{a['runs']} [{num(100 * a['success_rate_lo'], '.0f')}, "
                f"{num(100 * a['success_rate_hi'], '.0f')}]")
        broken = ", ".join(f"{_SHORT[k]} {n}" for k, n in a["violated_steps"].items() if n)
        m = a["min_margins"]
        margins = "/".join(num(m[c], ".2f") for c in ("margin_obstacle_m", "margin_link_m",
                                                      "margin_robot_m", "margin_scale"))
        loss = (f"{num(100 * a['mean_worst_follower_tag_loss_rate'], '.1f')}/"
                f"{num(100 * a['worst_follower_tag_loss_rate'], '.1f')}%")
        out.append(f"{case:<22} {a['runs']:4d} {rate:>18} {broken or '0':>22} {loss:>15} "
                   f"{num(a['longest_tag_loss_s'], '.1f'):>6}s "
                   f"{num(a['worst_final_tracking_error_m'], '.3f'):>8}m {margins:>26}")
    for r in result.runs:
        if not r["success"]:
            out.append(f"  {r['case']} seed {r['seed']}: "
                       f"{CLASS_LABELS.get(r['failure_class'], r['failure_class'])}: "
                       f"{r['failure_detail']}"
                       + (f" | faults then: {r['faults_at_failure']}"
                          if r["faults_at_failure"] else "")
                       + (f" | also: {r['also']}" if r["also"] else ""))
    if result.resumed:
        out.append(f"{result.resumed} of {len(result.runs)} runs read back (resumed)")
    return out


__all__ = ["CSV_COLUMNS", "FAULT_CASES", "FaultsResult", "aggregate_case", "case_overrides",
           "fault_measure", "format_faults", "results_csv", "run_faults"]
