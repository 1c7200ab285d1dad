"""The one QP solver of the baselines, behind one function: quadprog, imported on first
use (the optional extra ``baselines``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from vision_transport.errors import ConfigError

EXTRA_HINT = "pip install vision-transport[baselines]"

_SOLVER: Any = None


def require_quadprog() -> Any:
    """The quadprog module, or a one-line error naming the extra.

    Raises:
        ConfigError: quadprog is not installed.
    """
    global _SOLVER
    if _SOLVER is None:
        try:
            import quadprog
        except ImportError:
            raise ConfigError("<environment>", "", "the CBF-QP and HQP baselines "
                              "(controller.kind, bench table1) need the optional extra "
                              "'baselines' (module 'quadprog' is missing): "
                              f"{EXTRA_HINT}") from None
        _SOLVER = quadprog
    return _SOLVER


@dataclass(frozen=True)
class QPSolution:
    """What one QP solve gave.

    Attributes:
        ok: a solution was found (False: the constraints are inconsistent, or the solver
            failed otherwise).
        x: (n,) the minimiser (None when not ok).
        iterations: the active-set iterations (0 when not ok).
    """

    ok: bool
    x: np.ndarray | None
    iterations: int = 0


def solve_qp(G: np.ndarray, a: np.ndarray, C: np.ndarray, b: np.ndarray) -> QPSolution:
    """min 1/2 x^T G x - a^T x subject to C^T x >= b.

    Args:
        G: (n, n) symmetric positive definite. a: (n,).
        C: (n, m) constraint columns. b: (m,).

    Returns:
        :class:`QPSolution`; never raises on an infeasible problem.
    """
    qp = require_quadprog()
    try:
        x, _, _, its, _, _ = qp.solve_qp(G, a, C, b, 0)
    except ValueError:  # "constraints are inconsistent", or G not positive definite
        return QPSolution(False, None, 0)
    return QPSolution(True, x, int(its[0]))
