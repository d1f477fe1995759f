"""The MuJoCo check on a small grasp set (issue #18's ideal-controller targets): on the box, the
icosphere and the cylinder, the planner's top 4-finger grasps (fixed rounds) and antipodal-style
3-finger candidates, hard contacts and the same grasps with soft ones (torsion 5 mm); the ideal
controller, the 12 signed axes. Prints per grasp the ratios simulated / predicted, and overall the
share within +-3 % of the prediction (target >= 95 % of the directions with nonzero resistance),
the zero-resistance directions that failed their 1 % test (target: all), and seconds per grasp.

    python benchmarks/physics_check.py [--objects box,icosphere,cylinder] [--planned 2] [--sampled 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ellipgrasp.mesh import antipodal_grasps, plan_grasps, resolve_object
from ellipgrasp.physics import build_scene, simulate_directions
from ellipgrasp.studies.physics_grasps import with_soft_contacts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", default="box,icosphere,cylinder")
    parser.add_argument("--planned", type=int, default=2)
    parser.add_argument("--sampled", type=int, default=2)
    args = parser.parse_args()
    ratios, zeros, seconds, refused = [], [], [], 0
    for name in args.objects.split(","):
        obj = resolve_object(name)
        planned = [p.grasp for p in plan_grasps(obj, fingers=4, rounds=3, top=args.planned, check=False,
                                                seed=1).grasps]
        sampled = antipodal_grasps(obj, 3, args.sampled, 0.5, 5.0, seed=2)
        for label, grasp in [("planned", g) for g in planned] + [("antipodal", sampled[k]) for k in range(args.sampled)]:
            for contact, g in (("hard", grasp), ("soft", with_soft_contacts(grasp))):
                try:
                    scene = build_scene(obj, g)
                except ValueError as error:
                    refused += 1
                    print(f"{name} {label} {contact}: refused: {error}")
                    continue
                start = time.perf_counter()
                result = simulate_directions(scene)
                seconds.append(time.perf_counter() - start)
                finite = result.ratio[np.isfinite(result.ratio)]
                ratios += list(finite)
                zeros += list(result.zero_failed[result.predicted == 0])
                print(f"{name} {label} {g.contact_count} {contact}: {seconds[-1]:.2f} s, ratios {np.round(finite, 3)}, "
                      f"zero directions {int(np.sum(result.predicted == 0))} (failed {int(np.sum(result.zero_failed))}), "
                      f"normals moved {scene.normal_deviation:.1f} deg")
    r = np.array(ratios)
    print(f"{len(seconds)} grasps, {len(r)} directions of nonzero resistance: {100 * np.mean(np.abs(r - 1) <= 0.03):.1f} % "
          f"within +-3 % (median {np.median(r):.4f}, min {r.min():.3f}, max {r.max():.3f}); {len(zeros)} directions "
          f"of zero resistance, {int(np.sum(zeros))} failed at 1 % of the test disturbance; {np.mean(seconds):.2f} s "
          f"per grasp (12 directions, one core); {refused} grasps refused")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
