"""What the planner ranks its final candidates by: the search itself scores by the ellipsoid
method's d_min (microseconds a grasp), then the best distinct candidates are scored by the chosen
objective and the top grasps are picked by it.

- ``"dmin"``: the paper model's d_min (no second stage);
- ``"refined"``: the ellipsoid method's ``refine=True`` quality (the true cones' support function in
  the ellipsoids' weakest directions, compiled);
- ``"exact"``: the exact circular-cone epsilon (its direction search, compiled; milliseconds a grasp).
"""

from __future__ import annotations

import time

import numpy as np

from ellipgrasp.grasp import Grasp
from ellipgrasp.methods.ellipsoid import evaluate_ellipsoid
from ellipgrasp.methods.exact import evaluate_exact

OBJECTIVES = ("dmin", "refined", "exact")


def objective_values(grasps: Grasp, objective: str, cone: str = "paper") -> np.ndarray:
    """(B,) the objective of a batch of grasps (B,): higher is better, -inf where not force closure."""
    if objective == "exact":
        ev = evaluate_exact(grasps)
        return np.where(ev.force_closure, ev.quality, -np.inf)
    ev = evaluate_ellipsoid(grasps, cone, refine=objective == "refined")
    value = ev.refined_quality if objective == "refined" else ev.quality
    return np.where(ev.force_closure & np.isfinite(value), value, -np.inf)


def seconds_per_grasp(grasps: Grasp, objective: str, cone: str = "paper") -> float:
    """The objective's time per grasp, measured on a few grasps (after loading its kernels)."""
    if objective == "dmin":
        return 0.0
    objective_values(grasps[:1], objective, cone)  # load the compiled kernels
    start = time.perf_counter()
    objective_values(grasps, objective, cone)
    return (time.perf_counter() - start) / grasps.size


__all__ = ["OBJECTIVES", "objective_values", "seconds_per_grasp"]
