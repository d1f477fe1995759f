"""The paper's method: ellipsoidal friction cones and their grasp wrench space (Eqs. 4-32).

A combination j picks one cone ellipsoid per contact; its GWS ellipsoid (Eqs. 13, 21, see ``gws``) is

    (w - c_j)^T A_j (w - c_j) <= m,   c_j = sum_i c_{i,k_i},   A_j^-1 = sum_i M_{i,k_i}

and the GWS is the common set of all k^m of them (Eq. 22). Force closure: ``e_j = c_j^T A_j c_j < m``
for every j. Quality: d_min (Eq. 32) of d1 (homothetic, Eqs. 24-27) and d2 (confocal, Eqs. 28-31); also
the exact Euclidean distance to each boundary. Measures: ``_measures`` (numpy) and ``_kernels``
(compiled); formulas: docs/method.md.
"""

from __future__ import annotations

import numpy as np

from ellipgrasp._validate import require_bool, require_choice
from ellipgrasp.choices import (
    CONFOCAL_ROOTS,
    KERNELS,
    PRESETS,
    SPACES,
    WEIGHTS,
    Confocal,
    Kernel,
    Preset,
    Space,
    Weights,
)
from ellipgrasp.cones import EllipsoidCone, resolve_cone
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods import _kernels
from ellipgrasp.methods._measures import eigen_terms
from ellipgrasp.methods._scaling import search_scalings
from ellipgrasp.methods._weights import SEARCH_ITERATIONS, optimal_weights, solve_symmetric
from ellipgrasp.methods.compiled import PER_ROWS, compiled_arrays, count_deferred, kernel_inputs, weighted_arrays
from ellipgrasp.methods.gws import CHUNK_ENTRIES, combinations, contact_terms, gws_ellipsoids, weighted_ellipsoids
from ellipgrasp.methods.reference import reference_arrays, summarise
from ellipgrasp.methods.support_refine import refine_on_cones, weakest_directions
from ellipgrasp.result import Evaluation
from ellipgrasp.units import unit_free


def ellipsoid_force_closure(grasp: Grasp, cone="paper", space: Space = "wrench", kernel: Kernel = "auto") -> np.ndarray:
    """Force-closure verdicts by the quadratic inequalities alone, with early rejection.

    Combinations are tested one at a time; a grasp leaves at its first failed inequality
    ``e_j < m``, so a clearly failing grasp costs one 6x6 factorisation.

    Returns
    -------
    (...) bool array.
    """
    if not isinstance(grasp, Grasp):
        raise ValueError(f"grasp must be an ellipgrasp.Grasp; got {type(grasp).__name__}.")
    require_choice(space, "space", SPACES)
    require_choice(kernel, "kernel", KERNELS)
    cone = resolve_cone(cone)
    flat_grasp = grasp.reshape(-1)
    m = grasp.contact_count
    combos = combinations(m, cone.count)
    if _use_numba(kernel, "exact"):
        res, _, flagged = _kernels.run(combos, _kernels.VERDICT, **kernel_inputs(grasp, cone, space))
        count_deferred(res.shape[1], flagged)
        verdict = res[0] == 1.0
        if flagged:
            redo = np.flatnonzero(res[2] == 1.0)
            verdict[redo] = summarise(reference_arrays(flat_grasp[redo], cone, space, "exact", combos, "uniform"),
                                       m, True)["force_closure"]
        return verdict.reshape(grasp.batch_shape)
    centers, shapes = contact_terms(flat_grasp, cone, space)  # (B, m, k, D), (B, m, k, D, D)
    alive = np.arange(flat_grasp.size)
    idx = np.arange(m)
    for row in combos:
        if alive.size == 0:
            break
        c = centers[alive[:, None], idx, row, :].sum(axis=-2)
        A_inv = shapes[alive[:, None], idx, row, :, :].sum(axis=-3)
        _, lam, g, flat, g_null2, _ = eigen_terms(A_inv, c)
        alive = alive[~flat & (np.sum(lam * g * g, axis=-1) < m)]
    verdict = np.zeros(flat_grasp.size, dtype=bool)
    verdict[alive] = True
    return verdict.reshape(grasp.batch_shape)


def best_scalings(grasp: Grasp, cone, space: Space = "wrench", weights: Weights = "uniform", rounds: int = 8,
                  kernel: Kernel = "auto") -> np.ndarray:
    """Per-contact scalings t in (0, 1] of the cone model that bring the origin deepest inside.

    The objective is the worst combination's ``e_j / m`` (uniform weights) or ``phi_j`` (optimal
    weights) with contact i's ellipsoids scaled by t_i (centre t_i c, shape t_i^2 M); the origin is
    inside every combination where it is below 1. ``kernel``: ``"auto"`` / ``"numba"`` (compiled,
    ``_kernels.scalings``) or ``"numpy"`` (the reference). Returns (..., m).
    """
    cone = resolve_cone(cone)
    flat = grasp.reshape(-1)
    m = flat.contact_count
    combos = combinations(m, cone.count)
    centers, shapes = contact_terms(flat, cone, space)
    # a scaled max force stays above min_force (by a relative 1e-6, so the scaled model is a valid cone)
    lowest = np.minimum(1.0, flat.min_force / flat.max_force * (1.0 + 1e-6))
    if kernel != "numpy":
        from ellipgrasp.methods._kernels import scalings

        kind = scalings.OPTIMAL if weights == "optimal" else scalings.UNIFORM
        t = scalings.compiled_scalings(kind, centers, shapes, shapes, lowest, np.zeros(flat.size, dtype=bool),
                                       rounds, combos)
        return t.reshape(grasp.batch_shape + (m,))
    D = centers.shape[-1]
    chunk = max(1, CHUNK_ENTRIES // (len(combos) * m * D * D))
    t = np.empty((flat.size, m))
    for start in range(0, flat.size, chunk):
        part = slice(start, min(flat.size, start + chunk))
        t[part] = _scalings_chunk(centers[part], shapes[part], combos, weights, rounds, lowest[part])
    return t.reshape(grasp.batch_shape + (m,))


def _scalings_chunk(centers, shapes, combos, weights, rounds, lowest):
    """:func:`best_scalings` for one chunk of flat grasps: centres (B, m, k, D), shapes (B, m, k, D, D)."""
    m = combos.shape[1]
    idx = np.arange(m)
    C, M = centers[:, idx, combos], shapes[:, idx, combos]  # (B, J, m, D), (B, J, m, D, D)

    def objective(t):
        c = np.einsum("bm,bjmD->bjD", t, C)
        Mt = M * (t * t)[:, None, :, None, None]
        if weights == "optimal":
            return optimal_weights(Mt, c, iterations=SEARCH_ITERATIONS)[1].max(axis=1)
        x = solve_symmetric(Mt.sum(axis=2), c)
        return (np.einsum("bjD,bjD->bj", c, x) / m).max(axis=1)

    return search_scalings(objective, len(centers), m, rounds, lowest)


def _refined(original: Grasp, model: Grasp, cone: EllipsoidCone, space: Space, combos: np.ndarray, weights: str,
             force_closure: np.ndarray, kernel: Kernel):
    """Quality on the true cones of ``original`` from the weakest directions of ``model``'s GWS
    ellipsoids (support_refine), for the grasps the ellipsoid verdict accepts.

    Returns (B,) value (NaN where not accepted), (B, D) direction (NaN likewise), (B,) bool
    still possible (False where a direction with h <= 0 was found).
    """
    flat_model, flat_original = model.reshape(-1), original.reshape(-1)
    accepted = np.flatnonzero(np.reshape(force_closure, -1))
    centers, shapes = contact_terms(flat_model[accepted], cone, space)
    D = centers.shape[-1]
    value = np.full(flat_model.size, np.nan)
    direction = np.full((flat_model.size, D), np.nan)
    possible = np.ones(flat_model.size, dtype=bool)
    chunk = max(1, CHUNK_ENTRIES // (len(combos) * D * D * combos.shape[1]))
    for start in range(0, len(accepted), chunk):
        rows = accepted[start:start + chunk]
        part = slice(start, start + len(rows))
        c, A_inv, level = weighted_ellipsoids(centers[part], shapes[part], combos, weights, kernel)
        v, u, ok = refine_on_cones(flat_original[rows], weakest_directions(A_inv, c, level), space, kernel=kernel)
        value[rows], direction[rows], possible[rows] = v, u, ok
    return value, direction, possible


#: Named option sets: the paper's model, and the model that agrees best with the exact circular cones
#: (docs/accuracy.md: 98-99 % verdicts, no false positive, quality correlation 0.98-0.995 with the
#: exact epsilon, at about 1 ms a grasp). No configuration within twice the paper model's time
#: reached 98 % agreement, so there is no "fast" one.
PRESETS_OPTIONS: dict[str, dict] = {
    "paper": {"cone": "paper", "weights": "uniform", "scaling": False, "refine": False},
    "accurate": {"cone": "single", "weights": "optimal", "scaling": True, "refine": True},
}


def _preset_options(preset, cone, weights, scaling, refine) -> tuple:
    """(cone, weights, scaling, refine) of a preset; the options as given without one."""
    if preset is None:
        return cone, weights, scaling, refine
    require_choice(preset, "preset", PRESETS)
    if not (isinstance(cone, str) and cone == "paper") or weights != "uniform" or scaling is not False \
            or refine is not False:
        raise ValueError(f"preset {preset!r} sets cone, weights, scaling and refine; give either preset or those "
                         f"options.")
    chosen = PRESETS_OPTIONS[preset]
    return chosen["cone"], chosen["weights"], chosen["scaling"], chosen["refine"]


def _use_numba(kernel: str, confocal: Confocal) -> bool:
    """Whether the compiled kernels run: ``"auto"`` picks them wherever they apply (confocal "exact")."""
    if kernel == "numba" and confocal != "exact":
        raise ValueError("kernel 'numba' computes the exact confocal root only; use confocal='exact' or kernel='numpy'.")
    return kernel == "numba" or (kernel == "auto" and confocal == "exact")


def _cone_in_units(options: dict, force_scale: float) -> dict | None:
    """A custom cone's triples (absolute force units) divided by the force scale; None for the
    named models (they scale with each contact's max_force)."""
    cone = resolve_cone(options.get("cone", "paper"))
    if cone.name != "custom":
        return None
    scaled = tuple((o / force_scale, a / force_scale, c / force_scale) for o, a, c in cone.ellipsoids)
    return {**options, "cone": EllipsoidCone("custom", scaled)}


@unit_free(force_extras=("d1", "d2", "d_min", "distance", "combination_d1", "combination_d2",
                         "combination_distance", "refined_quality"), scale_options=_cone_in_units,
           show_option=lambda key, cone: [list(t) for t in resolve_cone(cone).ellipsoids])
def evaluate_ellipsoid(
    grasp: Grasp,
    cone="paper",
    space: Space = "wrench",
    confocal: Confocal = "exact",
    early_rejection: bool = False,
    kernel: Kernel = "auto",
    weights: Weights = "uniform",
    scaling: bool = False,
    refine: bool = False,
    preset: Preset | None = None,
) -> Evaluation:
    """Judge grasps by the paper's ellipsoidal method.

    Parameters
    ----------
    grasp : Grasp, batch shape (...), m contacts.
    cone : ``"paper"`` (default, Eqs. 15-16), ``"single"`` (Eq. 4), an EllipsoidCone or a list of
        (offset, tangential, normal) triples.
    space : ``"wrench"`` (6-D spatial, 3-D planar) or ``"force"`` (resultant force only).
    confocal : ``"exact"`` (default: the confocal root of Eq. 30 by a 1-D search) or ``"paper"``
        (Eq. 31: only the three largest eigenvalues shifted; the exact root where Eq. 31 has none).
    early_rejection : stop each grasp at its first failed inequality (the paper's quick rejection)
        and return the verdict and d_min only (the fast path for large batches). Force-closure
        grasps get their exact d_min; a rejected grasp gets the rejection margin
        ``-(e_j - m) / (2 |A_j c_j|)`` of its first failing combination j, a negative upper bound
        of its d_min (by convexity of e the distance to that ellipsoid is at least the margin).
    kernel : ``"auto"`` (default: the compiled numba kernels wherever confocal is ``"exact"``),
        ``"numba"`` or ``"numpy"`` (the reference, by eigen-decomposition). Both give the same
        verdicts and values to rounding.
    weights : ``"uniform"`` (default: the paper's Eq. 13, beta_i = 1/m, level m) or ``"optimal"``
        (beyond the paper, docs/method.md#optimal-weights: per combination the contact weights that
        maximise
        ``c^T (sum_i M_i / beta_i)^-1 c``, so that its verdict is exactly whether the origin lies in
        the Minkowski sum of that combination's ellipsoids; the measures are those of that
        ellipsoid at level 1, ``combination_e`` = m phi; compiled like the paper's model).
    scaling : beyond the paper: first search per-contact scalings t_i in (0, 1] of the cone model
        (:func:`best_scalings`; the model of contact i then uses max force t_i max_force_i, still
        inside its cone) that bring the origin deepest inside, then evaluate the scaled model; the
        extra ``scalings`` (..., m) holds t. The paper's fixed-size ellipsoids need the contacts'
        ellipsoid centres to balance; the cones themselves are scale-free.
        Use it with ``weights="optimal"``: with the paper's uniform weights the search exploits
        Eq. 13's optimism (on 40 bunny grasps 62 % false positives against the exact cones).
    refine : beyond the paper (``support_refine``): for the grasps the ellipsoids accept, measure
        the quality on the true cones: start from the directions in which the GWS ellipsoids are
        weakest (one per combination, plus 72 fixed directions), lower the true support function h by a
        short local search (4 starts, 40 rounds of 12 proposals) and report ``quality`` = the h found, an upper bound
        of the exact epsilon that tracks it far better than d_min. A direction with h <= 0 proves
        the grasp is not force closure, so such grasps are rejected (never a new acceptance).
        Extras ``refined_quality`` and ``refined_direction`` (NaN where the ellipsoids reject).
    preset : None (the options as given), ``"paper"`` (the paper's model: the defaults) or
        ``"accurate"`` (``cone="single", weights="optimal", scaling=True, refine=True``: the
        configuration closest to the exact circular cones, docs/accuracy.md); it sets cone,
        weights, scaling and refine, which must then be left at their defaults.

    Returns
    -------
    Evaluation with ``force_closure`` and ``quality`` = d_min (Eq. 32), and extras ``d1``, ``d2``,
    ``d_min``, ``distance`` (min over combinations of the exact signed distance), and per
    combination ``combination_e``, ``combination_d1``, ``combination_d2``,
    ``combination_distance`` (shape (..., J)) with ``combinations`` (J, m).
    """
    require_choice(space, "space", SPACES)
    require_choice(confocal, "confocal", CONFOCAL_ROOTS)
    require_choice(kernel, "kernel", KERNELS)
    cone, weights, scaling, refine = _preset_options(preset, cone, weights, scaling, refine)
    require_choice(weights, "weights", WEIGHTS)
    early_rejection = require_bool(early_rejection, "early_rejection")
    scaling = require_bool(scaling, "scaling")
    refine = require_bool(refine, "refine")
    cone = resolve_cone(cone)
    use_numba = _use_numba(kernel, confocal)
    early = bool(early_rejection)
    cone_option = cone.name if cone.name != "custom" else [list(t) for t in cone.ellipsoids]
    options = {"cone": cone_option, "space": space, "confocal": confocal, "early_rejection": early,
               "kernel": "numba" if use_numba else "numpy", "weights": weights, "scaling": bool(scaling),
               "refine": bool(refine), "preset": preset}

    scalings = None
    original = grasp
    if scaling:
        scalings = best_scalings(grasp, cone, space, weights, kernel="numpy" if kernel == "numpy" else "numba")
        grasp = grasp.with_forces(max_force=grasp.max_force * scalings)
    m = grasp.contact_count
    combos = combinations(m, cone.count)
    J = len(combos)
    batch = grasp.batch_shape
    if use_numba:
        arrays = weighted_arrays if weights == "optimal" else compiled_arrays
        res, per = arrays(grasp, cone, space, combos, early)
        rows = res.reshape(res.shape[:1] + batch)  # rows[k, ...]: a 0-d array for one grasp, as elsewhere
        force_closure, d_min = rows[0, ...] == 1.0, rows[1, ...]
        extras = {"d_min": d_min}
        if not early:
            extras = {"d1": rows[2, ...], "d2": rows[3, ...], "d_min": d_min, "distance": rows[4, ...]}
            per_rows = per.reshape((4,) + batch + (J,))
            for row, key in enumerate(PER_ROWS):
                extras["combination_" + key] = per_rows[row]
    else:
        per = reference_arrays(grasp.reshape(-1), cone, space, confocal, combos, weights)
        out = summarise(per, m, early)
        force_closure, d_min = out["force_closure"].reshape(batch), out["d_min"].reshape(batch)
        extras = {key: out[key].reshape(batch) for key in ("d1", "d2", "d_min", "distance") if key in out}
        if not early:
            for key in PER_ROWS:
                extras[f"combination_{key}"] = per[key].reshape(batch + (J,))
    extras["combinations"] = combos
    if refine:
        value, direction, possible = _refined(original, grasp, cone, space, combos, weights, force_closure,
                                              "numba" if use_numba else "numpy")
        value, possible = value.reshape(batch), possible.reshape(batch)
        force_closure = np.asarray(force_closure) & possible
        d_min = np.where(np.isnan(value), d_min, np.where(possible, value, np.minimum(value, 0.0)))
        extras["refined_quality"] = value
        extras["refined_direction"] = direction.reshape(batch + direction.shape[-1:])
    if scalings is not None:
        extras["scalings"] = scalings
    return Evaluation(force_closure, d_min, "ellipsoid", options, extras)


__all__ = ["best_scalings", "ellipsoid_force_closure", "evaluate_ellipsoid", "gws_ellipsoids"]
