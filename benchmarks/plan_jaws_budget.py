"""Parallel-jaw planning within 0.5 s against a 30-second search, on the bunny and the built-in
trimesh.creation shapes: jaws opening the object's largest extent, soft pads (torsion 0.005 length
units), friction 0.5, max force 5 N. Prints each 0.5-s run's best quality over the 30-s search's
best (the target: at least 0.90, with a force-closure grasp). Run alone: the budget is wall-clock.

    python benchmarks/plan_jaws_budget.py [--seeds 5] [--long 30] [--objects bunny,box]
"""

from __future__ import annotations

import argparse

import numpy as np

from ellipgrasp.mesh import SHAPES, resolve_object
from ellipgrasp.mesh.jaw_planning import plan_jaw_grasps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--long", type=float, default=30.0)
    parser.add_argument("--objects", default=",".join(["bunny", *SHAPES]))
    args = parser.parse_args()
    print("| object | best of the long search | 0.5-s runs | ratio (min-max, median) | runs >= 0.90 |")
    print("|---|---|---|---|---|")
    for name in args.objects.split(","):
        obj = resolve_object(name)
        width = float(np.max(obj.mesh.extents))
        long = plan_jaw_grasps(obj, max_width=width, time_budget=args.long, seed=1000, check=False, top=1)
        short = [plan_jaw_grasps(obj, max_width=width, time_budget=0.5, seed=s, check=False, top=1) for s in range(args.seeds)]
        reference = max(long.grasps[0].quality, max(r.grasps[0].quality for r in short))
        ratios = np.array([r.grasps[0].quality / reference for r in short])
        closed = all(r.grasps[0].force_closure for r in short)
        print(f"| {name} | {reference:.4f} | {min(r.grasps[0].quality for r in short):.4f}-"
              f"{max(r.grasps[0].quality for r in short):.4f} | {ratios.min():.3f}-{ratios.max():.3f}, "
              f"{np.median(ratios):.3f} | {int(np.sum(ratios >= 0.9))} / {len(ratios)}{'' if closed else ' (not all FC)'} |",
              flush=True)


if __name__ == "__main__":
    main()
