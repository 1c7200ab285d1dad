"""The layout benchmark: one robot team in layouts nobody tuned for, as a study folder.

``run_layouts`` draws layouts 0..N-1 (``[layout] kind = "random"``, see
:mod:`vision_transport.config.layout`) for the robots, gains and camera of a scenario,
runs each on K run seeds in each sensing mode (``sensing.mode``) through the studies
service (:mod:`vision_transport.studies.batch`: any backend, resume), classifies every run
(:mod:`vision_transport.eval.metrics.outcome`) and writes::

    OUT/study.toml                       what was asked (first)
    OUT/runs/<mode>/layout<L>/seed<k>/   ordinary run directories (their scenario.toml
                                         holds the drawn layout with kind = "file")
    OUT/results.csv                      one row per run (:data:`CSV_COLUMNS`)
    OUT/summary.json                     the passage widths, every layout, per sensing mode
                                         the success rate with its 95 % Wilson interval,
                                         failures by class, tag-loss figures, the share of
                                         runs inside the (2b)/(2d) Q bands; every run row
    OUT/gallery.png                      the failed runs' trajectories
    OUT/layouts.png                      every layout's world: obstacles, start slots, goal

(the last three atomically, when every run has finished). As in the sweeps, ``[variation]``
is on by default, so run seeds differ in their initial conditions too. A folder that
already holds a study is only continued with ``resume`` (finished runs are read back,
not run again).

Per sensing mode: ``success_rate`` (``_lo``, ``_hi``: Wilson), ``failures`` (class ->
count), ``median_worst_follower_tag_loss_rate`` and ``worst_follower_tag_loss_rate`` (the
median and the largest over runs of each run's worst follower), ``long_tag_losses`` (runs
with a loss longer than 5 s), ``entered_band_rate`` (runs in which a follower came inside
d_o + gamma_obstacle of an obstacle or d_l + gamma_link with a link), and over the
successful runs the largest worst-robot sign changes per second of omega and v
(``success_max_omega_sign_changes_per_s``, ``success_max_v_sign_changes_per_s``) and the
runs with a period-2 oscillation (``success_period2_runs``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vision_transport.config import SENSING_MODES, load_scenario
from vision_transport.config.layout import generate_layout, passage_width
from vision_transport.errors import ConfigError
from vision_transport.eval.metrics.outcome import CLASS_LABELS, FAILURE_CLASSES, classify_run
from vision_transport.eval.rundir.writer import atomic_write_text, json_safe
from vision_transport.studies.batch import (
    Backend,
    RunResult,
    RunTask,
    check_tasks,
    require_new_study,
    run_batch,
)
from vision_transport.studies.stats import wilson_interval
from vision_transport.studies.sweep import seed_list, study_overrides, write_study_toml

#: ``--sensing`` choices: one mode or both.
SENSING_CHOICES = (*SENSING_MODES, "both")

CSV_COLUMNS = (
    "sensing", "layout", "seed", "success", "failure_class", "failure_detail", "also",
    "goal_reached", "time_to_goal_s", "time_ratio", "wait_fraction", "followers",
    "side_panels", "collisions",
    "violations",
    "worst_follower_tag_loss_rate", "longest_tag_loss_s", "long_tag_loss",
    "min_follower_obstacle_distance_m", "min_link_distance_m", "entered_band",
    "estimate_error_max_m", "estimate_off_longest_s", "max_omega_sign_changes_per_s",
    "max_v_sign_changes_per_s", "period2", "period2_where", "goal_distance_m", "goal_bearing_rad",
    "obstacles", "passage_m", "needs_band", "wall_time_s", "run_dir")


def sensing_modes(choice: str) -> list[str]:
    """``"both"`` -> every mode; else the one mode (ConfigError if unknown)."""
    if choice == "both":
        return list(SENSING_MODES)
    if choice not in SENSING_MODES:
        raise ConfigError("<cli>", "sensing", f"{choice!r} is not one of "
                          f"{', '.join(SENSING_CHOICES)}")
    return [choice]


def layout_measure(summary: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    """The batch measure: :func:`~vision_transport.eval.metrics.outcome.classify_run` with the run's
    own scenario.toml (computed where the run ran; JSON-safe)."""
    sc = load_scenario(str(Path(run_dir) / "scenario.toml"))
    # What the table must say of each run's robots: the side panels, and a crowd's size.
    return json_safe({**classify_run(summary, run_dir, sc), "side_panels": sc.tag.side_panels,
                      "followers": len(sc.followers)})


@dataclass(frozen=True)
class LayoutsResult:
    """A finished layout study: run rows (sensing, then layout, then seed), the layouts,
    the per-mode aggregates, the passage widths, how many runs were read back, and the
    layouts' ``layout.split`` (``"file"`` for a ``--worlds`` folder, which ``worlds``
    names, with the files that did not load in ``skipped``)."""

    runs: list[dict[str, Any]]
    layouts: list[dict[str, Any]]
    modes: dict[str, dict[str, Any]]
    widths: dict[str, float]
    resumed: int
    split: str = "dev"
    worlds: str | None = None
    skipped: list[dict[str, str]] = dataclasses.field(default_factory=list)


def _layout_row(spec: str, base: list[str], seed: int) -> dict[str, Any]:
    """What layout ``seed`` is for these robots (drawn again here, as every run draws it)."""
    raw = load_scenario(spec, [*base, "layout.kind=file", f"layout.seed={seed}"])
    lay = generate_layout(raw, spec)
    passage = passage_width(lay.goal_xy, lay.obstacles, lay.corridor_m)
    return {"layout": seed, "family": lay.family, "redraws": lay.redraws,
            "goal_x_m": lay.goal_xy[0], "goal_y_m": lay.goal_xy[1],
            "goal_distance_m": lay.distance_m, "goal_bearing_rad": lay.bearing_rad,
            "obstacles": len(lay.obstacles), "route_gap_m": lay.gap_m, "passage_m": passage,
            "stratum": lay.stratum, "gate_closed": lay.gate_closed,
            "needs_band": bool(passage < lay.widths.band_m), "duration_s": lay.duration_s,
            "_widths": lay.widths}


def aggregate_mode(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per sensing mode: success rate and Wilson interval, failures by class, tag loss,
    and the medians of the leader's formation-wait share and of the time ratio of the
    runs that reached the goal (:mod:`~vision_transport.eval.metrics.efficiency`)."""
    n = len(rows)
    ok = sum(bool(r["success"]) for r in rows)
    rate, lo, hi = wilson_interval(ok, n)
    worst = [r["worst_follower_tag_loss_rate"] for r in rows
             if r["worst_follower_tag_loss_rate"] is not None
             and math.isfinite(r["worst_follower_tag_loss_rate"])]
    return {
        "runs": n, "successes": ok, "success_rate": rate, "success_rate_lo": lo,
        "success_rate_hi": hi,
        "failures": {c: sum(r["failure_class"] == c for r in rows) for c in FAILURE_CLASSES},
        "median_worst_follower_tag_loss_rate": statistics.median(worst) if worst else math.nan,
        "worst_follower_tag_loss_rate": max(worst) if worst else math.nan,
        "long_tag_losses": sum(bool(r["long_tag_loss"]) for r in rows),
        "entered_band_rate": (sum(bool(r["entered_band"]) for r in rows) / n) if n else math.nan,
        "median_wait_fraction": _median(r.get("wait_fraction") for r in rows),
        "median_time_ratio": _median(r.get("time_ratio") for r in rows),
        "side_panel_runs": sum(bool(r.get("side_panels")) for r in rows),
        **_success_smoothness([r for r in rows if r["success"]]),
    }


def _median(values: Any) -> float:
    """The median of the finite values (NaN without one)."""
    vals = [x for x in values if x is not None and math.isfinite(x)]
    return statistics.median(vals) if vals else math.nan


def _success_smoothness(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Over the successful runs: the largest worst-robot sign changes per second of omega
    and of v, and how many had a period-2 oscillation (the issue's smoothness target:
    at most one a second, none)."""
    def worst(key: str) -> float:
        vals = [r.get(key) for r in rows]
        vals = [x for x in vals if x is not None and math.isfinite(x)]
        return max(vals) if vals else math.nan

    return {"success_max_omega_sign_changes_per_s": worst("max_omega_sign_changes_per_s"),
            "success_max_v_sign_changes_per_s": worst("max_v_sign_changes_per_s"),
            "success_period2_runs": sum(bool(r.get("period2")) for r in rows)}


def _prepare(sensing: Sequence[str], backend: Backend | None, out_dir: Path, resume: bool,
             overrides: Sequence[str], variation: bool
             ) -> tuple[list[str], Backend, Path, list[str]]:
    """What every layout study checks first: the modes, the backend, a folder that holds
    no other study (unless resuming); and the overrides of every run."""
    modes = list(dict.fromkeys(sensing))
    for m in modes:
        sensing_modes(m)
    backend = (backend or Backend()).check()
    out_dir = Path(out_dir)
    require_new_study(out_dir, resume)
    return modes, backend, out_dir, study_overrides(overrides, variation)


def run_layouts(spec: str, out_dir: Path, count: int, seeds: int | Sequence[int] = 1,
                sensing: Sequence[str] = ("camera",), overrides: Sequence[str] = (),
                backend: Backend | None = None, variation: bool = True, resume: bool = False,
                progress: bool = False) -> LayoutsResult:
    """Run ``count`` layouts x ``seeds`` x ``sensing`` modes of ``spec``'s robots; write the
    study folder (module docstring).

    Args:
        spec: built-in scenario name or .toml path: the robots, gains and camera (and any
            ``[layout]`` ranges it sets).
        out_dir: the study folder.
        count: layouts 0..count-1 (``layout.seed``).
        seeds: K (run seeds scenario.seed + 0..K-1) or an explicit list.
        sensing: ``sensing.mode`` values.
        overrides: ``KEY=VALUE`` strings for every run (layout ranges among them).
        backend: where runs execute (default: local, one process).
        variation: turn ``[variation]`` on (the study default).
        resume: continue a study already in ``out_dir``.
        progress: a progress bar on stderr.

    Raises:
        ConfigError: bad scenario, override, count, seed or mode, or ``out_dir`` already
            holds a study and ``resume`` is False (before anything runs).
    """
    if count < 1:
        raise ConfigError("<cli>", "count", f"must be >= 1, got {count}")
    modes, backend, out_dir, base = _prepare(sensing, backend, out_dir, resume, overrides,
                                             variation)
    sc = load_scenario(spec, base)
    seeds = seed_list(seeds, sc.scenario.seed)
    layouts = [_layout_row(spec, base, k) for k in range(count)]  # bad ranges fail here
    widths = layouts[0].pop("_widths")
    for row in layouts[1:]:
        row.pop("_widths")
    tasks, keys = [], []
    # Seed-major, then layout: a study stopped half-way has seen every layout once.
    for seed in seeds:
        for lay in range(count):
            for mode in modes:
                run_dir = out_dir / "runs" / mode / f"layout{lay:03d}" / f"seed{seed}"
                tasks.append(RunTask(spec, (*base, "layout.kind=random", f"layout.seed={lay}",
                                            f"scenario.seed={seed}", f"sensing.mode={mode}"),
                                     str(run_dir), f"{mode}/layout{lay:03d}/seed{seed}"))
                keys.append((mode, lay, seed))
    check_tasks(tasks)  # every run's input is checked before the folder is made
    out_dir.mkdir(parents=True, exist_ok=True)
    write_study_toml(out_dir / "study.toml", {
        "kind": "layouts", "scenario": spec, "overrides": list(overrides),
        "variation": variation, "layouts": count, "split": sc.layout.split, "seeds": seeds,
        "sensing": modes}, sc)
    return _finish(out_dir, spec, overrides, tasks, keys, layouts, modes, backend, progress,
                   widths, sc.layout.split)


def _widths_dict(widths: Any) -> dict[str, float]:
    return {"leader_clearance_m": widths.leader_clearance_m, "formation_m": widths.formation_m,
            "min_gap_m": widths.min_gap_m, "min_m": widths.min_m, "band_m": widths.band_m,
            "nominal_m": widths.nominal_m, "scaled_m": widths.scaled_m,
            "r_minus": widths.r_minus}


def _finish(out_dir: Path, spec: str, overrides: Sequence[str], tasks: list[RunTask],
            keys: list[tuple[str, Any, int]], layouts: list[dict[str, Any]],
            modes: list[str], backend: Backend, progress: bool, widths: Any, split: str,
            worlds: str | None = None, skipped: Sequence[dict[str, str]] = ()
            ) -> LayoutsResult:
    """Run the tasks, classify every run, aggregate per mode and write the files."""
    results = run_batch(tasks, backend, layout_measure, progress=progress, desc="layouts")
    by_key = {x["layout"]: x for x in layouts}
    runs = [_run_row(mode, lay, seed, res, by_key[lay])
            for (mode, lay, seed), res in zip(keys, results, strict=True)]
    position = {x["layout"]: k for k, x in enumerate(layouts)}
    seeds = list(dict.fromkeys(seed for _, _, seed in keys))
    order = {s: k for k, s in enumerate(seeds)}
    runs.sort(key=lambda r: (modes.index(r["sensing"]), position[r["layout"]], order[r["seed"]]))
    agg = {m: aggregate_mode([r for r in runs if r["sensing"] == m]) for m in modes}
    result = LayoutsResult(runs, layouts, agg, _widths_dict(widths),
                           sum(r.resumed for r in results), split, worlds, list(skipped))
    write_layouts_files(out_dir, spec, list(overrides), result)
    return result


def _world_row(path: Path, sc: Any) -> dict[str, Any]:
    """What the world in scenario file ``path`` is (``sc``: it, loaded)."""
    from vision_transport.config.layout import layout_corridor
    from vision_transport.config.passage import passage_widths

    widths = passage_widths(sc)
    goal = (sc.goal.x_m, sc.goal.y_m)
    passage = passage_width(goal, sc.obstacles, layout_corridor(sc))
    return {"layout": path.stem, "family": "file", "redraws": 0, "file": str(path),
            "goal_x_m": goal[0], "goal_y_m": goal[1],
            "goal_distance_m": math.hypot(*goal), "goal_bearing_rad": math.atan2(goal[1], goal[0]),
            "obstacles": len(sc.obstacles), "route_gap_m": math.nan, "passage_m": passage,
            "stratum": "band" if passage < widths.band_m else "wide", "gate_closed": False,
            "needs_band": bool(passage < widths.band_m),
            "duration_s": sc.scenario.duration_s, "widths": _widths_dict(widths),
            "_widths": widths}


def run_worlds(worlds_dir: Path, out_dir: Path, seeds: int | Sequence[int] = 1,
               sensing: Sequence[str] = ("camera",), overrides: Sequence[str] = (),
               backend: Backend | None = None, variation: bool = True, resume: bool = False,
               progress: bool = False) -> LayoutsResult:
    """The layout benchmark over a folder of the user's own scenario files: every
    ``*.toml`` in ``worlds_dir`` (sorted by name) is one world, run as it is (its robots,
    gains, camera and obstacles; a ``[layout] kind = "random"`` in it is drawn as usual)
    on K seeds (its own ``scenario.seed`` + 0..K-1) in each sensing mode, and the study
    folder is written as :func:`run_layouts` writes it, the file's stem in the
    ``layout`` column and ``runs/<mode>/<stem>/seed<k>/``. A file that does not load is
    left out and listed under ``skipped`` (file and error) in summary.json and the table;
    the rest run.

    Raises:
        ConfigError: no ``*.toml`` in the folder, none of them loads, a bad override,
            seed or mode, or ``out_dir`` already holds a study and ``resume`` is False.
    """
    worlds_dir = Path(worlds_dir)
    files = sorted(worlds_dir.glob("*.toml"))
    if not files:
        raise ConfigError(str(worlds_dir), "", "holds no .toml scenario file (--worlds)")
    modes, backend, out_dir, base = _prepare(sensing, backend, out_dir, resume, overrides,
                                             variation)
    layouts, skipped, loaded = [], [], []
    for f in files:
        try:
            sc = load_scenario(str(f), base)
            layouts.append(_world_row(f, sc))
        except ConfigError as exc:
            skipped.append({"file": str(f), "error": str(exc)})
            continue
        loaded.append((f, sc))
    if not loaded:
        raise ConfigError(str(worlds_dir), "", "no scenario file in it loads; the first: "
                          + skipped[0]["error"])
    widths = layouts[0]["_widths"]
    for row in layouts:
        row.pop("_widths")
    tasks, keys = [], []
    per_world = {f.stem: seed_list(seeds, sc.scenario.seed) for f, sc in loaded}
    for k in range(len(next(iter(per_world.values())))):
        for f, _ in loaded:
            seed = per_world[f.stem][k]
            for mode in modes:
                run_dir = out_dir / "runs" / mode / f.stem / f"seed{seed}"
                tasks.append(RunTask(str(f), (*base, f"scenario.seed={seed}",
                                              f"sensing.mode={mode}"),
                                     str(run_dir), f"{mode}/{f.stem}/seed{seed}"))
                keys.append((mode, f.stem, seed))
    check_tasks(tasks)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_study_toml(out_dir / "study.toml", {
        "kind": "layouts", "worlds": str(worlds_dir), "files": [str(f) for f, _ in loaded],
        "skipped": skipped, "overrides": list(overrides), "variation": variation,
        "seeds": seeds if isinstance(seeds, int) else list(seeds), "sensing": modes},
        loaded[0][1])
    return _finish(out_dir, str(worlds_dir), overrides, tasks, keys, layouts, modes,
                   backend, progress, widths, "file", str(worlds_dir), skipped)


def _run_row(mode: str, lay: int, seed: int, res: RunResult, layout: dict[str, Any]
             ) -> dict[str, Any]:
    s, o = res.summary, res.extra
    return {
        "sensing": mode, "layout": lay, "seed": seed, "success": o["success"],
        "failure_class": o["failure_class"], "failure_detail": o["failure_detail"],
        "also": o["also"], "goal_reached": bool(s["goal_reached"]),
        "time_to_goal_s": s.get("time_to_goal_s"),
        "time_ratio": s.get("efficiency", {}).get("time_ratio", math.nan),
        "wait_fraction": s.get("leader", {}).get("wait_fraction", math.nan),
        "followers": o.get("followers"), "side_panels": o.get("side_panels"),
        "collisions": o["collisions"],
        "violations": o["violations"], "violated": o["violated"],
        "worst_follower_tag_loss_rate": o["worst_follower_tag_loss_rate"],
        "longest_tag_loss_s": o["longest_tag_loss_s"], "long_tag_loss": o["long_tag_loss"],
        "min_follower_obstacle_distance_m": o["min_follower_obstacle_distance_m"],
        "min_link_distance_m": o["min_link_distance_m"], "entered_band": o["entered_band"],
        "estimate_error_max_m": o["estimate_error_max_m"],
        "estimate_off_longest_s": o["estimate_off_longest_s"],
        "max_omega_sign_changes_per_s": o.get("max_omega_sign_changes_per_s", math.nan),
        "max_v_sign_changes_per_s": o.get("max_v_sign_changes_per_s", math.nan),
        "period2": bool(o.get("period2", False)),
        "period2_where": o.get("period2_where", ""),
        "goal_distance_m": layout["goal_distance_m"],
        "goal_bearing_rad": layout["goal_bearing_rad"], "obstacles": layout["obstacles"],
        "passage_m": layout["passage_m"], "needs_band": layout["needs_band"],
        "wall_time_s": s.get("wall_time_s"), "run_dir": res.task.run_dir,
    }


def csv_cell(v: Any) -> str:
    """One results.csv cell: empty for None/NaN, 1/0 for bools, %.6g floats, quoted text."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    text = str(v)
    return '"' + text.replace('"', '""') + '"' if ("," in text or '"' in text) else text


def results_csv(result: LayoutsResult) -> str:
    """results.csv: one row per run, :data:`CSV_COLUMNS`."""
    lines = [",".join(CSV_COLUMNS)]
    lines += [",".join(csv_cell(r.get(c)) for c in CSV_COLUMNS) for r in result.runs]
    return "\n".join(lines) + "\n"


def write_layouts_files(out_dir: Path, spec: str, overrides: list[str],
                        result: LayoutsResult) -> None:
    """results.csv, summary.json, gallery.png and layouts.png, each written atomically."""
    from vision_transport.eval.views.layout_gallery import Panel, gallery_png, worlds_png

    atomic_write_text(out_dir / "results.csv", results_csv(result))
    atomic_write_text(out_dir / "summary.json", json.dumps(json_safe({
        "scenario": spec, "split": result.split, "overrides": overrides,
        "family": _family(result), "redrawn": sum(int(x.get("redraws", 0))
                                                  for x in result.layouts),
        **({"worlds": result.worlds, "skipped": result.skipped} if result.worlds else {}),
        "widths": result.widths,
        "layouts": result.layouts, "modes": result.modes, "resumed": result.resumed,
        "runs": result.runs}), indent=2) + "\n")
    panels = []
    for r in result.runs:
        if not r["success"]:
            run_dir = Path(r["run_dir"])
            label = CLASS_LABELS.get(r["failure_class"], r["failure_class"])
            panels.append(Panel(run_dir, load_scenario(str(run_dir / "scenario.toml")),
                                f"{r['sensing']} layout {r['layout']} seed {r['seed']}: "
                                f"{label}\n{_short(r['failure_detail'])}"))
    gallery_png(out_dir / "gallery.png", panels, f"{spec}: failed runs")
    worlds_png(out_dir / "layouts.png", _worlds(result), f"{spec}: the {result.split} "
               f"{_family(result)} layouts")


def _family(result: LayoutsResult) -> str:
    return "/".join(dict.fromkeys(str(x.get("family", "mixed")) for x in result.layouts))


def _worlds(result: LayoutsResult) -> list[tuple[Any, str]]:
    """Each layout's world, read from the scenario.toml of its first run, and a title."""
    first: dict[Any, str] = {}
    for r in result.runs:
        first.setdefault(r["layout"], r["run_dir"])
    out = []
    for x in result.layouts:
        if x["layout"] not in first:
            continue
        sc = load_scenario(str(Path(first[x["layout"]]) / "scenario.toml"))
        redrawn = f", {x['redraws']} redrawn" if x.get("redraws") else ""
        out.append((sc, f"layout {x['layout']}: passage {x['passage_m']:.2f} m{redrawn}"))
    return out


def _short(text: str, n: int = 48) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


def format_layouts(result: LayoutsResult) -> list[str]:
    """The study as a table: one line per sensing mode, then one per failed run."""
    w = result.widths
    needs = sum(bool(x["needs_band"]) for x in result.layouts)
    redrawn = sum(int(x.get("redraws", 0)) for x in result.layouts)
    if result.worlds:
        out = [f"{len(result.layouts)} worlds from {result.worlds}; {needs} need the "
               "(2b)/(2d) Q bands"]
        out += [f"  skipped {x['file']}: {x['error']}" for x in result.skipped]
    else:
        out = [f"{len(result.layouts)} {result.split} {_family(result)} layouts: "
               f"W = {w['min_m']:.2f} m (formation plus margins {w['formation_m']:.2f} m + "
               f"min gap {w['min_gap_m']:.2f} m), solvable >= {w['scaled_m']:.2f} m "
               f"(scaled to r- = {w['r_minus']:.2f}); {needs} need the (2b)/(2d) Q bands "
               f"(passage < {w['band_m']:.2f} m); {redrawn} unsolvable draws redrawn"]
    head = (f"{'sensing':>8} {'runs':>5} {'success [95% CI]':>20} "
            + " ".join(f"{CLASS_LABELS[c]:>13}" for c in FAILURE_CLASSES)
            + f" {'tag loss med/worst':>19} {'>5 s':>5} {'in band':>8}"
            + f" {'succ. sc/s w/v':>15} {'p2':>3}")
    out.append(head)

    def pct(v: float) -> str:
        return "   -" if v is None or not math.isfinite(v) else f"{100 * v:4.0f}"

    for mode, a in result.modes.items():
        rate = (f"{pct(a['success_rate']).strip()}% [{pct(a['success_rate_lo']).strip()}, "
                f"{pct(a['success_rate_hi']).strip()}]")
        loss = (f"{pct(a['median_worst_follower_tag_loss_rate']).strip()}% / "
                f"{pct(a['worst_follower_tag_loss_rate']).strip()}%")
        out.append(f"{mode:>8} {a['runs']:5d} {rate:>20} "
                   + " ".join(f"{a['failures'][c]:13d}" for c in FAILURE_CLASSES)
                   + f" {loss:>19} {a['long_tag_losses']:5d} "
                   f"{pct(a['entered_band_rate']):>7}%"
                   f" {a['success_max_omega_sign_changes_per_s']:7.2f}/"
                   f"{a['success_max_v_sign_changes_per_s']:<7.2f} "
                   f"{a['success_period2_runs']:3d}")
    for r in result.runs:
        if not r["success"]:
            loss = r["worst_follower_tag_loss_rate"]
            longest = r["longest_tag_loss_s"]
            out.append(
                f"  {r['sensing']} layout {r['layout']} seed {r['seed']}: "
                f"{CLASS_LABELS[r['failure_class']]}: {r['failure_detail']}"
                + (f" | also: {r['also']}" if r["also"] else "")
                + f" | tag loss {pct(loss).strip()}%, longest "
                + ("-" if longest is None or not math.isfinite(longest) else f"{longest:.1f} s"))
    panels = sum(a["side_panel_runs"] for a in result.modes.values())
    out.append(f"tag.side_panels on in {panels} of {len(result.runs)} runs"
               + (f"; {result.resumed} read back (resumed)" if result.resumed else ""))
    return out


__all__ = ["CSV_COLUMNS", "SENSING_CHOICES", "LayoutsResult", "aggregate_mode", "csv_cell",
           "format_layouts", "layout_measure", "results_csv", "run_layouts", "run_worlds",
           "sensing_modes", "write_layouts_files"]
