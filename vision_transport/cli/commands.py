"""The subcommands: each takes the parsed arguments, calls the library and returns the
exit status. Heavy modules are imported inside each command so ``--help`` stays fast."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from vision_transport.errors import ConfigError


def cmd_scenarios(args: argparse.Namespace) -> int:
    from vision_transport.config import builtin_names, load_scenario

    if args.generate is not None:
        return generate_layout(args)
    if args.out or args.layout_seed is not None or args.set or args.split or args.family:
        raise ConfigError("<cli>", "generate", "--out, --layout-seed, --split, --family and "
                          "--set go with --generate ROBOTS")
    from vision_transport.config.presets import preset_description, preset_names

    for name in builtin_names():
        sc = load_scenario(name)
        print(f"{name:18s} {sc.scenario.description}")
    for name in preset_names():
        print(f"{'--preset ' + name:18s} {preset_description(name)}")
    return 0


def generate_layout(args: argparse.Namespace) -> int:
    """``scenarios --generate ROBOTS``: one drawn layout as a plain scenario file."""
    from vision_transport.config import dump_toml, load_scenario
    from vision_transport.config.layout import GRID_M, layout_corridor, passage_width
    from vision_transport.eval.rundir.writer import atomic_write_text

    if not args.out:
        raise ConfigError("<cli>", "out", "--generate needs --out FILE.toml")
    out = Path(args.out)
    if out.suffix != ".toml":
        raise ConfigError("<cli>", "out", f"{out} must end in .toml (so `run` reads it as a "
                          "file)")
    seed = 0 if args.layout_seed is None else args.layout_seed
    split = args.split or "dev"
    family = [f"layout.family={args.family}"] if args.family else []
    sc = load_scenario(args.generate, [*(args.set or []), "layout.kind=random",
                                       f"layout.seed={seed}", f"layout.split={split}",
                                       *family])
    text = (f"# vision-transport scenarios --generate {args.generate} --layout-seed {seed}"
            f" --split {split}" + (f" --family {args.family}" if args.family else "")
            + "".join(f" --set {o}" for o in args.set or []) + "\n" + dump_toml(sc))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out, text)
    except OSError as exc:
        raise ConfigError(str(out), "", f"cannot write file ({exc.strerror})") from None
    passage = passage_width((sc.goal.x_m, sc.goal.y_m), sc.obstacles, layout_corridor(sc))
    print(f"wrote {out}: {sc.scenario.description}; widest route inside the corridor "
          f"{passage:.2f} m ({GRID_M:g} m grid); duration {sc.scenario.duration_s:g} s")
    return 0


def scenario_overrides(args: argparse.Namespace) -> list[str]:
    """``--preset`` keys, then ``--set`` strings (so they win), then ``--seed`` and
    ``--duration`` as the keys they override."""
    from vision_transport.config.presets import preset_overrides

    overrides = [o for name in getattr(args, "preset", None) or []
                 for o in preset_overrides(name)]
    overrides += list(args.set or [])
    if args.seed is not None:
        overrides.append(f"scenario.seed={args.seed}")
    if args.duration is not None:
        overrides.append(f"scenario.duration_s={args.duration}")
    if getattr(args, "split", None):
        overrides.append(f"layout.split={args.split}")
    if getattr(args, "family", None):
        overrides.append(f"layout.family={args.family}")
    return overrides


def cmd_run(args: argparse.Namespace) -> int:
    from vision_transport.config import load_scenario

    # --family or --split asks for a generated layout (a --set layout.kind=file still wins).
    drawn = ["layout.kind=random"] if args.family or args.split else []
    overrides = [*drawn, *scenario_overrides(args)]
    scenario = load_scenario(args.scenario, overrides)
    # Imported after the scenario is checked: bad input fails fast, before pybullet loads.
    from vision_transport.config.control_params import scenario_warnings
    from vision_transport.eval.metrics.summary import format_summary_lines
    from vision_transport.studies.run import run_scenario

    for text in scenario_warnings(scenario):
        print(f"vision-transport: warning: {args.scenario}: {text}", file=sys.stderr)

    out = Path(args.out) if args.out else None
    summary, run_dir = run_scenario(scenario, out_dir=out, frames_every=args.frames,
                                    plots=not args.no_plots, progress=sys.stderr.isatty(),
                                    record_timing=not args.no_timing, record=args.record,
                                    video=args.video)
    print(f"run directory: {run_dir}")
    for line in format_summary_lines(summary):
        print(line)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from vision_transport.config import load_scenario
    from vision_transport.eval.metrics.summary import format_summary_lines
    from vision_transport.studies.run import run_scenario

    scenario = load_scenario("paper-sim")
    out = Path(args.out) if args.out else Path("runs") / "demo-paper-sim"
    summary, run_dir = run_scenario(scenario, out_dir=out, frames_every=0, plots=True,
                                    progress=sys.stderr.isatty())
    print(f"run directory: {run_dir}")
    for line in format_summary_lines(summary):
        print(line)
    return 0


def cmd_video(args: argparse.Namespace) -> int:
    from vision_transport.eval.views.video import make_video

    path = make_video(Path(args.run_dir), Path(args.out) if args.out else None,
                      progress=sys.stderr.isatty())
    print(f"video: {path}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from vision_transport.eval.views.mcap_export import export_mcap

    path, counts = export_mcap(Path(args.run_dir), Path(args.mcap))
    print(f"mcap: {path}")
    for topic, n in counts.items():
        print(f"  {topic}: {n} messages")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from vision_transport.config import CameraConfig
    from vision_transport.sim.calibrate import run_calibration

    camera = CameraConfig(width_px=args.width, height_px=args.height, hfov_deg=args.hfov,
                          distortion=args.distortion)
    result = run_calibration(out_dir=Path(args.out), camera=camera, n_poses=args.poses,
                             seed=args.seed)
    for line in result.summary_lines():
        print(line)
    return 0


def cmd_sensing_check(args: argparse.Namespace) -> int:
    from vision_transport.eval.sensing.check import run_sensing_check

    if args.visibility:
        from vision_transport.eval.sensing.visibility import run_visibility

        vis = run_visibility(Path(args.out), seed=args.seed, width_px=args.width,
                             height_px=args.height, per_cell=args.per_cell)
        for line in vis.summary_lines():
            print(line)
        return 0

    report = run_sensing_check(out_dir=Path(args.out), n_poses=args.poses, seed=args.seed,
                               width_px=args.width, height_px=args.height,
                               render_mode=args.render_mode, distortion=args.distortion)
    for line in report.summary_lines():
        print(line)
    return 0


def backend(args: argparse.Namespace):
    from vision_transport.studies.batch import Backend

    return Backend(jobs=args.jobs, scheduler=args.scheduler, dask_workers=args.dask_workers)


def print_study(out: str, lines: list[str], warnings: Sequence[str] = ()) -> int:
    """A finished study: what its resume had to say (stderr, one line each), its folder,
    then its table."""
    for text in warnings:
        print(f"vision-transport: warning: {out}: {text}", file=sys.stderr)
    print(f"study folder: {out}")
    for line in lines:
        print(line)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from vision_transport.studies.sweep import format_sweep, run_sweep

    result = run_sweep(args.scenario, Path(args.out), args.delta_c, args.k_c, args.seeds,
                       scenario_overrides(args), backend(args),
                       variation=not args.no_variation, progress=not args.no_progress,
                       objective=args.objective)
    return print_study(args.out, format_sweep(result), result.warnings)


def cmd_tune(args: argparse.Namespace) -> int:
    from vision_transport.studies.tune import format_tune, run_tune

    result = run_tune(args.scenario, Path(args.out), trials=args.trials, seeds=args.seeds,
                      overrides=scenario_overrides(args), backend=backend(args),
                      storage=args.storage, k_c_range=tuple(args.k_c_range),
                      sampler_seed=args.sampler_seed, variation=not args.no_variation,
                      progress=not args.no_progress, objective=args.objective)
    return print_study(args.out, format_tune(result), result.warnings)


def cmd_layouts(args: argparse.Namespace) -> int:
    from vision_transport.studies.layouts import (
        format_layouts,
        run_layouts,
        run_worlds,
        sensing_modes,
    )

    if args.worlds:
        if args.robots or args.count or args.family or args.split:
            raise ConfigError("<cli>", "worlds", "--worlds DIR runs its own scenario files: "
                              "give no ROBOTS, --count, --family or --split with it")
        result = run_worlds(Path(args.worlds), Path(args.out), args.seeds,
                            sensing_modes(args.sensing), scenario_overrides(args),
                            backend(args), variation=not args.no_variation,
                            resume=args.resume, progress=not args.no_progress)
        return print_study(args.out, format_layouts(result))
    if not args.robots or not args.count:
        raise ConfigError("<cli>", "count", "layouts needs ROBOTS and --count N (or "
                          "--worlds DIR)")
    result = run_layouts(args.robots, Path(args.out), args.count, args.seeds,
                         sensing_modes(args.sensing), scenario_overrides(args), backend(args),
                         variation=not args.no_variation, resume=args.resume,
                         progress=not args.no_progress)
    return print_study(args.out, format_layouts(result))


def cmd_faults(args: argparse.Namespace) -> int:
    from vision_transport.studies.faults import format_faults, run_faults

    result = run_faults(args.scenario, Path(args.out), args.seeds, args.fault_seeds,
                        args.faults_preset, args.case, scenario_overrides(args), backend(args),
                        variation=not args.no_variation, resume=args.resume,
                        progress=not args.no_progress)
    return print_study(args.out, format_faults(result))


def cmd_bench_loop(args: argparse.Namespace) -> int:
    from vision_transport.config import load_scenario

    overrides = scenario_overrides(args)
    scenario = load_scenario(args.scenario, overrides)
    if args.compare and args.layouts:
        from vision_transport.config.world import LAYOUT_FAMILIES
        from vision_transport.studies.batch import Backend
        from vision_transport.studies.compare import (
            compare_render_layouts,
            format_compare_layouts,
        )

        bad = [f for f in args.families if f not in LAYOUT_FAMILIES]
        if bad:
            raise ConfigError("<cli>", "families", f"{bad[0]!r} is not a layout family "
                              f"({', '.join(LAYOUT_FAMILIES)})")
        rows = compare_render_layouts(args.scenario, args.families, args.layouts,
                                      Path(args.out), overrides,
                                      Backend(jobs=args.jobs).check())
        print(f"comparison directory: {args.out}")
        for line in format_compare_layouts(rows):
            print(line)
        return 0
    if args.compare:
        from vision_transport.studies.batch import Backend
        from vision_transport.studies.compare import compare_render_modes, format_compare

        rows = compare_render_modes(args.scenario, args.seeds, Path(args.out), overrides,
                                    Backend(jobs=args.jobs).check())
        print(f"comparison directory: {args.out}")
        for line in format_compare(rows):
            print(line)
        return 0
    from vision_transport.eval.benchmarks.loop import bench_loop, format_bench_loop

    return print_result(bench_loop(scenario), format_bench_loop, args.json)


def print_result(result: dict, formatter, as_json: bool) -> int:
    """Print a benchmark's result as JSON or as its formatter's lines."""
    lines = [json.dumps(result, indent=2)] if as_json else formatter(result)
    for line in lines:
        print(line)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from vision_transport.eval.benchmarks.controller import bench_controller, format_bench

    return print_result(bench_controller(repeats=args.repeats, seed=args.seed), format_bench,
                         args.json)


def cmd_bench_table1(args: argparse.Namespace) -> int:
    from vision_transport.eval.benchmarks.table1 import bench_table1, format_table1

    return print_result(bench_table1(repeats=args.repeats, seed=args.seed,
                                      min_rounds=args.min_rounds, budget_s=args.budget,
                                      scaling=not args.no_scaling, method=args.method),
                         format_table1, args.json)


def cmd_bench_baseline(args: argparse.Namespace) -> int:
    from vision_transport.eval.benchmarks.baseline import bench_baseline, format_bench_baseline

    return print_result(bench_baseline(args.rev, tuple(args.scenarios), args.rounds,
                                       args.duration, args.tune_trials, args.tune_seeds,
                                       args.tune_jobs, args.core, args.controller_rounds,
                                       args.controller_repeats),
                        format_bench_baseline, args.json)


def cmd_bench_outage(args: argparse.Namespace) -> int:
    from vision_transport.eval.benchmarks.outage import format_outage
    from vision_transport.studies.batch import Backend
    from vision_transport.studies.outage import run_outage

    out = args.out or f"runs/outage-{Path(args.scenario).stem}"
    result = run_outage(args.scenario, args.seeds, Path(out), scenario_overrides(args),
                        Backend(jobs=args.jobs).check(), progress=not args.no_progress)
    if not args.json:
        print(f"benchmark folder: {out}")
    return print_result(result, format_outage, args.json)
