"""Time per grasp, one grasp at a time, paper settings (friction 0.5, max force 5 N, 6 sides).

Ellipsoid method (paper model, d_min) against the polyhedral L-infinity baseline (qhull), on the
same facet grasps of the demo capsule, measured side by side in one run.

    python benchmarks/single_grasp.py [--grasps 10]
"""

import argparse
import platform

import numpy as np
import scipy

import ellipgrasp
from ellipgrasp import evaluate
from ellipgrasp.mesh import demo_object, facet_grasps
from ellipgrasp.studies.paper import SPATIAL_FRICTION, SPATIAL_MAX_FORCE, SPATIAL_SIDES
from ellipgrasp.studies.timing import format_seconds, median_seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=10)
    args = parser.parse_args()
    obj = demo_object()
    print(f"ellipgrasp {ellipgrasp.__version__}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"Python {platform.python_version()}, {platform.processor() or platform.machine()}")
    print(f"object: {obj.name}, torque scale {obj.torque_scale:.4g}")
    for fingers in (3, 4):
        grasps = facet_grasps(obj, fingers, args.grasps, SPATIAL_FRICTION, SPATIAL_MAX_FORCE, seed=fingers)
        ell, poly, agree = [], [], 0
        for i in range(args.grasps):
            one = grasps[i]
            ell.append(median_seconds(lambda: evaluate(one), repeats=7))
            poly.append(median_seconds(lambda: evaluate(one, "polyhedral", sides=SPATIAL_SIDES), repeats=1, warmup=0))
            agree += bool(evaluate(one).force_closure) == bool(evaluate(one, "polyhedral").force_closure)
        te, tp = float(np.mean(ell)), float(np.mean(poly))
        print(f"{fingers} contacts: ellipsoid {format_seconds(te)}, polyhedral {format_seconds(tp)}, "
              f"ratio {tp / te:.0f}, verdicts agree {agree}/{args.grasps}")


if __name__ == "__main__":
    main()
