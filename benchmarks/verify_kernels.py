"""The compiled kernels against the numpy reference on many random grasps.

Random 4-contact grasps on a sphere and on the bunny facets (paper settings), in chunks: verdicts
must be equal and every value (d1, d2, d_min, exact distance, per combination) within 1e-9
relative (absolute 1e-12 x the largest value). Prints the counts and the worst deviations.

    python benchmarks/verify_kernels.py [--grasps 1000000]
"""

import argparse
import sys
import time

import numpy as np

from ellipgrasp import evaluate
from ellipgrasp.mesh import demo_object, facet_grasps
from ellipgrasp.testing import random_grasps

KEYS = ("quality", "d1", "d2", "distance", "combination_e", "combination_d1", "combination_d2", "combination_distance")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--grasps", type=int, default=1_000_000)
    parser.add_argument("--chunk", type=int, default=20_000)
    args = parser.parse_args()
    try:
        from ellipgrasp.mesh import bunny_object

        obj = bunny_object()
    except ValueError:
        obj = demo_object()
    worst = {key: 0.0 for key in KEYS}
    verdict_mismatch = 0
    start = time.perf_counter()
    done = 0
    for index, first in enumerate(range(0, args.grasps, args.chunk)):
        count = min(args.chunk, args.grasps - first)
        if index % 2:
            g = facet_grasps(obj, 4, count, 0.5, 5.0, seed=index)
        else:
            g = random_grasps(count, 4, seed=index)
        a, b = evaluate(g, kernel="numba"), evaluate(g, kernel="numpy")
        verdict_mismatch += int(np.sum(a.force_closure != b.force_closure))
        for key in KEYS:
            x, y = getattr(a, key), getattr(b, key)
            scale = max(1.0, float(np.max(np.abs(y))))
            excess = np.abs(x - y) / np.maximum(np.abs(y), 1e-3 * scale)
            worst[key] = max(worst[key], float(np.max(excess)))
        done += count
        print(f"\r{done} grasps, {time.perf_counter() - start:.0f} s", end="", file=sys.stderr)
    print(file=sys.stderr)
    print(f"grasps: {done}, verdict mismatches: {verdict_mismatch}")
    for key, value in worst.items():
        print(f"worst relative difference {key}: {value:.2e}")
    ok = verdict_mismatch == 0 and max(worst.values()) <= 1e-9
    print("PASS" if ok else "FAIL")


if __name__ == "__main__":
    main()
