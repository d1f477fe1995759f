"""Planning within 0.5 s against 30-second searches (issue #6's target), on the bunny and the
built-in trimesh.creation shapes, 4 fingers, friction 0.5, max force 5 N.

For each object: the planner with the default settings and a 0.5 s budget for ``--seeds`` seeds,
and ``--long-seeds`` 30 s searches in each of three modes (the default; screening by the
one-ellipsoid model, which finds other basins; and contacts anywhere on the surface, a 12,000-point
cloud, so that the reference is not limited to the default's contacts near the convex hull).
Prints each 0.5 s run's best quality over the best quality of all the 30 s searches of that
object. The target: at least 0.90, with a force-closure grasp. Run alone: the budget is
wall-clock time, so a busy machine gives fewer rounds.

    python benchmarks/plan_budget.py [--seeds 10] [--long 30] [--long-seeds 1] [--objects bunny,box]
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
    parser.add_argument("--long", type=float, default=30.0, help="seconds of the long searches")
    parser.add_argument("--long-seeds", type=int, default=1, help="long searches per mode")
    parser.add_argument("--budget", type=float, default=0.5)
    parser.add_argument("--objects", default="bunny," + ",".join(SHAPES))
    args = parser.parse_args()
    worst = np.inf
    for name in args.objects.split(","):
        obj = resolve_object(name)
        plan_grasps(obj, time_budget=0.1, check=False)  # load the compiled kernels once
        long_runs = [dict(seed=100 + s) for s in range(args.long_seeds)]
        long_runs += [dict(seed=200 + s, screen="single") for s in range(args.long_seeds)]
        long_runs += [dict(seed=300 + s, reach=None, cloud_size=12000) for s in range(args.long_seeds)]
        best_long, long_text = -np.inf, []
        for options in long_runs:
            r = plan_grasps(obj, time_budget=args.long, check=False, **options)
            best_long = max(best_long, r.grasps[0].quality)
            long_text.append(f"{r.grasps[0].quality:.4f} ({r.rounds} rounds, {r.settings['restarts']} restarts"
                             f"{', screened' if 'screen' in options else ''}"
                             f"{', anywhere' if 'reach' in options else ''})")
        short, seconds, fc = [], [], []
        for seed in range(args.seeds):
            t0 = time.perf_counter()
            r = plan_grasps(obj, time_budget=args.budget, check=False, seed=seed)
            seconds.append(time.perf_counter() - t0)
            short.append(r.grasps[0].quality)
            fc.append(r.grasps[0].force_closure)
        ratio = np.array(short) / best_long
        worst = min(worst, float(ratio.min()))
        print(f"{name}: best of {args.long:.0f} s searches {best_long:.4f} [{'; '.join(long_text)}]")
        print(f"  {args.budget} s runs ({args.seeds} seeds): wall {min(seconds):.3f}-{max(seconds):.3f} s, "
              f"all force closure {all(fc)}, best quality {min(short):.4f}-{max(short):.4f}, ratio "
              f"{ratio.min():.3f}-{ratio.max():.3f} (median {np.median(ratio):.3f}); "
              f"runs at or above 0.90: {int(np.sum(ratio >= 0.9))}/{args.seeds}", flush=True)
    print(f"worst ratio over all objects: {worst:.3f} (target 0.90: {'met' if worst >= 0.9 else 'missed'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
