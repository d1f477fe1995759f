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


def objective_values(grasps: Grasp, objective: str, cone="paper") -> np.ndarray:
    """(B,) the objective of a batch of grasps (B,): higher is better, -inf where not force closure;
    ``cone`` (a model name or an EllipsoidCone) makes the ellipsoids of "dmin" and "refined"."""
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


def stage_costs(grasps: Grasp, objective: str, cone: str = "paper") -> tuple[float, float]:
    """Seconds per grasp of the planners' stages after the search, measured on a few of ``grasps``:
    the objective's (8 grasps) and, for ``"refined"`` (whose picked grasps are listed by their exact
    epsilon), the exact method's (4 grasps; else 0)."""
    if not grasps.size:
        return 0.0, 0.0
    exact = seconds_per_grasp(grasps[:4], "exact") if objective == "refined" else 0.0
    return seconds_per_grasp(grasps[:8], objective, cone), exact


def rerank_count(rerank: int, per_grasp: float, time_budget: float) -> int:
    """How many candidates the objective scores: ``rerank``, fewer where that would take more than
    half the budget (at 1.5 times the measured ``per_grasp`` seconds)."""
    if per_grasp == 0.0:
        return rerank
    return max(1, min(rerank, int(0.5 * time_budget / (1.5 * per_grasp))))


def reranked(order: np.ndarray, head_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Candidate rows ``order`` (N,) whose first len(head_values) were scored by the objective,
    those reordered by it (stable: ties keep the given order) before the rest; and (N,) the
    objective values in that order (NaN for the rest)."""
    ranking = np.argsort(-head_values, kind="stable")
    head = len(head_values)
    return (np.concatenate([order[:head][ranking], order[head:]]),
            np.concatenate([head_values[ranking], np.full(len(order) - head, np.nan)]))


def listing_order(objective: str, force_closure: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """(N,) the order the picked grasps are listed in: for ``"refined"`` by their exact epsilon (N,)
    (force closure first), otherwise as picked."""
    if objective != "refined":
        return np.arange(len(exact))
    return np.argsort(-np.where(force_closure, exact, -np.inf), kind="stable")


__all__ = ["OBJECTIVES", "listing_order", "objective_values", "rerank_count", "reranked", "seconds_per_grasp",
           "stage_costs"]
