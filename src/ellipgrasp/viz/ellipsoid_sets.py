"""Geometry of a common set of ellipsoids ``{w : (w - c_j)^T A_j (w - c_j) <= level}``: an interior
point and boundary points by ray casting (for pictures and checks)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize


def _levels(points: np.ndarray, centers: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    d = points[..., None, :] - centers  # (P, J, D)
    return np.einsum("pji,jik,pjk->pj", d, shapes, d)


def interior_point(centers: np.ndarray, inverse_shapes: np.ndarray, level: float) -> np.ndarray:
    """A point deep inside the common set: the minimiser of max_j e_j(w) / level.

    Parameters
    ----------
    centers : (J, D) float.
    inverse_shapes : (J, D, D) float, A_j^-1.
    level : float, the right-hand side (m).

    Returns
    -------
    (D,) float. ValueError when the common set is empty.
    """
    shapes = np.linalg.inv(inverse_shapes)
    start = centers.mean(axis=0)
    worst = lambda w: float(np.max(_levels(w[None], centers, shapes)))
    result = minimize(worst, start, method="Nelder-Mead",
                      options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 20000, "maxfev": 40000})
    if result.fun >= level:
        raise ValueError("the common set of the ellipsoids is empty.")
    return result.x


def ray_exit(centers: np.ndarray, inverse_shapes: np.ndarray, level: float, start: np.ndarray,
             directions: np.ndarray) -> np.ndarray:
    """Distance along each unit direction from ``start`` (inside) to the common set's boundary.

    Parameters
    ----------
    directions : (P, D) unit vectors.

    Returns
    -------
    (P,) float, ``min_j`` of the exit distance of ellipsoid j.
    """
    shapes = np.linalg.inv(inverse_shapes)
    d = start - centers  # (J, D)
    a = np.einsum("pi,jik,pk->pj", directions, shapes, directions)
    b = np.einsum("pi,jik,jk->pj", directions, shapes, d)
    e = np.einsum("ji,jik,jk->j", d, shapes, d)
    exit_t = (-b + np.sqrt(np.maximum(b * b - a * (e - level), 0.0))) / a
    return exit_t.min(axis=1)


def boundary_points(centers: np.ndarray, inverse_shapes: np.ndarray, level: float, count: int = 20000,
                    seed: int = 0, start: np.ndarray | None = None) -> np.ndarray:
    """(count, D) points on the boundary of the common set, along random rays from an interior point."""
    rng = np.random.default_rng(seed)
    start = interior_point(centers, inverse_shapes, level) if start is None else start
    u = rng.normal(size=(count, centers.shape[-1]))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return start + ray_exit(centers, inverse_shapes, level, start, u)[:, None] * u
