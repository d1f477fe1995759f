"""Scale figures of ``ellipgrasp dataset`` (issue #17): the random_urdfs objects of pybullet_data,
``--per-object`` antipodal-style 4-finger candidates each, the ellipsoid verdict + d_min (early
rejection), on the embedded Dask cluster (one worker per core) and, for comparison, on one worker
and in this process (``--compare`` objects).

Prints objects per minute and grasps per second (whole run, cluster start included, and after the
first task), peak memory of the client and of each worker, the data set's size on disk, and the
scheduler's overhead per task (no-op tasks through the same cluster). Needs the ``paper`` and
``dataset`` extras.

    python benchmarks/dataset_scale.py [--objects 1000] [--per-object 1000] [--compare 100] [--out /tmp/scale]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import time

from ellipgrasp.dataset import build_dataset, expand_sources
from ellipgrasp.dataset.engine import dask_client


def _noop(x: int) -> int:
    return x


def task_overhead(tasks: int = 2000) -> dict:
    """Seconds per no-op task submitted, run and gathered through the embedded cluster (after a warm-up)."""
    with dask_client(None, None) as (client, _):
        client.gather(client.map(_noop, range(100), pure=False))
        start = time.perf_counter()
        client.gather(client.map(_noop, range(tasks), pure=False))
        seconds = time.perf_counter() - start
    return {"tasks": tasks, "seconds_per_task": seconds / tasks}


def _size(folder: str) -> int:
    return sum(entry.stat().st_size for entry in os.scandir(os.path.join(folder, "objects")))


def run(sources: list[str], out: str, per_object: int, workers: int | None) -> dict:
    """One data set run; its figures."""
    start = time.perf_counter()
    manifest = build_dataset(sources, out, per_object=per_object, values="dmin", workers=workers, overwrite=True,
                             show=False)
    seconds = time.perf_counter() - start
    totals, engine = manifest["totals"], manifest["engine"]
    task_seconds = sorted(entry["seconds"] for entry in manifest["objects"])
    return {"workers": engine["workers"], "engine": engine["engine"], "objects": totals["objects"],
            "failed": totals["failed"], "rows": totals["rows"], "seconds": seconds,
            "objects_per_minute": 60 * totals["objects"] / seconds, "grasps_per_second": totals["rows"] / seconds,
            "median_task_seconds": task_seconds[len(task_seconds) // 2],
            "client_peak_mib": engine["client_peak_memory_mib"],
            "worker_peak_mib": sorted(engine.get("worker_peak_memory_mib", {}).values()),
            "disk_bytes": _size(out), "failures": [o["error"] for o in manifest["objects"] if o["status"] != "ok"][:5]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=1000)
    parser.add_argument("--per-object", type=int, default=1000)
    parser.add_argument("--compare", type=int, default=100, help="objects of the one-worker and in-process runs")
    parser.add_argument("--out", default="/tmp/ellipgrasp-dataset-scale")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    import pybullet_data

    folder = os.path.join(pybullet_data.getDataPath(), "random_urdfs")
    sources = sorted(os.path.join(folder, name) for name in os.listdir(folder))[:args.objects]
    print(f"{len(expand_sources(sources))} objects from {folder}, {args.per_object} candidates each")
    results = {"full": run(sources, os.path.join(args.out, "full"), args.per_object, None)}
    for label, workers in (("one_worker", 1), ("this_process", 0)):
        results[label] = run(sources[:args.compare], os.path.join(args.out, label), args.per_object, workers)
    results["scheduler"] = task_overhead()
    shutil.rmtree(args.out, ignore_errors=True)
    if args.json:
        print(json.dumps(results, indent=1))
        return 0
    print(f"{'run':<14} {'workers':>7} {'objects':>7} {'failed':>6} {'s':>7} {'objects/min':>11} {'grasps/s':>9} "
          f"{'task s':>7} {'client MiB':>10} {'worker MiB':>14} {'disk MB':>8}")
    for label in ("full", "one_worker", "this_process"):
        r = results[label]
        workers_mib = "/".join(f"{m:.0f}" for m in r["worker_peak_mib"]) or "-"
        print(f"{label:<14} {r['workers']:>7} {r['objects']:>7} {r['failed']:>6} {r['seconds']:>7.1f} "
              f"{r['objects_per_minute']:>11,.0f} {r['grasps_per_second']:>9,.0f} {r['median_task_seconds']:>7.3f} "
              f"{r['client_peak_mib']:>10.0f} {workers_mib:>14} {r['disk_bytes'] / 1e6:>8.1f}")
        for error in r["failures"]:
            print(f"  failed: {error}")
    print(f"scheduler: {1e3 * results['scheduler']['seconds_per_task']:.2f} ms per no-op task "
          f"({results['scheduler']['tasks']} tasks, {results['full']['workers']} workers)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
