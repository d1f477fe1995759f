"""Clarabel with retries: a cone program's solver status becomes an outcome, never an exception.

Shared by the exact references (cone-program verdicts, tangent-plane steps) and the polyhedral
baseline (distances to polytopes); a leaf module that imports no sibling.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Clarabel settings tried in turn when a solve ends without an answer (insufficient progress,
#: numerical error, iteration limit): the defaults, then more iterations with tighter static
#: regularisation, then without presolve and with iterative refinement relaxed tolerances.
_RETRY_SETTINGS: tuple[dict[str, Any], ...] = (
    {},
    {"max_iter": 400, "static_regularization_constant": 1e-7, "tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9},
    {"max_iter": 800, "presolve_enable": False, "equilibrate_max_iter": 50, "tol_feas": 1e-7, "tol_gap_abs": 1e-7,
     "tol_gap_rel": 1e-7, "tol_ktratio": 1e-5},
)


def clarabel_solve(P, q, A, b, cones):
    """Clarabel's ``min 1/2 x'Px + q'x s.t. A x + s = b, s in cones`` with retries.

    Returns ``("solved", x)`` (also for AlmostSolved), ``("infeasible", None)`` (primal
    infeasible, certified by Clarabel's dual ray) or ``("undecided", None)`` when every setting in
    :data:`_RETRY_SETTINGS` ended without an answer; never raises for a solver status.
    """
    import clarabel

    for extra in _RETRY_SETTINGS:
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        for key, value in extra.items():
            if hasattr(settings, key):
                setattr(settings, key, value)
        solution = clarabel.DefaultSolver(P, q, A, b, cones, settings).solve()
        status = str(solution.status).rsplit(".", 1)[-1]
        if status in ("Solved", "AlmostSolved") and np.all(np.isfinite(solution.x)):
            return "solved", np.array(solution.x)
        if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
            return "infeasible", None
    return "undecided", None
