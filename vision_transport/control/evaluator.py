"""The one interface of a constraint evaluator: what the follower step, its descent guard
and the baselines ask of the evaluation of a follower's constraint set.

Three evaluators implement it, found by name (``[preservation] method``) in
:data:`.constraint_set.EVALUATORS` (:func:`.constraint_set.get_evaluator`):

* ``"fast"`` (the default): numpy block code, gradient rows only for the active terms
  (:mod:`._fast_terms`); its float operations are what the simulation logs are made of;
* ``"reference"``: every term from its per-constraint function (:mod:`.constraint_set`),
  Psi and tau by numpy over every term: the tested oracle;
* ``"jit"``: the fast path compiled with numba, the optional extra ``fast``
  (:mod:`._jit_terms`).

They give the same numbers up to rounding (the tests hold them to 1e-9), not bit for bit.
Shapes: neighbours (n_nb, 2) ^i p_j and obstacles (M, 2) points in the follower's body
frame, m; margins (n_terms,) in the terms' units, gradients (n_terms, 2) with respect to
p_i.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from vision_transport.control.constraint_terms import ConstraintSet, ConstraintState

__all__ = ["ConstraintEvaluator", "NumpyOnly", "StepTerms", "Terms"]

#: (margin (n_terms,), psi, tau (2,), beta, rho_o m, rho_l m) of one step.
Terms = tuple[np.ndarray, float, np.ndarray, float, float, float]
#: :data:`Terms`, then the descent guard's merit of the margins and the per-kind minimum
#: margins where the evaluator had them from the same call (else None each).
StepTerms = tuple[np.ndarray, float, np.ndarray, float, float, float, float | None,
                  dict[str, float] | None]


@runtime_checkable
class ConstraintEvaluator(Protocol):
    """How a follower's constraint terms, Psi_i, tau_i and the guard's merit are computed."""

    @property
    def name(self) -> str:
        """The ``[preservation] method`` value that selects it."""
        ...

    def available(self) -> bool:
        """Whether it can run here (its optional extra is installed)."""
        ...

    def require(self) -> None:
        """Raise :class:`~vision_transport.errors.ConfigError` (one line naming the extra)
        where it cannot run here."""
        ...

    def warm_up(self, cs: ConstraintSet) -> None:
        """Pay any one-off cost for ``cs`` (compiling) now, not in the first step."""
        ...

    def compiles_step(self, cs: ConstraintSet) -> bool:
        """Whether the whole follower step runs in one compiled call for ``cs``
        (:func:`.preservation.follower_step`)."""
        ...

    def evaluate(self, cs: ConstraintSet, neighbours: np.ndarray, obstacles: np.ndarray
                 ) -> ConstraintState:
        """Margins and gradients of every term (the baselines' linearisation)."""
        ...

    def terms(self, cs: ConstraintSet, neighbours: np.ndarray, obstacles: np.ndarray
              ) -> Terms:
        """:meth:`evaluate` followed by :meth:`psi_tau` (Algorithm 3, lines 1-3)."""
        ...

    def step_terms(self, cs: ConstraintSet, neighbours: np.ndarray, obstacles: np.ndarray
                   ) -> StepTerms:
        """What the follower step needs of one call (:data:`StepTerms`)."""
        ...

    def psi_tau(self, margin: np.ndarray, gamma: np.ndarray, grad: np.ndarray
                ) -> tuple[float, np.ndarray, float]:
        """(psi, tau (2,), beta) of one-sided terms (:func:`.qfunc.psi_tau`)."""
        ...

    def merit(self, cs: ConstraintSet, margin: np.ndarray) -> float:
        """The descent guard's merit of the margins (:func:`.guard_merit.guard_merit`)."""
        ...

    def predicted_merit(self, cs: ConstraintSet, neighbours: np.ndarray,
                        obstacles: np.ndarray, v: float, omega: float, dt: float) -> float:
        """The merit after driving (v m/s, omega rad/s) for dt s, everything else held
        (:func:`.preservation.predicted_merit`)."""
        ...

    def guard_speed(self, cs: ConstraintSet, merit: float, v: float, omega: float,
                    neighbours: np.ndarray, obstacles: np.ndarray, dt: float,
                    halvings: int) -> float:
        """v halved until a period of it lowers ``merit``, at most ``halvings`` times,
        then 0, m/s (:func:`.preservation.descent_guard`)."""
        ...


class NumpyOnly:
    """The availability part of :class:`ConstraintEvaluator` for an evaluator that needs
    nothing beyond numpy: always available, nothing to compile."""

    def available(self) -> bool:
        return True

    def require(self) -> None:
        return None

    def warm_up(self, cs: ConstraintSet) -> None:
        return None

    def compiles_step(self, cs: ConstraintSet) -> bool:
        return False
