"""One run: :class:`~vision_transport.sim.simulation.Simulation` ->
:class:`~vision_transport.eval.steplog.StepLogger` -> run directory -> summary -> plots."""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from vision_transport.config import Scenario, dump_toml
from vision_transport.config.control_params import scenario_warnings
from vision_transport.control.constraint_set import ScalableConstraint
from vision_transport.eval.metrics.summary import summarize
from vision_transport.eval.rundir.recording import Recorder, recording_meta
from vision_transport.eval.rundir.writer import RunWriter
from vision_transport.eval.steplog import StepLogger
from vision_transport.perception.camera_model import write_camera_yaml
from vision_transport.records import StepRecord
from vision_transport.sim.simulation import Simulation


def default_run_dir(sc: Scenario) -> Path:
    """``runs/<scenario name>-seed<seed>``."""
    return Path("runs") / f"{sc.scenario.name}-seed{sc.scenario.seed}"


def steps(sim: Simulation, progress: bool = False) -> Iterator[StepRecord]:
    """Step ``sim`` until done, with a progress bar on stderr if asked."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sim.n_steps + 1, unit="step", desc=sim.scenario.scenario.name,
                   leave=False)
    try:
        while not sim.done:
            yield sim.step()
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()


def run_scenario(sc: Scenario, out_dir: Path | None = None, frames_every: int = 0,
                 plots: bool = True, progress: bool = False, record_timing: bool = True,
                 constraints: Sequence[ScalableConstraint] = (), record: bool = False,
                 video: bool = False) -> tuple[dict[str, Any], Path]:
    """Run one scenario headless and write its run directory.

    Args:
        sc: the resolved scenario.
        out_dir: run directory (default :func:`default_run_dir`).
        frames_every: save every N-th frame of every follower under ``frames/`` (0: none).
        plots: write ``plots/*.png``.
        progress: show a progress bar on stderr.
        record_timing: fill camera.csv's wall-clock columns (False makes camera.csv
            byte-identical across runs with the same seed; timing.csv has them anyway).
        constraints: extra scalable constraints (2g) from Python, for every follower.
        record: keep every exposure's full image, the detections and every scan under
            ``record/`` (:mod:`vision_transport.eval.rundir.recording`; for video and MCAP).
            Renders the full image of every exposure beside the window, which costs a
            full frame per exposure; no result changes.
        video: also write ``video.mp4`` from the recording (implies ``record``; the extra
            ``viz``).

    Returns:
        (the summary dict, the run directory).
    """
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(sc)
    record = record or video
    if video:
        from vision_transport.eval.views.video import require_viz

        require_viz()  # before the run, not after minutes of it
    wall0 = time.perf_counter()
    full_every = 1 if record else frames_every
    with Simulation(sc, constraints, full_frames_every=full_every) as sim, \
            RunWriter(run_dir, record_timing=record_timing) as writer:
        writer.write_scenario(dump_toml(sc))
        write_camera_yaml(run_dir / "camera.yaml", sim.K, sim.dist, sc.camera.width_px,
                          sc.camera.height_px, sc.tag.size_m)
        logger = StepLogger(sc, writer, frames_every)
        recorder = Recorder(run_dir, recording_meta(sim)) if record else None
        try:
            for step in steps(sim, progress):
                logger.write(step)
                if recorder is not None:
                    recorder.write(step)
        except BaseException:
            if recorder is not None:
                recorder.abort()
            raise
        if recorder is not None:
            recorder.finish()
        writer.finish()
        summary = summarize(run_dir, sc, {"wall_time_s": time.perf_counter() - wall0,
                                          **logger.timing()})
        if plots:
            from vision_transport.eval.views.plots import make_plots

            make_plots(run_dir, sc)
        summary["warnings"] = scenario_warnings(sc)
        if sc.variation.enabled:
            summary["initial_conditions"] = sim.initial.as_dict()
        if sim.lighting is not None:
            summary["lighting"] = sim.lighting.as_dict()
        summary["wall_time_s"] = time.perf_counter() - wall0
        summary["real_time_factor"] = (summary.get("sim_time_s") or 0.0) / summary["wall_time_s"]
        if video:
            from vision_transport.eval.views.video import make_video

            summary["video"] = make_video(run_dir, progress=progress).name
        writer.write_summary(summary)
    return summary, run_dir
