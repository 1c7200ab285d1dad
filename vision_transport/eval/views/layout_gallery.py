"""The layout benchmark's gallery: a grid of runs' trajectories with their obstacles, one
panel per run, drawn from each run's ``log.csv`` in the style of
:mod:`vision_transport.eval.views.plots`' trajectory figure (its robot colours and labels, its
figure helper and resolution; PNG metadata pinned, so the same runs give the same bytes).
Every panel's title names its sensing mode. :func:`worlds_png` draws the worlds themselves
(no run): each layout's obstacles, the robots' start slots and the goal, one panel per
layout (a family's gallery)."""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vision_transport.config import Scenario
from vision_transport.eval.rundir.read import read_log
from vision_transport.eval.rundir.schema import LOG_NAME
from vision_transport.eval.rundir.writer import atomic_write_bytes
from vision_transport.eval.views.figure import (
    DPI,
    draw_obstacles,
    new_figure,
    note,
    robot_colour,
    robot_label,
)

#: At most this many panels; the title says how many more failed.
MAX_PANELS = 48


@dataclass(frozen=True)
class Panel:
    """One run of the gallery: its directory, the scenario it ran and a title."""

    run_dir: Path
    scenario: Scenario
    title: str


def _panel(ax: Any, panel: Panel) -> None:
    from matplotlib.patches import Circle

    sc = panel.scenario
    draw_obstacles(ax, sc)
    log = read_log(panel.run_dir / LOG_NAME, n_followers=len(sc.followers))
    xy = log.xy
    for k in range(xy.shape[1]):
        ax.plot(xy[:, k, 0], xy[:, k, 1], color=robot_colour(k), lw=0.9, label=robot_label(k))
        if xy.shape[0]:
            ax.plot(xy[-1, k, 0], xy[-1, k, 1], "o", color=robot_colour(k), ms=3)
    g = sc.goal
    ax.add_patch(Circle((g.x_m, g.y_m), g.tolerance_m, fill=False, edgecolor="green", ls="--"))
    ax.plot(g.x_m, g.y_m, marker="*", color="green", ms=10, ls="none")
    ax.plot(0.0, 0.0, marker="s", color="black", ms=5, ls="none", mfc="none")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(panel.title, fontsize=7)
    ax.tick_params(labelsize=6)
    ax.grid(alpha=0.3)


def _world_panel(ax: Any, sc: Scenario, title: str) -> None:
    from matplotlib.patches import Circle

    draw_obstacles(ax, sc)
    starts = [(0.0, 0.0)] + [(-f.s_m + f.dx0_m, f.q_m + f.dy0_m) for f in sc.followers]
    for k, (x, y) in enumerate(starts):
        ax.plot(x, y, "o", color=robot_colour(k), ms=3, label=robot_label(k))
    g = sc.goal
    ax.add_patch(Circle((g.x_m, g.y_m), g.tolerance_m, fill=False, edgecolor="green", ls="--"))
    ax.plot(g.x_m, g.y_m, marker="*", color="green", ms=10, ls="none")
    ax.plot([0.0, g.x_m], [0.0, g.y_m], color="green", lw=0.5, ls=":")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=7)
    ax.tick_params(labelsize=6)
    ax.grid(alpha=0.3)


def _grid_png(path: Path, count: int, draw: Any, title: str, cols_max: int,
              height: float, width: float, legend_size: float, empty: str | None) -> Path:
    """A grid of ``count`` panels (``draw(ax, k)`` fills panel k), written atomically;
    with none, one panel that says ``empty`` (or nothing)."""
    n = max(count, 1)
    cols = min(cols_max, n)
    rows = math.ceil(n / cols)
    fig, axes = new_figure(rows, cols, height, width=width * cols, sharex=False)
    fig.suptitle(title, fontsize=9)
    for k, ax in enumerate(axes.ravel()):
        if k < count:
            draw(ax, k)
        else:
            ax.set_axis_off()
    if not count and empty:
        axes[0, 0].set_axis_on()
        note(axes[0, 0], empty)
    elif count:
        axes[0, 0].legend(loc="best", fontsize=legend_size)
    buf = io.BytesIO()
    # Metadata pinned (as plots' figures) so the same runs give the same bytes; not
    # plots._save, whose suptitle names one sensing mode and a gallery may hold both.
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return atomic_write_bytes(path, buf.getvalue())


def worlds_png(path: Path, worlds: Sequence[tuple[Scenario, str]], title: str) -> Path:
    """Write the worlds (resolved scenarios with their panel titles; the first
    :data:`MAX_PANELS`) to ``path`` atomically: obstacles, start slots, goal and the
    start-goal line of each."""
    shown = list(worlds)[:MAX_PANELS]
    more = len(worlds) - len(shown)
    return _grid_png(path, len(shown), lambda ax, k: _world_panel(ax, *shown[k]),
                     title + (f" (first {len(shown)} of {len(worlds)})" if more else ""),
                     5, 2.6, 2.8, 5, None)


def gallery_png(path: Path, panels: Sequence[Panel], title: str) -> Path:
    """Write the gallery of ``panels`` (the first :data:`MAX_PANELS`) to ``path``
    atomically; with no panels, one that says so.

    Args:
        path: the PNG file. panels: the runs, in order. title: the figure's title.
    """
    shown = list(panels)[:MAX_PANELS]
    more = len(panels) - len(shown)
    return _grid_png(path, len(shown), lambda ax, k: _panel(ax, shown[k]),
                     title + (f" (first {len(shown)}; {more} more in results.csv)"
                              if more else ""), 4, 3.0, 3.2, 6, "no failed runs")


__all__ = ["MAX_PANELS", "Panel", "gallery_png", "worlds_png"]
