"""The 3-D study on the Stanford bunny (Table I, Figs. 10-11).

Paper settings: friction 0.5, maximum normal force 5 N, contacts at the centroids of randomly
chosen facets with inward normals; the polyhedral reference is the 6-sided L-infinity GWS (qhull).
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from scipy.stats import pearsonr, spearmanr

from ellipgrasp.evaluation import evaluate
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh import MeshObject, facet_grasps
from ellipgrasp.methods.ellipsoid import ellipsoid_force_closure
from ellipgrasp.methods.polyhedral import gws_points, hull_epsilon, lp_force_closure, wrench_vertices
from ellipgrasp.studies.paper import SPATIAL_FRICTION, SPATIAL_MAX_FORCE, SPATIAL_SIDES
from ellipgrasp.studies.progress import Progress
from ellipgrasp.studies.timing import median_seconds

#: The paper's Table I and section IV-B figures.
PAPER: dict[str, Any] = {
    "polyhedral_seconds": {"3": 0.1948, "4": 2.0704},
    "ellipsoid_seconds": {"3": 0.0020, "4": 0.0046},
    "quick_rejection_seconds": 0.00043,
    "agreement": 0.90,
    "correlation": 0.96,
    "machine": "Intel Xeon 2.32 GHz, 3.2 GB",
}


#: A grasp is "clearly outside" when its first inequality fails by this factor: e_0 > factor * m.
QUICK_REJECTION_FACTOR = 1.25


def study_grasps(obj: MeshObject, fingers: int, count: int, seed: int) -> Grasp:
    """Random facet grasps with the paper's friction and force bound."""
    return facet_grasps(obj, fingers, count, SPATIAL_FRICTION, SPATIAL_MAX_FORCE, 0.0, seed)


def time_table(obj: MeshObject, grasps: int = 30, seed: int = 0, show: bool = True) -> dict:
    """Table I: mean seconds per grasp, one grasp at a time, both methods, in the same run.

    ``ellipsoid`` times :func:`evaluate` (every combination, force closure, d1, d2, d_min and the
    exact distance); ``ellipsoid_verdict`` the quadratic inequalities alone; ``quick_rejection``
    the verdict on grasps whose first inequality fails clearly (``e_0 > 1.25 m``: the origin lies
    well outside the first GWS ellipsoid, so one inequality decides).
    """
    rows = {}
    for fingers in (3, 4):
        batch = study_grasps(obj, fingers, grasps, seed + fingers)
        poly, ell, verdict = [], [], []
        with Progress(f"Table I, {fingers} contacts", grasps, show) as bar:
            for i in range(grasps):
                one = batch[i]
                poly.append(median_seconds(lambda: evaluate(one, "polyhedral", sides=SPATIAL_SIDES), repeats=1, warmup=0))
                ell.append(median_seconds(lambda: evaluate(one), repeats=5))
                verdict.append(median_seconds(lambda: ellipsoid_force_closure(one), repeats=5))
                bar.update()
        rows[str(fingers)] = {
            "grasps": grasps,
            "polyhedral_seconds": float(np.mean(poly)),
            "ellipsoid_seconds": float(np.mean(ell)),
            "ellipsoid_verdict_seconds": float(np.mean(verdict)),
            "ratio": float(np.mean(poly) / np.mean(ell)),
            "hull_points": (SPATIAL_SIDES + 1) ** fingers,
        }
    # quick rejection: 4-contact grasps whose first combination already fails clearly
    pool = study_grasps(obj, 4, 400, seed + 100)
    first_e = evaluate(pool).combination_e[:, 0]
    outside = np.flatnonzero(first_e > QUICK_REJECTION_FACTOR * 4)[:grasps]
    times = [median_seconds(lambda: ellipsoid_force_closure(pool[int(i)]), repeats=5) for i in outside]
    return {
        "rows": rows,
        "quick_rejection_seconds": float(np.mean(times)) if times else None,
        "quick_rejection_grasps": int(len(outside)),
        "quick_rejection_rule": f"e_0 > {QUICK_REJECTION_FACTOR} m",
        "paper": PAPER,
    }


def _lp_verdict(vertices: np.ndarray) -> bool:
    return lp_force_closure(list(vertices))


def _epsilon(vertices: np.ndarray) -> float:
    return hull_epsilon(gws_points(vertices, "linf"))


def _parallel(fn, items, label: str, show: bool, workers: int) -> list:
    results = []
    with Progress(label, len(items), show) as bar:
        if workers <= 1:
            for item in items:
                results.append(fn(item))
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=workers) as executor:
                for value in executor.map(fn, items, chunksize=1):
                    results.append(value)
                    bar.update()
    return results


def agreement_and_correlation(obj: MeshObject, grasps: int = 1000, hull_grasps: int | None = None, seed: int = 0,
                              show: bool = True, workers: int | None = None, zero_checks: int = 10) -> dict:
    """Verdict agreement and quality correlation over ``grasps`` random 4-contact grasps.

    Polyhedral verdicts come from the exact LP test of the 6-sided L-infinity model. With a zero
    minimum force the polyhedral GWS always holds the zero wrench, so a grasp that is not force
    closure has epsilon exactly 0; only the force-closure ones (the first ``hull_grasps`` of them,
    all by default) need the 6-D hull of 2401 points for their epsilon. ``zero_checks`` grasps
    that are not force closure are hulled too, to confirm their epsilon of 0.
    """
    workers = workers or min(2, os.cpu_count() or 1)
    batch = study_grasps(obj, 4, grasps, seed + 1000)
    ev = evaluate(batch)
    vertices = wrench_vertices(batch, SPATIAL_SIDES)
    poly_fc = np.array(_parallel(_lp_verdict, list(vertices), "agreement (LP verdicts)", show, workers), dtype=bool)
    ell_fc = ev.force_closure
    confusion = {
        "both": int(np.sum(ell_fc & poly_fc)),
        "neither": int(np.sum(~ell_fc & ~poly_fc)),
        "ellipsoid_only": int(np.sum(ell_fc & ~poly_fc)),
        "polyhedral_only": int(np.sum(~ell_fc & poly_fc)),
    }
    hulled = np.flatnonzero(poly_fc)[:hull_grasps]
    checked = np.flatnonzero(~poly_fc)[:zero_checks]
    todo = np.concatenate([hulled, checked])
    values = _parallel(_epsilon, list(vertices[todo]), "correlation (qhull epsilon)", show, workers)
    eps = np.where(poly_fc, np.nan, 0.0)
    eps[todo] = values
    known = np.isfinite(eps)
    d_min = ev.quality
    both = ell_fc & poly_fc & known

    def corr(x, y):
        if len(x) < 3 or np.std(x) == 0 or np.std(y) == 0:
            return None
        return float(pearsonr(x, y)[0])

    disagreeing = ell_fc != poly_fc
    return {
        "grasps": grasps,
        "agreement": float(np.mean(~disagreeing)),
        "confusion": confusion,
        "hulls": int(len(todo)),
        "hull_equals_lp": int(np.sum((eps[todo] > 0) == poly_fc[todo])),
        "zero_checks": int(len(checked)),
        "correlation_both_fc": corr(d_min[both], eps[both]),
        "spearman_both_fc": float(spearmanr(d_min[both], eps[both])[0]) if both.sum() > 2 else None,
        "correlation_all": corr(d_min[known], eps[known]),
        "correlation_all_clipped": corr(np.maximum(d_min[known], 0.0), eps[known]),
        "both_fc_pairs": int(both.sum()),
        "known_pairs": int(known.sum()),
        "disagreeing_median_abs_d_min": float(np.median(np.abs(d_min[disagreeing]))) if disagreeing.any() else None,
        "agreeing_fc_median_d_min": float(np.median(d_min[ell_fc & poly_fc])) if (ell_fc & poly_fc).any() else None,
        "values": {
            "d_min": d_min.tolist(),
            "epsilon": [None if not np.isfinite(x) else float(x) for x in eps],
            "ellipsoid_fc": ell_fc.tolist(),
            "polyhedral_fc": poly_fc.tolist(),
        },
        "_batch": batch,
    }
