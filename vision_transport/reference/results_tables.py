"""The tables of the parts that run and benchmark single runs (scenarios, controller,
table1, sensing, loop), and the cell formats every part's tables share."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any


def load_json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


def fmt_cell(x: Any) -> Any:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def make_table(name: str, caption: str, columns: list[str], rows: list[list[Any]]
           ) -> dict[str, Any]:
    return {"name": name, "caption": caption, "columns": columns,
            "rows": [[fmt_cell(x) for x in row] for row in rows]}


def fmt_percent(x: float | None, digits: int = 1) -> str:
    return "-" if x is None else f"{100 * x:.{digits}f} %"


def fmt_fixed(x: float | None, digits: int) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def fmt_pair(a: float | None, b: float | None, digits: int, unit: str = "") -> str:
    return f"{fmt_fixed(a, digits)} / {fmt_fixed(b, digits)}{unit}"


def fmt_interval(lo: float | None, hi: float | None) -> str:
    """`` [lo, hi]`` in percent, or nothing without an interval (one seed)."""
    return "" if lo is None or hi is None else f" [{100 * lo:.1f}, {100 * hi:.1f}]"


def fmt_ratio(r: float) -> str:
    return f"{r:.1f}x" if r < 10 else f"{r:.0f}x"


# abbreviations of summary.json's constraint names, as the paper numbers them
CONSTRAINTS = {"formation_scale": "2a", "obstacle_distance": "2b", "robot_distance": "2c",
               "link_distance": "2d", "velocity": "2e", "sensor_range": "2f",
               "scalable": "2g"}

def max_finite(values) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return max(vals) if vals else None


# scenarios: whole runs of the built-ins, as a user runs them
SCENARIO_RUNS = (("paper-experiment", 0), ("paper-experiment", 1), ("paper-sim", 0))


def _pose_error_rms(camera_csv: Path) -> float | None:
    """RMS over detected frames of the leader position from one frame against truth."""
    sq, n = 0.0, 0
    with camera_csv.open(newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            if r["detected"] == "1" and r["est_x_m"]:
                sq += ((float(r["est_x_m"]) - float(r["true_x_m"])) ** 2
                       + (float(r["est_y_m"]) - float(r["true_y_m"])) ** 2)
                n += 1
    return math.sqrt(sq / n) if n else None


def _run_figures(run: Path) -> dict[str, Any]:
    s = load_json(run / "summary.json")
    fol, smooth = list(s["followers"].values()), list(s.get("smoothness", {}).values())
    return {
        "scenario": s["scenario"], "seed": s["seed"], "goal_reached": s["goal_reached"],
        "time_to_goal_s": s["time_to_goal_s"], "sim_time_s": s["sim_time_s"],
        "camera_frames": s["camera_frames"], "tag_loss_rate": s["tag_loss_rate"],
        "worst_follower_tag_loss_rate": max_finite(f["tag_loss_rate"] for f in fol),
        "violated_steps": s["constraint_violations"],
        "pose_error_rms_m": _pose_error_rms(run / "camera.csv"),
        "final_tracking_error_m": max_finite(f["final_tracking_error_m"] for f in fol),
        "true_final_tracking_error_m": max_finite(f.get("true_final_tracking_error_m")
                                            for f in fol),
        "omega_sign_changes_per_s": max_finite(r["omega_sign_changes_per_s"] for r in smooth),
        "v_sign_changes_per_s": max_finite(r["v_sign_changes_per_s"] for r in smooth),
        "period2": any(r["period2"] for r in smooth),
        "wall_time_s": s["wall_time_s"], "real_time_factor": s["real_time_factor"],
        "plant": s.get("plant", {}).get("model", "ideal")}


def build_scenarios(work: Path) -> dict[str, Any]:
    runs = [_run_figures(work / f"{name}-seed{seed}") for name, seed in SCENARIO_RUNS]
    cm = 100.0
    rows = [[r["scenario"], r["seed"], "yes" if r["goal_reached"] else "no",
             "not reached" if r["time_to_goal_s"] is None else round(r["time_to_goal_s"], 1),
             fmt_percent(r["tag_loss_rate"]), fmt_percent(r["worst_follower_tag_loss_rate"]),
             sum(r["violated_steps"].values()),
             None if r["pose_error_rms_m"] is None else round(cm * r["pose_error_rms_m"], 1),
             fmt_pair(cm * r["final_tracking_error_m"], cm * r["true_final_tracking_error_m"], 1),
             fmt_pair(r["omega_sign_changes_per_s"], r["v_sign_changes_per_s"], 2),
             "yes" if r["period2"] else "no", round(r["wall_time_s"]),
             round(r["real_time_factor"], 2)] for r in runs]
    cols = ["scenario", "seed", "goal", "time to goal (s)", "tag loss", "worst follower",
            "violated steps", "pose error RMS (cm)", "final error, sensed / true (cm)",
            "sign changes/s ω / v (worst robot)", "period-2", "wall time (s)",
            "real-time factor"]
    plants = ", ".join(sorted({r["plant"] for r in runs}))
    caption = (f"Whole runs of the built-in scenarios (default configuration, plant.model "
               f"= {plants}, plots off). "
               "Tag loss: share of frames without a detection, over all followers and for "
               "the worst one; violated steps: logged steps breaking (2a)-(2g) on ground "
               "truth, summed over the constraints; pose error: RMS over detected frames "
               "of the leader position from one frame against truth; final error: worst "
               "follower's own (sensed) and true tracking error.")
    return {"tables": [make_table("scenarios", caption, cols, rows)], "data": {"runs": runs}}


# controller: bench controller


def build_controller(work: Path) -> dict[str, Any]:
    d = load_json(work / "controller.json")
    met = d["meets_targets"]

    def target(key: str, text: str) -> str:
        return f"{text}: {'met' if met[key] else 'not met'}"

    def row(label: str, st: dict, tgt: str = "") -> list[Any]:
        return [label, round(st["median"], 1), round(st["iqr"], 1), tgt]

    def scaled(key: str) -> str:
        return " / ".join(f"{d[key][n]['median']:.0f}" for n in ("10", "100", "1000"))

    t = d["targets"]
    rows = [
        row(f"leader step (Algorithm 1, {d['scan_points']}-point scan)", d["leader_step_us"]),
        row(f"follower step (Algorithm 3, {d['follower_terms']} constraint terms)",
            d["follower_step_us"],
            target("follower_step_median_us", f"≤ {t['follower_step_median_us']:g} µs")),
        row("the same, compiled (method 'jit')", d["follower_step_jit_us"],
            target("follower_step_jit_median_us",
                   f"≤ {t['follower_step_jit_median_us']:g} µs")),
        row("follower reference (Algorithm 2)", d["follower_reference_us"]),
        ["follower step, +10 / +100 / +1000 scalable constraints", scaled("scaling"), "", ""],
        ["the same, compiled", scaled("scaling_jit"), "", ""],
        ["t(1000) / t(100)", f"{d['ratio_1000_100']:.1f} (compiled "
         f"{d['ratio_1000_100_jit']:.1f})", "",
         target("ratio_1000_100", f"≤ {t['ratio_1000_100']:g}")]]
    if d.get("leader_step_jit_us"):
        rows.append(row("leader step, compiled (leader.method 'jit')",
                        d["leader_step_jit_us"]))
    caption = (f"Microseconds per step, {d['repeats']} steps per figure, each timed alone "
               f"over the benchmark's pool (follower 1 of paper-sim, seed {d['seed']}).")
    cols = ["figure", "median (µs)", "IQR (µs)", "target"]
    return {"tables": [make_table("controller", caption, cols, rows)], "data": d}


# table1: bench table1, numpy and compiled

TABLE1_METHODS = ("ours", "cbf_qp", "hqp", "cbf_qp_central", "hqp_central")
TABLE1_HERE = {"CBF-QP, centralised": "cbf_qp_central", "CBF-QP, distributed": "cbf_qp",
               "HQP, distributed": "hqp"}


def _table1_side(d: dict[str, Any]) -> list[list[Any]]:
    m = d["settings"]["paper"]["methods"]

    def paper(fig: list[float] | None) -> list[Any]:
        return [None, None] if fig is None else list(fig)

    def here(st: dict | None) -> list[Any]:
        return [None, None] if st is None else [round(st["median"] / 1000, 4),
                                                round(st["iqr"] / 1000, 4)]

    rows = []
    for name, figs in d["paper"].items():
        if name != "Ours":
            hq = m["hqp_central"] if name.startswith("HQP") else None
            rows.append([name, *paper(figs["generation"]), *here(None),
                         *paper(figs["tracking"]), *here(hq), fmt_ratio(hq["ratio"]) if hq else ""])
    for name, key in TABLE1_HERE.items():
        rows.append([name, *here(None), *here(None), *here(None), *here(m[key]),
                     fmt_ratio(m[key]["ratio"])])
    ours = d["paper"]["Ours"]
    rows.append(["Ours", *paper(ours["generation"]), *here(d["leader_us"]),
                 *paper(ours["tracking"]), *here(m["ours"]), "1.0x"])
    return rows


def _table1_tables(d: dict[str, Any]) -> list[dict[str, Any]]:
    method, st = d["method"], d["settings"]
    side_cols = ["method", "generation: paper mean (ms)", "paper std", "here median (ms)",
                 "here IQR", "tracking: paper mean (ms)", "paper std", "here median (ms)",
                 "here IQR", "ratio"]
    scale_rows, status_rows = [], []
    for name, s in st.items():
        mm = s["methods"]
        alone = mm["ours"].get("alone")
        scale_rows.append([name, s["terms_per_follower"], mm["hqp_central"].get("constraints"),
                           round(mm["ours"]["median"], 1),
                           round(alone["median"], 1) if alone else "-"]
                          + [f"{mm[k]['median']:.1f} ({fmt_ratio(mm[k]['ratio'])})"
                             for k in TABLE1_METHODS[1:]])
        status_rows.append([name] + ["{optimal}/{relaxed}/{infeasible}".format(
            **mm[k]["status"]) for k in TABLE1_METHODS[1:]])
    p = st["paper"]
    how = f"seed {d['seed']}; constraints evaluated by method '{method}'"
    where = (f"paper-sim, {p['followers']} followers, {p['terms_per_follower']} terms per "
             f"follower, {p['rounds']} rounds, {how}")
    return [
        make_table(f"side-by-side-{method}", f"Table I side by side ({where}). Paper: MATLAB, "
               "i7-12700H, mean and std; here: median and IQR on this machine.",
               side_cols, _table1_side(d)),
        make_table(f"scaling-{method}", f"Median µs per step, ratio over ours ({how}): ours "
               "(interleaved with the baselines, and alone on the same states) and the "
               "distributed forms per follower, the centralised per team.",
               ["setting", "terms", "rows", "ours", "ours alone", *TABLE1_METHODS[1:]],
               scale_rows),
        make_table(f"status-{method}", f"Solver status counts optimal/relaxed/infeasible over "
               f"the timed steps ({how}).", ["setting", *TABLE1_METHODS[1:]], status_rows)]


def build_table1(work: Path) -> dict[str, Any]:
    runs = [load_json(work / f"table1-{m}.json") for m in ("fast", "jit")]
    notes = []
    for d in runs:
        m = d["settings"]["paper"]["methods"]
        r = m["hqp_central"]["ratio"]
        notes.append(f"Method '{d['method']}': HQP (centralised) / ours = {r:.1f}x, CBF-QP "
                     f"(distributed) / ours = {m['cbf_qp']['ratio']:.1f}x; target ≥ "
                     f"{d['ratio_target']:g}x: {'met' if r >= d['ratio_target'] else 'not met'}.")
    return {"tables": [t for d in runs for t in _table1_tables(d)], "notes": " ".join(notes),
            "data": {d["method"]: d for d in runs}}


# sensing: sensing-check, 200 poses, seed 0

SENSING_RUNS = (("640x480-full", ()), ("640x480-window", ("--render-mode", "window")),
                ("320x240-full", ("--width", "320", "--height", "240")))


def _sensing_column(d: dict[str, Any]) -> list[str]:
    mm = 1000.0
    windows = (f"{d['windows']} (median {d['median_window_px']:.0f} px) / "
               f"{d['window_fallbacks']}" if d["render_mode"] == "window" else "-")
    return [
        fmt_percent(d["detection_rate_near"]), fmt_percent(d["detection_rate"]),
        f"{mm * d['position_rms_near_m']:.1f} mm, {fmt_percent(d['position_within_bound_near'])} "
        "of poses within",
        f"{mm * d['position_rms_m']:.1f} mm ({fmt_percent(d['position_rel_rms'], 2)} of range), "
        f"{fmt_percent(d['position_within_bound'])} within",
        f"{d['heading_rms_near_deg']:.2f}°", f"{d['heading_rms_deg']:.2f}°",
        f"{d['false_positives']} in {d['false_positive_frames']}",
        f"{d['render_ms']:.1f} / {d['detect_ms']:.1f} / {d['pnp_ms']:.1f} ms", windows,
        f"{mm * d['lidar_max_error_m']:.3f} mm"]


def build_sensing(work: Path) -> dict[str, Any]:
    runs = {key: load_json(work / key / "sensing.json") for key, _ in SENSING_RUNS}
    labels = ["detection, range ≤ 3 m & tilt ≤ 60° (target ≥ 99 %)",
              "detection, all poses (0.8-4 m, tilt ≤ 60°)",
              "position RMS, range ≤ 3 m (target per pose ≤ 1 % of range + 1 cm)",
              "position RMS, all poses", "heading RMS, range ≤ 3 m (target ≤ 2°)",
              "heading RMS, all poses", "false positives in frames without the tag (target 0)",
              "render / detect / PnP per frame", "windows / full-frame fallbacks",
              "lidar, max range error without noise (target ≤ 1 mm)"]
    cols = [_sensing_column(d) for d in runs.values()]
    rows = [[label, *(c[i] for c in cols)] for i, label in enumerate(labels)]
    first = next(iter(runs.values()))
    caption = (f"Tag detection, PnP and lidar against truth: {first['n_poses']} leader poses, "
               f"seed {first['seed']}, tag {first['tag_size_m']} m, hfov "
               f"{first['hfov_deg']:g}°, corner refinement '{first['refinement']}'.")
    cols_names = ["figure", *(k.replace("-", " ") for k in runs)]
    return {"tables": [make_table("sensing", caption, cols_names, rows)], "data": runs}


# loop: bench loop, per-stage times of the closed loop

LOOP_RUNS = (("paper-experiment", ("paper-experiment",)),
             ("paper-sim-30s", ("paper-sim", "--duration", "30")))
LOOP_FRAME = (("render", "render"), ("pixel noise", "noise"), ("detection", "detect"),
              ("PnP", "pnp"), ("perception", "perception"))
LOOP_STEP = (("lidar", "lidar"), ("controller", "controller"), ("logging", "logging"),
             ("other", "other"))


def _loop_cells(d: dict[str, Any]) -> list[list[Any]]:
    full, win = d["modes"]["full"], d["modes"]["window"]
    out = [[round(full["ms_per_frame"][k], 1), round(win["ms_per_frame"][k], 1),
            round(full["ms_per_frame"][k] / win["ms_per_frame"][k], 1)] for _, k in LOOP_FRAME]
    out += [[round(full["ms_per_step"][k], 1), round(win["ms_per_step"][k], 1), ""]
            for _, k in LOOP_STEP]
    out.append([round(full["real_time_factor"], 2), round(win["real_time_factor"], 2),
                round(d["ratio"]["real_time_factor"], 1)])
    out.append([fmt_percent(full["tag_loss_rate"], 2), fmt_percent(win["tag_loss_rate"], 2), ""])
    out.append(["", f"{win['window_frames']} / {win['fallbacks']} / {win['culled_frames']}", ""])
    out.append([round(full["mean_rendered_px"]), round(win["mean_rendered_px"]), ""])
    return out


def build_loop(work: Path) -> dict[str, Any]:
    runs = {key: load_json(work / f"{key}.json") for key, _ in LOOP_RUNS}
    cells = [_loop_cells(d) for d in runs.values()]
    labels = ([f"{name}, ms per follower frame" for name, _ in LOOP_FRAME]
              + [f"{name}, ms per control step" for name, _ in LOOP_STEP]
              + ["real-time factor", "tag loss",
                 "windows / full-frame fallbacks / culled full frames",
                 "pixels drawn per frame"])
    rows = [[label, *(v for c in cells for v in c[i])] for i, label in enumerate(labels)]
    cols = ["figure"] + [f"{key} {m}" for key in runs for m in ("full", "window", "ratio")]
    parts = [f"{key}: {d['modes']['window']['sim_time_s']:.1f} s simulated, "
             f"{d['modes']['window']['frames']} follower frames per mode"
             for key, d in runs.items()]
    caption = (f"Both render modes in one process at {next(iter(runs.values()))['width_px']}x"
               f"{next(iter(runs.values()))['height_px']} ({'; '.join(parts)}); ratio: full "
               "over window (real-time factor: window over full).")
    return {"tables": [make_table("loop", caption, cols, rows)], "data": runs}


#: the commit before issue 32's speed work: the baseline of part ``speed``.
SPEED_BASELINE = "4845e4c"


def _speed_controller_table(d: dict[str, Any]) -> dict[str, Any]:
    """``bench baseline --controller-rounds``: the steps' medians per round, baseline /
    new, and the ratios of the compiled follower step and of the leader step."""
    ctl = d["controller"]
    runs = list(zip(ctl["baseline"], ctl["new"], strict=True))

    def us(x: float | None) -> str:
        return "-" if x is None else f"{x:.1f}"

    def pair(key: str) -> list[str]:
        return [f"{us(b[key])} / {us(n[key])}" for b, n in runs]

    r = ctl["ratios"]
    rows = [["follower step, compiled, us", *pair("follower_jit")],
            ["new / baseline", *(f"{x:.2f}" for x in r["follower_jit"])],
            ["follower step, numpy, us", *pair("follower")],
            ["leader step, numpy, us", *pair("leader")],
            ["leader step, compiled, us", *pair("leader_jit")],
            ["leader, new (compiled where it is) / baseline", *(f"{x:.2f}" for x in
                                                                r["leader"])]]
    s = d["settings"]
    caption = (f"`bench controller` (paper-sim's follower 1, 360-point scans), median of "
               f"{s['controller_repeats']} calls stepped back to back, baseline "
               f"{d['baseline']['commit'][:7]} / new {d['new']['commit'][:7]}, the two "
               f"codes alternating, each pinned to core {s['core']}; mean ratios: "
               f"follower step {r['follower_jit_mean']:.2f}, leader step "
               f"{r['leader_mean']:.2f}.")
    cols = ["figure (baseline / new)"] + [f"round {k + 1}" for k in range(len(runs))]
    return make_table("speed-controller", caption, cols, rows)


def build_speed(work: Path, key: str = "speed") -> dict[str, Any]:
    """``bench baseline``'s comparison (the step ``key``'s output) as one table per
    scenario, the controller table and the tune row, each where it was run."""
    d = load_json(work / f"{key}.json")
    tables = []
    for sc, loop in d["loop"].items():
        runs = list(zip(loop["baseline"], loop["new"], strict=True))
        rows = [["real-time factor", *(f"{b['real_time_factor']:.2f} / "
                                       f"{n['real_time_factor']:.2f}" for b, n in runs)],
                ["new / baseline", *(f"{r:.2f}" for r in loop["ratios"])]]
        for label, key in LOOP_FRAME[:-1]:  # the stages, not their sum
            rows.append([f"{label}, ms per frame", *(
                f"{b['ms_per_frame'][key]:.2f} / {n['ms_per_frame'][key]:.2f}"
                for b, n in runs)])
        for label, key in LOOP_STEP:
            rows.append([f"{label}, ms per step", *(
                f"{b['ms_per_step'][key]:.2f} / {n['ms_per_step'][key]:.2f}" for b, n in runs)])
        rows.append(["tag loss", *(f"{100 * b['tag_loss_rate']:.2f} % / "
                                   f"{100 * n['tag_loss_rate']:.2f} %" for b, n in runs)])
        rows.append(["median window px / full-frame fallbacks", *(
            f"{b['median_window_px']:.0f}, {b['fallbacks']} / "
            f"{n['median_window_px']:.0f}, {n['fallbacks']}" for b, n in runs)])
        caption = (f"{sc}: `bench loop` window mode, baseline {d['baseline']['commit'][:7]} "
                   f"/ new {d['new']['commit'][:7]}, {d['settings']['duration_s']:g} s "
                   f"simulated per run, the two codes alternating, each pinned to core "
                   f"{d['settings']['core']}; mean ratio {loop['ratio_mean']:.2f}.")
        cols = ["figure (baseline / new)"] + [f"round {k + 1}" for k in range(len(runs))]
        tables.append(make_table(f"speed-{sc}", caption, cols, rows))
    if d.get("controller"):
        tables.append(_speed_controller_table(d))
    tune = d.get("tune")
    if tune:
        s = d["settings"]
        tables.append(make_table(
            "speed-tune", f"`tune {tune['scenario']} --trials {s['tune_trials']} --seeds "
            f"{s['tune_seeds']} --jobs {s['tune_jobs']}`, wall time, baseline first.",
            ["baseline s", "new s", "new / baseline"],
            [[round(tune["baseline_s"]), round(tune["new_s"]), round(tune["ratio"], 2)]]))
    return {"tables": tables, "data": d}
