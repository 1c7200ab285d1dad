"""The paper's Table I, side by side: our controller against CBF-QP and HQP baselines on
the same constraints (``vision-transport bench table1``).

Table I (MATLAB, i7-12700H) gives per-step times of trajectory generation (ours: the
leader's Algorithm 1; MIQP and dec_iSCP: offline planners) and of trajectory tracking under
constraints (ours: Algorithm 3 per follower; cascade QP and HQP: centralised QPs). Here,
in one Python process on this machine, every figure is timed one call at a time with
``time.perf_counter_ns`` and reported as median and interquartile range, in
microseconds:

* ``leader``: Algorithm 1 (:func:`~vision_transport.control.leader.leader_step`) on a
  360-point scan, as ``bench controller`` times it (with ``method = "jit"`` the compiled
  step, ``[leader] method = "jit"``);
* ``ours``: Algorithm 3 (:func:`~vision_transport.control.preservation.follower_step`),
  per follower step;
* ``cbf_qp``, ``hqp``: the distributed baselines
  (:mod:`vision_transport.control.baselines.distributed`), per follower step;
* ``cbf_qp_central``, ``hqp_central``: the centralised ones
  (:mod:`vision_transport.control.baselines.central`), per team step (all followers).

Every method evaluates the constraints the same way: ``method`` (``--method``) is
``[preservation] method`` for ours and the baselines alike, the numpy block code by
default, compiled with ``"jit"`` (the extra ``fast``), so that a ratio compares the
controllers, not two implementations of their shared part. ``"jit"`` compiles the
leader's Algorithm 1 too (``[leader] method = "jit"``), so that the leader row and ours
are both the compiled steps.

Every method sees the same inputs and is timed interleaved: in each round every follower
of one drawn team state is stepped by ours, the CBF-QP and the HQP (in an order that
rotates from round to round), then the team by both centralised forms, so that the load
of a shared machine falls on all of them alike. ``ratio`` is a method's median over ours.
Ours is then timed once more alone on the same states (``ours.alone``): every follower
stepped back to back, the figure of a controller that owns its core and caches (the
interleaved one pays for the baselines' cache traffic).

A team state: the followers at their formation slots (the leader at the origin heading
along x) moved by N(0, 0.15 m) and turned by N(0, 0.15 rad); tracking errors and
reference velocities as ``bench controller`` draws them; every follower its own
360-point scan (:func:`.bench._scan`). The neighbours each follower sees are the others'
true positions in its body frame, so the centralised problem's couplings are consistent.

Settings: ``paper`` is paper-sim (Section V-A: 3 followers, the two scalable constraints
of the paper). The follower-scaling rows put 3, 10 and 30 followers on a grid 1 m apart
behind the leader (:func:`grid_followers`) and keep (2a)-(2f) only: the paper's two
scalable constraints bound every neighbour distance by 2.5 m, which no formation wider
than that can meet. The constraint-scaling rows are paper-sim with 10, 100 and 1000
further scalable constraints (:func:`.bench.extra_constraints`, each on every neighbour).
Slow figures get fewer rounds: at least ``min_rounds``, at most ``repeats``, within about
``budget_s`` seconds per setting.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from vision_transport.config import FollowerConfig, Scenario, load_scenario
from vision_transport.config.control_params import follower_params, followers_sq
from vision_transport.control.baselines import STATUSES
from vision_transport.control.baselines.central import TeamMember, central_cbf_qp, central_hqp
from vision_transport.control.baselines.distributed import (
    cbf_qp_step,
    hqp_step,
    make_baseline_params,
)
from vision_transport.control.constraint_set import get_evaluator
from vision_transport.control.formation import formation_slots, neighbour_robots
from vision_transport.control.geometry import inverse_transform_points
from vision_transport.control.leader import LEADER_METHODS, leader_step
from vision_transport.control.preservation import FollowerObservation, follower_step
from vision_transport.eval.benchmarks.controller import (
    _scan,
    _stats,
    extra_constraints,
    leader_pool,
)

#: The paper's Table I, ms: (mean, std) of trajectory generation and of tracking.
PAPER_TABLE_I: dict[str, dict[str, tuple[float, float] | None]] = {
    "Cascade QP [O.K.2011]": {"generation": None, "tracking": (730.1, 130.5)},
    "HQP [D.K.2021]": {"generation": None, "tracking": (415.3, 80.1)},
    "MIQP [D.M.2011]": {"generation": (31261.2, 2514.6), "tracking": None},
    "dec_iSCP [Y.C.2015]": {"generation": (10524.4, 975.1), "tracking": None},
    "Ours": {"generation": (0.091, 0.013), "tracking": (0.17, 0.022)},
}
#: The paper's experiment (Section V-B): ours on the robots' C++, ms per update.
PAPER_CPP_MS = (0.0087, 0.0011)
FOLLOWER_COUNTS = (3, 10, 30)
CONSTRAINT_COUNTS = (10, 100, 1000)
METHODS = ("ours", "cbf_qp", "hqp", "cbf_qp_central", "hqp_central")
METHOD_NAMES = {"ours": "Ours (Algorithm 3)", "cbf_qp": "CBF-QP, distributed",
                "hqp": "HQP, distributed", "cbf_qp_central": "CBF-QP, centralised",
                "hqp_central": "HQP, centralised"}
#: The target of the issue: ours at least this many times faster than the baselines.
TARGET_RATIO = 100.0
_POOL = 16


def grid_followers(n: int, spacing_m: float = 1.0) -> tuple[FollowerConfig, ...]:
    """n followers on a grid behind the leader: rows of ceil(sqrt(n)) at s = 1, 2, ...
    m, centred laterally, ``spacing_m`` apart."""
    width = math.ceil(math.sqrt(n))
    out = []
    for k in range(n):
        row, col = divmod(k, width)
        out.append(FollowerConfig(s_m=spacing_m * (row + 1),
                                  q_m=spacing_m * (col - 0.5 * (width - 1))))
    return tuple(out)


def _team_pool(sc: Scenario, rng: np.random.Generator, size: int) -> list[list]:
    """``size`` team states: per state, per follower (observation, pose (3,), neighbours)."""
    slots = formation_slots(followers_sq(sc))  # (n_f + 1, 2), leader at the origin
    n_f = len(sc.followers)
    pool = []
    for _ in range(size):
        poses = np.zeros((n_f + 1, 3))
        poses[1:, :2] = slots[1:] + rng.normal(0.0, 0.15, (n_f, 2))
        poses[1:, 2] = rng.normal(0.0, 0.15, n_f)
        team = []
        for i in range(1, n_f + 1):
            nbr = tuple(neighbour_robots(n_f, i))
            nb = inverse_transform_points(poses[i], poses[list(nbr), :2])
            obs = FollowerObservation(float(rng.normal(0, 0.3)), float(rng.normal(0, 0.3)),
                                      float(rng.normal(0, 0.2)), 0.5,
                                      float(rng.normal(0, 0.2)), nb, _scan(rng))
            team.append((obs, poses[i].copy(), nbr))
        pool.append(team)
    return pool


def _setting(sc: Scenario, rng: np.random.Generator, method: str):
    """(follower params per follower, baseline params per follower, team pool), every
    constraint evaluation by ``method``."""
    fps = [replace(follower_params(sc, i), method=method)
           for i in range(1, len(sc.followers) + 1)]
    bps = [make_baseline_params(fp, sc.scenario.dt_s) for fp in fps]
    return fps, bps, _team_pool(sc, rng, _POOL)


def _measure(sc: Scenario, rng: np.random.Generator, repeats: int, min_rounds: int,
             budget_s: float, method: str) -> dict:
    """Interleaved timings of every method on one setting (see the module docstring)."""
    fps, bps, pool = _setting(sc, rng, method)
    n_f = len(fps)
    clock = time.perf_counter_ns
    ns: dict[str, list[int]] = {m: [] for m in METHODS}
    statuses: dict[str, dict[str, int]] = {m: dict.fromkeys(STATUSES, 0)
                                           for m in METHODS[1:]}
    sizes: dict[str, dict] = {}

    def distributed(kind: str, i: int, obs):
        if kind == "ours":
            t0 = clock()
            follower_step(obs, fps[i])
            ns["ours"].append(clock() - t0)
            return
        fn = cbf_qp_step if kind == "cbf_qp" else hqp_step
        t0 = clock()
        r = fn(obs, bps[i])
        ns[kind].append(clock() - t0)
        statuses[kind][r.status] += 1
        sizes.setdefault(kind, {"variables": 0, "constraints": 0})
        sizes[kind]["variables"] = max(sizes[kind]["variables"], r.variables)
        sizes[kind]["constraints"] = max(sizes[kind]["constraints"], r.constraints)

    def central(kind: str, members):
        fn = central_cbf_qp if kind == "cbf_qp_central" else central_hqp
        t0 = clock()
        r = fn(members)
        ns[kind].append(clock() - t0)
        statuses[kind][r.status] += 1
        sizes.setdefault(kind, {"variables": 0, "constraints": 0})
        sizes[kind]["variables"] = max(sizes[kind]["variables"], r.variables)
        sizes[kind]["constraints"] = max(sizes[kind]["constraints"], r.constraints)

    order = ("ours", "cbf_qp", "hqp")
    rounds, started, k = 0, time.perf_counter(), 0
    warm = True
    while True:
        team = pool[k % len(pool)]
        members = [TeamMember(bps[i], obs, pose, nbr) for i, (obs, pose, nbr)
                   in enumerate(team)]
        for i, (obs, _, _) in enumerate(team):
            for j in range(3):
                distributed(order[(j + k) % 3], i, obs)
        for kind in (("cbf_qp_central", "hqp_central") if k % 2 == 0
                     else ("hqp_central", "cbf_qp_central")):
            central(kind, members)
        k += 1
        if warm:  # the first round warms caches up and is not kept
            warm = False
            ns = {m: [] for m in METHODS}
            statuses = {m: dict.fromkeys(STATUSES, 0) for m in METHODS[1:]}
            started = time.perf_counter()
            continue
        rounds += 1
        spent = time.perf_counter() - started
        if rounds >= repeats or (rounds >= min_rounds and spent >= budget_s):
            break
    out = {m: _stats(ns[m]) for m in METHODS}
    out["ours"]["alone"] = _stats(_ours_alone(pool, fps, rounds, clock))
    ours = out["ours"]["median"]
    for m in METHODS:
        out[m]["ratio"] = out[m]["median"] / ours if ours > 0 else math.inf
        if m in statuses:
            out[m]["status"] = statuses[m]
            out[m].update(sizes[m])
    return {"followers": n_f, "rounds": rounds,
            "terms_per_follower": int(fps[0].constraints.n_terms), "methods": out}


def _ours_alone(pool, fps, rounds: int, clock) -> list[int]:
    """Ours again on the same team states for as many rounds, every follower stepped back
    to back with nothing between (warm caches: the figure beside the interleaved one);
    the first round warms up and is not kept."""
    ns = []
    for k in range(rounds + 1):
        for i, (obs, _, _) in enumerate(pool[k % len(pool)]):
            t0 = clock()
            follower_step(obs, fps[i])
            if k:
                ns.append(clock() - t0)
    return ns


def bench_table1(repeats: int = 200, seed: int = 0, min_rounds: int = 5,
                 budget_s: float = 3.0, scaling: bool = True, method: str = "fast") -> dict:
    """Time ours and every baseline in the paper's setting and the scaling settings.

    Args:
        repeats: the most rounds per setting (each round steps every follower once per
            distributed method and the team once per centralised one).
        seed: seed of the inputs.
        min_rounds: the fewest rounds per setting, whatever the budget.
        budget_s: a setting stops after this many seconds once it has min_rounds.
        scaling: include the follower and constraint scaling rows.
        method: how ours and the baselines evaluate the constraints (``[preservation]
            method``): ``"fast"`` (numpy, a run's default), ``"jit"`` (compiled: the
            extra ``fast``; the leader row then times the compiled leader step,
            ``[leader] method = "jit"``) or ``"reference"``.

    Returns:
        A JSON-serialisable dict: ``leader_us`` (median/iqr/mean/std/n of Algorithm 1),
        ``settings`` (name -> followers, rounds, terms_per_follower, methods -> stats
        with ``ratio`` over ours, and for the baselines ``status`` counts, ``variables``,
        ``constraints``), ``paper`` (Table I in ms), ``ratio_target``.
    """
    repeats, min_rounds = max(1, int(repeats)), max(1, int(min_rounds))
    min_rounds = min(min_rounds, repeats)
    rng = np.random.default_rng(seed)
    base = load_scenario("paper-sim")
    get_evaluator(method)  # an unknown name or a missing extra: one line before any timing
    leaders = leader_pool(rng, base, _POOL)
    if method in LEADER_METHODS:  # "jit": the leader row compiled too
        lp = replace(leaders[0][3], method=method)
        leaders = [(*args[:3], lp) for args in leaders]
    for k in range(min(20, repeats)):
        leader_step(*leaders[k % _POOL])
    lns = []
    for k in range(max(repeats, 200)):
        args = leaders[k % _POOL]
        t0 = time.perf_counter_ns()
        leader_step(*args)
        lns.append(time.perf_counter_ns() - t0)
    settings = {"paper": _measure(base, rng, repeats, min_rounds, budget_s, method)}
    if scaling:
        for n in FOLLOWER_COUNTS:
            sc = replace(base, followers=grid_followers(n), constraints=())
            settings[f"followers {n}"] = _measure(sc, rng, repeats, min_rounds, budget_s,
                                                  method)
        for n in CONSTRAINT_COUNTS:
            sc = replace(base, constraints=base.constraints + extra_constraints(n, seed))
            st = _measure(sc, rng, repeats, min_rounds, budget_s, method)
            st["constraints_added"] = n
            settings[f"constraints +{n}"] = st
    return {"repeats": repeats, "seed": seed, "min_rounds": min_rounds, "budget_s": budget_s,
            "method": method, "scan_points": 360, "leader_us": _stats(lns), "settings": settings,
            "paper": {k: dict(v) for k, v in PAPER_TABLE_I.items()},
            "paper_cpp_ms": PAPER_CPP_MS, "ratio_target": TARGET_RATIO}


def _ratio(r: float) -> str:
    return f"{r:.1f}x" if r < 10.0 else f"{r:.0f}x"


def _ms(s: dict) -> str:
    return f"{s['median'] / 1e3:9.4f} {s['iqr'] / 1e3:8.4f}"


def _paper(fig) -> str:
    return f"{fig[0]:>9g} {fig[1]:>8g}" if fig else f"{'-':>9} {'-':>8}"


def format_table1(result: dict) -> list[str]:
    """Table I as the paper lays it out (trajectory generation | trajectory tracking),
    the paper's figures beside ours, then the scaling rows."""
    paper = result["settings"]["paper"]
    m = paper["methods"]
    lines = [
        f"Table I, side by side: paper-sim, {paper['followers']} followers, "
        f"{paper['terms_per_follower']} terms per follower, {paper['rounds']} rounds "
        f"(seed {result['seed']}, {result['scan_points']}-point scans; constraints "
        f"evaluated by method {result['method']!r})",
        "paper: MATLAB, i7-12700H, mean and std in ms; here: Python on this machine, "
        "median and IQR in ms",
        f"{'method':26s} | {'trajectory generation':^38s} | {'trajectory tracking':^38s} | "
        "ratio",
        f"{'':26s} | {'paper mean   std':>18s} {'here median   IQR':>19s} | "
        f"{'paper mean   std':>18s} {'here median   IQR':>19s} |",
    ]
    gap = f"{'-':>9} {'-':>8}"
    for name, figs in PAPER_TABLE_I.items():
        if name == "Ours":
            continue
        here = gap
        ratio = ""
        if name.startswith("HQP"):
            here, ratio = _ms(m["hqp_central"]), f"{m['hqp_central']['ratio']:.1f}x"
        lines.append(f"{name:26s} | {_paper(figs['generation'])} {gap} | "
                     f"{_paper(figs['tracking'])} {here} | {ratio}")
    for key in ("cbf_qp_central", "cbf_qp", "hqp"):
        lines.append(f"{METHOD_NAMES[key]:26s} | {gap} {gap} | {gap} {_ms(m[key])} | "
                     f"{m[key]['ratio']:.1f}x")
    ours = PAPER_TABLE_I["Ours"]
    lines.append(f"{'Ours':26s} | {_paper(ours['generation'])} {_ms(result['leader_us'])} | "
                 f"{_paper(ours['tracking'])} {_ms(m['ours'])} | 1.0x")
    lines.append(f"{'Ours, alone':26s} | {gap} {gap} | {gap} {_ms(m['ours']['alone'])} | "
                 "(the follower step back to back, no other method between)")
    cpp = result["paper_cpp_ms"]
    lines.append(f"(paper, Section V-B: ours on the robots' C++ {cpp[0]:g} +- {cpp[1]:g} ms "
                 "per update; HQP there 'at least 4 ms')")
    lines.append("HQP, centralised is the row beside the paper's HQP; the cascade QP, MIQP "
                 "and dec_iSCP are not run here.")
    lines.append("")
    lines.append("Scaling, median us per step (ours and the distributed forms per follower, "
                 "the centralised per team); ratio over ours")
    head = f"{'setting':18s} {'terms':>6s} {'rows':>6s}"
    for key in METHODS:
        head += f" {key:>15s}"
    lines.append(head)
    for name, st in result["settings"].items():
        mm = st["methods"]
        rows = mm["hqp_central"].get("constraints", 0)
        line = f"{name:18s} {st['terms_per_follower']:6d} {rows:6d}"
        for key in METHODS:
            line += f" {mm[key]['median']:9.1f}"
            line += f" {_ratio(mm[key]['ratio']):>5s}" if key != "ours" else f" {'':5s}"
        lines.append(line)
    lines.append("status counts (optimal / relaxed / infeasible) over the timed steps:")
    for name, st in result["settings"].items():
        parts = []
        for key in METHODS[1:]:
            s = st["methods"][key]["status"]
            parts.append(f"{key} {s['optimal']}/{s['relaxed']}/{s['infeasible']}")
        lines.append(f"  {name:18s} " + ", ".join(parts))
    ratio = m["hqp_central"]["ratio"]
    target = result["ratio_target"]
    lines.append(f"paper setting: HQP (centralised) / ours = {ratio:.1f}x, CBF-QP (distributed)"
                 f" / ours = {m['cbf_qp']['ratio']:.1f}x; target >= {target:g}x: "
                 f"{'met' if ratio >= target else 'NOT met'}")
    return lines
