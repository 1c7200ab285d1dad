"""Render modes compared on whole runs: does the window change what the followers see?

``vision-transport bench loop SCENARIO --compare --seeds 0,1,2 [--jobs N]`` runs the
scenario once per seed in each render mode (ordinary run directories under
``OUT/<mode>/seed<k>``, through :mod:`~vision_transport.studies.batch`, so a stopped
comparison resumes) and
tabulates, per seed and follower, the tag-loss rate in both modes, with goal and
violations; ``compare.json`` holds the table (written atomically).

``... --compare --layouts N [--families mixed,wall,...]`` instead runs generated layouts
0..N-1 of each family (``[layout] kind = "random"``, ``[variation]`` on, run seed
``scenario.seed``) in both modes, under ``OUT/<family>/layout<L>/<mode>/``, and
tabulates one row per run pair (:func:`compare_render_layouts`): success, worst-follower
tag loss and goal time in each mode and the largest distance between where a robot was
in the two runs at the same time (the window renders only part of each frame, so its
detections, and from the first differing one on the runs, may differ; this says by how
much).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vision_transport.config import RENDER_MODES as MODES
from vision_transport.eval.rundir.read import read_log
from vision_transport.eval.rundir.writer import atomic_write_text, json_safe
from vision_transport.studies.batch import Backend, RunTask, run_batch


def compare_render_modes(spec: str, seeds: list[int], out_dir: Path,
                         overrides: list[str] | None = None,
                         backend: Backend | None = None) -> list[dict[str, Any]]:
    """One run per (seed, mode) on the studies service (resumable); returns one row per
    seed and follower.

    Each row: ``seed, follower, loss_full, loss_window, loss_diff_pp`` (percentage
    points, window - full), ``goal_full, goal_window, violations_full,
    violations_window``, ``rtf_full, rtf_window``.
    """
    tasks = [RunTask(spec, (*(overrides or []), f"scenario.seed={seed}",
                            f"camera.render_mode={mode}"),
                     str(Path(out_dir) / mode / f"seed{seed}"), f"{mode} seed {seed}")
             for seed in seeds for mode in MODES]
    results = iter(run_batch(tasks, backend, desc="render modes"))
    rows = []
    for seed in seeds:
        summaries = {mode: next(results).summary for mode in MODES}
        full, win = summaries["full"], summaries["window"]
        for key in full["followers"]:
            lf = full["followers"][key]["tag_loss_rate"]
            lw = win["followers"][key]["tag_loss_rate"]
            rows.append({
                "seed": seed, "follower": int(key), "loss_full": lf, "loss_window": lw,
                "loss_diff_pp": 100.0 * (lw - lf),
                "goal_full": full["goal_reached"], "goal_window": win["goal_reached"],
                "violations_full": int(sum(full["constraint_violations"].values())),
                "violations_window": int(sum(win["constraint_violations"].values())),
                "rtf_full": full["real_time_factor"], "rtf_window": win["real_time_factor"],
            })
    atomic_write_text(Path(out_dir) / "compare.json",
                      json.dumps(json_safe(rows), indent=2) + "\n")
    return rows


def _worst_loss(summary: dict[str, Any]) -> float:
    return max((f["tag_loss_rate"] for f in summary["followers"].values()), default=0.0)


def largest_pose_difference(a: Path, b: Path) -> float:
    """The largest distance between where a robot was in run ``a`` and in run ``b`` at
    the same logged time, over the times both logged, m."""
    la, lb = read_log(Path(a) / "log.csv"), read_log(Path(b) / "log.csv")
    n = min(la.t_s.shape[0], lb.t_s.shape[0])
    r = min(len(la.robots), len(lb.robots))
    d = np.hypot(la["x_m"][:n, :r] - lb["x_m"][:n, :r], la["y_m"][:n, :r] - lb["y_m"][:n, :r])
    d = d[np.isfinite(d)]
    return float(d.max()) if d.size else math.nan


def compare_render_layouts(spec: str, families: Sequence[str], count: int, out_dir: Path,
                           overrides: Sequence[str] = (), backend: Backend | None = None
                           ) -> list[dict[str, Any]]:
    """Generated layouts 0..count-1 of each family, run in both render modes (module
    docstring); one row per (family, layout): ``family, layout, success_full,
    success_window, loss_full, loss_window`` (worst follower), ``goal_s_full,
    goal_s_window`` (None where not reached), ``pose_diff_m``. ``compare.json`` holds
    the rows."""
    base = ["variation.enabled=true", *overrides, "layout.kind=random"]
    keys = [(f, k) for f in families for k in range(count)]
    tasks = [RunTask(spec, (*base, f"layout.family={f}", f"layout.seed={k}",
                            f"camera.render_mode={mode}"),
                     str(Path(out_dir) / f / f"layout{k:03d}" / mode), f"{f} {k} {mode}")
             for f, k in keys for mode in MODES]
    results = iter(run_batch(tasks, backend, desc="render modes"))
    rows = []
    for family, k in keys:
        runs = {mode: next(results) for mode in MODES}
        full, win = runs["full"].summary, runs["window"].summary
        rows.append({
            "family": family, "layout": k,
            "success_full": bool(full["success"]), "success_window": bool(win["success"]),
            "loss_full": _worst_loss(full), "loss_window": _worst_loss(win),
            "goal_s_full": full.get("time_to_goal_s"),
            "goal_s_window": win.get("time_to_goal_s"),
            "pose_diff_m": largest_pose_difference(Path(runs["full"].task.run_dir),
                                                   Path(runs["window"].task.run_dir))})
    atomic_write_text(Path(out_dir) / "compare.json",
                      json.dumps(json_safe(rows), indent=2) + "\n")
    return rows


def format_compare_layouts(rows: list[dict[str, Any]]) -> list[str]:
    """The layout comparison, one line per run pair, then the agreement in numbers."""
    def goal(v: float | None) -> str:
        return "-" if v is None else f"{v:.1f}"

    lines = ["family   layout  success f/w  worst loss f/w   goal s f/w      pose diff m"]
    for r in rows:
        lines.append(
            f"{r['family']:8s} {r['layout']:6d}  {'yes' if r['success_full'] else 'no':>4s}/"
            f"{'yes' if r['success_window'] else 'no':3s}   {100 * r['loss_full']:5.1f}/"
            f"{100 * r['loss_window']:5.1f} %  {goal(r['goal_s_full']):>6s}/"
            f"{goal(r['goal_s_window']):6s}  {r['pose_diff_m']:.3f}")
    same = sum(r["success_full"] == r["success_window"] for r in rows)
    lines.append(f"{same} of {len(rows)} pairs agree on success; largest worst-follower "
                 "loss difference "
                 f"{max((abs(r['loss_full'] - r['loss_window']) for r in rows), default=0):.1%}")
    return lines


def format_compare(rows: list[dict[str, Any]]) -> list[str]:
    """The comparison as a table, one line per seed and follower."""
    lines = ["seed follower  loss full  loss window  diff pp  goal f/w  violations f/w"
             "  rtf f/w"]
    for r in rows:
        lines.append(
            f"{r['seed']:4d} {r['follower']:8d} {100 * r['loss_full']:9.2f}% "
            f"{100 * r['loss_window']:10.2f}% {r['loss_diff_pp']:+8.2f} "
            f"{'yes' if r['goal_full'] else 'no':>5s}/{'yes' if r['goal_window'] else 'no':3s} "
            f"{r['violations_full']:8d}/{r['violations_window']:<5d} "
            f"{r['rtf_full']:5.2f}/{r['rtf_window']:.2f}")
    worst = max((abs(r["loss_diff_pp"]) for r in rows), default=0.0)
    lines.append(f"largest |tag-loss difference| {worst:.2f} percentage points")
    return lines
