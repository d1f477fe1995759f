"""Where the compiled kernels' time goes on the planner workloads: per grasp on one core.

For each 4-contact workload of ``ellipgrasp bench`` (antipodal candidates and facet grasps of the
bunny, box, cylinder and capsule), the grasps are split by verdict and each part is timed on one
thread in every kernel mode (paper model, wrench space):

- ``verdict``: the quadratic inequalities with early rejection (a force-closure grasp factorises
  all 16 combinations, a rejected one stops at its first failing inequality);
- ``+ d1``: verdict and every combination's d1, no confocal root (the summary kernel with a floor
  of +inf: what a search that drops grasps below a floor pays);
- ``+ d_min``: verdict and d_min (the d2 confocal roots of the combinations that can still hold
  the minimum), what ``evaluate(..., early_rejection=True)`` runs;
- ``every value``: every combination's e, d1, d2 and exact distance (``evaluate``'s default).

The differences between the columns are the cost of each step; "rate on 2 cores" is what the two
threads of a batch would reach at perfect scaling, to set against the issue's targets. One grasp
through ``evaluate`` is timed too, and split into the kernel and the Python around it.

    python benchmarks/profile_kernels.py [--grasps 40000] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ellipgrasp import evaluate
from ellipgrasp.cones import resolve_cone
from ellipgrasp.methods import _kernels
from ellipgrasp.methods._kernels import driver
from ellipgrasp.methods.compiled import kernel_inputs
from ellipgrasp.methods.gws import combinations
from ellipgrasp.studies.bench import workload_object
from ellipgrasp.studies.bench_workloads import SAMPLERS, sample, workload_objects
from ellipgrasp.studies.machine import machine_info
from ellipgrasp.studies.tables import text_table
from ellipgrasp.studies.timing import median_seconds

MODES = (("verdict", _kernels.VERDICT, -np.inf), ("+ d1", _kernels.SUMMARY, np.inf),
         ("+ d_min", _kernels.SUMMARY, -np.inf), ("every value", _kernels.FULL, -np.inf))


def kernel_call(grasps, mode: int, floor: float = -np.inf):
    """A call of the paper model's kernel in ``mode`` on ``grasps`` (wrench space), inputs prepared once."""
    cone = resolve_cone("paper")
    combos = combinations(grasps.contact_count, cone.count)
    inputs = kernel_inputs(grasps, cone, "wrench")
    extra = {"floor": floor} if mode == _kernels.SUMMARY else {}
    return lambda: _kernels.run(combos, mode, **inputs, **extra)


def per_grasp_us(grasps, mode: int, floor: float, repeats: int = 3) -> float:
    """Median microseconds per grasp of one kernel mode over ``grasps``, on the calling thread."""
    if grasps.size == 0:
        return float("nan")
    return 1e6 * median_seconds(kernel_call(grasps, mode, floor), repeats=repeats, warmup=1) / grasps.size


def profile_workload(obj, sampler: str, count: int, seed: int) -> list:
    """The row of one workload: force-closure share, then per mode the microseconds per grasp of the
    force-closure grasps, of the rejected ones, and of the whole batch."""
    grasps = sample(obj, sampler, 4, count, seed)
    fc = np.asarray(evaluate(grasps, early_rejection=True).force_closure)
    cells = [obj.name.split(" (")[0], sampler, f"{100 * fc.mean():.0f} %"]
    whole = {}
    for name, mode, floor in MODES:
        parts = [per_grasp_us(grasps[fc], mode, floor), per_grasp_us(grasps[~fc], mode, floor)]
        whole[name] = per_grasp_us(grasps, mode, floor)
        cells.append(" / ".join("-" if np.isnan(p) else f"{p:.2f}" for p in parts))
    cells += [f"{2e6 / whole['+ d_min']:,.0f}", f"{2e6 / whole['verdict']:,.0f}", f"{2e6 / whole['every value']:,.0f}"]
    return cells


def one_grasp_split(obj, seed: int) -> str:
    """One 4-contact grasp through evaluate, and the every-value kernel alone on the same grasp."""
    grasp = sample(obj, "antipodal", 4, 1, seed)[0]
    total = median_seconds(lambda: evaluate(grasp), repeats=2001, warmup=50)
    kernel = median_seconds(kernel_call(grasp, _kernels.FULL), repeats=2001, warmup=50)
    return (f"one grasp ({obj.name}, antipodal, 4 contacts), every value: evaluate {1e6 * total:.1f} us, "
            f"of which the kernel call {1e6 * kernel:.1f} us and the Python around it {1e6 * (total - kernel):.1f} us")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=40_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    threads, driver.THREADS = driver.THREADS, 1  # one core: the per-grasp cost, free of thread scaling
    info = machine_info()
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {info['cpu']}, {info['cores']} cores, numpy {info['versions']['numpy']}; "
          f"one thread (of {threads}); {args.grasps:,} grasps per 4-contact workload")
    rows = [profile_workload(obj, sampler, args.grasps, args.seed + 7)
            for obj in workload_objects(workload_object()) for sampler in SAMPLERS]
    print(text_table(["object", "grasps", "FC"] + [f"{name} us (FC / rejected)" for name, _, _ in MODES]
                     + ["d_min /s on 2", "verdict /s on 2", "every value /s on 2"], rows))
    print(one_grasp_split(workload_object(), args.seed))


if __name__ == "__main__":
    main()
