"""The numpy reference measures of one GWS ellipsoid ``{(w - c)^T A (w - c) <= level}``, from the
eigen-decomposition of A^-1: the force-closure value e, d1 (homothetic), d2 (confocal), the exact signed
distance and the rejection margin; and the two secular equations behind them (the confocal root of d2
and the exact distance), solved by a vectorised safeguarded Newton iteration.

All functions work on the last axis of their arrays (the D eigen-coordinates) and broadcast over the
leading ones. The formulas: docs/method.md. This module imports no other ellipgrasp module.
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

    def psi(y):  # 1/f - 1/target at x = y * unit, increasing in y
        x = (y * unit)[..., None]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            terms = np.where(g2 > 0.0, g2 / (gap + x), 0.0)
            f = np.sum(terms, axis=-1)
            # d psi / dy = unit sum_k g2_k / (gap_k + x)^2 / f^2 = sum_k (term_k / f) (unit / (gap_k + x)) / f:
            # no squares of the terms, and in the bracket's units (a slope in x, about 1 / g2_0, is past
            # the float range when g_0 is near 1e-155, and a slope that overflowed stopped Newton early)
            share = terms / f[..., None]
            slope = np.sum(np.where(g2 > 0.0, share * (unit[..., None] / (gap + x)), 0.0), axis=-1) / f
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
    upper = np.where(x_hi > x_lo, x_hi, x_lo + 1.0)
    unit = np.where(upper > 0.0, upper, 1.0)  # x is solved for as y = x / unit in (x_lo / unit, 1]
    x = unit * solve_increasing(psi, x_lo / unit, upper / unit)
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
    and t the root of ``sum_k lam_k g_k^2 / (1 + t lam_k)^2 = m`` on ``t > -1 / max(lam)`` (one
    monotone root, docs/method.md#exact-euclidean-distance), solved in ``u = 1 + t max(lam)``.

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
    # Degenerate inner case: no root when the top component of g vanishes and F(0+) <= m; a component
    # below NO_COMPONENT |g| counts as none (the root is then within about its square of u = 0).
    den0 = 1.0 - r
    with np.errstate(divide="ignore", invalid="ignore"):
        F0 = np.sum(np.where(active & ~top & (g2 > 0.0), lam * g2 / den0**2, 0.0), axis=-1)
    degenerate = inside & (g2_top <= NO_COMPONENT**2 * np.sum(g2, axis=-1)) & (F0 <= m)
    # F's other terms only fall as u grows, so at the root lam_max g_top^2 / u^2 >= m - F0: a tight
    # upper end u <= sqrt(lam_max g_top^2 / (m - F0)) where the root sits next to u = 0, which
    # bisection from root_e would not reach within the iteration limit
    with np.errstate(divide="ignore", invalid="ignore"):
        u_near = np.where(inside & (F0 < m) & (g2_top > 0.0), np.sqrt(g2_top * lam_max[..., 0] / (m - F0)), np.inf)
    u_hi = np.where(inside, np.minimum(u_hi, np.maximum(u_near, u_lo)), u_hi)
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


#: A combination whose smallest eigenvalue of A^-1 is below this share of the largest is flat.
FLAT_TOLERANCE = 1e-10
#: A centre component along the shortest axis at most this share of |c| counts as none: the
#: distance's multiplier then sits at the pole (docs/method.md#exact-distance-at-the-pole).
NO_COMPONENT = 1e-12
#: A line whose discriminant is within this share of q^2 of zero touches the ellipsoid (docs/method.md#homothetic-measure-d1).
TANGENT = 1e-6


def eigen_terms(A_inv: np.ndarray, c: np.ndarray):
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


def signed_from_terms(lam, g, flat, g_null2, e_range, level):
    """Signed exact distance (positive inside) from the eigen terms; a flat ellipsoid gets minus the
    distance to the flat solid ellipsoid (0 when the origin is in it)."""
    distance = ellipsoid_distance(lam, g, level)
    signed = np.where(e_range < level, distance, -distance)
    off = np.sqrt(g_null2 + np.where(e_range > level, distance, 0.0) ** 2)
    return np.where(flat, -off, signed) + 0.0  # + 0.0 turns -0.0 into 0.0


def signed_distance(A_inv: np.ndarray, c: np.ndarray, level: float = 1.0) -> np.ndarray:
    """Signed distance from the origin to the boundary of {(w - c)^T A (w - c) <= level}, (...) float."""
    _, lam, g, flat, g_null2, _ = eigen_terms(A_inv, c)
    return signed_from_terms(lam, g, flat, g_null2, np.sum(lam * g * g, axis=-1), level)


def line_distance(lam, g, h, e, m, fallback):
    """Signed distance from the origin to the boundary along direction h (eigenbasis).

    The line ``w = d h`` meets ``(w - c)^T A (w - c) = m`` where
    ``(h^T A h) d^2 - 2 (c^T A h) d + (e - m) = 0`` (Eq. 27); the nearer root's distance is
    ``(sqrt(b^2 + a (m - e)) - b) / a``, positive inside. Where the line misses, ``-fallback``; a
    discriminant within ``TANGENT b^2`` of zero is a tangent line, ``d = -b / a`` (near tangency the root
    is ill-conditioned and rounding decides whether the line meets the ellipsoid at all).
    """
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    a = np.sum(lam * h * h, axis=-1)
    b = np.sum(lam * g * h, axis=-1)
    disc = b * b + a * (m - e)
    touch = np.abs(disc) <= TANGENT * b * b
    with np.errstate(invalid="ignore", divide="ignore"):
        d = (np.sqrt(np.where(touch, 0.0, np.maximum(disc, 0.0))) - b) / a
    return np.where(touch | (disc >= 0.0), d, -fallback)


def measures(A_inv: np.ndarray, c: np.ndarray, m: int, confocal: str):
    """e, d1, d2 and the signed exact distance of each GWS ellipsoid; arrays (..., J)."""
    mu, lam, g, flat, g_null2, _ = eigen_terms(A_inv, c)
    D = mu.shape[-1]
    e_range = np.sum(lam * g * g, axis=-1)
    e = np.where(flat & (g_null2 > 0.0), np.inf, e_range)

    signed = signed_from_terms(lam, g, flat, g_null2, e_range, m)

    # Direction of the homothetic ellipsoid's normal at the origin, A c (Eq. 25).
    h1 = lam * g
    zero_g = np.all(h1 == 0.0, axis=-1)
    shortest = np.zeros_like(g)
    np.put_along_axis(shortest, np.argmax(lam, axis=-1)[..., None], 1.0, axis=-1)
    h1 = np.where(zero_g[..., None], shortest, h1)
    safe_e = e_range
    d1 = line_distance(lam, g, h1, safe_e, m, np.abs(signed))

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
    d2 = line_distance(lam, g, h2, safe_e, m, np.abs(signed))

    d1 = np.where(flat, signed, d1)
    d2 = np.where(flat, signed, d2)
    # rejection margin -(e - m) / (2 |A c|): an upper bound of -distance where the origin is outside
    with np.errstate(divide="ignore", invalid="ignore"):
        margin = np.where(flat, d1, -(e_range - m) / (2.0 * np.linalg.norm(lam * g, axis=-1)))
    return e, d1, d2, signed, flat, margin
