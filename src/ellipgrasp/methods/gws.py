"""The GWS ellipsoids of the paper's method (Eqs. 13, 17-22): each contact's cone ellipsoids mapped to
wrench space, and one ellipsoid per combination of one cone ellipsoid per contact (k^m of them).

Contact i's ellipsoid k (centre o n_i, shape Q_ik, see ``cones``) maps to centre ``c_ik = G_i o_ik n_i`` and
shape ``M_ik = G_i Q_ik G_i^T``; combination j has ``c_j = sum_i c_{i,k_i}`` and ``A_j^-1 = sum_i M_{i,k_i}``
(level m), or the optimal-weight outer ellipsoid of the Minkowski sum (level 1). See docs/method.md.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np

from ellipgrasp.choices import Space
from ellipgrasp.cones import EllipsoidCone, contact_ellipsoids, resolve_cone
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods._weights import optimal_weights
from ellipgrasp.wrench import grasp_maps, torsion_wrenches

#: Grasp-combination-entries per chunk of the batched computation (bounds the memory).
CHUNK_ENTRIES = 2_000_000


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


def contact_terms(grasp: Grasp, cone: EllipsoidCone, space: Space = "wrench"):
    """Per-contact, per-ellipsoid wrench-space centres and shapes.

    Returns
    -------
    centers : (..., m, k, D) float, ``G_i o_ik n_i``.
    shapes : (..., m, k, D, D) float, ``G_i Q_ik G_i^T``, plus for a soft contact
        ``(a_ik torsion_i / mu_i)^2 w_i w_i^T`` with ``w_i = [0, gamma n_i]``: scaling tau_n by
        mu / torsion makes its elliptic cone circular in 4-D, where the model ellipsoid has the
        tangential semi-axis a on all three axes orthogonal to the normal
        (docs/method.md#soft-contacts).
    """
    force_centers, force_shapes = contact_ellipsoids(grasp, cone)  # (..., m, k, d), (..., m, k, d, d)
    G = grasp_maps(grasp, space)[..., None, :, :]  # (..., m, 1, D, d)
    centers = np.einsum("...ij,...j->...i", G, force_centers)
    shapes = G @ force_shapes @ np.swapaxes(G, -1, -2)
    if grasp.has_soft_contacts and space == "wrench":
        _, tangential, _ = cone.parameters(grasp.friction, grasp.max_force, grasp.min_force, grasp.dim)
        twist = torsion_wrenches(grasp, space)[..., None, :]  # (..., m, 1, D)
        scale = (tangential * (grasp.torsion / grasp.friction)[..., None])[..., None, None]  # (..., m, k, 1, 1)
        shapes = shapes + scale**2 * (twist[..., :, None] * twist[..., None, :])
    return centers, shapes


def gws_ellipsoids(grasp: Grasp, cone="paper", space: Space = "wrench"):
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
    return combine(centers, shapes, combos) + (combos,)


def combine(centers: np.ndarray, shapes: np.ndarray, combos: np.ndarray):
    m = combos.shape[1]
    idx = np.arange(m)
    c = centers[..., idx, combos, :].sum(axis=-2)  # (..., J, D)
    A_inv = shapes[..., idx, combos, :, :].sum(axis=-3)  # (..., J, D, D)
    return c, A_inv


def weighted_ellipsoids(centers: np.ndarray, shapes: np.ndarray, combos: np.ndarray, weights: str,
                        kernel: str = "numpy"):
    """Each combination's GWS ellipsoid: c (B, J, D), A^-1 (B, J, D, D) and its level.

    ``"uniform"``: Eq. 13 at level m; ``"optimal"``: the optimal-weight outer ellipsoid of the
    combination's Minkowski sum at level 1 (its weights compiled unless ``kernel="numpy"``).
    """
    if weights == "optimal":
        idx = np.arange(combos.shape[1])
        c = centers[:, idx, combos].sum(axis=-2)
        M = shapes[:, idx, combos]
        if kernel == "numpy":
            return c, optimal_weights(M, c)[2], 1.0
        from ellipgrasp.methods._kernels.scalings import compiled_weights

        return c, compiled_weights(M, c)[2], 1.0
    c, A_inv = combine(centers, shapes, combos)
    return c, A_inv, float(combos.shape[1])
