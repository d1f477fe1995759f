"""The bridge to the compiled kernels (``_kernels``, numba): the flat arrays they read, their results
with the grasps they flag handed to the numpy reference, and the planner's screening scores."""

from __future__ import annotations

import numpy as np

from ellipgrasp.choices import Space, Weights
from ellipgrasp.cones import EllipsoidCone, resolve_cone
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods import _kernels
from ellipgrasp.methods.gws import CHUNK_ENTRIES, combinations, contact_terms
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
        _redo(res, per, grasp.reshape(-1), cone, space, combos, early, "uniform")
    return res, per


def _redo(res: np.ndarray, per: np.ndarray, flat: Grasp, cone: EllipsoidCone, space: Space, combos: np.ndarray,
          early: bool, weights: Weights) -> None:
    """The grasps with status 1 (the last row of res) recomputed by the numpy reference, in place."""
    redo = np.flatnonzero(res[-1] == 1.0)
    ref_per = reference_arrays(flat[redo], cone, space, "exact", combos, weights)
    ref = summarise(ref_per, flat.contact_count, early)
    for row, key in enumerate(FULL_ROWS[:2] if early else FULL_ROWS):
        res[row, redo] = ref[key]
    if not early:
        for row, key in enumerate(PER_ROWS):
            per[row, redo] = ref_per[key]


def weighted_arrays(grasp: Grasp, cone: EllipsoidCone, space: Space, combos: np.ndarray, early: bool):
    """:func:`compiled_arrays` for ``weights="optimal"``: each combination's weights by the compiled
    Newton iteration (``_kernels.weights``), then the combination as a grasp of its own whose
    contact shapes are ``M_i / (m beta_i)``: its Eq. 13 ellipsoid at level m is the optimal-weight
    ellipsoid (``sum_i M_i / beta_i`` at level 1), so the kernels' measures are that ellipsoid's and
    e = m phi, as the reference reports. Grasps the kernels flag go to the reference."""
    from ellipgrasp.methods._kernels.scalings import compiled_weights

    flat = grasp.reshape(-1)
    B, m, J = flat.size, grasp.contact_count, len(combos)
    centers, shapes = contact_terms(flat, cone, space)
    D = centers.shape[-1]
    res, per = np.empty((3 if early else 6, B)), np.empty((4, B, J))
    chunk = max(1, CHUNK_ENTRIES // (J * m * D * D))
    one = np.zeros((1, m), dtype=np.intp)
    for start in range(0, B, chunk):
        part = slice(start, min(B, start + chunk))
        b = part.stop - part.start
        C, M = centers[part][:, np.arange(m), combos], shapes[part][:, np.arange(m), combos]  # (b, J, m, D(, D))
        beta = compiled_weights(M, C.sum(axis=2))[0]  # (b, J, m)
        M = M / (m * beta)[..., None, None]
        sub, sub_per, _ = _kernels.run(one, _kernels.SUMMARY if early else _kernels.FULL,
                                       centers=C.reshape(b * J, m, 1, D), shapes=M.reshape(b * J, m, 1, D, D))
        res[:, part] = _combined(sub.reshape(len(sub), b, J), early)
        if not early:
            per[:, part] = sub_per.reshape(4, b, J)
    flagged = int(np.count_nonzero(res[-1] == 1.0))
    count_deferred(B, flagged)
    if flagged:
        _redo(res, per, flat, cone, space, combos, early, "optimal")
    return res, per


def _combined(sub: np.ndarray, early: bool) -> np.ndarray:
    """Per-grasp rows from its J one-combination grasps' rows sub (rows, b, J): force closure where
    every combination is; FULL: the minima; SUMMARY: d_min, or the margin of the first failing
    combination; status 1 where any combination has it."""
    fc = np.all(sub[0] == 1.0, axis=1)
    status = np.any(sub[-1] == 1.0, axis=1)
    if early:
        first = np.argmax(sub[0] != 1.0, axis=1)
        quality = np.where(fc, sub[1].min(axis=1), sub[1][np.arange(len(first)), first])
        return np.stack([fc, quality, status]).astype(np.float64)
    d1, d2, distance = sub[2].min(axis=1), sub[3].min(axis=1), sub[4].min(axis=1)
    return np.stack([fc, np.minimum(d1, d2), d1, d2, distance, status]).astype(np.float64)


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
        out = summarise(reference_arrays(grasp, cone, "wrench", "exact", combinations(m, cone.count), "uniform"),
                        m, True)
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
