"""Planning measured against the truth (issue #19): per object (the bunny and the built-in shapes),
the exact circular-cone epsilon of each 0.5-s run's top grasp (``--seeds`` seeds, each objective)
over the best exact epsilon of any grasp returned by ``--long``-second searches (one per
objective). 4 fingers, friction 0.5, max force 5 N; the compiled kernels are loaded before each
budget starts. Target: median >= 0.97 and every run >= 0.90 on every object, for the default.
Run alone: the budget is wall-clock time.

    python benchmarks/plan_truth.py [--seeds 10] [--long 30] [--objects bunny,box] [--objectives dmin,refined,exact]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ellipgrasp.mesh import SHAPES, resolve_object
from ellipgrasp.mesh.planning import plan_grasps


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--long", type=float, default=30.0, help="seconds of each reference search")
    parser.add_argument("--budget", type=float, default=0.5)
    parser.add_argument("--objects", default="bunny," + ",".join(SHAPES))
    parser.add_argument("--objectives", default="dmin,refined,exact")
    args = parser.parse_args()
    objectives = args.objectives.split(",")
    summary: dict[str, list[float]] = {o: [] for o in objectives}
    worst = {o: np.inf for o in objectives}
    for name in args.objects.split(","):
        obj = resolve_object(name)
        for objective in objectives:
            plan_grasps(obj, time_budget=0.1, check=False, objective=objective)  # load every kernel once
        best = -np.inf
        for k, objective in enumerate(objectives):
            r = plan_grasps(obj, time_budget=args.long, check=False, seed=100 + k, objective=objective)
            best = max([best] + [p.exact_epsilon for p in r.grasps if p.exact_epsilon is not None])
        print(f"{name}: best exact epsilon of the {args.long:.0f}-s searches {best:.4f}", flush=True)
        for objective in objectives:
            values, seconds, dmin_ratio = [], [], []
            for seed in range(args.seeds):
                start = time.perf_counter()
                r = plan_grasps(obj, time_budget=args.budget, check=False, seed=seed, objective=objective)
                seconds.append(time.perf_counter() - start)
                values.append(r.grasps[0].exact_epsilon if r.grasps[0].force_closure else 0.0)
                dmin_ratio.append(r.grasps[0].quality)
            ratio = np.array(values) / best
            summary[objective] += list(ratio)
            worst[objective] = min(worst[objective], float(ratio.min()))
            print(f"  {objective:>7}: exact epsilon of the top grasp / best {ratio.min():.3f}-{ratio.max():.3f} "
                  f"(median {np.median(ratio):.3f}), runs >= 0.90: {int(np.sum(ratio >= 0.9))}/{args.seeds}, "
                  f"wall {min(seconds):.2f}-{max(seconds):.2f} s (with the exact epsilons of the top grasps)",
                  flush=True)
    for objective in objectives:
        r = np.array(summary[objective])
        print(f"{objective}: median {np.median(r):.3f}, worst {worst[objective]:.3f} over every object and seed")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
