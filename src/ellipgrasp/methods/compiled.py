"""The bridge to the compiled kernels (``_kernels``, numba): the flat arrays they read, their results
with the grasps they flag handed to the numpy reference, and the planner's screening scores."""

from __future__ import annotations

import numpy as np

from ellipgrasp.choices import Space
from ellipgrasp.cones import EllipsoidCone, resolve_cone
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods import _kernels
from ellipgrasp.methods.gws import combinations, contact_terms
from ellipgrasp.methods.reference import reference_arrays, summarise

#: Cone models the spatial kernel builds itself (others pass their terms in).
KERNEL_MODELS = ("paper", "single", "custom")


#: Rows of the compiled kernel's FULL result and per-combination result.
FULL_ROWS = ("force_closure", "d_min", "d1", "d2", "distance")


PER_ROWS = ("e", "d1", "d2", "distance")


#: Grasps the compiled kernels evaluated and the ones among them they could not settle (nearly singular
#: matrices, unsettled roots: the numpy reference recomputes them, or the planner's screening scores
#: them NaN), counted since the process started (``ellipgrasp bench`` reports the share;
#: :func:`reference_share` reads it).
COUNTS = {"grasps": 0, "deferred": 0}


def count_deferred(grasps: int, deferred: int) -> None:
    """Add one kernel run's grasps and deferred grasps to :data:`COUNTS`."""
    COUNTS["grasps"] += int(grasps)
    COUNTS["deferred"] += int(deferred)


def reference_share(since: dict | None = None) -> float:
    """Share of the kernels' grasps left to the numpy reference since ``since`` (a copy of
    :data:`COUNTS` taken earlier; None: since the process started)."""
    grasps = COUNTS["grasps"] - (since["grasps"] if since else 0)
    deferred = COUNTS["deferred"] - (since["deferred"] if since else 0)
    return deferred / grasps if grasps else 0.0


FLAT_NAMES = ("points", "normals", "center", "torque_scale", "friction", "max_force", "min_force", "torsion")


def flat_arrays(grasp: Grasp) -> tuple:
    """The arrays the spatial kernel reads (points, normals, center, torque_scale, friction,
    max_force, min_force, torsion), as views with one flat batch axis (cheaper than Grasp.reshape)."""
    lead = len(grasp.batch_shape)
    if lead == 0:
        return (grasp.points[None], grasp.normals[None], grasp.center[None], grasp.torque_scale[None],
                grasp.friction[None], grasp.max_force[None], grasp.min_force[None], grasp.torsion[None])
    views = []
    for name in FLAT_NAMES:
        value = getattr(grasp, name)
        value = value.reshape((-1,) + value.shape[lead:])
        if not value.flags.c_contiguous:  # one layout, one compiled kernel signature
            value = np.ascontiguousarray(value)
            value.setflags(write=False)
        views.append(value)
    return tuple(views)


def kernel_inputs(grasp: Grasp, cone: EllipsoidCone, space: Space) -> dict:
    """Spatial wrench space: the kernel builds the terms itself; otherwise they are passed in."""
    if space == "wrench" and grasp.dim == 3 and cone.name in KERNEL_MODELS:
        return {"arrays": flat_arrays(grasp), "cone": cone}
    centers, shapes = contact_terms(grasp.reshape(-1), cone, space)
    return {"centers": centers, "shapes": shapes}


def compiled_arrays(grasp: Grasp, cone: EllipsoidCone, space: Space, combos: np.ndarray, early: bool):
    """The compiled kernel's results, rows first: res (3, B) [fc, d_min, status] when early, else
    (6, B) [fc, d_min, d1, d2, distance, status] and per (4, B, J) [e, d1, d2, distance]."""
    res, per, flagged = _kernels.run(combos, _kernels.SUMMARY if early else _kernels.FULL,
                                     **kernel_inputs(grasp, cone, space))
    count_deferred(res.shape[1], flagged)
    if flagged:  # (nearly) singular matrices or unsettled roots: the reference decides
        redo = np.flatnonzero(res[-1] == 1.0)
        ref_per = reference_arrays(grasp.reshape(-1)[redo], cone, space, "exact", combos)
        ref = summarise(ref_per, grasp.contact_count, early)
        for row, key in enumerate(FULL_ROWS[:2] if early else FULL_ROWS):
            res[row, redo] = ref[key]
        if not early:
            for row, key in enumerate(PER_ROWS):
                per[row, redo] = ref_per[key]
    return res, per


def screening_scores(points: np.ndarray, normals: np.ndarray, center: np.ndarray, torque_scale: float,
                     friction: float, max_force: float, cone="paper",
                     floor: float = -np.inf) -> tuple[np.ndarray, np.ndarray]:
    """Early-rejection scores for a search loop: (B,) quality and (B,) verdicts as
    ``evaluate_ellipsoid(grasp, cone, early_rejection=True)`` gives them for the spatial grasps
    ``points``, ``normals`` (B, m, 3) sharing one reference point ``center`` (3,), torque scale,
    friction and max force (no min force), without the Grasp checks (the caller guarantees unit
    normals and finite values). Where the compiled kernel would defer a grasp to the numpy
    reference (nearly singular matrices, roots at a pole: about 1 in 1,000 planner candidates,
    each costing milliseconds) its quality is NaN and its verdict False instead.

    ``floor``: a force-closure grasp whose d_min is certainly below it (its smallest d1 is) gets
    that d1, an upper bound in [d_min, floor), without the d2 roots (about four fifths of the
    cost); every quality at or above the floor is the exact d_min. A search that keeps only grasps
    above a floor loses nothing.
    """
    cone = resolve_cone(cone)
    B, m = points.shape[:2]
    if cone.name not in KERNEL_MODELS:  # the kernels take this model's terms from the reference
        grasp = Grasp(points, normals, friction, max_force, 0.0, torque_scale, center)
        out = summarise(reference_arrays(grasp, cone, "wrench", "exact", combinations(m, cone.count)), m, True)
        return np.asarray(out["d_min"], dtype=np.float64), np.asarray(out["force_closure"])

    def frozen(array):
        array = np.ascontiguousarray(array, dtype=np.float64)
        array.setflags(write=False)
        return array

    per_contact = np.empty((3, B, m))
    per_contact[0], per_contact[1], per_contact[2] = friction, max_force, 0.0
    arrays = (frozen(points), frozen(normals), frozen(np.broadcast_to(center, (B, 3))),
              frozen(np.full(B, torque_scale)), frozen(per_contact[0]), frozen(per_contact[1]),
              frozen(per_contact[2]), frozen(per_contact[2]))  # no min force, hard contacts (torsion 0)
    res, _, flagged = _kernels.run(combinations(m, cone.count), _kernels.SUMMARY, arrays=arrays, cone=cone,
                                   floor=floor)
    count_deferred(B, flagged)
    quality, verdict = res[1], res[0] == 1.0
    if flagged:
        deferred = res[2] == 1.0
        quality[deferred], verdict[deferred] = np.nan, False
    return quality, verdict
