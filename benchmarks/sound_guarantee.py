"""The sound method's guarantee on many random grasps: no false positive against the exact SOCP test.

Random 3-, 4- and 5-contact grasps on the bunny facets (or the demo capsule without the paper
extra) and on a sphere, friction 0.3 to 0.9, max force 5 N. Every grasp the sound method accepts is
checked by the exact circular-cone SOCP; also its quality against the exact epsilon on a subsample,
and the share of exact force-closure grasps with epsilon above 10 % of the largest that it accepts.

    python benchmarks/sound_guarantee.py [--grasps 100000]
"""

import argparse
import sys
import time

import numpy as np
import trimesh

from ellipgrasp import evaluate
from ellipgrasp.mesh import demo_object, facet_grasps, mesh_object


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--grasps", type=int, default=100_000)
    parser.add_argument("--chunk", type=int, default=2_000)
    parser.add_argument("--exact-sample", type=int, default=2_000, help="grasps also given the exact epsilon")
    args = parser.parse_args()
    try:
        from ellipgrasp.mesh import bunny_object

        objects = [bunny_object()]
    except ValueError:
        objects = [demo_object()]
    objects.append(mesh_object(trimesh.creation.icosphere(subdivisions=3), "sphere"))
    rng = np.random.default_rng(0)
    accepted = false_positive = done = 0
    sound_time = 0.0
    start = time.perf_counter()
    quality_excess = 0.0
    eps, acc = [], []
    for index, first in enumerate(range(0, args.grasps, args.chunk)):
        count = min(args.chunk, args.grasps - first)
        obj = objects[index % len(objects)]
        g = facet_grasps(obj, 3 + index % 3, count, float(rng.uniform(0.3, 0.9)), 5.0, seed=index)
        t0 = time.perf_counter()
        sound = evaluate(g, "sound")
        sound_time += time.perf_counter() - t0
        yes = np.flatnonzero(sound.force_closure)
        accepted += yes.size
        if yes.size:
            exact_fc = evaluate(g[yes], "exact", samples=1, starts=1, rounds=0, polish=0).force_closure
            false_positive += int(np.sum(~exact_fc))
        if done < args.exact_sample:
            part = min(count, 200)
            ex = evaluate(g[:part], "exact")
            quality_excess = max(quality_excess, float(np.max(sound.quality[:part] - ex.quality)))
            eps.append(ex.quality[ex.force_closure])
            acc.append(sound.force_closure[:part][ex.force_closure])
        done += count
        print(f"\r{done} grasps, {accepted} accepted, {false_positive} false positives, "
              f"{time.perf_counter() - start:.0f} s", end="", file=sys.stderr)
    print(file=sys.stderr)
    eps, acc = np.concatenate(eps), np.concatenate(acc)
    big = eps > 0.1 * eps.max()
    print(f"grasps: {done}, accepted by the sound method: {accepted}, false positives (exact SOCP says not "
          f"force closure): {false_positive}")
    print(f"sound method: {1e3 * sound_time / done:.2f} ms per grasp")
    print(f"on {eps.size} exact force-closure grasps of the subsample: accepted {acc.mean():.1%}; with epsilon above "
          f"10 % of the largest ({big.sum()}): accepted {acc[big].mean():.1%}")
    print(f"largest quality - exact epsilon on the subsample: {quality_excess:.3g} (must be <= 0)")
    print("PASS" if false_positive == 0 and quality_excess <= 1e-9 else "FAIL")


if __name__ == "__main__":
    main()
