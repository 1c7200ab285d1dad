"""The parts of ``results/``: which CLI commands each runs and which builder turns their
output into tables (:mod:`vision_transport.reference.results` runs them)."""

from __future__ import annotations

import shlex
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from vision_transport.reference.results_belief import belief_runs, build_belief
from vision_transport.reference.results_studies import (
    FAMILY_PARTS,
    FAULT_RUNS,
    LAYOUT_PLANTS,
    LAYOUT_ROBOTS,
    RENDER_FAMILIES,
    RENDER_LAYOUTS,
    TUNE_RUNS,
    WEBCAM_FAMILIES,
    build_family,
    build_faults,
    build_layouts,
    build_render,
    build_tune,
    family_steps,
)
from vision_transport.reference.results_tables import (
    LOOP_RUNS,
    SCENARIO_RUNS,
    SENSING_RUNS,
    SPEED_BASELINE,
    build_controller,
    build_loop,
    build_scenarios,
    build_sensing,
    build_speed,
    build_table1,
)


@dataclass(frozen=True)
class Step:
    """One CLI command of a part. Its output is ``<work>/<key>/`` (``{out}`` in ``args``),
    finished when ``done`` exists there, or with ``stdout``: its JSON, kept as
    ``<work>/<key>.json``."""

    key: str
    args: tuple[str, ...]
    stdout: bool = False
    done: str = "summary.json"

    def argv(self, work: Path) -> list[str]:
        return [str(work / self.key) if a == "{out}" else a for a in self.args]

    def command(self, work: Path) -> str:
        return "vision-transport " + shlex.join(self.argv(work))

    def output(self, work: Path) -> Path:
        return work / (f"{self.key}.json" if self.stdout else self.key)

    def finished(self, work: Path) -> bool:
        out = self.output(work)
        return out.is_file() if self.stdout else (out / self.done).is_file()


@dataclass(frozen=True)
class Part:
    name: str
    title: str
    estimate_min: float
    steps: tuple[Step, ...]
    #: work folder -> {"tables": [...], "data": {...}, "notes": str}
    build: Callable[[Path], dict[str, Any]]
    timing: bool = False



def _study(key: str, *args: str) -> Step:
    return Step(key, (*args, "--jobs", "2", "--out", "{out}"))


PARTS: dict[str, Part] = {p.name: p for p in (
    Part("controller", "Controller step times (bench controller)", 0.5,
         (Step("controller", ("bench", "controller", "--json"), stdout=True),),
         build_controller, timing=True),
    Part("sensing", "Sensing check: detection, PnP, lidar (200 poses, seed 0)", 1.5,
         tuple(Step(k, ("sensing-check", "--out", "{out}", "--poses", "200", "--seed", "0",
                        *a), done="sensing.json") for k, a in SENSING_RUNS),
         build_sensing, timing=True),
    Part("scenarios", "The paper's scenarios, whole runs", 4,
         tuple(Step(f"{n}-seed{k}", ("run", n, "--seed", str(k), "--out", "{out}",
                                     "--no-plots")) for n, k in SCENARIO_RUNS),
         build_scenarios, timing=True),
    Part("table1", "Table I: ours against CBF-QP and HQP (bench table1)", 1,
         tuple(Step(f"table1-{m}", ("bench", "table1", "--json", *a), stdout=True)
               for m, a in (("fast", ()), ("jit", ("--method", "jit")))),
         build_table1, timing=True),
    Part("loop", "Speed of the closed loop, full frame against window (bench loop)", 4.5,
         tuple(Step(k, ("bench", "loop", *a, "--json"), stdout=True) for k, a in LOOP_RUNS),
         build_loop, timing=True),
    Part("speed", f"Speed against the commit before the speed work ({SPEED_BASELINE}): "
         "bench loop and bench controller in alternation, and a 20-trial tune", 50,
         (Step("speed", ("bench", "baseline", SPEED_BASELINE, "--rounds", "3",
                         "--controller-rounds", "3", "--tune-trials", "20", "--json"),
               stdout=True),),
         build_speed, timing=True),
    Part("speed-controller", "The controller steps against the commit before the speed "
         f"work ({SPEED_BASELINE}): bench controller in alternation, 4 rounds", 6,
         (Step("speed-controller", ("bench", "baseline", SPEED_BASELINE, "--rounds", "0",
                                    "--controller-rounds", "4", "--json"), stdout=True),),
         partial(build_speed, key="speed-controller"), timing=True),
    *(Part(part, f"The layout benchmark: 30 layouts x 2 seeds, camera, {plant} plant", 60,
           tuple(_study(r, "layouts", r, "--count", "30", "--seeds", "2", "--sensing",
                        "camera", "--set", f"plant.model={plant}", "--resume")
                 for r in LAYOUT_ROBOTS), partial(build_layouts, plant=plant))
      for part, plant in LAYOUT_PLANTS.items()),
    Part("belief", "The belief's calibration and what an outage costs (10 seeds x 3)", 15,
         tuple(Step(k, a) for k, a in belief_runs()), build_belief),
    Part("faults", "The fault table: single faults and the harsh preset", 30,
         tuple(_study(s, "faults", s, "--seeds", "20", "--fault-seeds", f, "--resume")
               for s, f in FAULT_RUNS), build_faults),
    Part("tune", "Tuning δc and kc on paper-experiment: the grid, then fresh seeds", 35,
         tuple(Step(k, ("sweep", "paper-experiment", *a, "--jobs", "2", "--out", "{out}"),
                    done="sweep.json") for k, a in TUNE_RUNS), build_tune),
    Part("render", f"Window against full frame on whole runs: {RENDER_LAYOUTS} layouts x "
         f"{len(RENDER_FAMILIES)} families per robot set", 90,
         tuple(Step(r, ("bench", "loop", r, "--compare", "--layouts", str(RENDER_LAYOUTS),
                        "--families", ",".join(RENDER_FAMILIES), "--jobs", "2", "--out",
                        "{out}"), done="compare.json") for r in LAYOUT_ROBOTS),
         build_render),
    # Issue 31's held-out worlds: dev per family (10 layouts x 2 seeds, each robot set's
    # own camera), the realistic camera on dev for two families (10 x 1), and test once
    # (10 x 1, the realistic camera): about 15 h in all. Estimates from the mixed
    # layouts' 36 s a run at --jobs 2 (x 2 for crowd's two worlds, x 3 for the webcam
    # preset's exposures).
    *(Part(f"families-dev-{f}", f"The {f} family on dev: 10 layouts x 2 seeds, own camera",
           80 if f == "crowd" else 40,
           tuple(_study(k, *a) for k, a in family_steps(f, "dev", 10, 2)),
           partial(build_family, family=f, split="dev"))
      for f in FAMILY_PARTS),
    *(Part(f"families-dev-webcam-{f}", f"The {f} family on dev with the webcam camera: "
           "10 layouts x 1 seed", 60,
           tuple(_study(k, *a) for k, a in family_steps(f, "dev", 10, 1, "webcam")),
           partial(build_family, family=f, split="dev", preset="webcam"))
      for f in WEBCAM_FAMILIES),
    *(Part(f"families-test-{f}", f"The {f} family on test, once: 10 layouts x 1 seed, "
           "webcam camera", 120 if f == "crowd" else 60,
           tuple(_study(k, *a) for k, a in family_steps(f, "test", 10, 1, "webcam")),
           partial(build_family, family=f, split="test", preset="webcam"))
      for f in ("mixed", *FAMILY_PARTS)),
)}
