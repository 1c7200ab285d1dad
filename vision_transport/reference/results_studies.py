"""The tables of the study parts (layouts, faults, tune), from their study folders."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vision_transport.reference.results_tables import (
    CONSTRAINTS,
    fmt_fixed,
    fmt_interval,
    fmt_pair,
    fmt_percent,
    load_json,
    make_table,
)

# layouts: the layout benchmark

#: The robot sets of the layout benchmark (each with its own camera, camera sensing).
LAYOUT_ROBOTS = ("paper-experiment", "paper-sim")
#: The plant of each layout part: the built-ins' own (the drive plant) and the ideal one.
LAYOUT_PLANTS = {"layouts": "diff_drive", "layouts-ideal": "ideal"}


def _layout_row(s: dict[str, Any], plant: str, m: dict[str, Any]) -> list[Any]:
    runs = [r for r in s["runs"] if r["sensing"] == "camera"]
    n_lay, n_seed = len({r["layout"] for r in runs}), len({r["seed"] for r in runs})
    f = m["failures"]
    return [s["scenario"], plant, f"{m['runs']} ({n_lay} x {n_seed})",
            f"{100 * m['success_rate']:.0f} % [{100 * m['success_rate_lo']:.0f}, "
            f"{100 * m['success_rate_hi']:.0f}]", f["leader_stuck_or_timeout"],
            f["formation_broken"], f["collision"], f["estimator_diverged"],
            f"{fmt_percent(m['median_worst_follower_tag_loss_rate'], 0)} / "
            f"{fmt_percent(m['worst_follower_tag_loss_rate'], 0)}", m["long_tag_losses"],
            fmt_percent(m["entered_band_rate"], 0),
            fmt_pair(m["success_max_omega_sign_changes_per_s"],
                  m["success_max_v_sign_changes_per_s"], 2), m["success_period2_runs"]]


def build_layouts(work: Path, plant: str = "diff_drive") -> dict[str, Any]:
    """The layout benchmark's tables with ``plant`` (``plant.model``), camera sensing."""
    studies = {r: load_json(work / r / "summary.json") for r in LAYOUT_ROBOTS}
    rows, failures = [], []
    for s in studies.values():
        rows.append(_layout_row(s, plant, s["modes"]["camera"]))
        failures += [[s["scenario"], plant, r["layout"], r["seed"], r["failure_class"],
                      r["failure_detail"]] for r in s["runs"] if not r["success"]]
    cols = ["robots", "plant", "runs (layouts x seeds)", "success [95 % CI]",
            "stuck / timed out", "formation broken", "collision", "estimator diverged",
            "worst-follower tag loss (median / worst)", "losses > 5 s", "inside a Q band",
            "successes: max sign changes/s ω / v", "successes with period-2"]
    caption = (f"Generated layouts x run seeds, the scenario's own robots and camera, "
               f"camera sensing, plant.model = {plant!r}, [variation] on. Success: goal "
               "reached, no constraint broken, no collision "
               "(Wilson 95 % interval over runs; runs of one layout are not independent).")
    return {"tables": [make_table("layouts", caption, cols, rows),
                       make_table("failures", "The runs that failed, by class.",
                              ["robots", "plant", "layout", "seed", "class", "detail"],
                              failures)],
            "data": {k: {key: v for key, v in s.items() if key != "layouts"}
                     for k, s in studies.items()}}


# faults: the fault table

FAULT_RUNS = (("paper-experiment", "3"), ("paper-sim", "0"))


def _seeds(seeds: list[int]) -> str:
    seeds = sorted(seeds)
    if seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 1:
        return f"seeds {seeds[0]}-{seeds[-1]}"
    return "seed" + ("s " if len(seeds) > 1 else " ") + ", ".join(map(str, seeds))


def _fault_row(scenario: str, case: str, c: dict[str, Any], seeds: list[int]) -> list[Any]:
    viol = ", ".join(f"{CONSTRAINTS.get(k, k)} {n}" for k, n in c["violated_steps"].items() if n)
    mg = c["min_margins"]
    return [scenario, case, f"{c['runs']} ({_seeds(seeds)})",
            f"{c['successes']}/{c['runs']} [{100 * c['success_rate_lo']:.0f}, "
            f"{100 * c['success_rate_hi']:.0f}] %", viol or "0",
            f"{fmt_percent(c['mean_worst_follower_tag_loss_rate'])[:-2]} / "
            f"{fmt_percent(c['worst_follower_tag_loss_rate'])}", f"{c['longest_tag_loss_s']:.1f} s",
            fmt_pair(c["mean_final_tracking_error_m"], c["worst_final_tracking_error_m"], 3, " m"),
            f"{fmt_fixed(mg['margin_obstacle_m'], 2)} / {fmt_fixed(mg['margin_link_m'], 2)} / "
            f"{fmt_fixed(mg['margin_robot_m'], 2)} / {fmt_fixed(mg['margin_scale'], 3)}"]


def _study_plant(folder: Path) -> str:
    """``plant.model`` of the study in ``folder`` (its study.toml; ideal before plants)."""
    import tomllib

    try:
        data = tomllib.loads((folder / "study.toml").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "ideal"
    return str(data.get("plant", {}).get("model", "ideal"))


def build_faults(work: Path) -> dict[str, Any]:
    studies = {key: load_json(work / key / "summary.json") for key, _ in FAULT_RUNS}
    plants = ", ".join(sorted({_study_plant(work / key) for key, _ in FAULT_RUNS}))
    rows, failures = [], []
    for s in studies.values():
        for case, c in s["cases"].items():
            seeds = [r["seed"] for r in s["runs"] if r["case"] == case]
            rows.append(_fault_row(s["scenario"], case, c, seeds))
            failures += [[s["scenario"], case, f["seed"], f["class"], f["detail"]]
                         for f in c["failures"]]
    cols = ["scenario", "case", "runs", "success [95 % CI]", "violated steps",
            "worst-follower tag loss mean / worst", "longest loss",
            "final tracking error mean / worst", "min margin 2b / 2d / 2c (m) / 2a"]
    caption = ("Each fault alone and the harsh preset's faults combined, over seeds "
               f"(640x480, window mode, [variation] on, plant.model = {plants}). Success: "
               "goal reached, no constraint broken, no collision (Wilson 95 % interval).")
    return {"tables": [make_table("faults", caption, cols, rows),
                       make_table("failures", "The runs that failed.",
                              ["scenario", "case", "seed", "class", "detail"], failures)],
            "data": studies}


# tune: the delta_c x k_c grid with intervals, then fresh seeds

TUNE_RUNS = (("grid", ("--delta-c", "0:0.5:6", "--k-c", "0.25,0.5,1,1.5,2,3", "--seeds", "3")),
             ("fresh-seeds", ("--delta-c", "0.2,0.4", "--k-c", "1,3", "--seeds", "3,4,5")))


def _tune_row(p: dict[str, Any]) -> list[Any]:
    n = int(p["n_seeds"])
    return [round(p["delta_c_rad"], 3), round(p["k_c"], 3),
            fmt_percent(p["worst_follower_tag_loss_rate_mean"]) + fmt_interval(
                p["worst_follower_tag_loss_rate_lo"], p["worst_follower_tag_loss_rate_hi"]),
            fmt_percent(p["tag_loss_rate_mean"]), round(p["longest_tag_loss_s_mean"], 1),
            f"{round(p['goal_reached_mean'] * n)} of {n}", round(p["violations_mean"], 1),
            round(p["pan_effort_rad_mean"], 2), round(p["pan_reversals_mean"], 1)]


def _near(p: dict[str, Any] | None, dc: float, kc: float) -> bool:
    return p is not None and abs(p["delta_c_rad"] - dc) < 1e-9 and abs(p["k_c"] - kc) < 1e-9


def build_tune(work: Path) -> dict[str, Any]:
    grid, fresh = (load_json(work / key / "sweep.json") for key, _ in TUNE_RUNS)
    cols = ["δc (rad)", "kc (1/s)", "worst-follower tag loss [95 % CI]", "overall",
            "longest loss (s)", "goal", "violations", "pan effort (rad)", "pan reversals"]
    paper = fresh["scenario_gains"]
    fresh_rows = []
    for p in fresh["points"]:
        how = ("the paper's" if _near(p, *paper) else "best of the grid"
               if _near(grid["best"], p["delta_c_rad"], p["k_c"]) else "")
        fresh_rows.append([*_tune_row(p)[:2], how, *_tune_row(p)[2:]])

    def seeds(s: dict) -> str:
        return ", ".join(map(str, s["seeds"]))

    # sweep.json names its plant and objective since issue 30 (before: ideal, tag loss).
    objective = grid.get("objective") or {"name": "tag-loss"}
    where = (f"{grid['scenario']}, plant.model = {grid.get('plant') or 'ideal'}, objective "
             f"{objective['name']}, [variation] on; means over seeds")
    best = grid["best"]
    note = ("Best feasible point of the grid: " + (f"δc {best['delta_c_rad']:g}, kc "
            f"{best['k_c']:g}." if best else "none."))
    return {"tables": [
        make_table("grid", f"The δc x kc grid ({where} {seeds(grid)}; 95 % t intervals, goal "
               "as reached of run).", cols, [_tune_row(p) for p in grid["points"]]),
        make_table("fresh-seeds", f"Chosen gains against the paper's on seeds the grid did not "
               f"use ({where} {seeds(fresh)}).", cols[:2] + ["chosen how"] + cols[2:],
               fresh_rows)],
        "notes": note, "data": {"grid": grid, "fresh-seeds": fresh}}


# families: the held-out worlds of issue 31, per family and split

#: The families of the family parts, in order (the mixed one has its own parts above).
FAMILY_PARTS = ("wall", "chicane", "clutter", "narrow", "behind", "crowd", "crossing")
#: The families whose dev runs are also measured with the realistic camera.
WEBCAM_FAMILIES = ("mixed", "chicane")


def family_steps(family: str, split: str, count: int, seeds: int,
                 preset: str | None = None) -> list[tuple[str, tuple[str, ...]]]:
    """(work key, ``layouts`` arguments) of one family part: both robot sets, and for
    ``crowd`` both of its worlds."""
    worlds = ("mixed", "wall") if family == "crowd" else (None,)
    out = []
    for robots in LAYOUT_ROBOTS:
        for world in worlds:
            key = robots + ("" if world is None else f"-{world}")
            args = ["layouts", robots, "--count", str(count), "--seeds", str(seeds),
                    "--sensing", "camera", "--split", split, "--family", family, "--resume"]
            if world is not None:
                args += ["--set", f"layout.crowd_world={world}"]
            if preset:
                args += ["--preset", preset]
            out.append((key, tuple(args)))
    return out


def build_family(work: Path, family: str, split: str, preset: str | None = None
                 ) -> dict[str, Any]:
    """One family's table: per robot set (and crowd world), success, failures by class,
    the medians the issue's targets are on, redrawn layouts and (crossing) the contacts
    people made."""
    keys = [k for k, _ in family_steps(family, split, 1, 1, preset)]
    studies = {k: load_json(work / k / "summary.json") for k in keys}
    rows, failures = [], []
    for key, s in studies.items():
        m = s["modes"]["camera"]
        runs = [r for r in s["runs"] if r["sensing"] == "camera"]
        n_lay, n_seed = len({r["layout"] for r in runs}), len({r["seed"] for r in runs})
        f = m["failures"]
        rows.append([key, _study_plant(work / key), f"{m['runs']} ({n_lay} x {n_seed})",
                     f"{100 * m['success_rate']:.0f} % [{100 * m['success_rate_lo']:.0f}, "
                     f"{100 * m['success_rate_hi']:.0f}]", f["leader_stuck_or_timeout"],
                     f["formation_broken"], f["collision"], f["estimator_diverged"],
                     f"{fmt_percent(m['median_worst_follower_tag_loss_rate'], 0)} / "
                     f"{fmt_percent(m['worst_follower_tag_loss_rate'], 0)}",
                     fmt_percent(m["median_wait_fraction"], 0),
                     fmt_fixed(m["median_time_ratio"], 2), s.get("redrawn", 0),
                     _panels(runs)])
        failures += [[key, r["layout"], r["seed"], r["failure_class"], r["failure_detail"]]
                     for r in runs if not r["success"]]
    cols = ["robots", "plant", "runs (layouts x seeds)", "success [95 % CI]",
            "stuck / timed out", "formation broken", "collision", "estimator diverged",
            "worst-follower tag loss (median / worst)", "leader wait (median)",
            "time ratio (median)", "unsolvable draws redrawn", "tag.side_panels"]
    camera = f"the {preset} camera preset" if preset else "each robot set's own camera"
    caption = (f"The {family} family, {split} layouts x run seeds, {camera}, camera "
               "sensing, [variation] on. Success: goal reached, no constraint broken, no "
               "collision a robot caused (Wilson 95 % interval over runs).")
    return {"tables": [make_table(f"{family}-{split}", caption, cols, rows),
                       make_table("failures", "The runs that failed, by class.",
                                  ["robots", "layout", "seed", "class", "detail"],
                                  failures)],
            "data": {k: {key: v for key, v in s.items() if key != "layouts"}
                     for k, s in studies.items()}}


def _panels(runs: list[dict[str, Any]]) -> str:
    """Whether the runs' leaders carried the side panels: on, off, or on in k of n (a
    crowd gives them to its hexagon; studies before the column say nothing)."""
    known = [r["side_panels"] for r in runs if r.get("side_panels") is not None]
    if not known:
        return "-"
    k = sum(map(bool, known))
    return "on" if k == len(known) else "off" if k == 0 else f"on in {k} of {len(known)}"


# render: windowed against full-frame rendering on whole runs of generated layouts

#: The families and layouts per family of the render comparison (20 runs per robot set).
RENDER_FAMILIES = ("mixed", "wall", "chicane", "clutter", "behind")
RENDER_LAYOUTS = 4


def build_render(work: Path) -> dict[str, Any]:
    """Per robot set and run pair: success, worst-follower tag loss and goal time in each
    mode and the largest pose difference; then the agreement over all pairs."""
    cols = ["robots", "family", "layout", "success full / window",
            "worst-follower tag loss full / window", "goal s full / window",
            "largest pose difference (m)"]
    rows, agree = [], []
    data = {}
    for robots in LAYOUT_ROBOTS:
        pairs = load_json(work / robots / "compare.json")
        data[robots] = pairs
        for r in pairs:
            goal = "/".join("-" if r[k] is None else f"{r[k]:.1f}"
                            for k in ("goal_s_full", "goal_s_window"))
            rows.append([robots, r["family"], r["layout"],
                         f"{'yes' if r['success_full'] else 'no'} / "
                         f"{'yes' if r['success_window'] else 'no'}",
                         f"{fmt_percent(r['loss_full'])} / {fmt_percent(r['loss_window'])}",
                         goal, fmt_fixed(r["pose_diff_m"], 3)])
        same = sum(r["success_full"] == r["success_window"] for r in pairs)
        agree.append([robots, f"{same} of {len(pairs)}",
                      fmt_percent(max(abs(r["loss_full"] - r["loss_window"]) for r in pairs)),
                      fmt_fixed(max(r["pose_diff_m"] for r in pairs), 3)])
    caption = (f"Generated dev layouts 0-{RENDER_LAYOUTS - 1} of the families "
               f"{', '.join(RENDER_FAMILIES)}, one run seed, each robot set's own camera "
               "and plant, run once rendering the whole frame and once the window "
               "(camera.render_mode).")
    return {"tables": [
        make_table("render-agreement", caption, ["robots", "pairs agreeing on success",
                                                 "largest tag-loss difference",
                                                 "largest pose difference (m)"], agree),
        make_table("render-pairs", "Every run pair.", cols, rows)], "data": data}
