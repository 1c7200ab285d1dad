"""Pictures of gain studies: delta_c x k_c heatmaps and the objective / pan effort Pareto
plot of a tune (the objective labelled with its unit; tag loss by default here). Arrays
in, PNG bytes out (the caller writes them atomically)."""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _grid_index(values: Sequence[float], x: float) -> int | None:
    """The index of the cell at ``x`` on an axis of cells at ``values``, or None when
    ``x`` is not one of them (to a relative 1e-9)."""
    for k, v in enumerate(values):
        if math.isclose(x, v, rel_tol=1e-9, abs_tol=1e-12):
            return k
    return None


def _cell_text(mean: float, lo: float, hi: float, fmt: str, small: bool) -> str:
    if not math.isfinite(mean):
        return "n/a"
    text = fmt.format(mean)
    if small and math.isfinite(lo) and math.isfinite(hi):
        text += "\n[" + fmt.format(lo) + ", " + fmt.format(hi) + "]"
    return text


def heatmap_png(mean: np.ndarray, lo: np.ndarray, hi: np.ndarray, delta_c: Sequence[float],
                k_c: Sequence[float], *, title: str, label: str, fmt: str = "{:.3g}",
                scale: float = 1.0, hatched: np.ndarray | None = None,
                paper: tuple[float, float] | None = None,
                best: tuple[int, int] | None = None,
                best_label: str = "best feasible pair") -> bytes:
    """One delta_c x k_c heatmap as PNG bytes.

    Args:
        mean, lo, hi: (n_delta_c, n_k_c) per-cell mean and 95 % bounds (NaN: none).
        delta_c: row values, rad (ascending). k_c: column values, 1/s (ascending).
        title: the figure title. label: the colour bar label.
        fmt: cell annotation format (applied to value * scale).
        scale: multiplies every value before colouring and annotating (100: percent).
        hatched: (n_delta_c, n_k_c) bool, cells that missed the goal or broke a
            constraint on some seed.
        paper: the scenario's (paper's) (delta_c, k_c), marked with a star in its cell
            when it is on the grid (else named in the legend as not on it).
        best: (row, column) of the best cell, outlined; best_label: its legend entry
            (e.g. naming the objective it is best by).
    """
    plt = _pyplot()
    from matplotlib.patches import Patch, Rectangle

    m = np.asarray(mean, float) * scale
    n_r, n_c = m.shape
    fig, ax = plt.subplots(figsize=(1.0 + 1.05 * max(n_c, 3), 1.2 + 0.8 * max(n_r, 3)))
    finite = m[np.isfinite(m)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    im = ax.imshow(np.ma.masked_invalid(m), origin="lower", cmap="viridis", aspect="auto",
                   vmin=vmin, vmax=vmax if vmax > vmin else vmin + 1e-9)
    fig.colorbar(im, ax=ax, label=label)
    small = n_r * n_c <= 64
    for i in range(n_r):
        for j in range(n_c):
            v = m[i, j]
            dark = math.isfinite(v) and vmax > vmin and (v - vmin) / (vmax - vmin) < 0.6
            ax.text(j, i, _cell_text(v, lo[i, j] * scale, hi[i, j] * scale, fmt, small),
                    ha="center", va="center", fontsize=8 if small else 7,
                    color="white" if dark else "black")
            if hatched is not None and hatched[i, j]:
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="/",
                                       edgecolor=(0.9, 0.1, 0.1, 0.7), linewidth=0))
    handles = []
    if hatched is not None and np.any(hatched):
        handles.append(Patch(fill=False, hatch="/", edgecolor=(0.9, 0.1, 0.1, 0.7),
                             label="missed the goal or broke a constraint"))
    if best is not None:
        ax.add_patch(Rectangle((best[1] - 0.5, best[0] - 0.5), 1, 1, fill=False,
                               edgecolor="orange", linewidth=3))
        handles.append(Patch(fill=False, edgecolor="orange", linewidth=3,
                             label=best_label))
    if paper is not None:
        y, x = _grid_index(delta_c, paper[0]), _grid_index(k_c, paper[1])
        on_grid = x is not None and y is not None
        # In the cell's upper left corner, clear of the annotation; off the grid: only
        # said in the legend (a position between unevenly spaced cells would mislead).
        (star,) = ax.plot([x - 0.32] if on_grid else [], [y + 0.3] if on_grid else [],
                          marker="*", markersize=14, color="red", markeredgecolor="white",
                          linestyle="none", label=f"paper gains ({paper[0]:g}, {paper[1]:g})"
                          + ("" if on_grid else ": not on this grid"))
        handles.append(star)
    ax.set_xticks(range(n_c), [f"{v:.3g}" for v in k_c])
    ax.set_yticks(range(n_r), [f"{v:.3g}" for v in delta_c])
    ax.set_xlabel("k_c (1/s)")
    ax.set_ylabel("delta_c (rad)")
    ax.set_title(title, fontsize=10)
    if handles:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.2),
                  ncol=1, fontsize=8, frameon=False)
    fig.tight_layout()
    return _png(fig, plt)


def pareto_front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the points (x, y) not dominated when both are minimised, by x."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    order = np.lexsort((y, x))
    front, best_y = [], math.inf
    for k in order:
        if y[k] < best_y:
            front.append(int(k))
            best_y = y[k]
    return np.array(front, dtype=int)


def pareto_png(value: np.ndarray, effort: np.ndarray, *, title: str,
               infeasible: tuple[np.ndarray, np.ndarray] | None = None,
               label: str = "worst-follower tag loss (%)", scale: float = 100.0,
               colour: np.ndarray | None = None,
               colour_label: str = "worst-follower tag loss (%)") -> bytes:
    """The objective (mean over seeds) against mean pan effort of the feasible trials
    (the front joined), with the infeasible ones greyed, as PNG bytes.

    Args:
        value: (n,) the feasible trials' objective; effort: (n,) their pan effort, rad.
        title: the figure title. infeasible: (value, effort) of the infeasible trials.
        label: the objective's axis label with its unit; scale: multiplies ``value``
            for the axis (100: a rate in %).
        colour: (n,) a second figure to colour the feasible trials by (already scaled,
            e.g. tag loss in %), with its colour bar ``colour_label``; None: one colour.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    value, effort = np.asarray(value, float), np.asarray(effort, float)
    if infeasible is not None and len(infeasible[0]):
        ax.scatter(infeasible[1], scale * np.asarray(infeasible[0], float), marker="x",
                   color="0.6", label="infeasible")
    if colour is None:
        ax.scatter(effort, scale * value, color="tab:blue", label="feasible trials")
    else:
        dots = ax.scatter(effort, scale * value, c=np.asarray(colour, float),
                          cmap="viridis", label="feasible trials", zorder=3)
        fig.colorbar(dots, ax=ax, label=colour_label)
    if value.size:
        front = pareto_front(effort, value)
        ax.plot(effort[front], scale * value[front], "-o", color="tab:red",
                label="Pareto front", zorder=2)
    ax.set_xlabel("pan effort, mean over followers (rad)")
    ax.set_ylabel(label)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig, plt)


def _png(fig, plt) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()
