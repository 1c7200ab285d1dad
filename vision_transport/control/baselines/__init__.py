"""Optimisation-based follower controllers on the same constraints as Algorithm 3: the
baselines of the paper's Table I.

* :func:`.distributed.cbf_qp_step`: a CBF-QP per follower. It tracks the normal law's
  (v^n, omega^n) (Section IV-A) subject to a discrete control-barrier row
  h_k(x_{k+1}) >= (1 - gamma) h_k(x_k) for every term of the follower's constraint set
  (2a)-(2d), (2f), (2g) (the same margins and gradients as Algorithm 3,
  :func:`..constraint_set.evaluate_constraints`), linearised about the current state
  (:mod:`.barrier`), and the velocity box (2e).
* :func:`.distributed.hqp_step`: a hierarchical QP (strict priorities, solved as a
  cascade of QPs, after Kanoun et al. / Escande et al.): the safety rows (2b), (2c), (2d)
  first (least squared violation), the formation rows (2a), (2f), (2g) second, tracking
  the normal law third.
* :func:`.central.central_cbf_qp` and :func:`.central.central_hqp`: the same two
  problems for all followers at once (2 n_f variables; every pair of followers couples
  through their distance rows), whose size grows with the number of robots.

Every step returns a typed result with a ``status`` (:data:`STATUSES`); an infeasible QP
is a result, never an exception, and the command then falls back to stopping
(:data:`FALLBACK`). The QP solver is quadprog (Goldfarb-Idnani dual active set, dense),
chosen by measurement (README, "Table I"); it is the optional extra ``baselines`` and is
imported on first use (:func:`._qp.require_quadprog`), so this package imports with numpy
alone.
"""

from __future__ import annotations

#: ``[controller] kind`` values: Algorithm 3, the CBF-QP, the HQP (distributed forms).
CONTROLLER_KINDS = ("paper", "cbf-qp", "hqp")

#: Result statuses: every barrier row holds ("optimal"); a priority level could not hold
#: all its rows and its least squared violation was kept ("relaxed", HQP only); the QP
#: has no solution and the command is :data:`FALLBACK` ("infeasible").
STATUSES = ("optimal", "relaxed", "infeasible")

#: The safe command of an infeasible step: stop, (v, omega) = (0, 0) m/s, rad/s. With the
#: follower still, every row whose margin is positive keeps h(x_{k+1}) = h(x_k) >=
#: (1 - gamma) h(x_k) as far as the follower's own motion goes.
FALLBACK = (0.0, 0.0)

__all__ = ["CONTROLLER_KINDS", "FALLBACK", "STATUSES"]
