"""Sweeps of the camera-tracking gains delta_c and k_c (Algorithm 2's camera law).

One closed-loop run per (delta_c, k_c) pair, each in its own run directory under the
sweep folder, then ``sweep.csv`` and ``sweep.json`` with the tag-loss figures of every
pair (written atomically, after all runs finished). Runs are independent, so they can
go to worker processes (each has its own PyBullet client).
"""

from __future__ import annotations

import json
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vision_transport.config import load_scenario
from vision_transport.eval.rundir import atomic_write_text, json_safe
from vision_transport.studies.run import run_scenario

SWEEP_COLUMNS = ("delta_c_rad", "k_c", "tag_loss_rate", "worst_follower_tag_loss_rate",
                 "longest_tag_loss_s", "goal_reached", "time_to_goal_s", "violations",
                 "pose_error_rms_m", "wall_time_s", "run_dir")


@dataclass(frozen=True)
class SweepPoint:
    """One (delta_c, k_c) pair and what its run measured."""

    delta_c_rad: float
    k_c: float
    tag_loss_rate: float
    worst_follower_tag_loss_rate: float
    longest_tag_loss_s: float
    goal_reached: bool
    time_to_goal_s: float
    violations: int
    pose_error_rms_m: float
    wall_time_s: float
    run_dir: str

    def row(self) -> dict[str, Any]:
        return {c: getattr(self, c) for c in SWEEP_COLUMNS}


def _run_one(args: tuple[str, list[str], float, float, str]) -> SweepPoint:
    """Worker: run the scenario with one gain pair (module-level so it pickles)."""
    spec, overrides, delta_c, k_c, run_dir = args
    sc = load_scenario(spec, [*overrides, f"camera.delta_c_rad={delta_c!r}",
                              f"camera.k_c={k_c!r}"])
    summary, _ = run_scenario(sc, Path(run_dir), plots=False)
    followers = summary["followers"].values()

    def _f(x: Any) -> float:
        return math.nan if x is None else float(x)

    errors = [_f(f["pose_error_rms_m"]) for f in followers]
    return SweepPoint(
        delta_c_rad=delta_c, k_c=k_c, tag_loss_rate=_f(summary["tag_loss_rate"]),
        worst_follower_tag_loss_rate=max(_f(f["tag_loss_rate"]) for f in followers),
        longest_tag_loss_s=max(_f(f["longest_tag_loss_s"]) for f in followers),
        goal_reached=bool(summary["goal_reached"]),
        time_to_goal_s=_f(summary["time_to_goal_s"]),
        violations=int(sum(summary["constraint_violations"].values())),
        pose_error_rms_m=max(errors) if errors else math.nan,
        wall_time_s=_f(summary["wall_time_s"]), run_dir=run_dir)


def run_sweep(spec: str, out_dir: Path, delta_c: list[float], k_c: list[float],
              overrides: list[str] | None = None, jobs: int = 1) -> list[SweepPoint]:
    """Run ``spec`` for every (delta_c, k_c) pair and write sweep.csv / sweep.json.

    Args:
        spec: built-in scenario name or .toml path.
        out_dir: sweep folder; each run goes to ``dc<delta_c>_kc<k_c>/``.
        delta_c: dead-zone values, rad. k_c: gains, 1/s.
        overrides: ``KEY=VALUE`` strings applied to every run (checked up front).
        jobs: worker processes (1: run in this process).

    Returns:
        One :class:`SweepPoint` per pair, in (delta_c, k_c) order.

    Raises:
        ConfigError: a bad scenario, override or gain value (before anything runs).
    """
    overrides = list(overrides or [])
    out_dir = Path(out_dir)
    tasks = []
    for dc in delta_c:
        for kc in k_c:
            # Fail fast on bad input: every combination is validated before any run.
            load_scenario(spec, [*overrides, f"camera.delta_c_rad={dc!r}", f"camera.k_c={kc!r}"])
            tasks.append((spec, overrides, float(dc), float(kc),
                          str(out_dir / f"dc{dc:g}_kc{kc:g}")))
    out_dir.mkdir(parents=True, exist_ok=True)
    if jobs > 1 and len(tasks) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            points = list(pool.map(_run_one, tasks))
    else:
        points = [_run_one(t) for t in tasks]
    lines = [",".join(SWEEP_COLUMNS)]
    for pt in points:
        cells = []
        for c in SWEEP_COLUMNS:
            v = getattr(pt, c)
            if isinstance(v, bool):
                cells.append("1" if v else "0")
            elif isinstance(v, float):
                cells.append("" if math.isnan(v) else f"{v:.6g}")
            else:
                cells.append(str(v))
        lines.append(",".join(cells))
    atomic_write_text(out_dir / "sweep.csv", "\n".join(lines) + "\n")
    atomic_write_text(out_dir / "sweep.json", json.dumps(
        json_safe({"scenario": spec, "overrides": overrides,
                   "points": [pt.row() for pt in points]}), indent=2) + "\n")
    return points


def format_sweep(points: list[SweepPoint]) -> list[str]:
    """A table of the sweep, one line per gain pair."""
    out = [f"{'delta_c':>8} {'k_c':>6} {'tag loss':>9} {'worst f':>8} {'longest':>8} "
           f"{'goal':>5} {'viol':>5}"]
    for pt in points:
        out.append(f"{pt.delta_c_rad:8.3g} {pt.k_c:6.3g} {100 * pt.tag_loss_rate:8.1f}% "
                   f"{100 * pt.worst_follower_tag_loss_rate:7.1f}% "
                   f"{pt.longest_tag_loss_s:7.1f}s {'yes' if pt.goal_reached else 'no':>5} "
                   f"{pt.violations:5d}")
    return out
