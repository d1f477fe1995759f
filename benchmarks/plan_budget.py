"""Planning within 0.5 s against 30-second searches, measured by the true stability (issue #19).

Per object (the bunny and the built-in shapes), 4 fingers, friction 0.5, max force 5 N: one
``--long``-second search per objective (dmin, refined, exact); then ``--seeds`` 0.5-s plans per
objective. Printed per objective: the exact circular-cone epsilon of each 0.5-s plan's top grasp
over the best exact epsilon of any grasp the long searches returned (the figure that counts;
target: median >= 0.97 and every run >= 0.90 on every object), and, labelled, the paper model's
d_min of that top grasp over the best d_min of the long searches' grasps (what the planner's search
itself maximises). The compiled kernels are loaded before each budget starts. Run alone: the budget
is wall-clock time.

    python benchmarks/plan_budget.py [--seeds 10] [--long 30] [--objects bunny,box] [--objectives dmin,refined,exact]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ellipgrasp.mesh import SHAPES, resolve_object
from ellipgrasp.mesh.planning import plan_grasps


def _best_of_long_searches(obj, objectives: list[str], seconds: float) -> tuple[float, float]:
    """The best exact epsilon and the best d_min of any force-closure grasp returned by one search of
    ``seconds`` per objective."""
    best_exact = best_dmin = -np.inf
    for k, objective in enumerate(objectives):
        r = plan_grasps(obj, time_budget=seconds, check=False, seed=100 + k, objective=objective)
        closed = [p for p in r.grasps if p.force_closure]
        best_exact = max([best_exact] + [p.exact_epsilon for p in closed if p.exact_epsilon is not None])
        best_dmin = max([best_dmin] + [p.quality for p in closed])
    return best_exact, best_dmin


def _short_runs(obj, objective: str, seeds: int, budget: float) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """(seeds,) exact epsilon and d_min of each plan's top grasp (0 where not force closure), wall times."""
    exact, dmin, seconds = [], [], []
    for seed in range(seeds):
        start = time.perf_counter()
        r = plan_grasps(obj, time_budget=budget, check=False, seed=seed, objective=objective)
        seconds.append(time.perf_counter() - start)
        top = r.grasps[0]
        exact.append(top.exact_epsilon if top.force_closure else 0.0)
        dmin.append(top.quality if top.force_closure else 0.0)
    return np.array(exact), np.array(dmin), seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--long", type=float, default=30.0, help="seconds of each reference search")
    parser.add_argument("--budget", type=float, default=0.5)
    parser.add_argument("--objects", default="bunny," + ",".join(SHAPES))
    parser.add_argument("--objectives", default="dmin,refined,exact")
    args = parser.parse_args()
    objectives = args.objectives.split(",")
    pooled: dict[str, list[float]] = {o: [] for o in objectives}
    for name in args.objects.split(","):
        obj = resolve_object(name)
        for objective in objectives:
            plan_grasps(obj, time_budget=0.1, check=False, objective=objective)  # load every kernel once
        best_exact, best_dmin = _best_of_long_searches(obj, objectives, args.long)
        print(f"{name}: best of the {args.long:.0f}-s searches' grasps: exact epsilon {best_exact:.4f}, "
              f"d_min {best_dmin:.4f}", flush=True)
        for objective in objectives:
            exact, dmin, seconds = _short_runs(obj, objective, args.seeds, args.budget)
            ratio, dmin_ratio = exact / best_exact, dmin / best_dmin
            pooled[objective] += list(ratio)
            print(f"  {objective:>7}: exact epsilon / best {ratio.min():.3f}-{ratio.max():.3f} "
                  f"(median {np.median(ratio):.3f}), runs >= 0.90: {int(np.sum(ratio >= 0.9))}/{args.seeds}; "
                  f"[d_min / best d_min: median {np.median(dmin_ratio):.3f}, worst {dmin_ratio.min():.3f}]; "
                  f"wall {min(seconds):.2f}-{max(seconds):.2f} s (with the exact epsilons of the returned grasps)",
                  flush=True)
    for objective in objectives:
        r = np.array(pooled[objective])
        print(f"{objective}: exact epsilon ratio median {np.median(r):.3f}, worst {r.min():.3f} over every object "
              f"and seed (target: median >= 0.97 and every run >= 0.90 on every object)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
