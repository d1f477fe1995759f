"""d2 where the confocal root sits at, or next to, the pole (numba, scalar, rare): deflation of the
smallest eigenpair of the tridiagonal form T (docs/method.md#confocal-root-at-the-pole).

With T's smallest eigenpair (l1, v) (Sturm bisection, then inverse iteration), c = g1 v + c_perp and
x = l1 - s > 0, the confocal equation c^T (T - sI)^-1 c = m reads

    g1^2 / x + r(x) = m,   r(x) = c_perp^T (T - sI + alpha v v^T)^-1 c_perp,

where the deflated matrix (alpha > 0) has no pole at l1, so r is smooth there and the root is found in
the shifted variable x without cancellation: x = g1^2 / (m - r(x)), a contraction near the pole. The
confocal normal is (g1 / x) v + (T - sI + alpha v v^T)^-1 c_perp; with g1 = 0 and r(0) <= m there is no
root on the branch and the normal is v, the limit as g1 -> 0 (as the numpy reference does).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ellipgrasp.methods import _measures
from ellipgrasp.methods._kernels.linalg import below, tridiagonal

D = 6
#: A component along the shortest axis at most this share of |c| counts as none (the normal is then
#: the axis itself to that relative precision, and g1^2 / x would underflow); the reference's too.
NO_COMPONENT = _measures.NO_COMPONENT
#: Eigenvalues within this share of the mean diagonal of the smallest count as a double pole (left to
#: the reference: the limit normal is then a direction in a plane).
DOUBLE_GAP = 1e-7


@njit(cache=True, error_model="numpy")
def smallest_eigenvalue(a, b):
    """The smallest eigenvalue of the positive definite tridiagonal (a, b), by Sturm bisection."""
    lo, hi = 0.0, a[0]
    for i in range(D):
        hi = min(hi, a[i])
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if below(a, b, D, mid) >= 1:
            hi = mid
        else:
            lo = mid
    return lo


@njit(cache=True, error_model="numpy")
def centre_distance(S, level):
    """d1 = d2 = distance of an ellipsoid whose centre is the origin (c = 0, so A c gives no direction:
    the shortest axis, as the numpy reference takes it): sqrt(m min eig(S)); S (6, 6) lower triangle."""
    W, a, b, ct, q, c = np.empty((D, D)), np.empty(D), np.zeros(D), np.empty(D), np.empty(D), np.zeros(D)
    tridiagonal(S, c, D, W, a, b, ct, q)
    return np.sqrt(level * smallest_eigenvalue(a, b))


@njit(cache=True, error_model="numpy")
def _cholesky(B, L):
    """Dense B = L L^T (lower); False unless positive definite."""
    for j in range(D):
        s = B[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, D):
            t = B[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    return True


@njit(cache=True, error_model="numpy")
def _solve(L, r, x):
    """x = (L L^T)^-1 r."""
    for i in range(D):
        t = r[i]
        for k in range(i):
            t -= L[i, k] * x[k]
        x[i] = t / L[i, i]
    for i in range(D - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, D):
            t -= L[k, i] * x[k]
        x[i] = t / L[i, i]


@njit(cache=True, error_model="numpy")
def _smallest_pair(a, b, B, L, v, y):
    """(l1, ok): T's smallest eigenvalue by Sturm bisection and its unit eigenvector into v (inverse
    iteration just below it); ok False where it is (nearly) double, or at most FLAT_TOLERANCE x trace
    (a flat ellipsoid by the reference's test, which then decides)."""
    scale = 0.0
    for i in range(D):
        scale += a[i] / D
    lo = smallest_eigenvalue(a, b)
    hi = lo
    if lo <= _measures.FLAT_TOLERANCE * scale * D:  # (nearly) flat, as the reference decides: its verdict
        return lo, False
    if below(a, b, D, hi + DOUBLE_GAP * scale) >= 2:
        return lo, False
    for i in range(D):  # a start with no special direction: symmetric objects make sparse eigenvectors
        v[i] = np.sqrt(i + 2.0) - np.floor(np.sqrt(i + 2.0)) + 0.1
    # inverse iteration a little below l1 (at l1 itself the factorisation can fail by rounding); the
    # other components shrink by (l1 - sigma) / (l2 - sigma) < 1e-4 per step. v is set before _dense
    # reads it (with alpha = 0 a NaN left in the caller's work array would still poison B)
    _dense(a, b, -(lo - 1e-10 * scale), 0.0, v, B)
    if not _cholesky(B, L):
        return lo, False
    for _ in range(5):
        _solve(L, v, y)
        n = np.sqrt(np.sum(y * y))
        for i in range(D):
            v[i] = y[i] / n
    return lo, True


@njit(cache=True, error_model="numpy")
def _dense(a, b, shift, alpha, v, B):
    """B = T + shift I + alpha v v^T (dense); v is not read where alpha is 0."""
    for i in range(D):
        for j in range(D):
            B[i, j] = alpha * v[i] * v[j] if alpha != 0.0 else 0.0
        B[i, i] += a[i] + shift
    for i in range(D - 1):
        B[i + 1, i] += b[i]
        B[i, i + 1] += b[i]


@njit(cache=True, error_model="numpy")
def _deflated_terms(a, b, l1, x, alpha, v, p, B, L, y, q):
    """(p^T y, |y|^2, y^T q) with y = P_perp B^-1 p and q = P_perp B^-1 y, B = T - (l1 - x) I + alpha v v^T
    (on the complement of v, B is T + t I with t = x - l1); p^T y = -inf where the factorisation failed.
    For d2, p^T y is r(x) and -|y|^2 its derivative in x."""
    _dense(a, b, -(l1 - x), alpha, v, B)
    if not _cholesky(B, L):
        return -np.inf, 0.0, 0.0
    _solve(L, p, y)
    proj = np.sum(v * y)
    for i in range(D):
        y[i] -= proj * v[i]
    _solve(L, y, q)
    proj = np.sum(v * q)
    for i in range(D):
        q[i] -= proj * v[i]
    return np.sum(p * y), np.sum(y * y), np.sum(y * q)


@njit(cache=True, error_model="numpy")
def _deflated_root(a, b, l1, g1, alpha, v, p, B, L, y, q, level, x):
    """The root x > 0 of g(x) = g1^2 / x + r(x) = m (g decreasing), from x: Newton steps on 1 / g, which
    is nearly linear next to the pole, kept inside the bracket (else bisection or doubling); -1.0 where
    it did not settle."""
    lo, hi = 0.0, np.inf
    for _ in range(200):
        r, yy, _ = _deflated_terms(a, b, l1, x, alpha, v, p, B, L, y, q)
        if r == -np.inf:
            return -1.0
        g = g1 * g1 / x + r
        dg = -g1 * g1 / (x * x) - yy
        if g > level:
            lo = x
        else:
            hi = x
        new = x + (1.0 / level - 1.0 / g) / (-dg / (g * g))
        if not (new > lo and new < hi):
            new = 0.5 * (lo + hi) if np.isfinite(hi) else 4.0 * x
        if abs(new - x) <= 1e-15 * x:
            return new
        x = new
    return -1.0


@njit(cache=True, error_model="numpy")
def near_pole_d2(a, b, ct, level):
    """d2 of the ellipsoid with tridiagonal form (a, b) and centre ct (the origin inside) by deflation;
    -inf where it must go to the reference (a double pole, or a root search that did not settle).

    Length: one computation (eigenpair, deflated root, normal, distance) sharing its work arrays.
    """
    B, L = np.empty((D, D)), np.empty((D, D))
    v, y, p, u = np.empty(D), np.empty(D), np.empty(D), np.empty(D)
    l1, ok = _smallest_pair(a, b, B, L, v, y)
    if not ok:
        return -np.inf
    alpha = 0.0
    for i in range(D):
        alpha += a[i] / D
    g1 = np.sum(v * ct)
    for i in range(D):
        p[i] = ct[i] - g1 * v[i]  # c_perp
    r0, _, _ = _deflated_terms(a, b, l1, 0.0, alpha, v, p, B, L, y, u)
    if r0 == -np.inf:
        return -np.inf
    if abs(g1) <= NO_COMPONENT * np.sqrt(np.sum(ct * ct)) and r0 <= level:
        # no root on the branch, or one within about g1^2 of the pole whose normal is v to about g1 / |c|:
        # the normal is v, the limit as g1 -> 0
        g1 = 0.0
        x = 0.0
    else:
        x = g1 * g1 / (level - r0) if r0 < level else alpha
        x = _deflated_root(a, b, l1, g1, alpha, v, p, B, L, y, u, level, x)
        if not x > 0.0:
            return -np.inf
        _deflated_terms(a, b, l1, x, alpha, v, p, B, L, y, u)
    # the normal, then the distance along it (Eq. 27 with T's unshifted inverse)
    for i in range(D):
        u[i] = v[i] if g1 == 0.0 else g1 / x * v[i] + y[i]
    un = np.sqrt(np.sum(u * u))
    for i in range(D):
        u[i] /= un
    _dense(a, b, 0.0, 0.0, v, B)
    if not _cholesky(B, L):
        return -np.inf
    _solve(L, ct, y)  # h = A c
    e = np.sum(ct * y)
    bb = np.sum(y * u)
    _solve(L, u, p)
    aa = np.sum(u * p)
    disc = bb * bb + aa * (level - e)
    return (np.sqrt(disc) - bb) / aa if disc >= 0.0 else -np.inf


@njit(cache=True, error_model="numpy")
def near_pole_distance(a, b, ct, level):
    """The exact distance from the origin (inside) to the boundary of the ellipsoid with tridiagonal
    form (a, b) of S = A^-1 and centre ct, where the Lagrange multiplier sits at, or next to, the pole
    t = -l1 (docs/method.md#exact-distance-at-the-pole); -1.0 where it must go to the reference (a
    double smallest eigenvalue, or a root that did not settle).

    With c = g1 v + p and t = x - l1, z = (S + t I)^-1 c has z_1 = g1 / x along v and y = (S + t I)^-1 p
    beside it, and the boundary condition z^T S z = m reads g(x) = l1 g1^2 / x^2 + R(x) = m with
    R = p^T y - t |y|^2 smooth at the pole: solved in x by Newton on g^-1/2 (nearly linear there). The
    distance is |t| |z|. With g1 = 0 and R(0) <= m (no root on the branch) the nearest point has the
    free component z_1^2 = (m - R(0)) / l1 at t = -l1.

    Length: one computation (eigenpair, root, distance) sharing its work arrays.
    """
    B, L = np.empty((D, D)), np.empty((D, D))
    v, y, p, q = np.empty(D), np.empty(D), np.empty(D), np.empty(D)
    l1, ok = _smallest_pair(a, b, B, L, v, y)
    if not ok or not l1 > 0.0:
        return -1.0
    alpha = 0.0
    for i in range(D):
        alpha += a[i] / D
    g1 = np.sum(v * ct)
    for i in range(D):
        p[i] = ct[i] - g1 * v[i]
    py, yy, _ = _deflated_terms(a, b, l1, 0.0, alpha, v, p, B, L, y, q)
    if py == -np.inf:
        return -1.0
    R0 = py + l1 * yy
    if abs(g1) <= NO_COMPONENT * np.sqrt(np.sum(ct * ct)) and R0 <= level:
        return l1 * np.sqrt(yy + (level - R0) / l1)
    lo, hi = 0.0, l1  # g(0+) = inf > m, g(l1) = e < m (t = 0)
    x = g1 * np.sqrt(l1 / (level - R0)) if R0 < level else 0.5 * l1
    x = min(abs(x), 0.5 * l1)
    target = 1.0 / np.sqrt(level)
    for _ in range(200):
        t = x - l1
        py, yy, yq = _deflated_terms(a, b, l1, x, alpha, v, p, B, L, y, q)
        if py == -np.inf:
            return -1.0
        g = l1 * g1 * g1 / (x * x) + py - t * yy
        dg = -2.0 * l1 * g1 * g1 / (x * x * x) - 2.0 * yy + 2.0 * t * yq
        phi = 1.0 / np.sqrt(g) - target  # increasing in x
        if phi == 0.0:
            return (l1 - x) * np.sqrt(g1 * g1 / (x * x) + yy)
        if phi < 0.0:
            lo = x
        else:
            hi = x
        new = x + 2.0 * phi * g * np.sqrt(g) / dg  # x - phi / phi', phi' = -dg / (2 g^1.5)
        if not (new > lo and new < hi):
            new = 0.5 * (lo + hi)
        if abs(new - x) <= 1e-15 * x:
            _, yy, _ = _deflated_terms(a, b, l1, new, alpha, v, p, B, L, y, q)
            return (l1 - new) * np.sqrt(g1 * g1 / (new * new) + yy)
        x = new
    return -1.0
