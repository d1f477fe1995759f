"""The compiled kernels against the numpy reference on many random grasps.

Default: random 4-contact grasps on a sphere and on the bunny facets (paper settings), in chunks,
every value: verdicts must be equal and every value (d1, d2, d_min, exact distance, per combination)
within 1e-9 relative (absolute 1e-12 x the largest value). Prints the counts and the worst deviations.

``--workloads``: the bench's planner workloads instead (antipodal-style candidates and facet grasps of
the bunny, box, cylinder and capsule, 4 contacts), verdict + d_min and verdict only (the lane kernels)
on every grasp and every value on a tenth, each against the reference, with the share of grasps the
kernels left to the reference.

``--accurate``: the options beyond the paper (optimal weights, scalings, refinement, the sound
method) on the same workloads, each compiled against its numpy reference.

    python benchmarks/verify_kernels.py [--grasps 1000000] [--workloads | --accurate]
"""

import argparse
import sys
import time

import numpy as np

from ellipgrasp import evaluate
from ellipgrasp.mesh import demo_object, facet_grasps
from ellipgrasp.testing import random_grasps

KEYS = ("quality", "d1", "d2", "distance", "combination_e", "combination_d1", "combination_d2", "combination_distance")


def _worst(a, b, keys, worst):
    for key in keys:
        x, y = np.asarray(getattr(a, key)), np.asarray(getattr(b, key))
        scale = max(1.0, float(np.max(np.abs(y)))) if y.size else 1.0
        excess = np.abs(x - y) / np.maximum(np.abs(y), 1e-3 * scale)
        worst[key] = max(worst.get(key, 0.0), float(np.max(excess, initial=0.0)))


def verify_workloads(grasps: int, chunk: int) -> None:
    """Every workload of ``ellipgrasp bench``'s planner table (4 contacts), ``grasps`` grasps each."""
    from ellipgrasp import ellipsoid_force_closure
    from ellipgrasp.mesh import bunny_object
    from ellipgrasp.methods.compiled import COUNTS, reference_share
    from ellipgrasp.studies.bench_workloads import SAMPLERS, sample, workload_objects

    ok = True
    for obj in workload_objects(bunny_object()):
        for sampler in SAMPLERS:
            before, start = dict(COUNTS), time.perf_counter()
            worst: dict = {}
            mismatches = done = 0
            for index, first in enumerate(range(0, grasps, chunk)):
                g = sample(obj, sampler, 4, min(chunk, grasps - first), 1000 + index)
                fast, slow = (evaluate(g, early_rejection=True, kernel=k) for k in ("numba", "numpy"))
                verdict = ellipsoid_force_closure(g)
                mismatches += int(np.sum(fast.force_closure != slow.force_closure))
                mismatches += int(np.sum(verdict != slow.force_closure))
                _worst(fast, slow, ("quality",), worst)
                part = g[: max(1, g.size // 10)]
                full = (evaluate(part, kernel="numba"), evaluate(part, kernel="numpy"))
                mismatches += int(np.sum(full[0].force_closure != full[1].force_closure))
                _worst(*full, KEYS, worst)
                done += g.size
            share = reference_share(before)
            good = mismatches == 0 and max(worst.values()) <= 1e-9
            ok = ok and good
            print(f"{obj.name.split(' ')[0]} {sampler}: {done} grasps, verdict mismatches {mismatches}, worst relative "
                  f"{max(worst.values()):.1e} ({max(worst, key=worst.get)}), left to the reference "
                  f"{100 * share:.4f} %, {time.perf_counter() - start:.0f} s {'ok' if good else 'FAIL'}", flush=True)
    print("PASS" if ok else "FAIL")


#: The options beyond the paper checked by ``--accurate`` (method, options, the extras compared).
ACCURATE = (
    ("ellipsoid", {"cone": "single", "weights": "optimal"}, KEYS),
    ("ellipsoid", {"cone": "paper", "weights": "optimal"}, KEYS),
    ("ellipsoid", {"cone": "single", "weights": "optimal", "scaling": True}, KEYS + ("scalings",)),
    ("ellipsoid", {"refine": True}, ("quality", "refined_quality")),
    ("sound", {}, ("quality", "threshold_scalings", "sqrt_scalings", "threshold_distance", "sqrt_distance")),
)


def verify_accurate(grasps: int, chunk: int) -> None:
    """The compiled options beyond the paper against their numpy reference on every workload of the
    bench's planner table (4 contacts): verdicts, and values relative to max(|reference|, 1e-3 x
    the largest) as elsewhere; also how many values differ by more than 1e-9 that way."""
    from ellipgrasp.mesh import bunny_object
    from ellipgrasp.studies.bench_workloads import SAMPLERS, sample, workload_objects

    for obj in workload_objects(bunny_object()):
        for sampler in SAMPLERS:
            for method, options, keys in ACCURATE:
                start, worst, mismatches, unfinite, above, done = time.perf_counter(), {}, 0, 0, 0, 0
                for index, first in enumerate(range(0, grasps, chunk)):
                    g = sample(obj, sampler, 4, min(chunk, grasps - first), 2000 + index)
                    fast, slow = (evaluate(g, method, kernel=k, **options) for k in ("numba", "numpy"))
                    mismatches += int(np.sum(fast.force_closure != slow.force_closure))
                    for key in keys:
                        x, y = np.asarray(getattr(fast, key)), np.asarray(getattr(slow, key))
                        both = np.isfinite(y)
                        unfinite += int(np.sum(np.isfinite(x) != both))
                        x, y = x[both & np.isfinite(x)], y[both & np.isfinite(x)]
                        scale = max(1.0, float(np.max(np.abs(y), initial=0.0)))
                        excess = np.abs(x - y) / np.maximum(np.abs(y), 1e-3 * scale)
                        worst[key] = max(worst.get(key, 0.0), float(np.max(excess, initial=0.0)))
                        above += int(np.sum(excess > 1e-9))
                    done += g.size
                name = method + " " + " ".join(f"{k}={v}" for k, v in options.items())
                print(f"{obj.name.split(' ')[0]} {sampler} {name}: {done} grasps, verdict mismatches {mismatches}, "
                      f"finite in one only {unfinite}, worst relative {max(worst.values()):.1e} "
                      f"({max(worst, key=worst.get)}), values above 1e-9: {above}, {time.perf_counter() - start:.0f} s",
                      flush=True)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--grasps", type=int, default=1_000_000)
    parser.add_argument("--chunk", type=int, default=20_000)
    parser.add_argument("--workloads", action="store_true", help="the bench's planner workloads, every mode")
    parser.add_argument("--accurate", action="store_true", help="the options beyond the paper on those workloads")
    args = parser.parse_args()
    if args.accurate:
        return verify_accurate(args.grasps, args.chunk)
    if args.workloads:
        return verify_workloads(args.grasps, args.chunk)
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
