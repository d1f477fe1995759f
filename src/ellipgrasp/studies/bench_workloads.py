"""The bench's planner workloads: antipodal-style candidates (mostly force closure, what a planner or a
data-set generator scores) and random facet grasps (mostly rejected at the first combination), on the
bunny and the box, cylinder and capsule, 3 to 5 contacts, hard and soft; for each, grasps per second for
verdict + d_min, verdict only and every value, the share of grasps left to the numpy reference, and the
polyhedral method's time per grasp in the same run. Also the cold start: the first calls in a fresh
process with an empty kernel cache."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

from ellipgrasp.evaluation import evaluate
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh import SHAPES, MeshObject, antipodal_grasps, facet_grasps, mesh_object
from ellipgrasp.methods.compiled import COUNTS, reference_share
from ellipgrasp.methods.ellipsoid import ellipsoid_force_closure
from ellipgrasp.studies.paper import SPATIAL_FRICTION, SPATIAL_MAX_FORCE, SPATIAL_SIDES
from ellipgrasp.studies.progress import Progress
from ellipgrasp.studies.tables import text_table
from ellipgrasp.studies.timing import format_seconds, median_seconds

#: Shapes beside the bunny, samplers and contact counts of the workloads.
SHAPE_NAMES = ("box", "cylinder", "capsule")
SAMPLERS = ("antipodal", "facet")
CONTACTS = (3, 4, 5)
#: Grasps per workload (every value: a twentieth) and polyhedral grasps per workload, full and quick.
SIZES: dict[str, dict[str, int]] = {"full": {"grasps": 200_000, "polyhedral": 3},
                                    "quick": {"grasps": 4_000, "polyhedral": 0}}
#: Torsional friction of the soft rows (length units of the objects; gamma mu_tau about 0.01-0.03).
SOFT_TORSION = 0.01


def workload_objects(bunny: MeshObject) -> list[MeshObject]:
    """The bunny (or its stand-in) and the built-in box, cylinder and capsule."""
    return [bunny] + [mesh_object(SHAPES[name](), name) for name in SHAPE_NAMES]


def sample(obj: MeshObject, sampler: str, contacts: int, count: int, seed: int, soft: bool = False) -> Grasp:
    """``count`` grasps of the workload (paper friction and force bound), soft fingers if asked."""
    make = antipodal_grasps if sampler == "antipodal" else facet_grasps
    g = make(obj, contacts, count, SPATIAL_FRICTION, SPATIAL_MAX_FORCE, 0.0, seed)
    return soft_copy(g) if soft else g


def soft_copy(grasps: Grasp) -> Grasp:
    """The same contacts as soft fingers with torsion :data:`SOFT_TORSION`."""
    return Grasp(grasps.points, grasps.normals, grasps.friction, grasps.max_force, grasps.min_force,
                 grasps.torque_scale, grasps.center, contact="soft", torsion=SOFT_TORSION)


def rate(fn, count: int, repeats: int = 3) -> float:
    """Median grasps per second of ``fn()`` over ``repeats`` runs (after one warm-up)."""
    return count / median_seconds(fn, repeats=repeats, warmup=1)


def polyhedral_seconds(grasps: Grasp, count: int, label: str = "", show: bool = False) -> float | None:
    """Mean seconds of the polyhedral baseline on the first ``count`` grasps, one at a time (None if 0)."""
    if count == 0:
        return None
    times = []
    with Progress(f"polyhedral, {label}", count, show) as bar:
        for i in range(count):
            start = time.perf_counter()
            evaluate(grasps[i], "polyhedral", sides=SPATIAL_SIDES)
            times.append(time.perf_counter() - start)
            bar.update()
    return float(np.mean(times))


def measure_workload(obj: MeshObject, sampler: str, contacts: int, sizes: dict[str, int], seed: int,
                     soft: bool = False) -> dict[str, Any]:
    """Every figure of one workload (see the module docstring); rates are medians of three runs."""
    count = sizes["grasps"]
    grasps = sample(obj, sampler, contacts, count, seed, soft)
    part = grasps[: max(1, count // 20)]
    before = dict(COUNTS)
    row: dict[str, Any] = {
        "object": obj.name, "sampler": sampler, "contacts": contacts, "contact": "soft" if soft else "hard",
        "grasps": count,
        "grasps_per_second": rate(lambda: evaluate(grasps, early_rejection=True), count, 3),
        "fc_only_grasps_per_second": rate(lambda: ellipsoid_force_closure(grasps), count, 3),
        "full_values_grasps_per_second": rate(lambda: evaluate(part), part.size, 1),
        "force_closure_share": float(np.mean(ellipsoid_force_closure(grasps))),
        "reference_share": reference_share(before),
        "polyhedral_seconds_per_grasp": polyhedral_seconds(grasps, sizes["polyhedral"]),
    }
    poly = row["polyhedral_seconds_per_grasp"]
    row["speedup_vs_polyhedral"] = poly * row["grasps_per_second"] if poly else None
    return row


def run_workloads(bunny: MeshObject, quick: bool, seed: int, show: bool) -> list[dict[str, Any]]:
    """Every workload: hard contacts for every object, sampler and contact count; soft 4-contact
    antipodal rows for every object."""
    sizes = SIZES["quick" if quick else "full"]
    rows = []
    for obj in workload_objects(bunny):
        for sampler in SAMPLERS:
            for contacts in CONTACTS:
                if show:
                    print(f"workload: {obj.name}, {sampler}, {contacts} contacts ...", file=sys.stderr, flush=True)
                rows.append(measure_workload(obj, sampler, contacts, sizes, seed + contacts))
        rows.append(measure_workload(obj, "antipodal", 4, sizes, seed + 40, soft=True))
    return rows


def spread(rows: list[dict[str, Any]], key: str = "grasps_per_second") -> dict[str, float]:
    """Per contact count (hard contacts): the fastest workload's rate over the slowest's."""
    out = {}
    for contacts in CONTACTS:
        rates = [r[key] for r in rows if r["contacts"] == contacts and r["contact"] == "hard"]
        if rates:
            out[str(contacts)] = max(rates) / min(rates)
    return out


def format_workloads(rows: list[dict[str, Any]]) -> str:
    """The workloads as one text table."""
    table = []
    for r in rows:
        poly = r["polyhedral_seconds_per_grasp"]
        table.append([r["object"].split(" ")[0], r["sampler"], f"{r['contacts']}{' soft' if r['contact'] == 'soft' else ''}",
                      f"{100 * r['force_closure_share']:.0f} %", f"{r['grasps_per_second']:,.0f}",
                      f"{r['fc_only_grasps_per_second']:,.0f}", f"{r['full_values_grasps_per_second']:,.0f}",
                      f"{100 * r['reference_share']:.3f} %", format_seconds(poly) if poly else "-",
                      f"{r['speedup_vs_polyhedral']:,.0f}" if poly else "-"])
    return text_table(["object", "grasps", "contacts", "FC", "FC + d_min /s", "FC only /s", "all values /s",
                       "to reference", "polyhedral /grasp", "speed-up"], table)


COLD_CODE = """
import time
start = time.perf_counter()
import ellipgrasp
from ellipgrasp.testing import random_grasps
imported = time.perf_counter()
ellipgrasp.evaluate(random_grasps(1, 4, seed=0))
first = time.perf_counter()
ellipgrasp.evaluate(random_grasps(2000, 4, seed=1), early_rejection=True)
batch = time.perf_counter()
print(imported - start, first - imported, batch - first)
"""


def cold_start() -> dict[str, float]:
    """A fresh process with an empty kernel cache: import, the first evaluate() of one grasp (every
    value), then the first verdict + d_min batch (which compiles the lane kernels)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", COLD_CODE], check=True, capture_output=True, text=True,
                             env=env).stdout.split()
    return {"import_s": float(out[0]), "first_evaluate_s": float(out[1]), "first_batch_early_s": float(out[2])}
