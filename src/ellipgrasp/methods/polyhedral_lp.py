"""The polyhedral GWS by linear programming (HiGHS), without its hull: the force-closure verdict and the
signed L1 distance from the origin to the boundary (docs/method.md#lp-verdict-and-l1-distance).

The GWS is the Minkowski sum of ``conv(group)`` over the groups (L-infinity: one group of V vertices per
contact) or the hull of one group (L1: every contact's vertices). A point x lies in it iff
``x = sum_q lambda_q v_q`` with ``lambda >= 0`` summing to 1 in each group.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

#: Interior margins below this share of the largest vertex coordinate count as zero.
LP_TOLERANCE = 1e-9


def _membership(groups: list[np.ndarray]) -> tuple[sparse.csr_matrix, np.ndarray, float]:
    """Rows [V^T; group sums] (D + G, n) of the membership equations ``V^T lambda = x``,
    ``sum_group lambda = 1``, the right-hand side's group part (G,), and the vertex scale (the
    largest coordinate; the rows use vertices divided by it)."""
    points = np.concatenate(groups, axis=0)
    scale = max(float(np.max(np.abs(points))), 1e-300)
    sums = sparse.block_diag([np.ones((1, len(g))) for g in groups])
    return sparse.vstack([sparse.csr_matrix(points.T / scale), sums]).tocsr(), np.ones(len(groups)), scale


def lp_force_closure(groups: list[np.ndarray]) -> bool:
    """Whether the origin is interior to the Minkowski sum of conv(group) over groups.

    LP: maximise delta subject to ``sum_q lambda_q v_q = 0``, ``sum over each group = 1``,
    ``lambda >= delta``; the origin lies in the sum of the relative interiors iff delta > 0, and that is
    the interior iff the sum is full-dimensional (the rank of the groups' vertex differences is D).

    Parameters
    ----------
    groups : list of (V_i, D) float arrays.
    """
    D = groups[0].shape[1]
    diffs = np.concatenate([g[1:] - g[:1] for g in groups], axis=0)
    rows, ones, scale = _membership(groups)
    if diffs.shape[0] < D or np.linalg.matrix_rank(diffs / scale, tol=1e-9) < D:
        return False
    n = rows.shape[1]
    cost = np.zeros(n + 1)
    cost[-1] = -1.0  # variables: lambda (n), delta; minimise -delta
    eq = sparse.hstack([rows, sparse.csr_matrix((rows.shape[0], 1))])
    ub = sparse.hstack([-sparse.identity(n), np.ones((n, 1))])  # delta - lambda <= 0
    result = linprog(cost, A_ub=ub, b_ub=np.zeros(n), A_eq=eq, b_eq=np.concatenate([np.zeros(D), ones]),
                     bounds=[(0, None)] * n + [(None, 1.0)], method="highs")
    return bool(result.status == 0 and -result.fun > LP_TOLERANCE)


def l1_signed_distance(groups: list[np.ndarray]) -> float:
    """Signed distance from the origin to the boundary of the GWS in the L1 norm (positive inside).

    Inside: the largest r with ``+-r e_k`` in the GWS for every axis k (the GWS is convex, so it then
    holds the L1 ball of radius r); one LP over 2D copies of the weights. Where that LP is infeasible
    (the origin outside): minus ``min |x|_1`` over x in the GWS, a second LP. Between the Euclidean
    values: ``epsilon <= r <= sqrt(D) epsilon`` inside, ``d <= |x|_1 <= sqrt(D) d`` outside. Zero
    when the origin lies on the boundary or the GWS is flat.

    Parameters
    ----------
    groups : list of (V_i, D) float arrays.
    """
    D = groups[0].shape[1]
    rows, ones, scale = _membership(groups)
    k, n = rows.shape
    # inside: variables [r, lambda_1 .. lambda_2D]; copy j holds the point s_j r e_(a_j)
    axes = np.zeros((k, 2 * D))
    axes[np.tile(np.arange(D), 2), np.arange(2 * D)] = np.repeat([1.0, -1.0], D)
    copies = sparse.block_diag([rows] * (2 * D))
    column = sparse.csr_matrix(-axes.T.reshape(-1, 1))  # - s_j e_(a_j) r in copy j's first D rows
    rhs = np.tile(np.concatenate([np.zeros(D), ones]), 2 * D)
    cost = np.zeros(1 + 2 * D * n)
    cost[0] = -1.0
    inside = linprog(cost, A_eq=sparse.hstack([column, copies]).tocsc(), b_eq=rhs, bounds=(0, None), method="highs")
    if inside.status == 0:
        r = -float(inside.fun)
        return r * scale if r > LP_TOLERANCE else 0.0
    # outside: variables [lambda (n), x+ (D), x- (D)], V^T lambda - x+ + x- = 0
    signs = sparse.vstack([sparse.hstack([-sparse.identity(D), sparse.identity(D)]), sparse.csr_matrix((k - D, 2 * D))])
    cost = np.concatenate([np.zeros(n), np.ones(2 * D)])
    outside = linprog(cost, A_eq=sparse.hstack([rows, signs]).tocsc(), b_eq=np.concatenate([np.zeros(D), ones]),
                      bounds=(0, None), method="highs")
    if outside.status != 0:
        raise RuntimeError(f"HiGHS found no L1 distance to the GWS ({outside.message}).")
    distance = float(outside.fun)
    return -distance * scale if distance > LP_TOLERANCE else 0.0


def lp_ray_length(groups: list[np.ndarray], direction: np.ndarray) -> float:
    """The largest t >= 0 with ``t direction`` in the Minkowski sum of conv(group) over ``groups``
    (one LP: ``sum lambda_q v_q = t direction``, each group's lambda >= 0 summing to 1); 0 where even
    t = 0 is not in it (the origin outside) or only t = 0 is (a direction that leaves a flat sum).

    Parameters
    ----------
    groups : list of (V_i, D) float arrays. direction : (D,) float.
    """
    D = groups[0].shape[1]
    rows, ones, scale = _membership(groups)
    n = rows.shape[1]
    column = np.zeros((rows.shape[0], 1))
    column[:D, 0] = -np.asarray(direction, dtype=np.float64) / scale  # V^T lambda / scale - t d / scale = 0
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    result = linprog(cost, A_eq=sparse.hstack([rows, sparse.csr_matrix(column)]).tocsc(),
                     b_eq=np.concatenate([np.zeros(D), ones]), bounds=[(0, None)] * (n + 1), method="highs")
    if result.status != 0:
        return 0.0
    t = float(result.x[-1])
    return t if t > LP_TOLERANCE * scale else 0.0


__all__ = ["l1_signed_distance", "lp_force_closure", "lp_ray_length"]
