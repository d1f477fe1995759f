"""Compiled (numba) kernels of the ellipsoid method: one pass per grasp, no eigen-decomposition.

- The verdict (and the summary mode's e, d1 and pruning bound) uses a Cholesky factor of
  ``S = A_j^-1``: ``e = c^T A c = |L^-1 c|^2``, ``e < m`` with early rejection at the first failure;
  d1 along ``h = A c`` (Eq. 25): ``b = |h|``, ``a = |L^-1 h|^2 / |h|^2`` (Eq. 27).
- The roots work on S's Householder tridiagonal form T = Q^T S Q (every measure is invariant under
  Q), where a shifted factorisation costs O(D):
  d2's confocal root s of ``c^T (S - s I)^-1 c = m`` (Eq. 30) by a one-pole model fitted to f, f'
  and f'' (third order), bracketed by the sign of f - m and by failed factorisations; the exact
  distance's t with ``z^T S z = m``, ``z = (S + t I)^-1 c`` (the GUIDE's Lagrange condition), by a
  double-pole model of ``F(t) = z^T S z``, started from the values at t = 0 that the unshifted
  factor gives; distance ``|t| |z|``.

A grasp whose matrices are (nearly) singular, or whose root iteration does not settle (or settles
within POLE_GAP of a pole, where rounding would show), gets status 1 and is recomputed by the reference
implementation (numpy, eigen-decomposition).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

_MAX_ITER = 100
#: Confocal roots closer to the pole than this share of the mean eigenvalue go to the reference.
POLE_GAP = 1e-10
_FLAT = 1e-10  # pivot^2 below this share of the largest diagonal entry: leave to the reference


@njit(cache=True, inline="always", error_model="numpy")
def _cholesky(S, L, D, shift, tol):
    """L L^T = S + shift I from S's lower triangle. L's diagonal holds the reciprocals 1 / L_jj (the
    solves multiply by them). False where a pivot is <= tol x the largest diagonal entry."""
    big = 0.0
    for j in range(D):
        v = S[j, j] + shift
        if v > big:
            big = v
    for j in range(D):
        s = S[j, j] + shift
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > tol * big:
            return False
        inv = 1.0 / np.sqrt(s)
        L[j, j] = inv
        for i in range(j + 1, D):
            t = S[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t * inv
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _forward(L, b, x, D):
    """x = L^-1 b (L from _cholesky, reciprocal diagonal)."""
    for i in range(D):
        t = b[i]
        for k in range(i):
            t -= L[i, k] * x[k]
        x[i] = t * L[i, i]


@njit(cache=True, inline="always", error_model="numpy")
def _back(L, y, x, D):
    """x = L^-T y (L from _cholesky, reciprocal diagonal)."""
    for i in range(D - 1, -1, -1):
        t = y[i]
        for k in range(i + 1, D):
            t -= L[k, i] * x[k]
        x[i] = t * L[i, i]


@njit(cache=True, inline="always", error_model="numpy")
def _dot(a, b, D):
    t = 0.0
    for i in range(D):
        t += a[i] * b[i]
    return t


@njit(cache=True, inline="always", error_model="numpy")
def _tridiagonal(S, c, D, W, a, b, ct, v):
    """Householder reduction Q^T S Q = T (diagonal a, off-diagonal b[:D-1]) and ct = Q^T c, from S's
    lower triangle. Every measure is invariant under Q, so the roots are found on T, where a shifted
    factorisation costs O(D) instead of O(D^3)."""
    for r in range(D):
        ct[r] = c[r]
        for col in range(r + 1):
            W[r, col] = S[r, col]
            W[col, r] = S[r, col]
    for k in range(D - 2):
        tail2 = 0.0  # squared norm below the subdiagonal
        for i in range(k + 2, D):
            tail2 += W[i, k] * W[i, k]
        x0 = W[k + 1, k]
        a[k] = W[k, k]
        if tail2 == 0.0:  # already tridiagonal in this column
            b[k] = x0
            continue
        alpha = -np.sqrt(x0 * x0 + tail2) if x0 >= 0.0 else np.sqrt(x0 * x0 + tail2)
        vv = tail2 + (x0 - alpha) * (x0 - alpha)
        b[k] = alpha
        scale = 1.0 / np.sqrt(vv)
        v[k + 1] = (x0 - alpha) * scale
        for i in range(k + 2, D):
            v[i] = W[i, k] * scale
        # W <- H W H on the trailing block, H = I - 2 v v^T: W -= 2 (v p'^T + p' v^T), p' = p - (v.p) v
        vp = 0.0
        for i in range(k + 1, D):
            t = 0.0
            for j in range(k + 1, D):
                t += W[i, j] * v[j]
            W[i, k] = t  # p stored in the finished column
            vp += v[i] * t
        for i in range(k + 1, D):
            W[i, k] -= vp * v[i]
        for i in range(k + 1, D):
            for j in range(k + 1, i + 1):
                W[i, j] -= 2.0 * (v[i] * W[j, k] + W[i, k] * v[j])
                W[j, i] = W[i, j]
        vc = 0.0
        for i in range(k + 1, D):
            vc += v[i] * ct[i]
        for i in range(k + 1, D):
            ct[i] -= 2.0 * vc * v[i]
    if D >= 2:
        a[D - 2] = W[D - 2, D - 2]
        b[D - 2] = W[D - 1, D - 2]
    a[D - 1] = W[D - 1, D - 1]


@njit(cache=True, inline="always", error_model="numpy")
def _tri_factor(a, b, D, shift, tol, ip, lr):
    """T + shift I = L diag(p) L^T (L unit lower bidiagonal, subdiagonal lr); ip = 1 / p.
    False where a pivot is <= tol x the largest diagonal entry (tol 0: not positive definite).

    The pivots come from the leading minors q_i = (a_i + shift) q_(i-1) - b_(i-1)^2 q_(i-2),
    p_i = q_i / q_(i-1): the same recurrence as p_i = a_i + shift - b_(i-1)^2 / p_(i-1) multiplied
    through, so as accurate, but its chain has no division (the divisions then run side by side).
    """
    big = 0.0
    for i in range(D):
        big = max(big, a[i] + shift)
    lim = tol * big
    q2 = 1.0
    q1 = a[0] + shift
    if not q1 > lim:
        return False
    ip[0] = 1.0 / q1
    for i in range(1, D):
        q = (a[i] + shift) * q1 - b[i - 1] * b[i - 1] * q2
        if not q > lim * q1:
            return False
        ip[i] = q1 / q
        q2 = q1
        q1 = q
    for i in range(D - 1):
        lr[i] = b[i] * ip[i]
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _tri_solve(ip, lr, r, y, x, D):
    """x = (T + shift I)^-1 r from _tri_factor; returns r^T x. y is scratch (x may be r)."""
    y[0] = r[0]
    for i in range(1, D):
        y[i] = r[i] - lr[i - 1] * y[i - 1]
    quad = 0.0
    for i in range(D):
        quad += y[i] * y[i] * ip[i]
    x[D - 1] = y[D - 1] * ip[D - 1]
    for i in range(D - 2, -1, -1):
        x[i] = y[i] * ip[i] - lr[i] * x[i + 1]
    return quad


@njit(cache=True, inline="always", error_model="numpy")
def _tri_quad(ip, lr, r, y, D):
    """r^T (T + shift I)^-1 r from _tri_factor."""
    y[0] = r[0]
    quad = y[0] * y[0] * ip[0]
    for i in range(1, D):
        y[i] = r[i] - lr[i - 1] * y[i - 1]
        quad += y[i] * y[i] * ip[i]
    return quad


@njit(cache=True, inline="always", error_model="numpy")
def _distance(a, b, c, D, level, e, hh, f2, ip, lr, y, z, q):
    """Exact distance from the origin to the boundary (unsigned), on the tridiagonal form; -1.0 when it
    did not settle. Needs e, hh = |A c|^2 and f2 = c^T A^3 c (F, F' and F'' at t = 0)."""
    scale = 0.0
    for i in range(D):
        scale += a[i]
    scale /= D
    t = 0.0
    lo = -np.inf  # largest t known with phi < 0 (or infeasible)
    hi = np.inf  # smallest t known with phi > 0
    target = 1.0 / np.sqrt(level)
    # at t = 0: z = A c, so F = e, F' = -2 |A c|^2, F'' = 6 c^T A^3 c
    F, zz, dF, d2F = e, hh, -2.0 * hh, 6.0 * f2
    step = np.inf  # the last model step (relative to the pole distance), inf after a bisection
    for it in range(_MAX_ITER):
        if it > 0:
            if not _tri_factor(a, b, D, t, 0.0, ip, lr):
                lo = t
                t = 0.5 * (lo + hi)
                step = np.inf
                continue
            cz = _tri_solve(ip, lr, c, y, z, D)  # z = (S + tI)^-1 c
            zz = _dot(z, z, D)
            F = cz - t * zz  # z^T S z
            zq = _tri_solve(ip, lr, z, y, q, D)  # q = (S + tI)^-1 z
            dF = -2.0 * (zz - t * zq)
            d2F = 6.0 * (zq - t * _dot(q, q, D))
        if F <= 0.0 or dF >= 0.0:
            return -1.0
        pole = -2.0 * F / dF  # x = mu_min + t, the distance to the nearest pole, estimated
        x = -3.0 * dF / d2F if d2F > 0.0 else -1.0  # the model's pole distance
        if step <= 1e-6 * x:
            # t came by a model step of at most 1e-6 of the model's pole distance: its third-order
            # error puts t within about 1e-18 of that of the root, below rounding
            if pole < 1e-6 * (abs(t) + scale):
                return -1.0
            return abs(t) * np.sqrt(zz)
        rF = 1.0 / np.sqrt(F)
        phi = rF - target
        if phi < 0.0:
            lo = t
        elif phi > 0.0:
            hi = t
        else:
            return abs(t) * np.sqrt(zz)
        # model F by one double pole and a constant, alpha / (x0 + t)^2 + gamma, fitted to F, F' and
        # F'' = 6 (z^T q - t |q|^2); its root is third order. Newton on phi where the fit fails.
        new = np.nan
        if x > 0.0:
            alpha = -0.5 * dF * x * x * x
            rest = level - (F - alpha / (x * x))
            if rest > 0.0:
                new = t - x + np.sqrt(alpha / rest)
        step = abs(new - t)  # nan (never small) unless the model gave the step
        if not np.isfinite(new):
            new = t + 2.0 * phi * F / (rF * dF)
        if not (new > lo and new < hi):
            step = np.inf
            if np.isfinite(lo) and np.isfinite(hi):
                new = 0.5 * (lo + hi)
            elif np.isfinite(hi):  # go left past the pole guard
                new = hi - 2.0 * (abs(hi) + scale)
            else:
                new = lo + 2.0 * (abs(lo) + scale)
        if abs(new - t) <= 4e-16 * (abs(t) + scale):
            # next to a pole, t's rounding would be amplified by scale / x in z: leave such grasps to
            # the reference
            if pole < 1e-6 * (abs(t) + scale):
                return -1.0
            return abs(new) * np.sqrt(zz)
        t = new
    return -1.0


@njit(cache=True, inline="always", error_model="numpy")
def _confocal(a, b, c, D, level, e, inside, h, f2, ip, lr, y, u):
    """Confocal root of Eq. 30 on the tridiagonal form; leaves u = (S - sI)^-1 c (the normal A2 c,
    unnormalised). Needs e, h = A c and f2 = h^T A h at s = 0. False if unsettled."""
    # d2: confocal root s of f(s) = c^T (S - sI)^-1 c = level. Each step fits f by one pole and a
    # constant, alpha / (beta - s) + gamma, to f, f' = |u|^2 and f''/2 = u^T (S - sI)^-1 u
    # (u = (S - sI)^-1 c) and takes the model's root: third order, so a few steps suffice. At s = 0
    # these are e, |h|^2 and h^T A h, already known. Bracket by the sign of f - level; a failed
    # factorisation of S - sI means s >= min eig(S).
    scale = 0.0
    for i in range(D):
        scale += a[i]
    scale /= D
    x = 0.0  # where f, f1, f2 and u were last evaluated
    lo = -np.inf  # f < level here
    hi = np.inf  # f > level here, or infeasible
    if inside:
        lo = 0.0
    else:
        hi = 0.0
    f = e
    f1 = _dot(h, h, D)
    for i in range(D):
        u[i] = h[i]
    settled = False
    for _ in range(_MAX_ITER):
        delta = f1 / f2  # distance to the model's pole
        den = level - f + f1 * delta
        new = x + delta - f1 * delta * delta / den if den > 0.0 else np.nan
        model = new > lo and new < hi
        if not model:
            if np.isfinite(lo) and np.isfinite(hi):
                new = 0.5 * (lo + hi)
            elif np.isfinite(lo):
                new = lo + 2.0 * (abs(lo) + scale)
            else:
                new = hi - 2.0 * (abs(hi) + scale)
        if abs(new - x) <= 1e-15 * (abs(x) + scale):
            # next to the pole (mu_min - x tiny, estimated by f / f'), x's rounding is amplified in u
            # (measured: 6e-8 relative in d2 at a gap of 1e-13 x scale; at gaps above POLE_GAP x scale
            # the worst of 8,192 near-symmetric planner grasps was 3e-12): below it leave such grasps
            # to the reference
            settled = f / f1 >= POLE_GAP * (abs(x) + scale)
            break
        if not _tri_factor(a, b, D, -new, 0.0, ip, lr):
            hi = new
            continue
        step = abs(new - x) if model else np.inf
        x = new
        f = _tri_solve(ip, lr, c, y, u, D)  # u = (S - xI)^-1 c, the normal A2 c
        f1 = _dot(u, u, D)
        f2 = _tri_quad(ip, lr, u, y, D)
        if step <= 1e-6 * (f1 / f2):
            # a model step of at most 1e-6 of the model's pole distance (f' / (f''/2)): x is within
            # about 1e-18 of that of the root (third order), below rounding
            settled = f / f1 >= POLE_GAP * (abs(x) + scale)
            break
        if f < level:
            lo = x
        elif f > level:
            hi = x
        else:
            settled = f / f1 >= POLE_GAP * (abs(x) + scale)
            break
    # An iteration that ends away from f = level found no root on the branch (c has no component
    # along the shortest axis): the reference takes that axis as the direction; leave it to it.
    if settled and not abs(f - level) <= 1e-6 * level:
        settled = False
    return settled


@njit(cache=True, inline="always", error_model="numpy")
def _line(a, b, D, level, e, h, hn, g, ip, lr, y):
    """Signed distance along the unit direction g from the origin to the boundary (Eq. 27 with a =
    g^T A g, b = h.g); np.nan where the line misses (the caller puts minus the distance there)."""
    aa = _tri_quad(ip, lr, g, y, D)
    bb = _dot(h, g, D)
    disc = bb * bb + aa * (level - e)
    return (np.sqrt(disc) - bb) / aa if disc >= 0.0 else np.nan


@njit(cache=True, inline="always", error_model="numpy")
def _combination(S, c, D, level, W, ta, tb, ct, ip, lr, y, h, z, q, u, out):
    """All measures of one GWS ellipsoid: out = [e, d1, d2, signed distance, status]; returns e < level.

    status: 0 done; 1 leave to the reference.
    """
    out[4] = 0.0
    _tridiagonal(S, c, D, W, ta, tb, ct, q)
    ip0, lr0, ips, lrs = ip[:D], lr[:D], ip[D:], lr[D:]  # the unshifted factor stays for d1 and d2
    if not _tri_factor(ta, tb, D, 0.0, _FLAT, ip0, lr0):
        out[4] = 1.0
        return False
    e = _tri_solve(ip0, lr0, ct, y, h, D)  # h = A c
    out[0] = e
    inside = e < level
    hn = np.sqrt(_dot(h, h, D))
    if hn == 0.0 or e < 1e-8 * level:  # origin at (or next to) the centre: directions degenerate
        out[4] = 1.0
        return inside
    f2 = _tri_quad(ip0, lr0, h, y, D)  # h^T A h
    for i in range(D):
        z[i] = h[i] / hn
    d1 = _line(ta, tb, D, level, e, h, hn, z, ip0, lr0, y)
    if not _confocal(ta, tb, ct, D, level, e, inside, h, f2, ips, lrs, y, u):
        out[4] = 1.0
        return inside
    un = np.sqrt(_dot(u, u, D))
    for i in range(D):
        u[i] /= un
    d2 = _line(ta, tb, D, level, e, h, hn, u, ip0, lr0, y)
    dist = _distance(ta, tb, ct, D, level, e, hn * hn, f2, ips, lrs, y, z, q)
    if dist < 0.0:
        out[4] = 1.0
        return inside
    # a line that misses the ellipsoid takes minus the exact distance (GUIDE)
    out[1] = d1 if np.isfinite(d1) else -dist
    out[2] = d2 if np.isfinite(d2) else -dist
    out[3] = dist if inside else -dist
    return inside


@njit(cache=True, inline="always", error_model="numpy")
def _assemble(centers, shapes, combos, j, S, c, D):
    """Lower triangle of S = A_j^-1 = sum_i M_{i,k_i}, and c = c_j, for combination j."""
    m = combos.shape[1]
    for r in range(D):
        c[r] = 0.0
        for col in range(r + 1):
            S[r, col] = 0.0
    for i in range(m):
        k = combos[j, i]
        for r in range(D):
            c[r] += centers[i, k, r]
            for col in range(r + 1):
                S[r, col] += shapes[i, k, r, col]


@njit(cache=True, inline="always", error_model="numpy")
def _grasp_full(centers, shapes, combos, level, b, res, per, S, c, W, ta, tb, ct, ip, lr, y, h, z, q, u, out, D):
    """Every measure of every combination of grasp b. res[:, b] = [fc, d_min, d1, d2, distance, status];
    per[:, b, j] = [e, d1, d2, distance]."""
    J = combos.shape[0]
    closed = True
    best1 = np.inf
    best2 = np.inf
    bestd = np.inf
    for j in range(J):
        _assemble(centers, shapes, combos, j, S, c, D)
        inside = _combination(S, c, D, level, W, ta, tb, ct, ip, lr, y, h, z, q, u, out)
        if out[4] == 1.0:
            res[5, b] = 1.0
            return
        for r in range(4):
            per[r, b, j] = out[r]
        best1 = min(best1, out[1])
        best2 = min(best2, out[2])
        bestd = min(bestd, out[3])
        closed = closed and inside
    res[0, b] = 1.0 if closed else 0.0
    res[1, b] = min(best1, best2)
    res[2, b] = best1
    res[3, b] = best2
    res[4, b] = bestd
    res[5, b] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _grasp_summary(centers, shapes, combos, level, floor, b, res, verdict_only, Sj, Lj, cj, hj, zj, ej, hnj, lbj,
                   W, ta, tb, ct, ip, lr, y, q, u, Linv, D):
    """Verdict with early rejection and, for force-closure grasps, d_min with pruning.

    A combination's d1 and d2 are at least its exact distance, which is at least
    ``(sqrt(|h|^2 + T (m - e)) - |h|) / T`` with h = A c and T = trace(A) >= max eig(A) (from
    ``m = e(w) <= e + 2 |h| |w| + max eig(A) |w|^2`` on the boundary); d2 is computed only where that
    bound is below the smallest value found so far, so d_min is exact. A rejected grasp gets the
    rejection margin ``-(e - m) / (2 |h|)`` of its first failing combination. A force-closure grasp
    whose smallest d1 is below ``floor`` gets that d1 (an upper bound of its d_min, below the
    floor) without the d2 roots: a search that drops grasps below a floor needs no more.
    res[:, b] = [fc, quality, status]. D is passed so that the spatial call site's literal 6 unrolls.
    """
    J = combos.shape[0]
    best = np.inf
    for j in range(J):
        S = Sj[j]
        L = Lj[j]
        c = cj[j]
        _assemble(centers, shapes, combos, j, S, c, D)
        if not _cholesky(S, L, D, 0.0, _FLAT):
            res[2, b] = 1.0
            return
        _forward(L, c, y, D)
        e = _dot(y, y, D)
        if verdict_only:
            if e >= level:
                res[0, b] = 0.0
                res[2, b] = 0.0
                return
            continue
        h = hj[j]
        _back(L, y, h, D)  # h = A c
        hn = np.sqrt(_dot(h, h, D))
        if hn == 0.0 or e < 1e-8 * level:
            res[2, b] = 1.0
            return
        if e >= level:
            res[0, b] = 0.0
            res[1, b] = -(e - level) / (2.0 * hn)
            res[2, b] = 0.0
            return
        z = zj[j]
        _forward(L, h, z, D)
        a = _dot(z, z, D) / (hn * hn)
        best = min(best, (np.sqrt(hn * hn + a * (level - e)) - hn) / a)
        # T = trace(A) = |L^-1|_F^2
        T = 0.0
        for col in range(D):
            for r in range(col, D):
                t = 1.0 if r == col else 0.0
                for k in range(col, r):
                    t -= L[r, k] * Linv[k, col]
                Linv[r, col] = t * L[r, r]
                T += Linv[r, col] * Linv[r, col]
        ej[j] = e
        hnj[j] = hn
        lbj[j] = (np.sqrt(hn * hn + T * (level - e)) - hn) / T
    if not verdict_only and best >= floor:
        for j in range(J):
            if lbj[j] >= best:
                continue
            # d2 on the tridiagonal form (h and A c recomputed there; e and the verdict as above)
            _tridiagonal(Sj[j], cj[j], D, W, ta, tb, ct, q)
            ip0, lr0, ips, lrs = ip[:D], lr[:D], ip[D:], lr[D:]
            if not _tri_factor(ta, tb, D, 0.0, 0.0, ip0, lr0):
                res[2, b] = 1.0
                return
            e = _tri_solve(ip0, lr0, ct, y, zj[j], D)
            h = zj[j]
            hn = np.sqrt(_dot(h, h, D))
            f2 = _tri_quad(ip0, lr0, h, y, D)
            if not _confocal(ta, tb, ct, D, level, e, True, h, f2, ips, lrs, y, u):
                res[2, b] = 1.0
                return
            un = np.sqrt(_dot(u, u, D))
            for i in range(D):
                u[i] /= un
            d2 = _line(ta, tb, D, level, e, h, hn, u, ip0, lr0, y)
            if not np.isfinite(d2):
                res[2, b] = 1.0
                return
            best = min(best, d2)
    res[0, b] = 1.0
    res[1, b] = best
    res[2, b] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _cone_parameters(model, triples, mu, fmax, fmin, kk):
    """(offset, tangential, normal) of ellipsoid kk: the formulas of ``cones.EllipsoidCone``
    (0 paper Eqs. 15-16, 1 single inscribed, 2 custom triples)."""
    if model == 0:
        if kk == 0:
            return fmax, mu * fmax / np.sqrt(2.0), fmax / np.sqrt(2.0)
        return fmax / 2.0, fmax, fmax / 2.0
    if model == 1:
        c = min(fmax / 4.0, (fmax - fmin) / 2.0)
        o = fmax - c
        return o, mu * np.sqrt(max(o * o - c * c, 0.0)), c
    return triples[kk, 0], triples[kk, 1], triples[kk, 2]


@njit(cache=True, inline="always", error_model="numpy")
def _spatial_terms(P, N, center, gamma, model, triples, mu, fmax, fmin, b, centers, shapes, GG, gn, pv, k_from, k_to):
    """centers (m, k, 6) = o G n and the lower triangles of shapes (m, k, 6, 6) =
    a^2 G G^T + (c^2 - a^2) (G n)(G n)^T, for the ellipsoids k_from..k_to-1."""
    m = P.shape[1]
    g = gamma[b]
    for i in range(m):
        px, py, pz = P[b, i, 0] - center[b, 0], P[b, i, 1] - center[b, 1], P[b, i, 2] - center[b, 2]
        nx, ny, nz = N[b, i, 0], N[b, i, 1], N[b, i, 2]
        # G = [I; g [p]x];  G G^T = [[I, g [p]x^T], [g [p]x, g^2 (|p|^2 I - p p^T)]]
        for r in range(6):
            for col in range(6):
                GG[r, col] = 0.0
        for r in range(3):
            GG[r, r] = 1.0
        # g [p]x rows: (0, -pz, py), (pz, 0, -px), (-py, px, 0), and its transpose above
        GG[3, 1], GG[3, 2] = -g * pz, g * py
        GG[4, 0], GG[4, 2] = g * pz, -g * px
        GG[5, 0], GG[5, 1] = -g * py, g * px
        for r in range(3):
            for col in range(3):
                GG[col, 3 + r] = GG[3 + r, col]
        pv[0], pv[1], pv[2] = px, py, pz
        pp = px * px + py * py + pz * pz
        for r in range(3):
            for col in range(3):
                GG[3 + r, 3 + col] = g * g * ((pp if r == col else 0.0) - pv[r] * pv[col])
        gn[0], gn[1], gn[2] = nx, ny, nz
        gn[3] = g * (py * nz - pz * ny)
        gn[4] = g * (pz * nx - px * nz)
        gn[5] = g * (px * ny - py * nx)
        for kk in range(k_from, k_to):
            o, ta, no = _cone_parameters(model, triples, mu[b, i], fmax[b, i], fmin[b, i], kk)
            a2 = ta * ta
            w = no * no - a2
            for r in range(6):
                centers[i, kk, r] = o * gn[r]
                for col in range(r + 1):
                    shapes[i, kk, r, col] = a2 * GG[r, col] + w * gn[r] * gn[col]


#: Kernel modes: every value of every combination; verdict and d_min; verdict only.
FULL, SUMMARY, VERDICT = 0, 1, 2


@njit(cache=True, error_model="numpy")
def _range(start, stop, spatial, P, N, center, gamma, model, triples, mu, fmax, fmin, k, centers_all, shapes_all,
           combos, level, floor, mode, res, per):
    """Grasps start..stop-1: per-contact terms from the raw contacts (spatial) or given. Returns the
    number of grasps left to the reference (status 1)."""
    J, m = combos.shape
    D = 6 if spatial else centers_all.shape[3]
    centers = np.empty((m, k, D))
    shapes = np.empty((m, k, D, D))
    GG = np.empty((6, 6))
    gn = np.empty(6)
    pv = np.empty(3)
    S = np.empty((D, D))
    L = np.zeros((D, D))
    W = np.empty((D, D))
    # ip, lr: two factorisations' scratch (the unshifted one, then the shifted ones of the roots)
    ta, tb, ct, ip, lr = np.empty(D), np.zeros(D), np.empty(D), np.empty(2 * D), np.zeros(2 * D)
    c, y, h, z, q, u = np.empty(D), np.empty(D), np.empty(D), np.empty(D), np.empty(D), np.empty(D)
    out = np.empty(5)
    Sj = np.empty((J, D, D))
    Lj = np.zeros((J, D, D))
    cj, hj, zj = np.empty((J, D)), np.empty((J, D)), np.empty((J, D))
    ej, hnj, lbj = np.empty(J), np.empty(J), np.empty(J)
    Linv = np.zeros((D, D))
    for b in range(start, stop):
        if spatial and mode != FULL:
            # the paper's quick rejection: the first combination (every contact's first ellipsoid)
            # needs only the first ellipsoids' terms
            _spatial_terms(P, N, center, gamma, model, triples, mu, fmax, fmin, b, centers, shapes, GG, gn, pv, 0, 1)
            _assemble(centers, shapes, combos, 0, S, c, 6)
            if not _cholesky(S, L, 6, 0.0, _FLAT):
                res[2, b] = 1.0
                continue
            _forward(L, c, y, 6)
            e = _dot(y, y, 6)
            if e >= level:
                res[0, b] = 0.0
                res[2, b] = 0.0
                if mode == SUMMARY:
                    _back(L, y, h, 6)
                    hn = np.sqrt(_dot(h, h, 6))
                    if hn == 0.0:
                        res[2, b] = 1.0
                    res[1, b] = -(e - level) / (2.0 * hn) if hn > 0.0 else 0.0
                continue
            _spatial_terms(P, N, center, gamma, model, triples, mu, fmax, fmin, b, centers, shapes, GG, gn, pv, 1, k)
            C, M = centers, shapes
        elif spatial:
            _spatial_terms(P, N, center, gamma, model, triples, mu, fmax, fmin, b, centers, shapes, GG, gn, pv, 0, k)
            C, M = centers, shapes
        else:
            C, M = centers_all[b], shapes_all[b]
        if mode == FULL and spatial:
            _grasp_full(C, M, combos, level, b, res, per, S, c, W, ta, tb, ct, ip, lr, y, h, z, q, u, out, 6)
        elif mode == FULL:
            _grasp_full(C, M, combos, level, b, res, per, S, c, W, ta, tb, ct, ip, lr, y, h, z, q, u, out, D)
        elif spatial:
            _grasp_summary(C, M, combos, level, floor, b, res, mode == VERDICT, Sj, Lj, cj, hj, zj, ej, hnj, lbj,
                           W, ta, tb, ct, ip, lr, y, q, u, Linv, 6)
        else:
            _grasp_summary(C, M, combos, level, floor, b, res, mode == VERDICT, Sj, Lj, cj, hj, zj, ej, hnj, lbj,
                           W, ta, tb, ct, ip, lr, y, q, u, Linv, D)
    flagged = 0
    for b in range(start, stop):
        if res[res.shape[0] - 1, b] == 1.0:
            flagged += 1
    return flagged


@njit(cache=True, parallel=True, error_model="numpy")
def _parallel(blocks, spatial, P, N, center, gamma, model, triples, mu, fmax, fmin, k, centers_all, shapes_all,
              combos, level, floor, mode, res, per):
    B = res.shape[1]
    flagged = 0
    for blk in prange(blocks):
        flagged += _range(blk * B // blocks, (blk + 1) * B // blocks, spatial, P, N, center, gamma, model, triples,
                          mu, fmax, fmin, k, centers_all, shapes_all, combos, level, floor, mode, res, per)
    return flagged


#: Below this many grasps the serial kernel runs (no thread start-up).
PARALLEL_FROM = 512


MODELS = {"paper": 0, "single": 1, "custom": 2}


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


#: Unused arguments (the kernels never write them). Every read-only input is passed read-only (the
#: grasp's arrays are), so that numba compiles one signature for every path instead of one per mix.
_PLACEHOLDERS = tuple(_readonly(np.zeros((1,) * n)) for n in (2, 3, 4, 5))
_NO_PER = np.zeros((4, 1, 1))
_NO_TRIPLES = _readonly(np.zeros((1, 3)))


def run(combos, mode, arrays=None, cone=None, centers=None, shapes=None, floor=-np.inf):
    """Run a kernel on a flat batch.

    Spatial wrench space: ``arrays`` (points (B, m, 3), normals (B, m, 3), center (B, 3),
    torque_scale (B,), friction, max_force, min_force (B, m)) and the EllipsoidCone ``cone`` (terms
    built in the kernel). Otherwise the per-contact terms centers (B, m, k, D) and shapes
    (B, m, k, D, D). ``floor`` (SUMMARY only): force-closure grasps whose d_min is certainly below
    it get an upper bound of d_min below it (the smallest d1) instead of d_min (see _grasp_summary).

    Returns
    -------
    res : (6, B) for FULL (rows fc, d_min, d1, d2, distance, status), (3, B) otherwise (rows fc,
        quality, status); per : (4, B, J) for FULL (rows e, d1, d2, distance); flagged : int, the
        number of grasps with status 1 (to be recomputed by the reference).
    """
    spatial = arrays is not None
    B, m = (arrays[0].shape[:2] if spatial else centers.shape[:2])
    J = len(combos)
    res = np.empty((6 if mode == FULL else 3, B))
    per = np.empty((4, B, J)) if mode == FULL else _NO_PER
    d2, d3, d4, d5 = _PLACEHOLDERS
    if spatial:
        triples = (_readonly(np.array(cone.ellipsoids, dtype=np.float64).reshape(-1, 3)) if cone.name == "custom"
                   else _NO_TRIPLES)
        points, normals, center, torque_scale, friction, max_force, min_force = arrays
        args = (True, points, normals, center, torque_scale, MODELS[cone.name], triples, friction, max_force,
                min_force, cone.count, d4, d5)
    else:
        args = (False, d3, d3, d2, _NO_TRIPLES[0], 0, _NO_TRIPLES, d2, d2, d2, centers.shape[2],
                _readonly(np.ascontiguousarray(centers)), _readonly(np.ascontiguousarray(shapes)))
    args = args + (combos, float(m), float(floor), mode, res, per)
    if B >= PARALLEL_FROM:
        flagged = _parallel(min(B // 64, 256), *args)
    else:
        flagged = _range(0, B, *args)
    return res, per, flagged
