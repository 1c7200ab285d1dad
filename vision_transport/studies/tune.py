"""Tuning delta_c and k_c with Optuna (TPE, seeded), through the studies service.

Search space: delta_c in [0, half the horizontal FOV) (uniform), k_c in ``k_c_range``
(log-uniform). Objective (minimised): the mean over K seeds of ``--objective``'s per-run
figure (:mod:`vision_transport.studies.objectives`; default the worst follower's true
tracking-error RMS, m). A trial whose runs missed the goal or broke any constraint on
some seed is infeasible: Optuna's constraint (``goal miss rate + mean violations``, > 0
infeasible) (``Trial.set_constraint``) steers the TPE sampler away from it, and it can
never be the best. Feasibility is the same whatever the objective.

Each objective has its own Optuna study in the storage (:data:`STUDY_NAMES`; tag loss
keeps the name ``tune`` of the tunes before ``--objective``). A tune resumed with another
objective first tells its study every gain pair completed under the others, their runs
read back from the study folder, so the values are recomputed, not run again; TPE then
goes on from them.

Trials run in parallel on the backend with ask/tell: up to ``ceil(parallelism / K)``
trials are in flight, each as K runs. The study lives in ``tune.db`` (SQLite) in the
study folder unless ``storage`` says otherwise, so an interrupted tune resumes: finished
trials are loaded, a trial that was in flight is marked failed and asked again with the
same gains, and its runs that had finished are read back (run directories are named
after the gains, ``runs/dc<delta_c>_kc<k_c>/seed<k>``).

When the trials are done: ``best.toml`` (the scenario with the best feasible gains, the
scenario's own ``[variation]`` and seed), a re-run of those gains and of the scenario's
own gains on the K seeds after the tuning seeds (``best/``, ``scenario_gains/``),
``pareto.png`` (the objective against pan effort, feasible trials coloured by tag loss)
and ``tune.json``; ``study.toml`` records the objective and the runs' ``[plant]``
(:mod:`vision_transport.studies.manifest`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vision_transport.config import Scenario, dump_toml, load_scenario
from vision_transport.errors import ConfigError
from vision_transport.eval.rundir.writer import atomic_write_bytes, atomic_write_text, json_safe
from vision_transport.studies.batch import Backend, Batch, RunTask, require_extra, run_batch
from vision_transport.studies.figures import aggregate, feasible, pan_measure, run_metrics
from vision_transport.studies.manifest import (
    objective_note,
    plant_notes,
    read_study_toml,
    write_study_toml,
)
from vision_transport.studies.objectives import (
    DEFAULT_OBJECTIVE,
    OBJECTIVES,
    Objective,
    get_objective,
)
from vision_transport.studies.sweep import (
    gain_overrides,
    objective_record,
    point_name,
    study_overrides,
)

#: The Optuna study of each objective in the storage.
STUDY_NAMES = {name: "tune" if name == "tag-loss" else f"tune-{name}" for name in OBJECTIVES}


@dataclass(frozen=True)
class TuneResult:
    """A finished tune.

    Attributes:
        trials: per complete trial: number, delta_c_rad, k_c, value, feasible, and the
            per-point figures of :func:`~vision_transport.studies.figures.aggregate`.
        best: the best feasible trial (as in ``trials``) or None.
        fresh: the best gains' figures on the fresh seeds (None without a best).
        scenario_fresh: the scenario's own gains on the same fresh seeds.
        scenario_gains: (delta_c, k_c) of the scenario. seeds, fresh_seeds: the seeds.
        objective: what ``value`` is. plant: the runs' ``plant.model``.
        resumed: the trials' runs read back instead of run (this invocation).
        warnings: what the resume had to say, one line each.
    """

    trials: list[dict[str, Any]]
    best: dict[str, Any] | None
    fresh: dict[str, Any] | None
    scenario_fresh: dict[str, Any]
    scenario_gains: tuple[float, float]
    seeds: list[int]
    fresh_seeds: list[int]
    objective: Objective
    plant: str = "ideal"
    resumed: int = 0
    warnings: tuple[str, ...] = ()


def _constraint(trial: Any) -> list[float]:
    """A trial's constraint values, <= 0 feasible (told without figures: infeasible)."""
    return [float(trial.user_attrs.get("constraint", 1.0))]


def _tasks(spec: str, base: list[str], out: Path, dc: float, kc: float,
           seeds: Sequence[int]) -> list[RunTask]:
    name = point_name(dc, kc)
    return [RunTask(spec, (*base, *gain_overrides(dc, kc, s)),
                    str(out / name / f"seed{s}"), f"{name}/seed{s}") for s in seeds]


def _open_study(optuna: Any, storage: str, sampler_seed: int, objective: str) -> Any:
    """Create or load the objective's study; in-flight trials of an interrupted tune are
    failed and their gains queued again, and so are the gains completed under another
    objective that this one has not seen (their runs are then read back)."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    name = STUDY_NAMES[objective]
    study = optuna.create_study(study_name=name, storage=storage,
                                direction="minimize", load_if_exists=True)
    seen = {_gains(t.params) for t in study.get_trials(deepcopy=False)}
    others = [optuna.load_study(study_name=n, storage=storage)
              for n in optuna.get_all_study_names(storage)
              if n != name and n in STUDY_NAMES.values()]
    drawn = len(study.trials) + sum(len(o.trials) for o in others)
    # Seeded, but offset by the trials already stored under any objective: a resumed
    # tune must not draw the earlier trials' gains again.
    study.sampler = optuna.samplers.TPESampler(seed=sampler_seed + drawn)
    for ft in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(ft.number, state=optuna.trial.TrialState.FAIL)
        if set(ft.params) == {"delta_c_rad", "k_c"}:
            study.enqueue_trial(dict(ft.params))
    for other in others:
        for ft in other.get_trials(deepcopy=False,
                                   states=(optuna.trial.TrialState.COMPLETE,)):
            if set(ft.params) == {"delta_c_rad", "k_c"} and _gains(ft.params) not in seen:
                seen.add(_gains(ft.params))
                study.enqueue_trial(dict(ft.params))
    return study


def _gains(params: dict[str, Any]) -> tuple[float, float] | None:
    """A trial's (delta_c, k_c), or None for a trial without both."""
    if set(params) != {"delta_c_rad", "k_c"}:
        return None
    return (float(params["delta_c_rad"]), float(params["k_c"]))


def _trial_row(ft: Any) -> dict[str, Any]:
    return {"number": ft.number, "delta_c_rad": ft.params["delta_c_rad"],
            "k_c": ft.params["k_c"], "value": ft.value,
            "feasible": _constraint(ft)[0] <= 0, **ft.user_attrs.get("figures", {})}


def _run_trials(study: Any, optuna: Any, spec: str, base: list[str], out: Path,
                trials: int, seeds: list[int], half_fov: float,
                k_c_range: tuple[float, float], backend: Backend, progress: bool,
                objective: Objective) -> int:
    """Ask, run (K seeds per trial, in parallel on the backend) and tell until
    ``trials`` trials are complete; returns the runs read back instead of run."""
    from tqdm import tqdm

    complete = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    done = len(complete)
    cap = max(1, math.ceil(backend.parallelism / len(seeds)))
    flying: dict[int, dict[str, Any]] = {}   # trial number -> trial, results
    owner: dict[int, tuple[int, int]] = {}   # ticket -> (trial number, seed index)
    best = min((t.value for t in complete if _constraint(t)[0] <= 0), default=math.inf)
    resumed = 0
    with Batch(backend, pan_measure, accept=objective.stored_in) as batch, \
            tqdm(total=trials * len(seeds), initial=min(done, trials) * len(seeds),
                 desc="tune", unit="run", disable=not progress, dynamic_ncols=True) as bar:
        while done + len(flying) < trials or flying:
            while len(flying) < cap and done + len(flying) < trials:
                trial = study.ask()
                dc = trial.suggest_float("delta_c_rad", 0.0, half_fov * (1.0 - 1e-9))
                kc = trial.suggest_float("k_c", k_c_range[0], k_c_range[1], log=True)
                flying[trial.number] = {"trial": trial, "results": [None] * len(seeds)}
                for k, task in enumerate(_tasks(spec, base, out / "runs", dc, kc, seeds)):
                    owner[batch.submit(task)] = (trial.number, k)
            for ticket, result in batch.wait():
                number, k = owner.pop(ticket)
                entry = flying[number]
                entry["results"][k] = result
                resumed += result.resumed
                bar.update(1)
                if any(r is None for r in entry["results"]):
                    continue
                agg = aggregate([run_metrics(r) for r in entry["results"]])
                value = agg[f"{objective.metric}_mean"]
                trial = entry["trial"]
                infeasibility = (1.0 - agg["goal_reached_mean"]) + agg["violations_mean"]
                if not math.isfinite(value):  # Optuna refuses NaN: told as infeasible
                    value, infeasibility = math.inf, max(infeasibility, 1.0)
                trial.set_user_attr("constraint", infeasibility)
                trial.set_constraint("infeasibility", infeasibility)
                trial.set_user_attr("figures", json_safe(agg))
                study.tell(trial, value)
                if feasible(agg) and value < best:
                    best = value
                bar.set_postfix(best=f"{best:.4g}", refresh=False)
                del flying[number]
                done += 1
    return resumed


def _fresh(spec: str, base: list[str], out: Path, dc: float, kc: float,
           seeds: list[int], backend: Backend, progress: bool,
           objective: Objective) -> dict[str, Any]:
    results = run_batch(_tasks(spec, base, out, dc, kc, seeds), backend, pan_measure,
                        progress=progress, desc=out.name, accept=objective.stored_in)
    agg = aggregate([run_metrics(r) for r in results])
    return {"delta_c_rad": dc, "k_c": kc, **agg, "feasible": feasible(agg)}


def run_tune(spec: str, out_dir: Path, trials: int, seeds: int = 3,
             overrides: Sequence[str] = (), backend: Backend | None = None,
             storage: str | None = None, k_c_range: tuple[float, float] = (0.05, 5.0),
             sampler_seed: int = 0, variation: bool = True,
             progress: bool = False, objective: str = DEFAULT_OBJECTIVE) -> TuneResult:
    """Tune the camera gains of ``spec``; write the study folder (see the module doc).

    Args:
        spec: built-in scenario name or .toml path. out_dir: the study folder.
        trials: complete trials wanted in total (a resumed tune adds the missing ones).
        seeds: K, seeds per trial: scenario.seed + 0..K-1; fresh seeds: + K..2K-1.
        overrides: ``KEY=VALUE`` strings for every run.
        backend: where runs execute. storage: Optuna storage URL (default
            ``sqlite:///<out_dir>/tune.db``).
        k_c_range: (low, high) of k_c, 1/s, log-uniform. sampler_seed: TPE's seed.
        variation: turn ``[variation]`` on (the study default). progress: bars on stderr.
        objective: what a trial's value is (a name of
            :data:`~vision_transport.studies.objectives.OBJECTIVES`).

    Raises:
        ConfigError: bad input, or the ``studies`` extra (Optuna) is missing.
    """
    goal = get_objective(objective)
    optuna = require_extra("optuna", "tune")
    lo, hi = float(k_c_range[0]), float(k_c_range[1])
    if not 0 < lo < hi:
        raise ConfigError("<cli>", "k-c-range", f"need 0 < LO < HI, got {lo:g} {hi:g}")
    backend = (backend or Backend()).check()
    base = study_overrides(overrides, variation)
    sc = load_scenario(spec, base)
    seed0 = sc.scenario.seed
    tune_seeds = [seed0 + k for k in range(seeds)]
    fresh_seeds = [seed0 + seeds + k for k in range(seeds)]
    half_fov = math.radians(sc.camera.hfov_deg) / 2
    out = Path(out_dir).resolve()
    previous = read_study_toml(out)
    notes = [*plant_notes(previous, sc), *objective_note(
        previous, goal.name, "the gains completed before are told again from their "
        "stored runs, recomputed")]
    out.mkdir(parents=True, exist_ok=True)
    storage = storage or f"sqlite:///{out / 'tune.db'}"
    write_study_toml(out / "study.toml", {
        "kind": "tune", "scenario": spec, "overrides": list(overrides),
        "variation": variation, "trials": trials, "seeds": tune_seeds,
        "fresh_seeds": fresh_seeds, "delta_c_rad": [0.0, half_fov], "k_c": [lo, hi],
        "k_c_log": True, "sampler": "TPE", "sampler_seed": sampler_seed,
        "storage": storage, "scenario_gains": [sc.camera.delta_c_rad, sc.camera.k_c],
        "objective": goal.name, "plant": sc.plant.model}, sc)
    study = _open_study(optuna, storage, sampler_seed, goal.name)
    resumed = _run_trials(study, optuna, spec, base, out, trials, tune_seeds, half_fov,
                          (lo, hi), backend, progress, goal)
    rows = [_trial_row(ft) for ft in study.get_trials(
        deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))]
    ok = [r for r in rows if r["feasible"] and r["value"] is not None
          and math.isfinite(r["value"])]
    best = min(ok, key=lambda r: r["value"]) if ok else None
    fresh = None
    if best is not None:
        write_best_toml(out / "best.toml", spec, overrides, best, goal)
        fresh = _fresh(spec, base, out / "best", best["delta_c_rad"], best["k_c"],
                       fresh_seeds, backend, progress, goal)
    paper = (sc.camera.delta_c_rad, sc.camera.k_c)
    scenario_fresh = _fresh(spec, base, out / "scenario_gains", *paper, fresh_seeds,
                            backend, progress, goal)
    result = TuneResult(rows, best, fresh, scenario_fresh, paper, tune_seeds, fresh_seeds,
                        goal, sc.plant.model, resumed, tuple(notes))
    _write_outputs(out, spec, result)
    return result


def write_best_toml(path: Path, spec: str, overrides: Sequence[str],
                    best: dict[str, Any], objective: Objective | None = None) -> Scenario:
    """The scenario (with the user's overrides, without the study's variation) at the
    best gains, as a scenario file; a first comment line names the objective they are
    best by and its value."""
    sc = load_scenario(spec, [*overrides, f"camera.delta_c_rad={best['delta_c_rad']!r}",
                              f"camera.k_c={best['k_c']!r}"])
    head = ""
    if objective is not None:
        head = (f"# vision-transport tune: the best feasible gains by --objective "
                f"{objective.name} ({objective.label}, mean over "
                f"{int(best.get('n_seeds', 0))} seeds: "
                f"{objective.shown(best.get(f'{objective.metric}_mean'))})\n")
    atomic_write_text(path, head + dump_toml(sc))
    return sc


def _write_outputs(out: Path, spec: str, result: TuneResult) -> None:
    """tune.json and pareto.png, atomically."""
    import numpy as np

    from vision_transport.eval.views.study_plots import pareto_png

    goal = result.objective
    atomic_write_text(out / "tune.json", json.dumps(json_safe({
        "scenario": spec, "objective": objective_record(goal), "plant": result.plant,
        "warnings": list(result.warnings), "seeds": result.seeds,
        "fresh_seeds": result.fresh_seeds,
        "scenario_gains": result.scenario_gains, "best": result.best,
        "best_fresh": result.fresh, "scenario_gains_fresh": result.scenario_fresh,
        "trials": result.trials}), indent=2) + "\n")

    def arr(rows: list[dict[str, Any]], key: str) -> np.ndarray:
        return np.array([math.nan if r.get(key) is None else r[key] for r in rows], float)

    ok = [r for r in result.trials if r["feasible"]]
    bad = [r for r in result.trials if not r["feasible"]]
    loss = goal.metric == "worst_follower_tag_loss_rate"
    png = pareto_png(arr(ok, "value"), arr(ok, "pan_effort_rad_mean"),
                     title=f"{spec}: {len(ok)} feasible of {len(result.trials)} trials; "
                           f"objective {goal.name}",
                     infeasible=(arr(bad, "value"), arr(bad, "pan_effort_rad_mean")),
                     label=f"{goal.axis}, mean over seeds", scale=goal.scale,
                     colour=None if loss else 100 * arr(ok, "worst_follower_tag_loss_rate_mean"))
    atomic_write_bytes(out / "pareto.png", png)


def _figure_line(name: str, p: dict[str, Any] | None, objective: Objective) -> str:
    """One line of figures at a pair of gains: the objective [95 % interval] (unless it
    is tag loss), then tag loss, goal, violations and pan effort."""
    if p is None:
        return f"{name:>26}: none"

    def pct(key: str) -> str:
        v = p.get(key)
        return "-" if v is None or not math.isfinite(v) else f"{100 * v:.1f}"

    def obj(kind: str) -> str:
        return objective.shown(p.get(f"{objective.metric}_{kind}"))

    first = "" if objective.metric == "worst_follower_tag_loss_rate" else (
        f"{objective.label} {obj('mean')} [{obj('lo')}, {obj('hi')}], ")
    return (f"{name:>26}: delta_c {p['delta_c_rad']:.3f}, k_c {p['k_c']:.3f}: {first}"
            f"worst-follower tag loss {pct('worst_follower_tag_loss_rate_mean')}% "
            f"[{pct('worst_follower_tag_loss_rate_lo')}, "
            f"{pct('worst_follower_tag_loss_rate_hi')}], goal "
            f"{pct('goal_reached_mean')}%, violations {p.get('violations_mean', 0):.1f}, "
            f"pan effort {p.get('pan_effort_rad_mean', math.nan):.2f} rad")


def format_tune(result: TuneResult) -> list[str]:
    """The tune's outcome: the objective, the trials, the best on its tuning seeds and
    on fresh seeds, and the scenario's own gains on the same fresh seeds."""
    goal = result.objective
    n_ok = sum(r["feasible"] for r in result.trials)
    lines = [f"objective: {goal.name}, {goal.axis}, mean over seeds (lower is better); "
             f"plant {result.plant}",
             f"{len(result.trials)} complete trials, {n_ok} feasible; tuning seeds "
             f"{result.seeds}, fresh seeds {result.fresh_seeds}",
             _figure_line(f"best by {goal.name} (tuning)", result.best, goal),
             _figure_line(f"best by {goal.name} (fresh)", result.fresh, goal),
             _figure_line("scenario gains (fresh seeds)", result.scenario_fresh, goal)]
    if result.resumed:
        lines.append(f"{result.resumed} trial runs read back (resumed)")
    return lines
