"""Speed against an earlier commit, measured the way the speed work is judged.

``vision-transport bench baseline REV`` checks REV out in a temporary git worktree and
runs the same commands on REV's code and on this checkout's, in alternation, in the same
session:

- ``bench loop SCENARIO --duration D --json`` for each scenario, ``rounds`` times, each
  run pinned to one core (``core``); the window mode's real-time factor, stage times,
  tag loss and windows of every run, and per round the ratio new / baseline;
- optionally ``bench controller --json``, ``controller_rounds`` times each, pinned as
  the loop: the medians of the leader step and of the follower step (numpy and
  compiled, each stepped back to back on its pool: the figure "alone"), and per round the
  ratios new / baseline, the leader's taken of the compiled leader where the new code
  has one;
- optionally ``tune paper-experiment --trials N --seeds K --jobs J``, once each, the
  baseline first: wall time of each and their ratio.

Absolute real-time factors drift by about 20 % on a shared machine; runs of the two
codes are interleaved so that a drift hits both, and the ratio is the figure. Each run
is a fresh ``python -m vision_transport`` with ``PYTHONPATH`` at its tree and its working
directory outside both trees (run from inside a source tree, ``-m`` would import that
tree first).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from vision_transport.errors import ConfigError, VisionTransportError

#: the package's checkout (the folder holding ``vision_transport/``).
ROOT = Path(__file__).resolve().parents[3]
#: what the loop figures keep of ``bench loop``'s window mode.
LOOP_KEYS = ("real_time_factor", "ms_per_frame", "ms_per_step", "tag_loss_rate",
             "window_frames", "fallbacks", "median_window_px")
TUNE_SCENARIO = "paper-experiment"
#: what the controller figures keep of ``bench controller --json``: name -> its key.
CONTROLLER_KEYS = {"leader": "leader_step_us", "leader_jit": "leader_step_jit_us",
                   "follower": "follower_step_us", "follower_jit": "follower_step_jit_us"}


def _git(*args: str) -> str:
    proc = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                          check=False)
    if proc.returncode != 0:
        raise VisionTransportError(f"git {' '.join(args)}: "
                                   f"{(proc.stderr or proc.stdout).strip()}")
    return proc.stdout.strip()


def _pinned(core: int | None):
    if core is None or not hasattr(os, "sched_setaffinity"):
        return None
    return lambda: os.sched_setaffinity(0, {core})


def _run(tree: Path, argv: list[str], cwd: Path, core: int | None) -> tuple[str, float]:
    """``python -m vision_transport argv`` on ``tree``'s code; (stdout, wall s)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "vision_transport", *argv], cwd=cwd,
                          env=env, capture_output=True, text=True,
                          preexec_fn=_pinned(core), check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise VisionTransportError(f"`vision-transport {' '.join(argv)}` on {tree} exited "
                                   f"with {proc.returncode}: {last}")
    return proc.stdout, wall


def _loop(tree: Path, scenario: str, duration_s: float, cwd: Path,
          core: int | None) -> dict[str, Any]:
    out, wall = _run(tree, ["bench", "loop", scenario, "--duration", f"{duration_s:g}",
                            "--json"], cwd, core)
    window = json.loads(out)["modes"]["window"]
    return {**{k: window[k] for k in LOOP_KEYS}, "wall_s": wall}


def _controller(tree: Path, repeats: int, cwd: Path, core: int | None) -> dict[str, Any]:
    """``bench controller`` on ``tree``: the median of each :data:`CONTROLLER_KEYS`
    figure, us (None where that code has no such figure), and the wall time."""
    out, wall = _run(tree, ["bench", "controller", "--json", "--repeats", str(repeats)],
                     cwd, core)
    d = json.loads(out)
    return {**{name: (d.get(key) or {}).get("median")
               for name, key in CONTROLLER_KEYS.items()}, "wall_s": wall}


def _controller_ratios(base: list[dict], new: list[dict]) -> dict[str, Any]:
    """Per round, new / baseline of the compiled follower step and of the leader step
    (the new code's compiled leader where it has one, else its numpy one)."""
    def ratio(n: float | None, b: float | None) -> float:
        return n / b if n is not None and b else math.nan

    follower = [ratio(n["follower_jit"], b["follower_jit"]) for b, n in zip(base, new,
                                                                          strict=True)]
    leader = [ratio(n["leader_jit"] if n["leader_jit"] is not None else n["leader"],
                    b["leader"]) for b, n in zip(base, new, strict=True)]
    return {"follower_jit": follower, "leader": leader,
            "follower_jit_mean": _mean(follower), "leader_mean": _mean(leader)}


def bench_baseline(rev: str, scenarios: tuple[str, ...] = ("paper-experiment", "paper-sim"),
                   rounds: int = 2, duration_s: float = 30.0, tune_trials: int = 0,
                   tune_seeds: int = 3, tune_jobs: int = 2, core: int | None = 0,
                   controller_rounds: int = 0, controller_repeats: int = 2000
                   ) -> dict[str, Any]:
    """Time this checkout against commit ``rev`` (see the module docstring).

    Args:
        rev: any git revision of this checkout's repository.
        scenarios: built-ins (or files) for ``bench loop``.
        rounds: runs of each code per scenario (0: no loop runs).
        duration_s: simulated time of each ``bench loop`` run, s.
        tune_trials: trials of the ``tune`` comparison (0: none).
        tune_seeds, tune_jobs: its seeds per trial and worker processes.
        core: the core the loop and controller runs are pinned to (None: not pinned).
        controller_rounds: ``bench controller`` runs of each code (0: none).
        controller_repeats: its ``--repeats`` (timed calls per figure).

    Returns:
        ``{"baseline": {"rev", "commit"}, "new": {"commit", "dirty"}, "settings": {...},
        "loop": {scenario: {"baseline": [run, ...], "new": [run, ...], "ratios": [...],
        "ratio_mean"}}, "controller": {"baseline": [...], "new": [...], "ratios": {...}}
        or None, "tune": {"baseline_s", "new_s", "ratio"} or None}``, a loop run being
        the window mode's :data:`LOOP_KEYS` plus its wall time, a controller run the
        medians of :data:`CONTROLLER_KEYS` plus its wall time (:func:`_controller_ratios`).

    Raises:
        ConfigError: ``rev`` is not a commit of the repository.
        VisionTransportError: no git checkout, or a command of either code failed.
    """
    if rounds < 0 or controller_rounds < 0 or controller_repeats < 1:
        raise VisionTransportError("rounds and controller_rounds must be >= 0 and "
                                   f"controller_repeats >= 1, got {rounds}, "
                                   f"{controller_rounds}, {controller_repeats}")
    _git("rev-parse", "--show-toplevel")
    try:
        base_commit = _git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}")
    except VisionTransportError:
        raise ConfigError("<cli>", "REV", f"{rev!r} is not a commit of {ROOT}") from None
    result: dict[str, Any] = {
        "baseline": {"rev": rev, "commit": base_commit},
        "new": {"commit": _git("rev-parse", "HEAD"),
                "dirty": bool(_git("status", "--porcelain", "--", "vision_transport"))},
        "settings": {"scenarios": list(scenarios), "rounds": rounds,
                     "duration_s": duration_s, "core": core, "tune_trials": tune_trials,
                     "tune_seeds": tune_seeds, "tune_jobs": tune_jobs,
                     "controller_rounds": controller_rounds,
                     "controller_repeats": controller_repeats},
        "loop": {}, "controller": None, "tune": None,
    }
    with tempfile.TemporaryDirectory(prefix="bench-baseline-") as tmp:
        tmp_path = Path(tmp)
        base_tree = tmp_path / "baseline"
        _git("worktree", "add", "--detach", "--force", str(base_tree), base_commit)
        try:
            cwd = tmp_path / "cwd"
            cwd.mkdir()
            _measure(result, {"baseline": base_tree, "new": ROOT}, cwd, tmp_path)
        finally:
            _git("worktree", "remove", "--force", str(base_tree))
    return result


def _measure(result: dict[str, Any], trees: dict[str, Path], cwd: Path, tmp: Path) -> None:
    """Fill ``result``'s loop, controller and tune entries as its settings say, running
    each command on both ``trees`` (baseline first) from ``cwd``."""
    s = result["settings"]
    core = s["core"]
    for sc in s["scenarios"] if s["rounds"] else ():
        runs: dict[str, list] = {"baseline": [], "new": []}
        for _ in range(s["rounds"]):
            for name, tree in trees.items():
                runs[name].append(_loop(tree, sc, s["duration_s"], cwd, core))
        ratios = [n["real_time_factor"] / b["real_time_factor"]
                  for b, n in zip(runs["baseline"], runs["new"], strict=True)]
        result["loop"][sc] = {**runs, "ratios": ratios,
                              "ratio_mean": sum(ratios) / len(ratios)}
    if s["controller_rounds"] > 0:
        ctl: dict[str, list] = {"baseline": [], "new": []}
        for _ in range(s["controller_rounds"]):
            for name, tree in trees.items():
                ctl[name].append(_controller(tree, s["controller_repeats"], cwd, core))
        result["controller"] = {**ctl, "ratios": _controller_ratios(ctl["baseline"],
                                                                    ctl["new"])}
    if s["tune_trials"] > 0:
        walls = {}
        for name, tree in trees.items():
            _, walls[name] = _run(tree, [
                "tune", TUNE_SCENARIO, "--trials", str(s["tune_trials"]), "--seeds",
                str(s["tune_seeds"]), "--jobs", str(s["tune_jobs"]), "--no-progress",
                "--out", str(tmp / f"tune-{name}")], cwd, None)
        result["tune"] = {"scenario": TUNE_SCENARIO, "baseline_s": walls["baseline"],
                          "new_s": walls["new"], "ratio": walls["new"] / walls["baseline"]}


def format_bench_baseline(result: dict[str, Any]) -> list[str]:
    """The comparison as a few lines: real-time factors per round, stage times, tune."""
    base = result["baseline"]
    lines = [f"bench baseline: {base['rev']} ({base['commit'][:7]}) against "
             f"{result['new']['commit'][:7]}{' + changes' if result['new']['dirty'] else ''}, "
             f"window mode, {result['settings']['duration_s']:g} s simulated, core "
             f"{result['settings']['core']}"]
    for sc, d in result["loop"].items():
        rtf = "; ".join(f"{b['real_time_factor']:.2f} -> {n['real_time_factor']:.2f}"
                        for b, n in zip(d["baseline"], d["new"], strict=True))
        lines.append(f"  {sc}: real-time factor {rtf}; new / baseline "
                     f"{d['ratio_mean']:.2f} (rounds {', '.join(f'{r:.2f}' for r in d['ratios'])})")
        for stage in ("render", "pnp"):
            b = _mean([r["ms_per_frame"][stage] for r in d["baseline"]])
            n = _mean([r["ms_per_frame"][stage] for r in d["new"]])
            lines.append(f"    {stage} ms/frame {b:.2f} -> {n:.2f}")
        for stage in ("lidar", "controller", "other"):
            b = _mean([r["ms_per_step"][stage] for r in d["baseline"]])
            n = _mean([r["ms_per_step"][stage] for r in d["new"]])
            lines.append(f"    {stage} ms/step {b:.2f} -> {n:.2f}")
    ctl = result.get("controller")
    if ctl is not None:
        lines.extend(_controller_lines(ctl))
    tune = result["tune"]
    if tune is not None:
        lines.append(f"  tune {tune['scenario']}: {tune['baseline_s']:.0f} s -> "
                     f"{tune['new_s']:.0f} s wall, new / baseline {tune['ratio']:.2f}")
    return lines


def _controller_lines(ctl: dict[str, Any]) -> list[str]:
    """The controller comparison: medians per round, baseline -> new, and the ratios."""
    def rounds(name: str) -> str:
        return "; ".join(f"{_us(b[name])} -> {_us(n[name])}"
                         for b, n in zip(ctl["baseline"], ctl["new"], strict=True))

    r = ctl["ratios"]
    compiled = any(n["leader_jit"] is not None for n in ctl["new"])
    return [
        "  controller (bench controller, median us, each step back to back):",
        f"    follower step, compiled: {rounds('follower_jit')}; new / baseline "
        f"{r['follower_jit_mean']:.2f}",
        f"    follower step, numpy: {rounds('follower')}",
        f"    leader step: {rounds('leader')}",
        *(["    leader step, compiled (new): "
           + "; ".join(_us(n["leader_jit"]) for n in ctl["new"])] if compiled else []),
        f"    leader new{' compiled' if compiled else ''} / baseline {r['leader_mean']:.2f}",
    ]


def _us(x: float | None) -> str:
    return "-" if x is None else f"{x:.1f}"


def _mean(xs: list[float]) -> float:
    return sum(xs) / len(xs) if xs else math.nan
