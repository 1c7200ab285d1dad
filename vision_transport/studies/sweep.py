"""Sweeps of the camera-tracking gains delta_c and k_c over seeds: a study folder.

``run_sweep`` runs the scenario once per (delta_c, k_c) point and seed through the
studies service (:mod:`vision_transport.studies.batch`: any backend, resume) and writes::

    OUT/study.toml               what was asked (first), with the objective, the runs'
                                 [variation] and [plant] (studies.manifest)
    OUT/runs/<point>/seed<k>/    ordinary run directories (<point> = dc<delta_c>_kc<k_c>)
    OUT/sweep.csv, sweep.json    one row per point and seed (kind "run"), then per point
                                 its mean, 95 % lower and upper bounds (kinds "mean",
                                 "lo", "hi") of every figure in studies.figures
    OUT/heatmaps/*.png           worst_follower_tracking_error.png,
                                 worst_follower_belief_error.png,
                                 worst_follower_tag_loss.png (the objective's titled so),
                                 pan_effort.png

(the last three atomically, once every run has finished). ``[variation]`` is turned on
by default (with the scenario's ranges, the documented defaults unless it sets its own),
so seeds differ in their initial conditions, not only in sensor noise.

The best point is the feasible one with the lowest mean of the objective
(:mod:`vision_transport.studies.objectives`, default the worst follower's true tracking
error); the objective is computed from each run's summary, so resuming with another one
recomputes every figure from the stored runs and runs nothing again.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vision_transport.config import load_scenario
from vision_transport.errors import ConfigError
from vision_transport.eval.rundir.writer import atomic_write_bytes, atomic_write_text, json_safe
from vision_transport.studies.batch import Backend, RunTask, check_tasks, run_batch
from vision_transport.studies.figures import (
    RUN_METRICS,
    aggregate,
    feasible,
    pan_measure,
    run_metrics,
)
from vision_transport.studies.manifest import (  # noqa: F401  (write_study_toml: re-exported)
    objective_note,
    plant_notes,
    pre_plant_runs_note,
    read_study_toml,
    write_study_toml,
)
from vision_transport.studies.objectives import (
    DEFAULT_OBJECTIVE,
    OBJECTIVES,
    Objective,
    get_objective,
)

CSV_COLUMNS = ("kind", "point", "delta_c_rad", "k_c", "seed", "n_seeds", *RUN_METRICS,
               "run_dir")


def study_overrides(overrides: Sequence[str], variation: bool) -> list[str]:
    """The overrides of every run of a study: ``variation.enabled=true`` first (so a
    ``--set variation.enabled=false`` still wins), the user's, and
    ``variation.enabled=false`` last when ``variation`` is False."""
    return [*(["variation.enabled=true"] if variation else []), *overrides,
            *([] if variation else ["variation.enabled=false"])]


def seed_list(seeds: int | Sequence[int], base_seed: int) -> list[int]:
    """``N`` -> ``base_seed .. base_seed + N - 1``; a list is taken as given."""
    if isinstance(seeds, int):
        return [base_seed + k for k in range(seeds)]
    out = [int(s) for s in seeds]
    if len(set(out)) != len(out) or not out:
        raise ConfigError("<cli>", "seeds", f"expected distinct seeds, got {out}")
    return out


def point_name(delta_c: float, k_c: float) -> str:
    """``dc<delta_c>_kc<k_c>`` (``%g``)."""
    return f"dc{delta_c:g}_kc{k_c:g}"


def gain_overrides(delta_c: float, k_c: float, seed: int) -> list[str]:
    return [f"scenario.seed={seed}", f"camera.delta_c_rad={delta_c!r}", f"camera.k_c={k_c!r}"]


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep: per-run rows and per-point aggregates, in grid order
    (delta_c outer, k_c inner; seeds in the order given), the objective the best point
    is chosen by, the runs' ``plant.model``, and what the resume had to say
    (``warnings``: one line each)."""

    runs: list[dict[str, Any]]
    points: list[dict[str, Any]]
    delta_c: list[float]
    k_c: list[float]
    seeds: list[int]
    paper: tuple[float, float]
    resumed: int
    objective: Objective
    plant: str = "ideal"
    warnings: tuple[str, ...] = ()


def run_sweep(spec: str, out_dir: Path, delta_c: Sequence[float], k_c: Sequence[float],
              seeds: int | Sequence[int] = 1, overrides: Sequence[str] = (),
              backend: Backend | None = None, variation: bool = True,
              progress: bool = False, objective: str = DEFAULT_OBJECTIVE) -> SweepResult:
    """Run ``spec`` for every (delta_c, k_c) point and seed; write the study folder.

    Args:
        spec: built-in scenario name or .toml path.
        out_dir: the study folder.
        delta_c: dead-zone values, rad. k_c: gains, 1/s (each deduplicated and sorted).
        seeds: N (seeds scenario.seed + 0..N-1) or an explicit list.
        overrides: ``KEY=VALUE`` strings for every run.
        backend: where runs execute (default: local, one process).
        variation: turn ``[variation]`` on (the study default).
        progress: a progress bar on stderr.
        objective: what the best point minimises (a name of
            :data:`~vision_transport.studies.objectives.OBJECTIVES`).

    Raises:
        ConfigError: bad scenario, override, gain, seed or objective (before anything
            runs).
    """
    goal = get_objective(objective)
    delta_c, k_c = sorted({float(v) for v in delta_c}), sorted({float(v) for v in k_c})
    backend = (backend or Backend()).check()
    base = study_overrides(overrides, variation)
    sc = load_scenario(spec, base)
    seeds = seed_list(seeds, sc.scenario.seed)
    out_dir = Path(out_dir)
    tasks, keys = [], []
    # Seed-major: the first seed of every point runs first, so a study stopped half-way
    # has covered the whole grid, and finishing it with fewer seeds is all resume.
    for seed in seeds:
        for dc in delta_c:
            for kc in k_c:
                name = point_name(dc, kc)
                run_dir = out_dir / "runs" / name / f"seed{seed}"
                tasks.append(RunTask(spec, (*base, *gain_overrides(dc, kc, seed)),
                                     str(run_dir), f"{name}/seed{seed}"))
                keys.append((name, dc, kc, seed))
    check_tasks(tasks)  # every run's input is checked before the folder is made
    previous = read_study_toml(out_dir)
    notes = [*plant_notes(previous, sc), *objective_note(previous, goal.name)]
    out_dir.mkdir(parents=True, exist_ok=True)
    write_study_toml(out_dir / "study.toml", {
        "kind": "sweep", "scenario": spec, "overrides": list(overrides),
        "variation": variation, "seeds": seeds, "delta_c_rad": delta_c, "k_c": k_c,
        "scenario_gains": [sc.camera.delta_c_rad, sc.camera.k_c],
        "objective": goal.name, "plant": sc.plant.model}, sc)
    # A stored run without the objective's key (written before it existed) is run again.
    results = run_batch(tasks, backend, pan_measure, progress=progress, desc="sweep",
                        objective=lambda r: run_metrics(r)[goal.metric],
                        accept=goal.stored_in)
    runs = []
    for (name, dc, kc, seed), res in zip(keys, results, strict=True):
        runs.append({"kind": "run", "point": name, "delta_c_rad": dc, "k_c": kc,
                     "seed": seed, "n_seeds": 1, **run_metrics(res),
                     "run_dir": res.task.run_dir})
    order = {s: k for k, s in enumerate(seeds)}
    runs.sort(key=lambda r: (delta_c.index(r["delta_c_rad"]), k_c.index(r["k_c"]),
                             order[r["seed"]]))
    points = []
    for dc in delta_c:
        for kc in k_c:
            name = point_name(dc, kc)
            agg = aggregate([r for r in runs if r["point"] == name])
            points.append({"point": name, "delta_c_rad": dc, "k_c": kc, **agg,
                           "feasible": feasible(agg)})
    result = SweepResult(runs, points, delta_c, k_c, seeds,
                         (sc.camera.delta_c_rad, sc.camera.k_c),
                         sum(r.resumed for r in results), goal, sc.plant.model,
                         (*notes, *pre_plant_runs_note(results)))
    write_sweep_files(out_dir, spec, list(overrides), result)
    return result


def best_point(points: Sequence[dict[str, Any]], objective: Objective
               ) -> dict[str, Any] | None:
    """The feasible point with the lowest mean of ``objective`` over seeds (ties: lower
    pan effort), or None if none is feasible (or none has the objective)."""
    key = f"{objective.metric}_mean"
    ok = [p for p in points if p["feasible"] and math.isfinite(p[key])]
    if not ok:
        return None
    return min(ok, key=lambda p: (p[key], p["pan_effort_rad_mean"]))


def _cell(v: Any) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def sweep_csv(result: SweepResult) -> str:
    """sweep.csv: the run rows, then the mean, lo and hi rows of every point."""
    lines = [",".join(CSV_COLUMNS)]
    for r in result.runs:
        lines.append(",".join(_cell(r.get(c, "")) for c in CSV_COLUMNS))
    for p in result.points:
        for kind in ("mean", "lo", "hi"):
            row = {"kind": kind, "point": p["point"], "delta_c_rad": p["delta_c_rad"],
                   "k_c": p["k_c"], "seed": "", "n_seeds": int(p["n_seeds"]), "run_dir": "",
                   **{m: p[f"{m}_{kind}"] for m in RUN_METRICS}}
            lines.append(",".join(_cell(row[c]) for c in CSV_COLUMNS))
    return "\n".join(lines) + "\n"


def heatmap_name(objective: Objective) -> str:
    """The stem of the objective's heatmap: ``worst_follower_tag_loss``,
    ``worst_follower_tracking_error``, ``worst_follower_belief_error``."""
    return objective.metric.removesuffix("_rate").removesuffix("_rms_m")


def _heatmaps(objective: Objective) -> list[tuple[str, str, str, float, str]]:
    """(file stem, metric, colour bar label, scale, cell format) of every heatmap: the
    chosen objective's first, then the other objectives' (so tag loss is always beside
    it, and no heatmap of an earlier objective is left stale), then pan effort."""
    order = [objective, *(o for o in OBJECTIVES.values() if o.name != objective.name)]
    return [*((heatmap_name(o), o.metric, o.axis, o.scale, o.fmt) for o in order),
            ("pan_effort", "pan_effort_rad", "pan effort per follower (rad)", 1.0, "{:.3g}")]


def write_sweep_files(out_dir: Path, spec: str, overrides: list[str],
                      result: SweepResult) -> None:
    """sweep.csv, sweep.json and heatmaps/*.png, each written atomically."""
    import numpy as np

    from vision_transport.eval.views.study_plots import heatmap_png

    goal = result.objective
    best = best_point(result.points, goal)
    atomic_write_text(out_dir / "sweep.csv", sweep_csv(result))
    atomic_write_text(out_dir / "sweep.json", json.dumps(json_safe({
        "scenario": spec, "overrides": overrides, "seeds": result.seeds,
        "delta_c_rad": result.delta_c, "k_c": result.k_c, "scenario_gains": result.paper,
        "objective": objective_record(goal), "plant": result.plant,
        "warnings": list(result.warnings), "best": best, "runs": result.runs,
        "points": result.points}), indent=2) + "\n")
    shape = (len(result.delta_c), len(result.k_c))

    def grid(key: str) -> np.ndarray:
        return np.array([p[key] for p in result.points], dtype=float).reshape(shape)

    hatched = np.array([not p["feasible"] for p in result.points]).reshape(shape)
    cell = None
    if best is not None:
        cell = (result.delta_c.index(best["delta_c_rad"]), result.k_c.index(best["k_c"]))
    n = len(result.seeds)
    (out_dir / "heatmaps").mkdir(exist_ok=True)
    for name, metric, label, scale, fmt in _heatmaps(goal):
        head = (f"{spec}, the objective:\n{label}" if metric == goal.metric
                else f"{spec}: {label}")
        png = heatmap_png(grid(f"{metric}_mean"), grid(f"{metric}_lo"), grid(f"{metric}_hi"),
                          result.delta_c, result.k_c,
                          title=f"{head}\n" + (
                              f"mean [95 % interval] over {n} seeds" if n > 1
                              else "1 seed (no interval)"),
                          label=label, scale=scale, fmt=fmt, hatched=hatched,
                          paper=result.paper, best=cell,
                          best_label=f"best feasible pair by {goal.axis}")
        atomic_write_bytes(out_dir / "heatmaps" / f"{name}.png", png)


def objective_record(objective: Objective) -> dict[str, Any]:
    """How sweep.json and tune.json name the objective: name, metric, label, unit."""
    return {"name": objective.name, "metric": objective.metric, "label": objective.label,
            "unit": objective.unit}


def _interval(objective: Objective, p: dict[str, Any]) -> str:
    """``mean [lo, hi]`` of the objective at point ``p``, scaled, without the unit."""
    def num(kind: str) -> str:
        v = p[f"{objective.metric}_{kind}"]
        return "-" if not math.isfinite(v) else objective.fmt.format(objective.scale * v)

    return f"{num('mean'):>6} [{num('lo')}, {num('hi')}]"


def format_sweep(result: SweepResult) -> list[str]:
    """A table of the sweep, one line per point (means over seeds, [95 % interval] of the
    objective and of the worst-follower tag loss, which is always shown)."""
    goal = result.objective
    extra = goal.metric != "worst_follower_tag_loss_rate"
    out = [f"objective: {goal.name}, {goal.axis}, mean over seeds; plant {result.plant}",
           (f"{'delta_c':>8} {'k_c':>6} " + (f"{goal.short + ' [95% CI]':>26} " if extra
                                             else "")
            + f"{'worst f loss [95% CI]':>24} {'overall':>8} "
            f"{'longest':>8} {'goal':>5} {'viol':>6} {'pan eff':>8} {'revs':>6}")]

    def pct(v: float) -> str:
        return "   -" if math.isnan(v) else f"{100 * v:4.1f}"

    for p in result.points:
        ci = f"{pct(p['worst_follower_tag_loss_rate_lo'])}, " \
             f"{pct(p['worst_follower_tag_loss_rate_hi'])}"
        out.append(
            f"{p['delta_c_rad']:8.3g} {p['k_c']:6.3g} "
            + (f"{_interval(goal, p):>26} " if extra else "")
            + f"{pct(p['worst_follower_tag_loss_rate_mean']):>6}% [{ci:>13}] "
            f"{pct(p['tag_loss_rate_mean']):>7}% {p['longest_tag_loss_s_mean']:7.1f}s "
            f"{100 * p['goal_reached_mean']:4.0f}% {p['violations_mean']:6.1f} "
            f"{p['pan_effort_rad_mean']:8.2f} {p['pan_reversals_mean']:6.1f}")
    best = best_point(result.points, goal)
    loss = "" if not extra or best is None else (
        f", worst-follower tag loss {pct(best['worst_follower_tag_loss_rate_mean']).strip()}%")
    out.append(f"best feasible by {goal.name}: " + (
        f"delta_c {best['delta_c_rad']:g}, k_c {best['k_c']:g} ({goal.label} "
        f"{goal.shown(best[f'{goal.metric}_mean'])}{loss})" if best else "none"))
    if result.resumed:
        out.append(f"{result.resumed} of {len(result.runs)} runs read back (resumed)")
    return out
