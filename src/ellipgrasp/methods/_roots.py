"""Vectorised safeguarded Newton iteration for monotone scalar equations, and the two secular
equations of the ellipsoid method (the confocal root of d2 and the exact distance).

All functions work on the last axis of their arrays (the D eigen-coordinates) and broadcast over
the leading ones.
"""

from __future__ import annotations

import numpy as np

_ITERATIONS = 80
_RTOL = 4e-16


def solve_increasing(fun, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Root of an increasing function bracketed by ``fun(lo) <= 0 <= fun(hi)``.

    ``fun(x)`` returns ``(value, derivative)``. Newton steps that leave the bracket are replaced by
    bisection, so the iteration always converges; Newton makes it quadratic near the root.
    """
    lo = np.array(lo, dtype=np.float64)
    hi = np.array(hi, dtype=np.float64)
    x = 0.5 * (lo + hi)
    for _ in range(_ITERATIONS):
        value, slope = fun(x)
        lo = np.where(value <= 0.0, x, lo)
        hi = np.where(value >= 0.0, x, hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = x - value / slope
        bad = ~((step > lo) & (step < hi))
        new = np.where(bad, 0.5 * (lo + hi), step)
        done = (np.abs(new - x) <= _RTOL * np.abs(x) + 1e-300) | (value == 0.0) | (hi - lo <= _RTOL * np.abs(hi))
        x = np.where(value == 0.0, x, new)
        if np.all(done):
            break
    return x


def confocal_gap(mu: np.ndarray, g: np.ndarray, target: np.ndarray) -> np.ndarray:
    """x = min(mu) - s > 0 with ``sum_k g_k^2 / (mu_k - s) = target`` (paper Eq. 30).

    Returned as the gap below the smallest eigenvalue, not s itself, so that a root very close to
    min(mu) keeps its precision.

    Parameters
    ----------
    mu : (..., D) eigenvalues of A^-1, ascending, > 0.
    g : (..., D) centre in the eigenbasis.
    target : (...) right-hand side (m, or less for the paper's Eq. 31 approximation), > 0.

    Returns
    -------
    (...) x >= 0. Where the root does not exist on that branch (the component of g along the
    smallest mu is zero and the sum stays below target) the limit x = 0 is returned.
    """
    g2 = g * g
    mu0 = mu[..., :1]
    gap = mu - mu0  # (..., D) >= 0
    target = np.asarray(target, dtype=np.float64)
    total = np.sum(g2, axis=-1)
    bottom = np.sum(np.where(gap <= 1e-12 * mu[..., -1:], g2, 0.0), axis=-1)
    # f(x) = sum g2 / (gap + x) with x = mu0 - s > 0; bracket: bottom/x <= f <= total/x.
    x_lo = bottom / target
    x_hi = total / target

    def psi(x):  # 1/f - 1/target, increasing in x
        x = x[..., None]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            terms = np.where(g2 > 0.0, g2 / (gap + x), 0.0)
            f = np.sum(terms, axis=-1)
            # psi' = sum_k g2_k / (gap_k + x)^2 / f^2 = sum_k (term_k / f)^2 / g2_k: no overflow near the pole
            share = terms / f[..., None]
            slope = np.sum(np.where(g2 > 0.0, share * share / np.where(g2 > 0.0, g2, 1.0), 0.0), axis=-1)
            return 1.0 / f - 1.0 / target, slope

    # The root exists on this branch unless f(0+) (finite only when bottom == 0) is below target.
    with np.errstate(divide="ignore", invalid="ignore"):
        f0 = np.sum(np.where(gap > 0.0, g2 / gap, 0.0), axis=-1)
    missing = (bottom == 0.0) & (f0 <= target)
    # At the root bottom / x + f0 >= f(x) = target, so x <= bottom / (target - f0) where f0 < target: a
    # tight upper end when c barely reaches the shortest axis (x tiny: rounding-level components of
    # c), where bisection from total / target would not get down to x within the iteration limit.
    with np.errstate(divide="ignore", invalid="ignore"):
        x_near = np.where((f0 < target) & (bottom > 0.0), bottom / (target - f0), np.inf)
    x_hi = np.minimum(x_hi, np.maximum(x_near, x_lo))
    x_lo = np.where(missing, 0.0, x_lo)
    x_hi = np.where(missing | (x_hi <= x_lo), np.maximum(x_lo, x_hi), x_hi)
    x = solve_increasing(psi, x_lo, np.where(x_hi > x_lo, x_hi, x_lo + 1.0))
    return np.where(missing, 0.0, np.where(x_hi > x_lo, x, x_lo))


def ellipsoid_distance(lam: np.ndarray, g: np.ndarray, m: float) -> np.ndarray:
    """Euclidean distance from the origin to the boundary ``(w - c)^T A (w - c) = m``.

    The length of :func:`nearest_point`; same arguments. Returns (...) float, unsigned (the caller
    signs it by ``e < m``).
    """
    return np.sqrt(np.sum(np.square(nearest_point(lam, g, m)), axis=-1))


def nearest_point(lam: np.ndarray, g: np.ndarray, m: float) -> np.ndarray:
    """The point of the boundary ``(w - c)^T A (w - c) = m`` nearest the origin, in A's eigenbasis.

    Works in A's eigenbasis (``lam`` its eigenvalues, ``g = V^T c``). Eigenvalues equal to 0 mark
    directions the ellipsoid does not extend in and are skipped (the caller adds the off-range
    part). Lagrange: the nearest boundary point is ``p = g + y`` with ``y_k = -g_k / (1 + t lam_k)``
    and t the root of ``sum_k lam_k g_k^2 / (1 + t lam_k)^2 = m`` on ``t > -1 / max(lam)`` (GUIDE
    section 2, one monotone root), solved in ``u = 1 + t max(lam)``.

    Parameters
    ----------
    lam : (..., D) float, >= 0 with max > 0.
    g : (..., D) float.
    m : float, the level.

    Returns
    -------
    (..., D) float, the nearest point's eigen-coordinates (0 on skipped directions).
    """
    g2 = g * g
    lam_max = np.max(lam, axis=-1, keepdims=True)
    r = lam / lam_max  # (..., D) in [0, 1]
    active = r > 0.0
    top = r >= 1.0 - 1e-12
    # eigenvalues within 1e-12 of the largest are the largest (their differences are rounding): with
    # the origin near the centre the root u is tiny and den = 1 - r + r u would be swamped by 1 - r
    r = np.where(top, 1.0, r)
    e = np.sum(lam * g2, axis=-1)
    root_e = np.sqrt(e / m)
    g2_top = np.sum(np.where(top, g2, 0.0), axis=-1)
    r_min = np.min(np.where(active, r, 1.0), axis=-1)

    def phi(u):  # F(u)^-1/2 - m^-1/2, increasing in u
        den = 1.0 - r + r * u[..., None]
        with np.errstate(divide="ignore", invalid="ignore"):
            terms = np.where(active & (g2 > 0.0), lam * g2 / den**2, 0.0)
            dterms = np.where(active & (g2 > 0.0), -2.0 * lam * g2 * r / den**3, 0.0)
        F = np.sum(terms, axis=-1)
        dF = np.sum(dterms, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return F**-0.5 - m**-0.5, -0.5 * F**-1.5 * dF

    inside = e < m
    u_lo = np.where(inside, np.sqrt(g2_top * lam_max[..., 0] / m), root_e)
    u_hi = np.where(inside, root_e, 1.0 + (root_e - 1.0) / r_min)
    # Degenerate inner case: no root when the top component of g vanishes and F(0+) <= m.
    den0 = 1.0 - r
    with np.errstate(divide="ignore", invalid="ignore"):
        F0 = np.sum(np.where(active & ~top & (g2 > 0.0), lam * g2 / den0**2, 0.0), axis=-1)
    degenerate = inside & (g2_top == 0.0) & (F0 <= m)
    width = u_hi - u_lo
    safe_hi = np.where(width > 0.0, u_hi, u_lo + 1.0)
    u = solve_increasing(phi, u_lo, safe_hi)
    u = np.where(width > 0.0, u, u_lo)
    u = np.where(degenerate, 0.0, u)
    den = 1.0 - r + r * u[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        point = np.where(active & (g2 > 0.0), g * ((u[..., None] - 1.0) * r / den), 0.0)
        on_top = np.where(active & (g2 > 0.0), lam * g2 / den**2, 0.0)
    # Degenerate: the first top axis takes what the constraint leaves (the point is not unique).
    rest = np.sum(np.where(top, 0.0, on_top), axis=-1)
    first_top = np.arange(lam.shape[-1]) == np.argmax(top, axis=-1)[..., None]
    extra = np.sqrt(np.maximum(m - rest, 0.0) / lam_max[..., 0])
    degenerate_top = top & degenerate[..., None]
    return np.where(degenerate_top, np.where(first_top, extra[..., None], 0.0), point)
