"""The paper's method: ellipsoidal friction cones and their grasp wrench space (Eqs. 4-32).

Contact i's cone model is a list of k ellipsoids (centre o n_i, shape Q_ik, see ``cones``). In
wrench space each maps to centre ``c_ik = G_i o_ik n_i`` and shape ``M_ik = G_i Q_ik G_i^T``. A
combination j picks one ellipsoid per contact; its GWS ellipsoid (Eqs. 13, 21) is

    (w - c_j)^T A_j (w - c_j) <= m,   c_j = sum_i c_{i,k_i},   A_j^-1 = sum_i M_{i,k_i}

and the GWS is the common set of all k^m of them (Eq. 22). Force closure: ``e_j = c_j^T A_j c_j
< m`` for every j. Quality: d_min (Eq. 32) of d1 (homothetic, Eqs. 24-27) and d2 (confocal, Eqs.
28-31); also the exact Euclidean distance to each boundary, whose minimum is the exact distance
to the boundary of the common set when the origin is inside it.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np

from .._validate import require_bool, require_choice
from ..cones import EllipsoidCone, contact_ellipsoids, resolve_cone
from ..evaluation import Evaluation
from ..grasp import Grasp
from ..wrench import grasp_maps
from ..units import unit_free
from ._roots import confocal_gap, ellipsoid_distance
from ._scaling import search_scalings

CONFOCAL_ROOTS = ("exact", "paper")
#: A combination whose smallest eigenvalue of A^-1 is below this share of the largest is flat.
FLAT_TOLERANCE = 1e-10
#: Grasp-combination-entries per chunk of the batched computation (bounds the memory).
_CHUNK_ENTRIES = 2_000_000
#: Most combinations k^m a grasp may have (e.g. 16 contacts with the paper's two ellipsoids).
MAX_COMBINATIONS = 65_536


@functools.lru_cache(maxsize=64)
def _combinations(contact_count: int, ellipsoid_count: int) -> np.ndarray:
    rows = itertools.product(range(ellipsoid_count), repeat=contact_count)
    table = np.array(list(rows), dtype=np.intp).reshape(-1, contact_count)
    table.setflags(write=False)
    return table


def combinations(contact_count: int, ellipsoid_count: int) -> np.ndarray:
    """(k^m, m) int array: row j lists the ellipsoid k_i each contact uses in combination j.

    The order is lexicographic, so combination 0 uses every contact's first ellipsoid (the
    paper model's side ellipsoid S1, the most selective one, tried first for early rejection).
    """
    if int(ellipsoid_count) ** int(contact_count) > MAX_COMBINATIONS:
        raise ValueError(f"cone: {contact_count} contacts with {ellipsoid_count} ellipsoids each give "
                         f"{ellipsoid_count}^{contact_count} combinations; at most {MAX_COMBINATIONS:,} "
                         f"(use fewer contacts or cone='single').")
    return _combinations(int(contact_count), int(ellipsoid_count))


def contact_terms(grasp: Grasp, cone: EllipsoidCone, space: str = "wrench"):
    """Per-contact, per-ellipsoid wrench-space centres and shapes.

    Returns
    -------
    centers : (..., m, k, D) float, ``G_i o_ik n_i``.
    shapes : (..., m, k, D, D) float, ``G_i Q_ik G_i^T``.
    """
    force_centers, force_shapes = contact_ellipsoids(grasp, cone)  # (..., m, k, d), (..., m, k, d, d)
    G = grasp_maps(grasp, space)[..., None, :, :]  # (..., m, 1, D, d)
    centers = np.einsum("...ij,...j->...i", G, force_centers)
    shapes = G @ force_shapes @ np.swapaxes(G, -1, -2)
    return centers, shapes


def gws_ellipsoids(grasp: Grasp, cone="paper", space: str = "wrench"):
    """The k^m GWS ellipsoids of each grasp (Eqs. 13, 17-21).

    Returns
    -------
    centers : (..., J, D) float, c_j.
    inverse_shapes : (..., J, D, D) float, A_j^-1 = G T_j^-1 G^T.
    combos : (J, m) int, see :func:`combinations`.
    """
    cone = resolve_cone(cone)
    centers, shapes = contact_terms(grasp, cone, space)
    combos = combinations(grasp.contact_count, cone.count)
    return _combine(centers, shapes, combos) + (combos,)


def _combine(centers: np.ndarray, shapes: np.ndarray, combos: np.ndarray):
    m = combos.shape[1]
    idx = np.arange(m)
    c = centers[..., idx, combos, :].sum(axis=-2)  # (..., J, D)
    A_inv = shapes[..., idx, combos, :, :].sum(axis=-3)  # (..., J, D, D)
    return c, A_inv


def _eigen_terms(A_inv: np.ndarray, c: np.ndarray):
    """Eigen-decomposition of A^-1 and the quantities every measure needs.

    Returns mu (ascending eigenvalues of A^-1), lam (eigenvalues of A; 0 on a flat combination's
    null directions), g (= V^T c), flat (bool), g_null2 (squared off-range part of c), V (the
    eigenvectors, columns).
    """
    mu, V = np.linalg.eigh(A_inv)
    g = np.einsum("...ki,...k->...i", V, c)
    mu_max = mu[..., -1:]
    in_range = mu > FLAT_TOLERANCE * mu_max
    flat = ~np.all(in_range, axis=-1) | (mu_max[..., 0] <= 0.0)
    with np.errstate(divide="ignore"):
        lam = np.where(in_range, 1.0 / np.where(in_range, mu, 1.0), 0.0)
    g_null2 = np.sum(np.where(in_range, 0.0, g * g), axis=-1)
    return mu, lam, g, flat, g_null2, V


def solve_symmetric(S: np.ndarray, c: np.ndarray) -> np.ndarray:
    """x = S^-1 c for (..., D, D) symmetric S and (..., D) c; the pseudo-inverse where some S in the
    batch is singular (a flat combination)."""
    try:
        return np.linalg.solve(S, c[..., None])[..., 0]
    except np.linalg.LinAlgError:  # one at a time, so a singular matrix does not change the others' answers
        flat_S, flat_c = S.reshape((-1,) + S.shape[-2:]), c.reshape((-1, c.shape[-1]))
        out = np.empty(flat_c.shape)
        for i in range(len(flat_c)):
            try:
                out[i] = np.linalg.solve(flat_S[i], flat_c[i])
            except np.linalg.LinAlgError:
                out[i] = np.linalg.pinv(flat_S[i], hermitian=True) @ flat_c[i]
        return out.reshape(c.shape)


def _signed_from_terms(lam, g, flat, g_null2, e_range, level):
    """Signed exact distance (positive inside) from the eigen terms; a flat ellipsoid gets minus the
    distance to the flat solid ellipsoid (0 when the origin is in it)."""
    distance = ellipsoid_distance(lam, g, level)
    signed = np.where(e_range < level, distance, -distance)
    off = np.sqrt(g_null2 + np.where(e_range > level, distance, 0.0) ** 2)
    return np.where(flat, -off, signed) + 0.0  # + 0.0 turns -0.0 into 0.0


def signed_distance(A_inv: np.ndarray, c: np.ndarray, level: float = 1.0) -> np.ndarray:
    """Signed distance from the origin to the boundary of {(w - c)^T A (w - c) <= level}, (...) float."""
    _, lam, g, flat, g_null2, _ = _eigen_terms(A_inv, c)
    return _signed_from_terms(lam, g, flat, g_null2, np.sum(lam * g * g, axis=-1), level)


def _line_distance(lam, g, h, e, m, fallback):
    """Signed distance from the origin to the boundary along direction h (eigenbasis).

    The line ``w = d h`` meets ``(w - c)^T A (w - c) = m`` where
    ``(h^T A h) d^2 - 2 (c^T A h) d + (e - m) = 0`` (Eq. 27); the nearer root's distance is
    ``(sqrt(b^2 + a (m - e)) - b) / a``, positive inside. Where the line misses, ``-fallback``.
    """
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    a = np.sum(lam * h * h, axis=-1)
    b = np.sum(lam * g * h, axis=-1)
    disc = b * b + a * (m - e)
    with np.errstate(invalid="ignore", divide="ignore"):
        d = (np.sqrt(np.maximum(disc, 0.0)) - b) / a
    return np.where(disc >= 0.0, d, -fallback)


def _measures(A_inv: np.ndarray, c: np.ndarray, m: int, confocal: str):
    """e, d1, d2 and the signed exact distance of each GWS ellipsoid; arrays (..., J)."""
    mu, lam, g, flat, g_null2, _ = _eigen_terms(A_inv, c)
    D = mu.shape[-1]
    e_range = np.sum(lam * g * g, axis=-1)
    e = np.where(flat & (g_null2 > 0.0), np.inf, e_range)

    signed = _signed_from_terms(lam, g, flat, g_null2, e_range, m)

    # Direction of the homothetic ellipsoid's normal at the origin, A c (Eq. 25).
    h1 = lam * g
    zero_g = np.all(h1 == 0.0, axis=-1)
    shortest = np.zeros_like(g)
    np.put_along_axis(shortest, np.argmax(lam, axis=-1)[..., None], 1.0, axis=-1)
    h1 = np.where(zero_g[..., None], shortest, h1)
    safe_e = e_range
    d1 = _line_distance(lam, g, h1, safe_e, m, np.abs(signed))

    # Confocal ellipsoid through the origin (Eqs. 28-31): A2 = V diag(1 / (mu - s)) V^T. Its normal
    # at the origin, A2 c, is computed as x A2 c with x = min(mu) - s, which stays finite when the
    # root sits next to min(mu).
    safe_mu = np.where(flat[..., None], 1.0, mu)
    gap = safe_mu - safe_mu[..., :1]
    x = confocal_gap(safe_mu, g, np.full(e.shape, float(m)))[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        h2 = np.where(g != 0.0, g * x / (gap + x), 0.0)
        if confocal == "paper" and D > 3:
            keep = m - np.sum((g * g / safe_mu)[..., 3:], axis=-1)
            use3 = keep > 0.0  # Eq. 31 has no root on the valid branch otherwise: keep the exact one
            x3 = confocal_gap(safe_mu[..., :3], g[..., :3], np.where(use3, keep, 1.0))[..., None]
            h3 = np.concatenate([g[..., :3] * x3 / (gap[..., :3] + x3), g[..., 3:] * x3 / safe_mu[..., 3:]], axis=-1)
            h3 = np.where(g != 0.0, h3, 0.0)
            x = np.where(use3[..., None], x3, x)
            h2 = np.where(use3[..., None], h3, h2)
    # No root on the branch (x = 0: c has no component along the shortest axis and the sum stays
    # below m): the shortest axis, the limit of A2 c's direction as that component goes to 0 (the root
    # then tends to the pole and A2 c to the pole's eigenvector), so d2 is continuous there and a
    # rounding-level component of c gives the same d2 as an exactly zero one.
    h2 = np.where(x == 0.0, shortest, h2)
    h2 = np.where((zero_g | np.all(h2 == 0.0, axis=-1))[..., None], shortest, h2)
    d2 = _line_distance(lam, g, h2, safe_e, m, np.abs(signed))

    d1 = np.where(flat, signed, d1)
    d2 = np.where(flat, signed, d2)
    # rejection margin -(e - m) / (2 |A c|): an upper bound of -distance where the origin is outside
    with np.errstate(divide="ignore", invalid="ignore"):
        margin = np.where(flat, d1, -(e_range - m) / (2.0 * np.linalg.norm(lam * g, axis=-1)))
    return e, d1, d2, signed, flat, margin


def ellipsoid_force_closure(grasp: Grasp, cone="paper", space: str = "wrench", kernel: str = "auto") -> np.ndarray:
    """Force-closure verdicts by the quadratic inequalities alone, with early rejection.

    Combinations are tested one at a time; a grasp leaves at its first failed inequality
    ``e_j < m``, so a clearly failing grasp costs one 6x6 factorisation.

    Returns
    -------
    (...) bool array.
    """
    if not isinstance(grasp, Grasp):
        raise ValueError(f"grasp must be an ellipgrasp.Grasp; got {type(grasp).__name__}.")
    require_choice(space, "space", ("wrench", "force"))
    require_choice(kernel, "kernel", KERNELS)
    cone = resolve_cone(cone)
    flat_grasp = grasp.reshape(-1)
    m = grasp.contact_count
    combos = combinations(m, cone.count)
    if _use_numba(kernel, "exact"):
        from . import _kernels

        res, _, flagged = _kernels.run(combos, _kernels.VERDICT, **_kernel_inputs(grasp, cone, space))
        verdict = res[0] == 1.0
        if flagged:
            redo = np.flatnonzero(res[2] == 1.0)
            verdict[redo] = _summaries(_reference_arrays(flat_grasp[redo], cone, space, "exact", combos), m,
                                       True)["force_closure"]
        return verdict.reshape(grasp.batch_shape)
    centers, shapes = contact_terms(flat_grasp, cone, space)  # (B, m, k, D), (B, m, k, D, D)
    alive = np.arange(flat_grasp.size)
    idx = np.arange(m)
    for row in combos:
        if alive.size == 0:
            break
        c = centers[alive[:, None], idx, row, :].sum(axis=-2)
        A_inv = shapes[alive[:, None], idx, row, :, :].sum(axis=-3)
        _, lam, g, flat, g_null2, _ = _eigen_terms(A_inv, c)
        alive = alive[~flat & (np.sum(lam * g * g, axis=-1) < m)]
    verdict = np.zeros(flat_grasp.size, dtype=bool)
    verdict[alive] = True
    return verdict.reshape(grasp.batch_shape)


KERNELS = ("auto", "numba", "numpy")
WEIGHTS = ("uniform", "optimal")


def optimal_weights(shapes: np.ndarray, c: np.ndarray, iterations: int = 100, tol: float = 1e-10):
    """Weights beta on the simplex that make the outer ellipsoid of a Minkowski sum tight at the origin.

    For ellipsoids ``{c_i + x : x^T M_i^+ x <= 1}`` every ``{(w - c)^T (sum_i M_i / beta_i)^-1 (w - c)
    <= 1}`` contains their sum, and ``phi = max_beta c^T (sum_i M_i / beta_i)^-1 c`` is at most 1
    exactly when the origin lies in the sum (GUIDE 2b). The maximiser satisfies
    ``beta_i ~ sqrt(x^T M_i x)``, ``x = (sum_i M_i / beta_i)^-1 c``: that fixed point is iterated
    (damped by half) from the paper's beta_i = 1/m, keeping the largest phi seen.

    Parameters
    ----------
    shapes : (..., m, D, D) per-contact shapes M_i; c : (..., D) the summed centre.

    Returns
    -------
    beta : (..., m); phi : (...); inverse_shape : (..., D, D) = sum_i M_i / beta_i.
    """
    m = shapes.shape[-3]
    beta = np.full(shapes.shape[:-2], 1.0 / m)
    best_phi = np.full(shapes.shape[:-3], -np.inf)
    best_beta = beta.copy()
    done = np.zeros(best_phi.shape, dtype=bool)
    for _ in range(iterations):
        x = solve_symmetric(np.sum(shapes / beta[..., None, None], axis=-3), c)
        phi = np.einsum("...D,...D->...", c, x)
        gain = np.where(done, 0.0, phi - best_phi)
        better = gain > 0.0
        best_beta = np.where(better[..., None], beta, best_beta)
        best_phi = np.where(better, phi, best_phi)
        done |= gain <= tol * np.abs(best_phi)  # per grasp, so a grasp's answer does not depend on its batch
        if np.all(done):
            break
        size = np.sqrt(np.maximum(np.einsum("...D,...mDE,...E->...m", x, shapes, x), 0.0))
        total = size.sum(axis=-1, keepdims=True)
        target = np.where(total > 0.0, np.maximum(size, 1e-6 * total) / np.where(total > 0.0, total, 1.0), beta)
        beta = np.where(done[..., None], beta, 0.5 * (beta + target))  # damped: the plain map can oscillate
    return best_beta, best_phi, np.sum(shapes / best_beta[..., None, None], axis=-3)


def best_scalings(grasp: Grasp, cone, space: str = "wrench", weights: str = "uniform", rounds: int = 8) -> np.ndarray:
    """Per-contact scalings t in (0, 1] of the cone model that bring the origin deepest inside.

    The objective is the worst combination's ``e_j / m`` (uniform weights) or ``phi_j`` (optimal
    weights) with contact i's ellipsoids scaled by t_i (centre t_i c, shape t_i^2 M); the origin is
    inside every combination where it is below 1. Returns (..., m).
    """
    cone = resolve_cone(cone)
    flat = grasp.reshape(-1)
    m = flat.contact_count
    combos = combinations(m, cone.count)
    centers, shapes = contact_terms(flat, cone, space)
    # a scaled max force stays above min_force (by a relative 1e-6, so the scaled model is a valid cone)
    lowest = np.minimum(1.0, flat.min_force / flat.max_force * (1.0 + 1e-6))
    D = centers.shape[-1]
    chunk = max(1, _CHUNK_ENTRIES // (len(combos) * m * D * D))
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
            return optimal_weights(Mt, c, iterations=40)[1].max(axis=1)
        x = solve_symmetric(Mt.sum(axis=2), c)
        return (np.einsum("bjD,bjD->bj", c, x) / m).max(axis=1)

    return search_scalings(objective, len(centers), m, rounds, lowest)


def _weighted_ellipsoids(centers: np.ndarray, shapes: np.ndarray, combos: np.ndarray, weights: str):
    """Each combination's GWS ellipsoid: c (B, J, D), A^-1 (B, J, D, D) and its level.

    ``"uniform"``: Eq. 13 at level m; ``"optimal"``: the optimal-weight outer ellipsoid of the
    combination's Minkowski sum at level 1.
    """
    if weights == "optimal":
        idx = np.arange(combos.shape[1])
        c = centers[:, idx, combos].sum(axis=-2)
        return c, optimal_weights(shapes[:, idx, combos], c)[2], 1.0
    c, A_inv = _combine(centers, shapes, combos)
    return c, A_inv, float(combos.shape[1])


def _refined(original: Grasp, model: Grasp, cone: EllipsoidCone, space: str, combos: np.ndarray, weights: str,
             force_closure: np.ndarray):
    """Quality on the true cones of ``original`` from the weakest directions of ``model``'s GWS
    ellipsoids (support_refine), for the grasps the ellipsoid verdict accepts.

    Returns (B,) value (NaN where not accepted), (B, D) direction (NaN likewise), (B,) bool
    still possible (False where a direction with h <= 0 was found).
    """
    from .support_refine import refine_on_cones, weakest_directions

    flat_model, flat_original = model.reshape(-1), original.reshape(-1)
    accepted = np.flatnonzero(np.reshape(force_closure, -1))
    centers, shapes = contact_terms(flat_model[accepted], cone, space)
    D = centers.shape[-1]
    value = np.full(flat_model.size, np.nan)
    direction = np.full((flat_model.size, D), np.nan)
    possible = np.ones(flat_model.size, dtype=bool)
    chunk = max(1, _CHUNK_ENTRIES // (len(combos) * D * D * combos.shape[1]))
    for start in range(0, len(accepted), chunk):
        rows = accepted[start:start + chunk]
        part = slice(start, start + len(rows))
        c, A_inv, level = _weighted_ellipsoids(centers[part], shapes[part], combos, weights)
        v, u, ok = refine_on_cones(flat_original[rows], weakest_directions(A_inv, c, level), space)
        value[rows], direction[rows], possible[rows] = v, u, ok
    return value, direction, possible


def _reference_arrays(flat_grasp: Grasp, cone: EllipsoidCone, space: str, confocal: str, combos: np.ndarray,
                      weights: str = "uniform") -> dict:
    """Per-combination e, d1, d2, distance (B, J) and flat (B, J) by eigen-decomposition (numpy).

    weights ``"optimal"``: each combination's ellipsoid is the optimal-weight outer ellipsoid of its
    Minkowski sum (level 1, e = phi); ``"uniform"``: the paper's Eq. 13 (level m).
    """
    m = flat_grasp.contact_count
    J = len(combos)
    B = flat_grasp.size
    centers, shapes = contact_terms(flat_grasp, cone, space)
    D = centers.shape[-1]
    chunk = max(1, _CHUNK_ENTRIES // (J * D * D * (m if weights == "optimal" else 1)))
    keys = ("e", "d1", "d2", "distance", "flat", "margin")
    out = {key: np.empty((B, J), dtype=bool if key == "flat" else np.float64) for key in keys}
    for start in range(0, B, chunk):
        part = slice(start, min(B, start + chunk))
        c, A_inv, level = _weighted_ellipsoids(centers[part], shapes[part], combos, weights)
        for key, value in zip(keys, _measures(A_inv, c, level, confocal)):
            out[key][part] = value
        if weights == "optimal":
            out["e"][part] *= m  # m phi: inside exactly when below m, as the paper's e
    return out


def _summaries(per: dict, m: int, early: bool) -> dict:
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


_FLAT_NAMES = ("points", "normals", "center", "torque_scale", "friction", "max_force", "min_force")


def _flat_arrays(grasp: Grasp) -> tuple:
    """The arrays the spatial kernel reads (points, normals, center, torque_scale, friction,
    max_force, min_force), as views with one flat batch axis (cheaper than Grasp.reshape)."""
    lead = len(grasp.batch_shape)
    if lead == 0:
        return (grasp.points[None], grasp.normals[None], grasp.center[None], grasp.torque_scale[None],
                grasp.friction[None], grasp.max_force[None], grasp.min_force[None])
    views = []
    for name in _FLAT_NAMES:
        value = getattr(grasp, name)
        value = value.reshape((-1,) + value.shape[lead:])
        if not value.flags.c_contiguous:  # one layout, one compiled kernel signature
            value = np.ascontiguousarray(value)
            value.setflags(write=False)
        views.append(value)
    return tuple(views)


def _kernel_inputs(grasp: Grasp, cone: EllipsoidCone, space: str) -> dict:
    """Spatial wrench space: the kernel builds the terms itself; otherwise they are passed in."""
    if space == "wrench" and grasp.dim == 3 and cone.name in _KERNEL_MODELS:
        return {"arrays": _flat_arrays(grasp), "cone": cone}
    centers, shapes = contact_terms(grasp.reshape(-1), cone, space)
    return {"centers": centers, "shapes": shapes}


#: Cone models the spatial kernel builds itself (others pass their terms in).
_KERNEL_MODELS = ("paper", "single", "custom")
#: Rows of the compiled kernel's FULL result and per-combination result.
_FULL_ROWS = ("force_closure", "d_min", "d1", "d2", "distance")
_PER_ROWS = ("e", "d1", "d2", "distance")


def _numba_arrays(grasp: Grasp, cone: EllipsoidCone, space: str, combos: np.ndarray, early: bool):
    """The compiled kernel's results, rows first: res (3, B) [fc, d_min, status] when early, else
    (6, B) [fc, d_min, d1, d2, distance, status] and per (4, B, J) [e, d1, d2, distance]."""
    from . import _kernels

    res, per, flagged = _kernels.run(combos, _kernels.SUMMARY if early else _kernels.FULL,
                                     **_kernel_inputs(grasp, cone, space))
    if flagged:  # (nearly) singular matrices or unsettled roots: the reference decides
        redo = np.flatnonzero(res[-1] == 1.0)
        ref_per = _reference_arrays(grasp.reshape(-1)[redo], cone, space, "exact", combos)
        ref = _summaries(ref_per, grasp.contact_count, early)
        for row, key in enumerate(_FULL_ROWS[:2] if early else _FULL_ROWS):
            res[row, redo] = ref[key]
        if not early:
            for row, key in enumerate(_PER_ROWS):
                per[row, redo] = ref_per[key]
    return res, per


@functools.lru_cache(maxsize=None)
def numba_available() -> bool:
    """Whether the compiled kernels can run (numba installed)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def _use_numba(kernel: str, confocal: str) -> bool:
    if kernel == "numba" and confocal != "exact":
        raise ValueError("kernel 'numba' computes the exact confocal root only; use confocal='exact' or kernel='numpy'.")
    if kernel == "numba" and not numba_available():
        raise ValueError("kernel 'numba' needs the numba package: pip install numba.")
    return kernel == "numba" or (kernel == "auto" and confocal == "exact" and numba_available())


def _cone_in_units(options: dict, force_scale: float) -> dict | None:
    """A custom cone's triples (absolute force units) divided by the force scale; None for the
    named models (they scale with each contact's max_force)."""
    cone = resolve_cone(options.get("cone", "paper"))
    if cone.name != "custom":
        return None
    scaled = tuple(tuple(x / force_scale for x in triple) for triple in cone.ellipsoids)
    return {**options, "cone": EllipsoidCone("custom", scaled)}


@unit_free(force_extras=("d1", "d2", "d_min", "distance", "combination_d1", "combination_d2",
                         "combination_distance", "refined_quality"), scale_options=_cone_in_units,
           show_option=lambda key, cone: [list(t) for t in resolve_cone(cone).ellipsoids])
def evaluate_ellipsoid(
    grasp: Grasp,
    cone="paper",
    space: str = "wrench",
    confocal: str = "exact",
    early_rejection: bool = False,
    kernel: str = "auto",
    weights: str = "uniform",
    scaling: bool = False,
    refine: bool = False,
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
    kernel : ``"auto"`` (default: compiled numba kernels where numba is installed and confocal is
        ``"exact"``), ``"numba"`` or ``"numpy"`` (the reference, by eigen-decomposition). Both give
        the same verdicts and values to rounding.
    weights : ``"uniform"`` (default: the paper's Eq. 13, beta_i = 1/m, level m) or ``"optimal"``
        (beyond the paper, GUIDE 2b: per combination the contact weights that maximise
        ``c^T (sum_i M_i / beta_i)^-1 c``, so that its verdict is exactly whether the origin lies in
        the Minkowski sum of that combination's ellipsoids; the measures are those of that
        ellipsoid at level 1, ``combination_e`` = m phi; numpy only).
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

    Returns
    -------
    Evaluation with ``force_closure`` and ``quality`` = d_min (Eq. 32), and extras ``d1``, ``d2``,
    ``d_min``, ``distance`` (min over combinations of the exact signed distance), and per
    combination ``combination_e``, ``combination_d1``, ``combination_d2``,
    ``combination_distance`` (shape (..., J)) with ``combinations`` (J, m).
    """
    require_choice(space, "space", ("wrench", "force"))
    require_choice(confocal, "confocal", CONFOCAL_ROOTS)
    require_choice(kernel, "kernel", KERNELS)
    require_choice(weights, "weights", WEIGHTS)
    early_rejection = require_bool(early_rejection, "early_rejection")
    scaling = require_bool(scaling, "scaling")
    refine = require_bool(refine, "refine")
    cone = resolve_cone(cone)
    if weights == "optimal" and kernel == "numba":
        raise ValueError("kernel 'numba' computes the uniform weights only; use weights='uniform' or kernel='numpy'.")
    use_numba = weights == "uniform" and _use_numba(kernel, confocal)
    early = bool(early_rejection)
    cone_option = cone.name if cone.name != "custom" else [list(t) for t in cone.ellipsoids]
    options = {"cone": cone_option, "space": space, "confocal": confocal, "early_rejection": early,
               "kernel": "numba" if use_numba else "numpy", "weights": weights, "scaling": bool(scaling),
               "refine": bool(refine)}

    scalings = None
    original = grasp
    if scaling:
        scalings = best_scalings(grasp, cone, space, weights)
        grasp = grasp.with_forces(max_force=grasp.max_force * scalings)
    m = grasp.contact_count
    combos = combinations(m, cone.count)
    J = len(combos)
    batch = grasp.batch_shape
    if use_numba:
        res, per = _numba_arrays(grasp, cone, space, combos, early)
        rows = res.reshape(res.shape[:1] + batch)  # rows[k, ...]: a 0-d array for one grasp, as elsewhere
        force_closure, d_min = rows[0, ...] == 1.0, rows[1, ...]
        extras = {"d_min": d_min}
        if not early:
            extras = {"d1": rows[2, ...], "d2": rows[3, ...], "d_min": d_min, "distance": rows[4, ...]}
            per_rows = per.reshape((4,) + batch + (J,))
            for row, key in enumerate(_PER_ROWS):
                extras["combination_" + key] = per_rows[row]
    else:
        per = _reference_arrays(grasp.reshape(-1), cone, space, confocal, combos, weights)
        out = _summaries(per, m, early)
        force_closure, d_min = out["force_closure"].reshape(batch), out["d_min"].reshape(batch)
        extras = {key: out[key].reshape(batch) for key in ("d1", "d2", "d_min", "distance") if key in out}
        if not early:
            for key in _PER_ROWS:
                extras[f"combination_{key}"] = per[key].reshape(batch + (J,))
    extras["combinations"] = combos
    if refine:
        value, direction, possible = _refined(original, grasp, cone, space, combos, weights, force_closure)
        value, possible = value.reshape(batch), possible.reshape(batch)
        force_closure = np.asarray(force_closure) & possible
        d_min = np.where(np.isnan(value), d_min, np.where(possible, value, np.minimum(value, 0.0)))
        extras["refined_quality"] = value
        extras["refined_direction"] = direction.reshape(batch + direction.shape[-1:])
    if scalings is not None:
        extras["scalings"] = scalings
    return Evaluation(force_closure, d_min, "ellipsoid", options, extras)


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
    if not (numba_available() and cone.name in _KERNEL_MODELS):
        grasp = Grasp(points, normals, friction, max_force, 0.0, torque_scale, center)
        result = evaluate_ellipsoid(grasp, cone, early_rejection=True)
        return np.asarray(result.quality, dtype=np.float64), np.asarray(result.force_closure)
    from . import _kernels

    def frozen(array):
        array = np.ascontiguousarray(array, dtype=np.float64)
        array.setflags(write=False)
        return array

    per_contact = np.empty((3, B, m))
    per_contact[0], per_contact[1], per_contact[2] = friction, max_force, 0.0
    arrays = (frozen(points), frozen(normals), frozen(np.broadcast_to(center, (B, 3))),
              frozen(np.full(B, torque_scale)), frozen(per_contact[0]), frozen(per_contact[1]),
              frozen(per_contact[2]))
    res, _, flagged = _kernels.run(combinations(m, cone.count), _kernels.SUMMARY, arrays=arrays, cone=cone,
                                   floor=floor)
    quality, verdict = res[1], res[0] == 1.0
    if flagged:
        deferred = res[2] == 1.0
        quality[deferred], verdict[deferred] = np.nan, False
    return quality, verdict
