"""``"jit"`` (:class:`JitEvaluator`): the follower step's constraint evaluation compiled
with numba.

Selected with ``[preservation] method = "jit"`` (:data:`.constraint_set.EVALUATORS`).
The kernels are in :mod:`._jit_kernels`, and a follower step is two calls of them: the
terms, Psi, tau and the guard's merit (:func:`step_terms_jit`), then every halving of
the descent guard (:func:`guard_speed_jit`). The expression constraints run there as
interval programs (:mod:`.interval_program`); Python scalable constraints are evaluated
here and passed in.
The numbers are those of ``"fast"`` and ``"reference"`` to rounding (not bit for bit: see
:mod:`._jit_kernels`), so a run with ``"jit"`` does not reproduce the logs of a run with
``"fast"`` byte for byte.

numba is the optional extra ``fast``; without it, choosing ``"jit"`` raises a one-line
:class:`~vision_transport.errors.ConfigError` naming the extra.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np

from vision_transport.control._fast_terms import python_rows
from vision_transport.control._psi_tau import psi_tau_fast
from vision_transport.control.constraint_terms import ConstraintSet, ConstraintState
from vision_transport.control.geometry import inverse_transform_points
from vision_transport.control.guard_merit import halving_guard
from vision_transport.control.jit_loader import kernel_points, load_kernels
from vision_transport.errors import ConfigError

_KERNELS = "vision_transport.control._jit_kernels"


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


#: No Python terms: (margins (0,), gradients (0, 2)), read-only constants.
_NO_TERMS = (_frozen(np.empty(0)), _frozen(np.empty((0, 2))))


def kernels() -> ModuleType:
    """The compiled kernels, or a one-line error naming the extra.

    Raises:
        ConfigError: numba is not installed.
    """
    return load_kernels(_KERNELS, "preservation.method")


def pack_constants(link_idx, sign, sbound, gamma, d_o: float, d_l: float, fd_step: float,
                   program: tuple, kind_starts) -> tuple[np.ndarray, np.ndarray]:
    """A constraint set's constants as the kernels take them: one int64 and one float64
    array (a numba call costs about 0.1 us per argument; two arrays instead of a dozen).

    ints: [L, n_ops, G + 1, R, depth, K, n, n_kinds], then link_idx (L,), ops (n_ops,),
    gstart (G + 1,), row_group (R,), row_lo (R,), kind_starts (n_kinds,). floats: sign
    (K,), sbound (K n,), gamma (n_terms,), [d_o, d_l, fd_step], args (2 n_ops,).
    ``program`` is :func:`._fast_terms.program_arrays`'s tuple;
    :func:`._jit_kernels.unpack` reads both.
    """
    ops, args, gstart, row_group, row_lo, depth = program
    link = np.asarray(link_idx, dtype=np.int64).ravel()
    kinds = np.asarray(kind_starts, dtype=np.int64).ravel()
    sbound = np.asarray(sbound, dtype=float)
    K, n = sbound.shape
    ints = np.concatenate([[link.size, ops.size, gstart.size, row_group.size, depth, K, n,
                            kinds.size], link, ops, gstart, row_group, row_lo,
                           kinds]).astype(np.int64)
    floats = np.concatenate([np.asarray(sign, dtype=float).ravel(), sbound.ravel(),
                             np.asarray(gamma, dtype=float), [d_o, d_l, fd_step],
                             np.asarray(args, dtype=float).ravel()])
    return _frozen(ints), _frozen(floats)


def _python_terms(cs: ConstraintSet, nb: np.ndarray):
    """(margins (P,), gradients (P, 2)) of the Python scalable constraints at ``nb``."""
    margins, rows = python_rows(cs.python, nb)
    return (np.array(margins, dtype=float),
            np.array([np.asarray(g, dtype=float).ravel() for g in rows]).reshape(-1, 2))


def _inputs(neighbours, obstacles):
    return kernel_points(neighbours), kernel_points(obstacles)


def follower_terms_jit(cs: ConstraintSet, neighbours: np.ndarray, obstacles: np.ndarray):
    """``follower_terms(..., method="jit")``: (margin (n_terms,), psi, tau (2,), beta,
    rho_o, rho_l), as :func:`.constraint_set.follower_terms`."""
    return step_terms_jit(cs, neighbours, obstacles)[:6]


def step_terms_jit(cs: ConstraintSet, neighbours: np.ndarray, obstacles: np.ndarray):
    """What the follower step needs of one call: :func:`follower_terms_jit`'s six, then
    the descent guard's merit of the margins (:func:`.guard_merit.guard_merit`) and the
    per-kind minimum margins (:func:`.constraint_set.kind_margins`)."""
    k = kernels()
    nb, obs = _inputs(neighbours, obstacles)
    py_margin, py_grad = _python_terms(cs, nb) if cs.python else _NO_TERMS
    margin, psi, tx, ty, beta, rho_o, rho_l, merit, kmins = k.step_terms(
        nb, obs, py_margin, py_grad, *cs.jit_arrays)
    mins = kmins.tolist()
    return (margin, psi, np.array([tx, ty]), beta, rho_o, rho_l, merit,
            {name: mins[i] for name, i in cs.kind_report})


def evaluate_jit(cs: ConstraintSet, neighbours: np.ndarray, obstacles: np.ndarray):
    """``evaluate_constraints(..., method="jit")``: (margin (n_terms,), grad (n_terms, 2),
    dist (n_nb,), rho_o, rho_l), every term's gradient (the baselines' linearisation)."""
    nb, obs = _inputs(neighbours, obstacles)
    py_margin, py_grad = _python_terms(cs, nb) if cs.python else _NO_TERMS
    return kernels().all_terms(nb, obs, py_margin, py_grad, *cs.jit_arrays)


def predicted_merit_jit(cs: ConstraintSet, neighbours: np.ndarray, obstacles: np.ndarray,
                        v: float, omega: float, dt: float) -> float:
    """:func:`.preservation.predicted_merit` (the exact unicycle step of eq. (1), then
    the merit of the margins there), compiled."""
    k = kernels()
    nb, obs = _inputs(neighbours, obstacles)
    x, y, th = k.unicycle(v, omega, dt)
    if cs.python:
        py_margin = _python_terms(cs, inverse_transform_points((x, y, th), nb))[0]
    else:
        py_margin = _NO_TERMS[0]
    return k.predicted_merit(nb, obs, py_margin, *cs.jit_arrays, x, y, th)


def guard_speed_jit(cs: ConstraintSet, merit: float, v: float, omega: float,
                    neighbours: np.ndarray, obstacles: np.ndarray, dt: float,
                    halvings: int) -> float:
    """:func:`.preservation.descent_guard`'s speed with every halving in one compiled
    call, for a set without Python terms (with them, the guard predicts one halving at a
    time through :func:`predicted_merit_jit`)."""
    nb, obs = _inputs(neighbours, obstacles)
    return kernels().guard_speed(nb, obs, *cs.jit_arrays, merit, v, omega, dt, halvings)


def step_constants(cs: ConstraintSet, v_bar: float, omega_bar: float, c1: float,
                   c2: float, c3: float, k_v: float, k_omega: float, beta_t: float,
                   guard_dt: float, guard_halvings: int, hysteresis_rad: float,
                   nearest: bool, transition_follows_normal: bool,
                   facing_band_mps: float) -> np.ndarray:
    """The constants of :func:`follower_step_jit`: ``cs``'s float constants
    (:func:`pack_constants`), then a follower's controller constants (the fields of
    :class:`.preservation.FollowerParams`; ``nearest``: heading mode "nearest") in the
    rows ``G_*`` of :mod:`._jit_kernels`, float64, read-only: one array, one argument of
    the compiled call less."""
    gains = [v_bar, omega_bar, c1, c2, c3, k_v, k_omega, beta_t, guard_dt, guard_halvings,
             hysteresis_rad, float(nearest), float(transition_follows_normal),
             facing_band_mps]
    return _frozen(np.concatenate([cs.jit_arrays[1], np.array(gains, dtype=float)]))


def follower_step_jit(cs: ConstraintSet, consts: np.ndarray, x_e: float, y_e: float,
                      theta_e: float, v_r: float, omega_r: float, facing: int,
                      neighbours: np.ndarray, obstacles: np.ndarray):
    """Algorithm 3 for one follower in one compiled call, for a set without Python terms
    (:func:`._jit_kernels.follower_step`); ``consts`` from :func:`step_constants`.

    Returns:
        (15 + n_kinds,) float64: the rows ``O_*`` of :mod:`._jit_kernels`, then the kinds'
        minimum margins in the order of ``cs.kind_report``'s indices.
    """
    return kernels().follower_step(x_e, y_e, theta_e, v_r, omega_r, facing,
                                   kernel_points(neighbours), kernel_points(obstacles),
                                   cs.jit_arrays[0], consts)


def warm_up(cs: ConstraintSet) -> None:
    """Compile (or load from numba's cache) the kernels for ``cs``'s argument types, so
    that the first control step does not pay for it (0.1-10 s)."""
    nb = np.ascontiguousarray(np.column_stack([cs.desired_dist, np.zeros(cs.n_nb)]))
    obs = np.array([[3.0, 0.5]])
    merit = step_terms_jit(cs, nb, obs)[6]
    if cs.python:
        predicted_merit_jit(cs, nb, obs, 0.1, 0.1, 0.05)
    else:
        guard_speed_jit(cs, merit, 0.1, 0.1, nb, obs, 0.05, 1)
        consts = step_constants(cs, 0.5, 1.0, 0.1, 1.0, 0.1, 0.5, 1.0, 0.5, 0.05, 1, 0.0,
                                True, True, 0.0)
        follower_step_jit(cs, consts, 0.0, 0.0, 0.0, 0.1, 0.0, 0, nb, obs)


@dataclass(frozen=True)
class JitEvaluator:
    """``"jit"``: the :class:`.evaluator.ConstraintEvaluator` of this module's compiled
    calls (numba, the optional extra ``fast``)."""

    name: str = "jit"

    def available(self) -> bool:
        try:
            kernels()
        except ConfigError:
            return False
        return True

    def require(self) -> None:
        kernels()

    def warm_up(self, cs: ConstraintSet) -> None:
        warm_up(cs)

    def compiles_step(self, cs: ConstraintSet) -> bool:
        return not cs.python  # Python terms are evaluated between the kernels' calls

    def evaluate(self, cs, neighbours, obstacles) -> ConstraintState:
        return ConstraintState(*evaluate_jit(cs, neighbours, obstacles))

    def terms(self, cs, neighbours, obstacles):
        return follower_terms_jit(cs, neighbours, obstacles)

    def step_terms(self, cs, neighbours, obstacles):
        return step_terms_jit(cs, neighbours, obstacles)

    def psi_tau(self, margin, gamma, grad):
        # The compiled step computes Psi inside its one call; alone, the fast numerics.
        return psi_tau_fast(margin, gamma, grad)

    def merit(self, cs, margin) -> float:
        return float(kernels().merit(np.ascontiguousarray(margin, dtype=float), cs.gamma))

    def predicted_merit(self, cs, neighbours, obstacles, v, omega, dt) -> float:
        return predicted_merit_jit(cs, neighbours, obstacles, v, omega, dt)

    def guard_speed(self, cs, merit, v, omega, neighbours, obstacles, dt, halvings
                    ) -> float:
        if cs.python:  # Python terms between the halvings: one prediction per call
            return halving_guard(self, cs, merit, v, omega, neighbours, obstacles, dt,
                                 halvings)
        return guard_speed_jit(cs, merit, v, omega, neighbours, obstacles, dt, halvings)


#: The ``"jit"`` evaluator.
JIT = JitEvaluator()
