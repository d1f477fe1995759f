"""The accurate configurations in ``ellipgrasp bench``: the paper's model beside the options that go
beyond it (optimal weights, per-contact scalings, refinement on the true cones, the sound method), on
4-contact antipodal-style candidates of the bunny and the box: grasps per second in one batch and the
median time of one grasp, every option in the kernels."""

from __future__ import annotations

import sys
from typing import Any

from ellipgrasp.choices import Method
from ellipgrasp.evaluation import evaluate
from ellipgrasp.mesh import SHAPES, MeshObject, mesh_object
from ellipgrasp.studies.bench_workloads import rate, sample
from ellipgrasp.studies.tables import text_table
from ellipgrasp.studies.timing import format_seconds, median_seconds

#: (name, method, options) of each row; the 99 % configuration is the accuracy study's best verdict.
CONFIGURATIONS: tuple[tuple[str, Method, dict[str, Any]], ...] = (
    ("paper model", "ellipsoid", {}),
    ("single, optimal weights", "ellipsoid", {"cone": "single", "weights": "optimal"}),
    ("99 % configuration (single, optimal weights, scaled)", "ellipsoid",
     {"cone": "single", "weights": "optimal", "scaling": True}),
    ("paper model, refined quality", "ellipsoid", {"refine": True}),
    ("99 % configuration, refined", "ellipsoid", {"cone": "single", "weights": "optimal", "scaling": True,
                                                 "refine": True}),
    ("sound", "sound", {}),
)
#: Grasps per batch and single-grasp repeats, full and quick.
SIZES = {"full": {"grasps": 2_000, "repeats": 21}, "quick": {"grasps": 100, "repeats": 3}}


def accurate_objects(bunny: MeshObject) -> list[MeshObject]:
    """The bunny (or its stand-in) and the built-in box."""
    return [bunny, mesh_object(SHAPES["box"](), "box")]


def run_accurate(bunny: MeshObject, quick: bool, seed: int, show: bool = True) -> list[dict]:
    """One row per object and configuration: batch grasps per second and one grasp's median seconds."""
    size = SIZES["quick" if quick else "full"]
    rows = []
    for obj in accurate_objects(bunny):
        grasps = sample(obj, "antipodal", 4, size["grasps"], seed + 11)
        one = grasps[0]
        for name, method, options in CONFIGURATIONS:
            if show:
                print(f"{obj.name}: {name}, {grasps.size} grasps ...", file=sys.stderr, flush=True)
            evaluate(grasps[:2], method, **options)  # compile or load
            rows.append({"object": obj.name, "configuration": name, "method": method, "options": options,
                         "grasps": grasps.size,
                         "grasps_per_second": rate(lambda: evaluate(grasps, method, **options), grasps.size,
                                                   repeats=1),
                         "single_s": median_seconds(lambda: evaluate(one, method, **options),
                                                    repeats=size["repeats"], warmup=1)})
    return rows


def format_accurate(rows: list[dict]) -> str:
    """The accurate configurations' table."""
    return text_table(["object", "configuration", "batch grasps/s", "one grasp (median)"],
                      [[r["object"], r["configuration"], f"{r['grasps_per_second']:,.0f}", format_seconds(r["single_s"])]
                       for r in rows])


__all__ = ["CONFIGURATIONS", "format_accurate", "run_accurate"]
