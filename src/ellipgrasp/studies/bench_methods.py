"""The slower methods in ``ellipgrasp bench``: one 4-contact grasp at a time and in a batch (spread
over the cores), for the sound and exact methods and the polyhedral baseline by hull and by LP, on
the bench's bunny facet grasps."""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from ellipgrasp.choices import Method
from ellipgrasp.evaluation import evaluate
from ellipgrasp.grasp import Grasp
from ellipgrasp.studies.tables import text_table
from ellipgrasp.studies.timing import format_seconds

#: (name, method, options) of each row.
METHODS: tuple[tuple[str, Method, dict[str, Any]], ...] = (
    ("sound", "sound", {}), ("exact", "exact", {}), ("polyhedral, hull", "polyhedral", {}),
    ("polyhedral, LP (no hull)", "polyhedral", {"test": "lp"}))


def measure_methods(grasps: Grasp, show: bool = True) -> dict:
    """Per method: the median seconds of one grasp at a time over ``grasps`` (after one warm-up call),
    and the seconds per grasp of the whole batch in one call."""
    out = {}
    for name, method, options in METHODS:
        if show:
            print(f"{name}, {grasps.size} grasps ...", file=sys.stderr, flush=True)
        evaluate(grasps[0], method, **options)
        single = []
        for i in range(grasps.size):
            start = time.perf_counter()
            evaluate(grasps[i], method, **options)
            single.append(time.perf_counter() - start)
        start = time.perf_counter()
        evaluate(grasps, method, **options)
        batch = (time.perf_counter() - start) / grasps.size
        out[name] = {"single_s": float(np.median(single)), "batch_s_per_grasp": batch}
    return out


def format_methods(rows: dict, count: int) -> str:
    """The slower methods' table."""
    return text_table(["method", "one grasp (median)", f"batch of {count}, per grasp", "batch speed-up"],
                      [[name, format_seconds(r["single_s"]), format_seconds(r["batch_s_per_grasp"]),
                        f"{r['single_s'] / r['batch_s_per_grasp']:.1f}x"] for name, r in rows.items()])


__all__ = ["METHODS", "format_methods", "measure_methods"]
