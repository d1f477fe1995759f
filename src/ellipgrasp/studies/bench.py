"""``ellipgrasp bench``: throughput, latency, start-up and memory, against the polyhedral baseline
in the same run, on a fixed seeded workload."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from typing import Any

from ellipgrasp.evaluation import evaluate
from ellipgrasp.mesh import SHAPES, MeshObject, facet_grasps, mesh_object
from ellipgrasp.methods.ellipsoid import ellipsoid_force_closure
from ellipgrasp.studies.bench_accurate import format_accurate, run_accurate
from ellipgrasp.studies.bench_methods import format_methods, measure_methods
from ellipgrasp.studies.bench_workloads import (
    SOFT_TORSION,
    cold_start,
    format_workloads,
    polyhedral_seconds,
    rate,
    run_workloads,
    soft_copy,
    spread,
)
from ellipgrasp.studies.machine import machine_info
from ellipgrasp.studies.paper import SPATIAL_FRICTION, SPATIAL_MAX_FORCE, SPATIAL_SIDES
from ellipgrasp.studies.tables import text_table
from ellipgrasp.studies.timing import format_seconds, median_seconds

#: Grasps per batch and polyhedral subsample per contact count (full and quick runs).
FULL: dict[str, Any] = {"batch": {3: 1_000_000, 4: 1_000_000, 5: 300_000}, "polyhedral": {3: 20, 4: 5, 5: 1},
                        "stream": 10_000_000, "soft": {2: 1_000_000, 4: 1_000_000}, "soft_polyhedral": {2: 5, 4: 1}}
QUICK: dict[str, Any] = {"batch": {3: 50_000, 4: 50_000, 5: 20_000}, "polyhedral": {3: 3, 4: 1, 5: 0}, "stream": 200_000,
                         "soft": {2: 50_000, 4: 50_000}, "soft_polyhedral": {2: 1, 4: 0}}
STREAM_CHUNK = 100_000


def workload_object() -> MeshObject:
    """The bunny when the paper extra is installed, else an icosphere."""
    try:
        from ellipgrasp.mesh import bunny_object

        return bunny_object()
    except ValueError:
        return mesh_object(SHAPES["icosphere"](), "icosphere r=0.05 (no paper extra)")


def _grasps(obj: MeshObject, fingers: int, count: int, seed: int):
    return facet_grasps(obj, fingers, count, SPATIAL_FRICTION, SPATIAL_MAX_FORCE, 0.0, seed)


def _soft_rows(obj, sizes: dict, seed: int, show: bool) -> dict:
    """Soft-contact rows: verdict + d_min and verdict-only rates, force-closure share, polyhedral time."""
    rows = {}
    for fingers, count in sizes["soft"].items():
        if show:
            print(f"ellipsoid, {fingers} soft contacts, {count} grasps ...", file=sys.stderr)
        grasps = soft_copy(_grasps(obj, fingers, count, seed + 10 + fingers))
        row: dict[str, float | None] = {"grasps_per_second": rate(lambda: evaluate(grasps, early_rejection=True), count),
               "fc_only_grasps_per_second": rate(lambda: ellipsoid_force_closure(grasps), count),
               "force_closure_share": float(evaluate(grasps, early_rejection=True).force_closure.mean())}
        if sizes["soft_polyhedral"][fingers]:
            row["polyhedral_seconds_per_grasp"] = polyhedral_seconds(
                grasps, sizes["soft_polyhedral"][fingers], f"{fingers} soft contacts", show)
        rows[str(fingers)] = row
    return rows


def _subprocess_seconds(code: str) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    return time.perf_counter() - start


STREAM_CODE = """
import resource, sys, time
import numpy as np
from ellipgrasp import evaluate_stream
from ellipgrasp.studies.bench import _grasps, workload_object
obj = workload_object()
total, chunk = {total}, {chunk}
start = time.perf_counter()
count = closed = 0
chunks = (_grasps(obj, 4, min(chunk, total - first), 7 + first // chunk) for first in range(0, total, chunk))
for ev in evaluate_stream(chunks, early_rejection=True):
    count += ev.force_closure.size
    closed += int(ev.force_closure.sum())
seconds = time.perf_counter() - start
# VmHWM (peak resident set of this process image); ru_maxrss would keep the parent's peak across exec
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
try:
    with open("/proc/self/status") as handle:
        peak = next(float(line.split()[1]) / 1024.0 for line in handle if line.startswith("VmHWM:"))
except (OSError, StopIteration):
    pass
print(count, closed, seconds, peak)
"""


#: Grasps of the slower methods' rows (full run, --quick).
METHOD_GRASPS = {False: 8, True: 2}


def run_bench(quick: bool = False, seed: int = 0, show: bool = True) -> dict:
    """Measure everything ``ellipgrasp bench`` reports; returns the figures as a dict."""
    sizes = QUICK if quick else FULL
    obj = workload_object()
    results: dict = {
        "workload": {"object": obj.name, "friction": SPATIAL_FRICTION, "max_force": SPATIAL_MAX_FORCE,
                     "torque_scale": obj.torque_scale, "cone": "paper", "sides": SPATIAL_SIDES, "seed": seed,
                     "batch": {str(k): v for k, v in sizes["batch"].items()}},
        "grasps_per_second": {},
        "fc_only_grasps_per_second": {},
        "full_values_grasps_per_second": {},
        "force_closure_share": {},
        "polyhedral_seconds_per_grasp": {},
        "speedup_vs_polyhedral": {},
    }
    evaluate(_grasps(obj, 4, 600, seed), early_rejection=True)  # compile or load the kernels
    ellipsoid_force_closure(_grasps(obj, 4, 600, seed))
    for fingers, count in sizes["batch"].items():
        key = str(fingers)
        if show:
            print(f"ellipsoid, {fingers} contacts, {count} grasps ...", file=sys.stderr)
        grasps = _grasps(obj, fingers, count, seed + fingers)
        results["grasps_per_second"][key] = rate(lambda: evaluate(grasps, early_rejection=True), count)
        results["fc_only_grasps_per_second"][key] = rate(lambda: ellipsoid_force_closure(grasps), count)
        part = grasps[: max(1, count // 20)]
        results["full_values_grasps_per_second"][key] = rate(lambda: evaluate(part), part.size, repeats=1)
        results["force_closure_share"][key] = float(evaluate(grasps, early_rejection=True).force_closure.mean())
        if sizes["polyhedral"][fingers]:
            poly = polyhedral_seconds(grasps, sizes["polyhedral"][fingers], f"{fingers} contacts", show)
            results["polyhedral_seconds_per_grasp"][key] = poly
            results["speedup_vs_polyhedral"][key] = poly * results["grasps_per_second"][key]
    results["soft"] = {"torsion": SOFT_TORSION, "rows": _soft_rows(obj, sizes, seed, show)}
    results["workloads"] = run_workloads(obj, quick, seed, show)
    results["workload_spread"] = {"grasps_per_second": spread(results["workloads"]),
                                  "fc_only_grasps_per_second": spread(results["workloads"], "fc_only_grasps_per_second")}
    few = _grasps(obj, 4, METHOD_GRASPS[quick], seed + 98)
    results["methods"] = {"grasps": few.size, "contacts": 4, "rows": measure_methods(few, show)}
    results["accurate"] = {"contacts": 4, "sampler": "antipodal", "rows": run_accurate(obj, quick, seed, show)}
    one = _grasps(obj, 4, 1, seed + 99)[0]
    evaluate(one)
    results["single_grasp_us"] = median_seconds(lambda: evaluate(one), repeats=2001, warmup=50) * 1e6
    results["single_grasp_fast_us"] = median_seconds(lambda: evaluate(one, early_rejection=True), repeats=2001,
                                                     warmup=50) * 1e6
    results["single_grasp_verdict_us"] = median_seconds(lambda: ellipsoid_force_closure(one), repeats=2001, warmup=50) * 1e6
    if show:
        print("start-up and streaming (subprocesses) ...", file=sys.stderr)
    results.update(_startup(quick, show))
    out = subprocess.run([sys.executable, "-c", STREAM_CODE.format(total=sizes["stream"], chunk=STREAM_CHUNK)],
                         check=True, capture_output=True, text=True).stdout.split()
    count, closed, seconds, peak = int(out[0]), int(out[1]), float(out[2]), float(out[3])
    results["stream"] = {"grasps": count, "chunk": STREAM_CHUNK, "force_closure": closed, "seconds": seconds,
                         "grasps_per_second_with_generation": count / seconds}
    results["peak_memory_mb"] = peak
    results["machine"] = machine_info()
    return results


def _startup(quick: bool, show: bool) -> dict:
    """Second CLI run, import and bare Python start-up times; the cold start (full runs only)."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    example = os.path.join(root, "examples", "grasps.json")
    cli = (f"from ellipgrasp.cli import main; main(['evaluate', {example!r}])" if os.path.isfile(example) else
           "from ellipgrasp.cli import main; main(['evaluate', '--help'])")
    _subprocess_seconds(cli)  # first run: fills the kernel cache if needed
    out: dict[str, Any] = {"cli_second_run_s": _subprocess_seconds(cli),
           "import_s": min(_subprocess_seconds("import ellipgrasp") for _ in range(3)),
           "python_start_s": min(_subprocess_seconds("pass") for _ in range(3))}
    if not quick:
        if show:
            print("cold start (a fresh process, empty kernel cache) ...", file=sys.stderr)
        out["cold_start"] = cold_start()
    return out


def format_bench(results: dict) -> str:
    """The figures as text tables."""
    rows = []
    for key in results["grasps_per_second"]:
        poly = results["polyhedral_seconds_per_grasp"].get(key)
        speed = results["speedup_vs_polyhedral"].get(key)
        rows.append([key, f"{results['grasps_per_second'][key]:,.0f}", f"{results['fc_only_grasps_per_second'][key]:,.0f}",
                     f"{results['full_values_grasps_per_second'][key]:,.0f}",
                     f"{100 * results['force_closure_share'][key]:.1f} %",
                     format_seconds(poly) if poly else "-", f"{speed:,.0f}" if speed else "-"])
    w = results["workload"]
    m = results["machine"]
    lines = [
        f"workload: {w['object']}, random facet grasps, friction {w['friction']}, max force {w['max_force']} N, "
        f"torque scale {w['torque_scale']:.4g}, paper cone, seed {w['seed']}",
        f"machine: {m['cpu']}, {m['cores']} cores, numpy {m['versions']['numpy']}, python {m['versions']['python']}",
        "",
        text_table(["contacts", "FC + d_min /s", "FC only /s", "all values /s", "FC share", "polyhedral /grasp",
                    "speed-up"], rows),
        "",
        f"soft contacts (torsion {results['soft']['torsion']:g}, the same workload):",
        text_table(["contacts", "FC + d_min /s", "FC only /s", "FC share", "polyhedral /grasp"],
                   [[key, f"{r['grasps_per_second']:,.0f}", f"{r['fc_only_grasps_per_second']:,.0f}",
                     f"{100 * r['force_closure_share']:.1f} %",
                     format_seconds(r["polyhedral_seconds_per_grasp"]) if "polyhedral_seconds_per_grasp" in r else "-"]
                    for key, r in results["soft"]["rows"].items()]),
        "",
        f"single 4-contact grasp: evaluate() {results['single_grasp_us']:.1f} us median (every value of all 16 "
        f"combinations), early_rejection=True {results['single_grasp_fast_us']:.1f} us, verdict only "
        f"{results['single_grasp_verdict_us']:.1f} us",
        f"slower methods, {results['methods']['contacts']}-contact grasps of the same workload:",
        format_methods(results["methods"]["rows"], results["methods"]["grasps"]),
        "",
        "accurate configurations, 4-contact antipodal-style candidates (every option compiled):",
        format_accurate(results["accurate"]["rows"]),
        "",
        f"start-up: import ellipgrasp {results['import_s']:.2f} s (python alone {results['python_start_s']:.2f} s), "
        f"second CLI run {results['cli_second_run_s']:.2f} s",
        _cold_line(results.get("cold_start")),
        f"stream: {results['stream']['grasps']:,} grasps in chunks of {results['stream']['chunk']:,}, "
        f"{results['stream']['seconds']:.1f} s with generation, peak memory {results['peak_memory_mb']:.0f} MB",
        "",
        "planner workloads (antipodal-style candidates and facet grasps; soft: torsion 0.01; every value on a "
        "twentieth of each batch):",
        format_workloads(results["workloads"]),
        "fastest over slowest workload, hard contacts: FC + d_min "
        + ", ".join(f"{k} contacts {v:.2f}x" for k, v in results["workload_spread"]["grasps_per_second"].items())
        + "; FC only " + ", ".join(f"{k} contacts {v:.2f}x"
                                   for k, v in results["workload_spread"]["fc_only_grasps_per_second"].items()),
    ]
    return "\n".join(lines)


def _cold_line(cold: dict | None) -> str:
    if not cold:
        return "cold start: not measured (--quick)"
    return (f"cold start (empty kernel cache): import {cold['import_s']:.1f} s, first evaluate() of one grasp "
            f"{cold['first_evaluate_s']:.1f} s, then the first verdict + d_min batch {cold['first_batch_early_s']:.1f} s "
            "(compiled once per machine; `ellipgrasp warmup` does it ahead of time)")


def bench_json(results: dict) -> str:
    return json.dumps(results, indent=2)
