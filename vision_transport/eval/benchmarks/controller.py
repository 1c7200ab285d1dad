"""Controller micro-benchmark: microseconds per leader and follower step.

``vision-transport bench controller`` calls :func:`bench_controller` and prints
:func:`format_bench`. Everything is timed with ``time.perf_counter_ns`` one call at a
time, over a pool of pre-generated inputs (a 360-point scan, perturbed neighbours and
tracking errors, so that all three processes of Algorithm 3 occur), and reported as
median and interquartile range (plus mean and std, the summary's fields).

Settings: the ``paper-sim`` scenario (Section V-A: 3 followers at (1, -1), (1, 1),
(2, 0), the two scalable constraints ``v_bar**2 + abs(omega)*dist <= 8`` and
``omega_bar + dist**2 <= 8``), follower 1, parameters from
:mod:`vision_transport.config.control_params` as in a run; the scaling figures add n = 10,
100, 1000 further scalable constraints with distinct expressions (each applies to all 3
neighbours, so it adds 3 Q terms) and report t(1000)/t(100), which is ~10 for linear complexity.
With the extra ``fast`` (numba) installed, the leader step is timed again with
``[leader] method = "jit"`` and every follower figure with ``[preservation] method =
"jit"`` (the compiled steps), on the same pools, right after.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from vision_transport.config import ConstraintConfig, Scenario, load_scenario
from vision_transport.config.control_params import follower_params, leader_params
from vision_transport.control.constraint_set import EVALUATORS
from vision_transport.control.follower import (
    append_sample,
    empty_trajectory,
    follower_reference,
    leader_pose_at,
)
from vision_transport.control.leader import leader_step
from vision_transport.control.preservation import FollowerObservation, follower_step

SCALING_N = (10, 100, 1000)
TARGET_FOLLOWER_US = 50.0
#: Issue 13's target for the compiled step (``[preservation] method = "jit"``).
TARGET_FOLLOWER_JIT_US = 25.0
TARGET_RATIO = 12.0
_POOL = 64


def _stats(ns: list[int]) -> dict:
    us = np.asarray(ns, dtype=float) / 1e3
    q1, med, q3 = np.percentile(us, [25, 50, 75])
    return {"median": float(med), "iqr": float(q3 - q1), "mean": float(us.mean()),
            "std": float(us.std()), "n": int(us.size)}


def jit_available() -> bool:
    """Whether ``method="jit"`` can run (the extra ``fast``: numba)."""
    return EVALUATORS["jit"].available()


def _time(fn, args_pool: list, repeats: int) -> dict:
    for k in range(min(20, repeats)):  # warm-up: caches, branch predictors
        fn(*args_pool[k % len(args_pool)])
    ns = []
    clock = time.perf_counter_ns
    for k in range(repeats):
        args = args_pool[k % len(args_pool)]
        t0 = clock()
        fn(*args)
        ns.append(clock() - t0)
    return _stats(ns)


def _scan(rng: np.random.Generator, beams: int = 360) -> np.ndarray:
    """A 360-beam scan in a cluttered room: ranges 0.6-6 m, points (beams, 2) in the body."""
    ang = np.linspace(-math.pi, math.pi, beams, endpoint=False)
    r = 6.0 - 5.0 * rng.random() * np.abs(np.sin(ang * rng.integers(1, 4) + rng.random() * 6))
    r = np.clip(r + rng.normal(0.0, 0.05, beams), 0.6, 6.0)
    return np.column_stack((r * np.cos(ang), r * np.sin(ang)))


def leader_pool(rng: np.random.Generator, sc: Scenario, n: int) -> list[tuple]:
    """``n`` argument tuples of ``leader_step``: a random 360-point scan, a random pose in
    the paper-sim field, the goal and the leader's parameters of ``sc``."""
    lp = leader_params(sc)
    goal = np.array([sc.goal.x_m, sc.goal.y_m])
    return [(_scan(rng), np.array([rng.uniform(0, 20), rng.uniform(0, 20),
                                   rng.uniform(-3, 3)]), goal, lp) for _ in range(n)]


def _paper_params(extra: int = 0, seed: int = 0):
    """Follower 1's parameters in paper-sim (:mod:`vision_transport.config.control_params`),
    with ``extra`` further scalable constraints of distinct expressions."""
    sc = load_scenario("paper-sim")
    return follower_params(replace(sc, constraints=sc.constraints
                                   + extra_constraints(extra, seed)), 1)


def extra_constraints(extra: int, seed: int = 0) -> tuple[ConstraintConfig, ...]:
    """``extra`` scalable constraints of distinct expressions (three templates, random
    coefficients from ``seed``), each applying to every neighbour: the scaling figures'."""
    rng = np.random.default_rng(seed + 1)
    templates = ("{a:.6f}*abs(omega) + dist <= {b:.6f}",
                 "{a:.6f}*v**2 + dist**2 <= {b:.6f}",
                 "dist - {a:.6f}*abs(v) >= {c:.6f}")
    added = []
    for k in range(extra):
        a, b, c = rng.uniform(0.01, 0.5), rng.uniform(9.0, 30.0), rng.uniform(0.01, 0.3)
        added.append(ConstraintConfig(name=f"extra {k}",
                                      expr=templates[k % 3].format(a=a, b=b, c=c)))
    return tuple(added)


def _observations(rng: np.random.Generator) -> list:
    base = np.array([[1.0, 1.0], [0.0, 2.0], [-1.0, 1.0]])  # follower 1 in formation
    pool = []
    for _ in range(_POOL):
        nb = base + rng.normal(0.0, 0.25, base.shape)
        obs = FollowerObservation(float(rng.normal(0, 0.3)), float(rng.normal(0, 0.3)),
                                  float(rng.normal(0, 0.2)), 0.5, float(rng.normal(0, 0.2)),
                                  nb, _scan(rng))
        pool.append(obs)
    return pool


def _leader_figures(pool: list[tuple], repeats: int, jit: bool) -> tuple[dict, dict | None]:
    """(the numpy step's, the compiled step's or None) figures of the leader step on
    ``pool``, the compiled one with the pool's parameters at ``method = "jit"``."""
    numpy_figure = _time(leader_step, pool, repeats)
    if not jit:
        return numpy_figure, None
    lp_jit = replace(pool[0][3], method="jit")  # one parameter set for the whole pool
    return numpy_figure, _time(leader_step, [(*args[:3], lp_jit) for args in pool], repeats)


def bench_controller(repeats: int, seed: int) -> dict:
    """Time the control core.

    Args:
        repeats: timed calls per figure (>= 1).
        seed: seed of the input generator.

    Returns:
        A JSON-serialisable dict: ``leader_step_us``, ``follower_step_us``,
        ``follower_reference_us`` and ``scaling`` entries hold median/iqr/mean/std/n in
        microseconds; ``ratio_1000_100`` = median t(1000)/t(100); ``meets_targets``.
        ``leader_step_jit_us``, ``follower_step_jit_us``, ``scaling_jit`` and
        ``ratio_1000_100_jit``: the same with ``method = "jit"`` (None without numba).
    """
    repeats = max(1, int(repeats))
    rng = np.random.default_rng(seed)
    sc = load_scenario("paper-sim")
    jit = jit_available()
    leader, leader_jit = _leader_figures(leader_pool(rng, sc, _POOL), repeats, jit)

    params = _paper_params(0, seed)
    obs_pool = _observations(rng)
    follower = _time(follower_step, [(o, params) for o in obs_pool], repeats)
    follower_jit = (_time(follower_step, [(o, replace(params, method="jit"))
                                          for o in obs_pool], repeats) if jit else None)
    processes = {"normal": 0, "transition": 0, "preservation": 0}
    for o in obs_pool:
        processes[follower_step(o, params).process] += 1

    # Algorithm 2 with a full 400-sample buffer of piecewise-constant leader velocities.
    traj = empty_trajectory(400)
    t, pose = 0.0, np.zeros(3)
    for _ in range(400):
        traj = append_sample(traj, t, pose, 0.5, float(rng.uniform(-0.4, 0.4)))
        t += 0.05
        pose = leader_pose_at(traj, t)
    ref_pool = [(traj, t + 0.01, 1.0 + rng.random(), float(rng.uniform(-1, 1)),
                 (1.0, 1.0, 0.1)) for _ in range(_POOL)]
    reference = _time(follower_reference, ref_pool, repeats)

    scaling, scaling_jit = {}, {}
    for n in SCALING_N:
        p_n = _paper_params(n, seed)
        for method, out in [("fast", scaling)] + ([("jit", scaling_jit)] if jit else []):
            p_m = replace(p_n, method=method)
            st = _time(follower_step, [(o, p_m) for o in obs_pool], repeats)
            st["constraints_added"] = n
            st["terms"] = int(p_n.constraints.n_terms)
            out[str(n)] = st
    ratio = scaling["1000"]["median"] / scaling["100"]["median"]
    ratio_jit = (scaling_jit["1000"]["median"] / scaling_jit["100"]["median"]) if jit else None
    return {
        "repeats": repeats,
        "seed": seed,
        "scan_points": 360,
        "followers": len(sc.followers),
        "follower_terms": int(params.constraints.n_terms),
        "leader_step_us": leader,
        "leader_step_jit_us": leader_jit,
        "follower_step_us": follower,
        "follower_step_jit_us": follower_jit,
        "follower_reference_us": reference,
        "follower_processes_in_pool": processes,
        "scaling": scaling,
        "scaling_jit": scaling_jit if jit else None,
        "ratio_1000_100": float(ratio),
        "ratio_1000_100_jit": ratio_jit,
        "targets": {"follower_step_median_us": TARGET_FOLLOWER_US,
                    "follower_step_jit_median_us": TARGET_FOLLOWER_JIT_US,
                    "ratio_1000_100": TARGET_RATIO},
        "meets_targets": {
            "follower_step_median_us": bool(follower["median"] <= TARGET_FOLLOWER_US),
            "follower_step_jit_median_us": (bool(follower_jit["median"]
                                                 <= TARGET_FOLLOWER_JIT_US) if jit else None),
            "ratio_1000_100": bool(ratio <= TARGET_RATIO),
        },
    }


def format_bench(result: dict) -> list[str]:
    """Human-readable lines of a :func:`bench_controller` result."""
    def fig(s: dict) -> str:
        return f"median {s['median']:8.1f} us  IQR {s['iqr']:7.1f} us  (mean {s['mean']:.1f}, " \
               f"std {s['std']:.1f}, n={s['n']})"

    ok = result["meets_targets"]
    leader_jit = result.get("leader_step_jit_us")
    if leader_jit:
        leader_jit_line = (f"leader step, compiled (method 'jit'):  {fig(leader_jit)}; "
                           f"{result['leader_step_us']['median'] / leader_jit['median']:.1f}x"
                           " faster than the numpy step")
    else:
        leader_jit_line = ("leader step, compiled (method 'jit'): not timed, the extra "
                           "'fast' (numba) is not installed")
    lines = [
        f"controller benchmark: {result['repeats']} steps per figure, seed {result['seed']}, "
        f"{result['scan_points']}-point scan",
        f"leader step (Algorithm 1):             {fig(result['leader_step_us'])}",
        leader_jit_line,
        f"follower step (Algorithm 3, {result['follower_terms']} terms): "
        f"{fig(result['follower_step_us'])}  target <= "
        f"{result['targets']['follower_step_median_us']:g} us: "
        f"{'met' if ok['follower_step_median_us'] else 'NOT met'}",
        f"follower reference (Algorithm 2, k=400): {fig(result['follower_reference_us'])}",
        "processes in the input pool: " + ", ".join(
            f"{k} {v}" for k, v in result["follower_processes_in_pool"].items()),
    ]
    jit = result.get("follower_step_jit_us")
    if jit:
        lines.insert(4, f"follower step, compiled (method 'jit'): {fig(jit)}  target <= "
                        f"{result['targets']['follower_step_jit_median_us']:g} us: "
                        f"{'met' if ok['follower_step_jit_median_us'] else 'NOT met'}; "
                        f"{result['follower_step_us']['median'] / jit['median']:.1f}x "
                        "faster than the numpy step")
    else:
        lines.insert(4, "follower step, compiled (method 'jit'): not timed, the extra "
                        "'fast' (numba) is not installed")
    for n, s in result["scaling"].items():
        lines.append(f"follower step, +{n:>4} constraints ({s['terms']:>4} terms): {fig(s)}")
        if jit:
            lines.append(f"                 compiled ('jit'):            "
                         f"{fig(result['scaling_jit'][n])}")
    lines.append(f"t(1000)/t(100) = {result['ratio_1000_100']:.2f}"
                 + (f" (compiled {result['ratio_1000_100_jit']:.2f})" if jit else "")
                 + f"  target <= {result['targets']['ratio_1000_100']:g}: "
                 f"{'met' if ok['ratio_1000_100'] else 'NOT met'}")
    return lines
