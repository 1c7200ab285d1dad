"""The ``vision-transport`` argument parser, one function per group of subcommands."""

from __future__ import annotations

import argparse

from vision_transport.cli import commands as cmd
from vision_transport.cli.arguments import (
    Parser,
    distortion,
    fault_seeds,
    grid,
    nonneg_int,
    positive_float,
    positive_int,
    seed_list,
    seeds,
)
from vision_transport.config import RENDER_MODES, SENSING_MODES
from vision_transport.config.world import LAYOUT_FAMILIES, LAYOUT_SPLITS
from vision_transport.control.constraint_set import TERM_METHODS
from vision_transport.studies.objectives import DEFAULT_OBJECTIVE, OBJECTIVES

#: The first line of ``--help``.
DESCRIPTION = "Command-line interface: argparse subcommands, a thin layer over library functions."


def add_preset_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", action="append", metavar="NAME",
                   help="lay a built-in preset over the scenario (see `vision-transport "
                        "scenarios`; --set wins over it; repeatable)")


def add_objective_option(p: argparse.ArgumentParser) -> None:
    """``--objective`` of sweep and tune (vision_transport.studies.objectives)."""
    p.add_argument("--objective", choices=tuple(OBJECTIVES), default=DEFAULT_OBJECTIVE,
                   help="what the best gains minimise, mean over seeds: 'tracking' the "
                        "worst follower's true tracking-error RMS (m), 'belief' its "
                        "belief-error RMS (m), 'tag-loss' its tag-loss rate; tag loss is "
                        f"reported beside any of them (default {DEFAULT_OBJECTIVE})")


def add_study_options(p: argparse.ArgumentParser, out: str) -> None:
    """Options shared by sweep and tune: scenario input, backend, variation."""
    p.add_argument("--out", default=out, help=f"study folder (default {out})")
    p.add_argument("--seed", type=nonneg_int, help="override scenario.seed (the seed base)")
    p.add_argument("--duration", type=positive_float, help="override scenario.duration_s, s")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override one key")
    p.add_argument("--jobs", type=positive_int, default=1,
                   help="local worker processes (default 1: this process)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scheduler", metavar="ADDR",
                   help="run on an existing Dask cluster, e.g. tcp://HOST:8786")
    g.add_argument("--dask-workers", type=positive_int, default=0, metavar="N",
                   help="start a Dask LocalCluster of N worker processes")
    p.add_argument("--no-variation", action="store_true",
                   help="leave [variation] as the scenario has it (off in the built-ins); "
                        "by default studies turn it on")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_preset_option(p)


def add_split_option(p: argparse.ArgumentParser) -> None:
    """``--split dev|test`` and ``--family NAME``: which generated layouts
    (``layout.split``, ``layout.family``)."""
    p.add_argument("--split", choices=LAYOUT_SPLITS,
                   help="generated layouts: 'dev' (the default: developed and tuned on) or "
                        "'test' (held out: run once, when a piece of work is finished)")
    p.add_argument("--family", choices=LAYOUT_FAMILIES,
                   help="generated layouts' family (layout.family; default mixed; "
                        "docs/guide/layouts.md); on run, --family or --split draws a "
                        "layout (layout.kind = random, layout.seed from --set)")


def _add_run_commands(sub: argparse._SubParsersAction) -> None:
    """run, demo, scenarios: one run, and the scenarios to run."""
    p = sub.add_parser("run", help="run a scenario headless and write a run directory")
    p.add_argument("scenario", nargs="?", default="paper-sim",
                   help="built-in name or path to a .toml file (default paper-sim)")
    p.add_argument("--out", help="run directory (default runs/<scenario>-seed<seed>)")
    p.add_argument("--seed", type=nonneg_int, help="override scenario.seed")
    p.add_argument("--duration", type=positive_float, help="override scenario.duration_s, s")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override one key, e.g. camera.delta_c_rad=0.3 (repeatable)")
    add_preset_option(p)
    add_split_option(p)
    p.add_argument("--frames", type=nonneg_int, default=0, metavar="N",
                   help="save every N-th camera frame of every follower (0: none)")
    p.add_argument("--record", action="store_true",
                   help="keep every exposure's full image, the detections and every scan "
                        "under record/ (for video and export; costs a full render per "
                        "exposure in window mode)")
    p.add_argument("--video", action="store_true",
                   help="also write video.mp4 (implies --record; extra 'viz')")
    p.add_argument("--no-plots", action="store_true", help="skip plots/")
    p.add_argument("--no-timing", action="store_true",
                   help="leave camera.csv's wall-clock columns empty, so that camera.csv is "
                        "byte-identical for the same seed (timing.csv keeps them)")
    p.set_defaults(func=cmd.cmd_run)

    p = sub.add_parser("demo", help="run paper-sim at 640x480 and print a short summary")
    p.add_argument("--out", help="run directory (default runs/demo-paper-sim)")
    p.set_defaults(func=cmd.cmd_demo)

    p = sub.add_parser("scenarios", help="list the built-in scenarios, or write a generated "
                                         "layout as a scenario file (--generate)")
    p.add_argument("--generate", metavar="ROBOTS",
                   help="draw a [layout] kind = \"random\" layout for the robots, gains and "
                        "camera of ROBOTS (built-in name or .toml) and write it to --out")
    p.add_argument("--layout-seed", type=nonneg_int, metavar="N",
                   help="layout.seed of --generate (default 0)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="--generate: override one key, e.g. layout.min_gap_m=0.2")
    p.add_argument("--out", metavar="FILE.toml", help="--generate: the scenario file to write")
    add_split_option(p)
    p.set_defaults(func=cmd.cmd_scenarios)


def _add_study_commands(sub: argparse._SubParsersAction) -> None:
    """sweep, tune, layouts, faults: studies over many runs (study folders, resume)."""
    p = sub.add_parser("sweep", help="a study over a grid of camera gains delta_c x k_c "
                                     "and seeds: intervals, heatmaps, resume")
    p.add_argument("scenario", nargs="?", default="paper-sim",
                   help="built-in name or path to a .toml file (default paper-sim)")
    p.add_argument("--delta-c", type=grid, required=True, metavar="LIST|A:B:N",
                   help="dead-zone values delta_c, rad: comma-separated or A:B:N")
    p.add_argument("--k-c", type=grid, required=True, metavar="LIST|A:B:N",
                   help="gains k_c, 1/s: comma-separated or A:B:N")
    p.add_argument("--seeds", type=seeds, default=1, metavar="N|LIST",
                   help="N: seeds scenario.seed + 0..N-1; LIST: comma-separated (default 1)")
    add_objective_option(p)
    add_study_options(p, "runs/sweep")
    p.set_defaults(func=cmd.cmd_sweep)

    p = sub.add_parser("tune", help="Optuna TPE over delta_c, k_c: the mean over seeds of "
                                    "--objective (default the worst follower's true "
                                    "tracking error), infeasible trials excluded, resumable")
    p.add_argument("scenario", nargs="?", default="paper-sim",
                   help="built-in name or path to a .toml file (default paper-sim)")
    p.add_argument("--trials", type=positive_int, required=True, help="trials in total")
    p.add_argument("--seeds", type=positive_int, default=3, metavar="K",
                   help="seeds per trial (scenario.seed + 0..K-1); best.toml is re-run on "
                        "the K seeds after them (default 3)")
    p.add_argument("--storage", metavar="URL",
                   help="Optuna storage (default sqlite:///OUT/tune.db)")
    p.add_argument("--k-c-range", type=positive_float, nargs=2, default=[0.05, 5.0],
                   metavar=("LO", "HI"), help="k_c search range, 1/s (log scale; default "
                                              "0.05 5)")
    p.add_argument("--sampler-seed", type=nonneg_int, default=0, help="TPE seed")
    add_objective_option(p)
    add_study_options(p, "runs/tune")
    p.set_defaults(func=cmd.cmd_tune)

    p = sub.add_parser("layouts", help="benchmark: N generated layouts x K seeds x sensing "
                                       "modes; success rate, failure classes, gallery")
    p.add_argument("robots", metavar="ROBOTS", nargs="?",
                   help="built-in name or .toml: the robots, gains and camera to use (not "
                        "with --worlds)")
    p.add_argument("--count", type=positive_int, metavar="N",
                   help="layouts 0..N-1 (layout.seed); needed unless --worlds")
    p.add_argument("--worlds", metavar="DIR",
                   help="benchmark the scenario files in DIR (*.toml, each run as it is) "
                        "instead of generated layouts; a file that does not load is "
                        "reported and the rest run")
    p.add_argument("--seeds", type=seeds, default=1, metavar="K|LIST",
                   help="K: run seeds scenario.seed + 0..K-1; LIST: comma-separated "
                        "(default 1)")
    p.add_argument("--sensing", choices=(*SENSING_MODES, "both"), default="camera",
                   help="sensing.mode of the runs (default camera)")
    add_split_option(p)
    p.add_argument("--resume", action="store_true",
                   help="continue the study in --out (finished runs are read back)")
    add_study_options(p, "runs/layouts")
    p.set_defaults(func=cmd.cmd_layouts)

    p = sub.add_parser("faults", help="the fault table: each fault alone and a preset's "
                                      "faults combined, over seeds; success, violations, "
                                      "tag loss, margins")
    p.add_argument("scenario", nargs="?", default="paper-experiment",
                   help="built-in name or path to a .toml file (default paper-experiment)")
    p.add_argument("--seeds", type=seeds, default=20, metavar="N|LIST",
                   help="the combined preset's seeds: N (scenario.seed + 0..N-1) or LIST "
                        "(default 20)")
    p.add_argument("--fault-seeds", type=fault_seeds, default=5, metavar="N|LIST",
                   help="each single fault's seeds (default 5; 0: only the preset)")
    p.add_argument("--faults-preset", default="harsh", metavar="NAME",
                   help="the combined case's preset (default harsh; '' for none)")
    p.add_argument("--case", action="append", metavar="NAME",
                   help="run only these single-fault cases (repeatable; default all; see "
                        "the README's fault table)")
    p.add_argument("--resume", action="store_true",
                   help="continue the study in --out (finished runs are read back)")
    add_study_options(p, "runs/faults")
    p.set_defaults(func=cmd.cmd_faults)


def _add_recording_commands(sub: argparse._SubParsersAction) -> None:
    """video, export: a recorded run as MP4 or MCAP (extra 'viz')."""
    p = sub.add_parser("video", help="the MP4 of a recorded run: camera views with "
                                     "detections beside a top-down map (extra 'viz')")
    p.add_argument("run_dir", help="a run directory made with run --record or --video")
    p.add_argument("--out", help="video file (default RUN_DIR/video.mp4)")
    p.set_defaults(func=cmd.cmd_video)

    p = sub.add_parser("export", help="export a recorded run for Foxglove (extra 'viz')")
    p.add_argument("run_dir", help="a run directory made with run --record")
    p.add_argument("--mcap", required=True, metavar="OUT.mcap", help="the MCAP file to write")
    p.set_defaults(func=cmd.cmd_export)


def _add_sensing_commands(sub: argparse._SubParsersAction) -> None:
    """calibrate, sensing-check: the camera and sensors measured against truth."""
    p = sub.add_parser("calibrate", help="calibrate the rendered camera with a chessboard")
    p.add_argument("--out", default="calibration", help="output folder (default calibration/)")
    p.add_argument("--poses", type=positive_int, default=20, help="chessboard poses (>= 15)")
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--width", type=positive_int, default=640, help="image width, px")
    p.add_argument("--height", type=positive_int, default=480, help="image height, px")
    p.add_argument("--hfov", type=positive_float, default=70.0, help="horizontal FOV, deg")
    p.add_argument("--distortion", type=distortion, default=(0.0,) * 5,
                   metavar="K1,K2,P1,P2,K3",
                   help="render through this lens (OpenCV's model, as camera.distortion) "
                        "and fit it (default: none)")
    p.set_defaults(func=cmd.cmd_calibrate)

    p = sub.add_parser("sensing-check", help="measure tag detection, PnP and lidar on truth")
    p.add_argument("--out", default="runs/sensing-check", help="output folder")
    p.add_argument("--poses", type=positive_int, default=200, help="leader poses")
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--width", type=positive_int, default=640, help="image width, px")
    p.add_argument("--height", type=positive_int, default=480, help="image height, px")
    p.add_argument("--render-mode", choices=RENDER_MODES, default="full",
                   help="window: each pose rendered in the window predicted from the truth "
                        "off by 5 cm / 3 deg, as a run renders it (default full)")
    p.add_argument("--visibility", action="store_true",
                   help="instead: the detection rate over tilt 0-85 deg x range 0.5-10 m and "
                        "the too_small / edge_on thresholds (visibility.csv/json/png)")
    p.add_argument("--per-cell", type=positive_int, default=4,
                   help="--visibility: renders per (tilt, range) cell (default 4)")
    p.add_argument("--distortion", type=distortion, default=(0.0,) * 5,
                   metavar="K1,K2,P1,P2,K3",
                   help="render through this lens and tell PnP (default: none; e.g. "
                        "--distortion=-0.25,0.08, the webcam's)")
    p.set_defaults(func=cmd.cmd_sensing_check)


def _add_bench_commands(sub: argparse._SubParsersAction) -> None:
    """bench controller|loop|table1|baseline|outage: benchmarks that print figures."""
    p = sub.add_parser("bench", help="benchmarks that print figures")
    bsub = p.add_subparsers(dest="what", required=True, parser_class=Parser)
    b = bsub.add_parser("controller", help="microseconds per leader and follower step")
    b.add_argument("--json", action="store_true", help="print JSON")
    b.add_argument("--repeats", type=positive_int, default=2000, help="steps per figure")
    b.add_argument("--seed", type=nonneg_int, default=0)
    b.set_defaults(func=cmd.cmd_bench)
    b = bsub.add_parser("loop", help="per-stage ms of the closed loop, full vs window render")
    b.add_argument("scenario", nargs="?", default="paper-experiment",
                   help="built-in name or path to a .toml file (default paper-experiment)")
    b.add_argument("--duration", type=positive_float, help="override scenario.duration_s, s")
    b.add_argument("--seed", type=nonneg_int, help="override scenario.seed")
    b.add_argument("--set", action="append", metavar="KEY=VALUE", help="override one key")
    b.add_argument("--json", action="store_true", help="print JSON")
    b.add_argument("--compare", action="store_true",
                   help="whole runs per seed in both modes: tag loss, goal, violations")
    b.add_argument("--seeds", type=seed_list, default=[0, 1, 2], metavar="LIST",
                   help="seeds of --compare, comma-separated (default 0,1,2)")
    b.add_argument("--out", default="runs/compare-render-modes",
                   help="folder of --compare's run directories")
    b.add_argument("--jobs", type=positive_int, default=1,
                   help="--compare: runs at a time (local processes)")
    b.add_argument("--layouts", type=positive_int, metavar="N",
                   help="--compare generated layouts 0..N-1 of each --families instead of "
                        "the scenario's own world (one run seed)")
    b.add_argument("--families", type=lambda t: [x.strip() for x in t.split(",") if x.strip()],
                   default=["mixed"], metavar="LIST",
                   help="--layouts: layout families, comma-separated (default mixed)")
    b.set_defaults(func=cmd.cmd_bench_loop)
    b = bsub.add_parser("table1", help="the paper's Table I: ours against CBF-QP and HQP "
                                       "(distributed and centralised) per step, and their "
                                       "growth with followers and constraints")
    b.add_argument("--json", action="store_true", help="print JSON")
    b.add_argument("--repeats", type=positive_int, default=300,
                   help="the most rounds per setting (default 300)")
    b.add_argument("--min-rounds", type=positive_int, default=5,
                   help="the fewest rounds per setting, whatever --budget (default 5)")
    b.add_argument("--budget", type=positive_float, default=3.0, metavar="S",
                   help="seconds per setting once it has --min-rounds (default 3)")
    b.add_argument("--no-scaling", action="store_true",
                   help="the paper's setting only (no follower or constraint scaling rows)")
    b.add_argument("--seed", type=nonneg_int, default=0)
    b.add_argument("--method", choices=TERM_METHODS, default="fast",
                   help="how every method evaluates the constraints: 'fast' (numpy, as a "
                        "run does by default), 'jit' (compiled, the extra 'fast'), "
                        "'reference' (default fast)")
    b.set_defaults(func=cmd.cmd_bench_table1)
    _add_bench_baseline(bsub)
    b = bsub.add_parser("outage", help="what a lost tag costs, over seeds: coverage of the "
                                       "belief's 90 %% region, belief error, error vs "
                                       "time since the last detection")
    b.add_argument("scenario", nargs="?", default="paper-experiment",
                   help="built-in name or path to a .toml file (default paper-experiment)")
    b.add_argument("--seeds", type=seed_list, default=[0, 1, 2], metavar="LIST",
                   help="seeds, comma-separated (default 0,1,2)")
    b.add_argument("--duration", type=positive_float, help="override scenario.duration_s, s")
    b.add_argument("--set", action="append", metavar="KEY=VALUE", help="override one key")
    add_preset_option(b)
    b.add_argument("--out", help="folder of the run directories and outage.json "
                                 "(default runs/outage-<scenario>)")
    b.add_argument("--jobs", type=positive_int, default=1,
                   help="runs at a time (local processes; default 1)")
    b.add_argument("--json", action="store_true", help="print JSON")
    b.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    b.set_defaults(func=cmd.cmd_bench_outage, seed=None)


def _add_bench_baseline(bsub: argparse._SubParsersAction) -> None:
    """bench baseline REV: this checkout's speed against an earlier commit."""
    b = bsub.add_parser("baseline", help="real-time factor (bench loop, window mode) and "
                                         "optionally tune wall time against an earlier "
                                         "commit, in alternation, on one core")
    b.add_argument("rev", metavar="REV", help="the baseline: a git revision of this checkout")
    b.add_argument("--scenarios", type=lambda t: [x.strip() for x in t.split(",") if x.strip()],
                   default=["paper-experiment", "paper-sim"], metavar="LIST",
                   help="bench loop scenarios, comma-separated (default paper-experiment,"
                        "paper-sim)")
    b.add_argument("--rounds", type=nonneg_int, default=2,
                   help="bench loop runs of each code per scenario (default 2; 0: none)")
    b.add_argument("--duration", type=positive_float, default=30.0,
                   help="simulated s per bench loop run (default 30)")
    b.add_argument("--core", type=nonneg_int, default=0,
                   help="the core the bench loop runs are pinned to (default 0)")
    b.add_argument("--controller-rounds", type=nonneg_int, default=0, metavar="N",
                   help="also run `bench controller` N times on each code, pinned "
                        "(default 0: not)")
    b.add_argument("--controller-repeats", type=positive_int, default=2000, metavar="N",
                   help="its timed calls per figure (default 2000)")
    b.add_argument("--tune-trials", type=nonneg_int, default=0, metavar="N",
                   help="also time `tune paper-experiment --trials N` on both (default 0: "
                        "not)")
    b.add_argument("--tune-seeds", type=positive_int, default=3, help="its seeds (default 3)")
    b.add_argument("--tune-jobs", type=positive_int, default=2, help="its jobs (default 2)")
    b.add_argument("--json", action="store_true", help="print JSON")
    b.set_defaults(func=cmd.cmd_bench_baseline)


def build_parser() -> argparse.ArgumentParser:
    """The ``vision-transport`` argument parser."""
    parser = Parser(prog="vision-transport", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    _add_run_commands(sub)
    _add_study_commands(sub)
    _add_recording_commands(sub)
    _add_sensing_commands(sub)
    _add_bench_commands(sub)
    return parser
