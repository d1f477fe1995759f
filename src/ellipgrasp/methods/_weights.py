"""Weights of a Minkowski sum's outer ellipsoid: the optimal contact weights beta (beyond the paper) and
the symmetric solve they rest on. Imports no other ellipgrasp module; the derivation: docs/method.md."""

from __future__ import annotations

import numpy as np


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


def optimal_weights(shapes: np.ndarray, c: np.ndarray, iterations: int = 100, tol: float = 1e-10):
    """Weights beta on the simplex that make the outer ellipsoid of a Minkowski sum tight at the origin.

    For ellipsoids ``{c_i + x : x^T M_i^+ x <= 1}`` every ``{(w - c)^T (sum_i M_i / beta_i)^-1 (w - c)
    <= 1}`` contains their sum, and ``phi = max_beta c^T (sum_i M_i / beta_i)^-1 c`` is at most 1
    exactly when the origin lies in the sum (docs/method.md#optimal-weights). The maximiser satisfies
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
