"""Parallel-jaw planning within 0.5 s against long searches, measured by the true stability, on the
bunny and the built-in trimesh.creation shapes: jaws opening the object's largest extent, soft pads
(torsion 0.005 length units), friction 0.5, max force 5 N. Per objective (dmin, refined, exact):
each 0.5-s run's top grasp's exact epsilon (soft contacts) over the best exact epsilon of any grasp
returned by the ``--long``-second searches (one per objective) or the short runs, and, labelled,
the same ratio by d_min. Run alone: the budget is wall-clock.

    python benchmarks/plan_jaws_budget.py [--seeds 5] [--long 30] [--objects bunny,box] [--objectives dmin,refined,exact]
"""

from __future__ import annotations

import argparse

import numpy as np

from ellipgrasp.mesh import SHAPES, resolve_object
from ellipgrasp.mesh.jaw_planning import plan_jaw_grasps


def _values(result) -> tuple[float, float]:
    """The exact epsilon and d_min of a plan's top grasp (0 where not force closure)."""
    top = result.grasps[0]
    return (top.exact_epsilon, top.quality) if top.force_closure else (0.0, 0.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--long", type=float, default=30.0)
    parser.add_argument("--objects", default=",".join(["bunny", *SHAPES]))
    parser.add_argument("--objectives", default="dmin,refined,exact")
    args = parser.parse_args()
    objectives = args.objectives.split(",")
    print("| object | best exact epsilon | " + " | ".join(f"{o}: exact ratio median (worst)" for o in objectives)
          + " | " + " | ".join(f"[{o}: d_min ratio median (worst)]" for o in objectives) + " |")
    print("|---|---|" + "---|" * (2 * len(objectives)))
    for name in args.objects.split(","):
        obj = resolve_object(name)
        width = float(np.max(obj.mesh.extents))
        common = dict(max_width=width, check=False, top=5)
        for objective in objectives:  # load every kernel once
            plan_jaw_grasps(obj, time_budget=0.1, seed=0, objective=objective, **common)
        best_exact = best_dmin = 0.0
        for k, objective in enumerate(objectives):
            long = plan_jaw_grasps(obj, time_budget=args.long, seed=1000 + k, objective=objective, **common)
            closed = [p for p in long.grasps if p.force_closure]
            best_exact = max([best_exact] + [p.exact_epsilon for p in closed])
            best_dmin = max([best_dmin] + [p.quality for p in closed])
        short = {o: np.array([_values(plan_jaw_grasps(obj, time_budget=0.5, seed=s, objective=o, **common))
                              for s in range(args.seeds)]) for o in objectives}
        best_exact = max([best_exact] + [float(v[:, 0].max()) for v in short.values()])
        best_dmin = max([best_dmin] + [float(v[:, 1].max()) for v in short.values()])
        cells = [f"{np.median(v[:, 0] / best_exact):.3f} ({np.min(v[:, 0] / best_exact):.3f})" for v in short.values()]
        cells += [f"[{np.median(v[:, 1] / best_dmin):.3f} ({np.min(v[:, 1] / best_dmin):.3f})]" for v in short.values()]
        print(f"| {name} | {best_exact:.4f} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
