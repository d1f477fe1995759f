"""The numpy reference of the ellipsoid method: every combination's measures by eigen-decomposition, and
the per-grasp verdict and minima. The compiled kernels are checked against it and defer to it."""

from __future__ import annotations

import numpy as np

from ellipgrasp.choices import Confocal, Space, Weights
from ellipgrasp.cones import EllipsoidCone
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods._measures import measures
from ellipgrasp.methods.gws import CHUNK_ENTRIES, contact_terms, weighted_ellipsoids


def reference_arrays(flat_grasp: Grasp, cone: EllipsoidCone, space: Space, confocal: Confocal, combos: np.ndarray,
                      weights: Weights) -> dict:
    """Per-combination e, d1, d2, distance (B, J) and flat (B, J) by eigen-decomposition (numpy).

    weights ``"optimal"``: each combination's ellipsoid is the optimal-weight outer ellipsoid of its
    Minkowski sum (level 1, e = phi); ``"uniform"``: the paper's Eq. 13 (level m).
    """
    m = flat_grasp.contact_count
    J = len(combos)
    B = flat_grasp.size
    centers, shapes = contact_terms(flat_grasp, cone, space)
    D = centers.shape[-1]
    chunk = max(1, CHUNK_ENTRIES // (J * D * D * (m if weights == "optimal" else 1)))
    keys = ("e", "d1", "d2", "distance", "flat", "margin")
    out = {key: np.empty((B, J), dtype=bool if key == "flat" else np.float64) for key in keys}
    for start in range(0, B, chunk):
        part = slice(start, min(B, start + chunk))
        c, A_inv, level = weighted_ellipsoids(centers[part], shapes[part], combos, weights)
        for key, value in zip(keys, measures(A_inv, c, level, confocal)):
            out[key][part] = value
        if weights == "optimal":
            out["e"][part] *= m  # m phi: inside exactly when below m, as the paper's e
    return out


def summarise(per: dict, m: int, early: bool) -> dict:
    """(B,) verdict and minima from per-combination arrays.

    early: the verdict and d_min only, a rejected grasp getting the rejection margin of its first
    failing combination (what the compiled kernel's summary mode returns).
    """
    fails = (per["e"] >= m) | per["flat"]
    verdict = ~np.any(fails, axis=-1)
    d_min = np.minimum(per["d1"], per["d2"]).min(axis=-1)
    if early:
        first = np.argmax(fails, axis=-1)
        margin = np.take_along_axis(per["margin"], first[:, None], axis=-1)[:, 0]
        return {"force_closure": verdict, "d_min": np.where(verdict, d_min, margin)}
    return {"force_closure": verdict, "d1": per["d1"].min(axis=-1), "d2": per["d2"].min(axis=-1), "d_min": d_min,
            "distance": per["distance"].min(axis=-1)}
