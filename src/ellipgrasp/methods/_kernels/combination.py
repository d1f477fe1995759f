"""One grasp's combinations (numba, inlined): every measure of each GWS ellipsoid (FULL mode), or the
verdict with early rejection and d_min with pruning (SUMMARY and VERDICT modes)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ellipgrasp.methods._kernels.linalg import (
    FLAT_PIVOT,
    back,
    cholesky,
    dot,
    forward,
    tri_factor,
    tri_quad,
    tri_solve,
    tridiagonal,
)
from ellipgrasp.methods._kernels.pole import centre_distance, near_pole_d2, near_pole_distance
from ellipgrasp.methods._kernels.roots import confocal, distance, line


@njit(cache=True, error_model="numpy")
def combination(S, c, D, level, W, ta, tb, ct, ip, lr, y, h, z, q, u, out):
    """All measures of one GWS ellipsoid: out = [e, d1, d2, signed distance, status]; returns e < level.

    status: 0 done; 1 leave to the reference.
    """
    out[4] = 0.0
    tridiagonal(S, c, D, W, ta, tb, ct, q)
    ip0, lr0, ips, lrs = ip[:D], lr[:D], ip[D:], lr[D:]  # the unshifted factor stays for d1 and d2
    if not tri_factor(ta, tb, D, 0.0, FLAT_PIVOT, ip0, lr0):
        out[4] = 1.0
        return False
    e = tri_solve(ip0, lr0, ct, y, h, D)  # h = A c
    out[0] = e
    inside = e < level
    hn = np.sqrt(dot(h, h, D))
    if hn == 0.0 and D == 6:  # origin at the centre: every measure along the shortest axis
        out[1] = out[2] = out[3] = centre_distance(S, level)
        return inside
    if hn == 0.0 or e < 1e-8 * level:  # origin next to the centre: directions degenerate
        out[4] = 1.0
        return inside
    f2 = tri_quad(ip0, lr0, h, y, D)  # h^T A h
    for i in range(D):
        z[i] = h[i] / hn
    d1 = line(ta, tb, D, level, e, h, hn, z, ip0, lr0, y)
    if confocal(ta, tb, ct, D, level, e, inside, h, f2, ips, lrs, y, u):
        un = np.sqrt(dot(u, u, D))
        for i in range(D):
            u[i] /= un
        d2 = line(ta, tb, D, level, e, h, hn, u, ip0, lr0, y)
    elif inside and D == 6:  # the root at the pole: by deflation
        d2 = near_pole_d2(ta, tb, ct, level)
        if d2 == -np.inf:
            out[4] = 1.0
            return inside
    else:
        out[4] = 1.0
        return inside
    dist = distance(ta, tb, ct, D, level, e, hn * hn, f2, ips, lrs, y, z, q)
    ok = dist >= 0.0 and (not inside or _distance_plausible(dist, d1, d2, level, e, hn, ip0, lr0, D))
    if not ok and inside and D == 6:
        # the multiplier at (or next to) the pole, where the root above settles on a wrong branch or not
        # at all: by deflation
        dist = near_pole_distance(ta, tb, ct, level)
        ok = dist >= 0.0 and _distance_plausible(dist, d1, d2, level, e, hn, ip0, lr0, D)
    if not ok:
        out[4] = 1.0
        return inside
    # a line that misses the ellipsoid takes minus the exact distance (docs/method.md#homothetic-measure-d1)
    out[1] = d1 if np.isfinite(d1) else -dist
    out[2] = d2 if np.isfinite(d2) else -dist
    out[3] = dist if inside else -dist
    return inside


@njit(cache=True, error_model="numpy")
def _distance_plausible(dist, d1, d2, level, e, hn, ip, lr, D):
    """Whether an exact distance found inside (origin in the ellipsoid) lies between its lower bound
    ``(sqrt(|h|^2 + T (m - e)) - |h|) / T`` (T = trace(A), from the tridiagonal factor: T = sum_j s_j / p_j,
    s_0 = 1, s_j = 1 + l_(j-1)^2 s_(j-1)) and the line distances d1, d2 (never shorter), up to rounding
    (1e-12 of a mean semi-axis). Next to a degenerate pole the root can settle on a wrong branch."""
    s = 1.0
    T = ip[0]
    for j in range(1, D):
        s = 1.0 + lr[j - 1] * lr[j - 1] * s
        T += s * ip[j]
    low = (np.sqrt(hn * hn + T * (level - e)) - hn) / T
    high = min(d1, d2) if np.isfinite(d1) and np.isfinite(d2) else np.inf
    slack = 1e-12 * np.sqrt(level * D / T)  # rounding, where the origin sits on the boundary (all three ~ 0)
    return dist >= low * (1.0 - 1e-9) - slack and dist <= high * (1.0 + 1e-9) + slack


@njit(cache=True, inline="always", error_model="numpy")
def assemble(centers, shapes, combos, j, S, c, D):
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


@njit(cache=True, error_model="numpy")
def grasp_full(centers, shapes, combos, level, b, res, per, w, D):
    """Every measure of every combination of grasp b. res[:, b] = [fc, d_min, d1, d2, distance, status];
    per[:, b, j] = [e, d1, d2, distance]. w: the work arrays (driver.Scratch)."""
    S, c, W, ta, tb, ct, ip, lr, y, h, z, q, u, out = (w.S, w.c, w.W, w.ta, w.tb, w.ct, w.ip, w.lr, w.y, w.h, w.z,
                                                        w.q, w.u, w.out)
    J = combos.shape[0]
    closed = True
    best1 = np.inf
    best2 = np.inf
    bestd = np.inf
    for j in range(J):
        assemble(centers, shapes, combos, j, S, c, D)
        inside = combination(S, c, D, level, W, ta, tb, ct, ip, lr, y, h, z, q, u, out)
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


@njit(cache=True, error_model="numpy")
def grasp_summary(centers, shapes, combos, level, floor, b, res, verdict_only, w, D):
    """Verdict with early rejection and, for force-closure grasps, d_min with pruning.

    A combination's d1 and d2 are at least its exact distance, which is at least
    ``(sqrt(|h|^2 + T (m - e)) - |h|) / T`` with h = A c and T = trace(A) >= max eig(A) (from
    ``m = e(w) <= e + 2 |h| |w| + max eig(A) |w|^2`` on the boundary); d2 is computed only where that
    bound is below the smallest value found so far, so d_min is exact. A rejected grasp gets the
    rejection margin ``-(e - m) / (2 |h|)`` of its first failing combination. A force-closure grasp
    whose smallest d1 is below ``floor`` gets that d1 (an upper bound of its d_min, below the
    floor) without the d2 roots: a search that drops grasps below a floor needs no more.
    res[:, b] = [fc, quality, status]; w: the work arrays (driver.Scratch). D is passed so that the
    spatial call site's literal 6 unrolls.
    """
    Sj, Lj, cj, hj, zj, ej, hnj, lbj = w.Sj, w.Lj, w.cj, w.hj, w.zj, w.ej, w.hnj, w.lbj
    y, Linv = w.y, w.Linv
    J = combos.shape[0]
    best = np.inf
    for j in range(J):
        S = Sj[j]
        L = Lj[j]
        c = cj[j]
        assemble(centers, shapes, combos, j, S, c, D)
        if not cholesky(S, L, D, 0.0, FLAT_PIVOT):
            res[2, b] = 1.0
            return
        forward(L, c, y, D)
        e = dot(y, y, D)
        if verdict_only:
            if e >= level:
                res[0, b] = 0.0
                res[2, b] = 0.0
                return
            continue
        h = hj[j]
        back(L, y, h, D)  # h = A c
        hn = np.sqrt(dot(h, h, D))
        if hn == 0.0 and D == 6:  # origin at the centre: d1 = d2 along the shortest axis, no d2 root
            best = min(best, centre_distance(S, level))
            lbj[j] = np.inf
            continue
        if hn == 0.0 or e < 1e-8 * level:
            res[2, b] = 1.0
            return
        if e >= level:
            res[0, b] = 0.0
            res[1, b] = -(e - level) / (2.0 * hn)
            res[2, b] = 0.0
            return
        z = zj[j]
        forward(L, h, z, D)
        a = dot(z, z, D) / (hn * hn)
        best = min(best, (np.sqrt(hn * hn + a * (level - e)) - hn) / a)
        T = _trace_of_inverse(L, Linv, D)
        ej[j] = e
        hnj[j] = hn
        lbj[j] = (np.sqrt(hn * hn + T * (level - e)) - hn) / T
    if not verdict_only and best >= floor:
        best = _pruned_d2(J, level, best, w, D)
        if best == -np.inf:  # a combination left to the reference
            res[2, b] = 1.0
            return
    res[0, b] = 1.0
    res[1, b] = best
    res[2, b] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _trace_of_inverse(L, Linv, D):
    """trace(A) = |L^-1|_F^2 for the Cholesky factor L of A^-1 (reciprocal diagonal); Linv is scratch."""
    T = 0.0
    for col in range(D):
        for r in range(col, D):
            t = 1.0 if r == col else 0.0
            for k in range(col, r):
                t -= L[r, k] * Linv[k, col]
            Linv[r, col] = t * L[r, r]
            T += Linv[r, col] * Linv[r, col]
    return T


@njit(cache=True, inline="always", error_model="numpy")
def _pruned_d2(J, level, best, w, D):
    """The smallest of ``best`` and the d2 of every combination whose distance bound (w.lbj) is
    below the smallest value so far, from the kept factors (w.Sj, w.cj); -inf where a combination
    must go to the reference."""
    for j in range(J):
        if w.lbj[j] >= best:
            continue
        d2 = d2_of(w.Sj[j], w.cj[j], level, w, D)
        if d2 == -np.inf:
            return -np.inf
        best = min(best, d2)
    return best


@njit(cache=True, error_model="numpy")
def d2_of(S, c, level, w, D):
    """d2 (Eq. 31) of the GWS ellipsoid with shape inverse S (lower triangle) and centre c, the origin
    inside it, on the tridiagonal form (h = A c and e recomputed there); -inf where it must go to the
    reference. w: the scalar work arrays (driver.Scratch; w.h receives A c)."""
    W, ta, tb, ct, ip, lr, y, q, u, h = w.W, w.ta, w.tb, w.ct, w.ip, w.lr, w.y, w.q, w.u, w.h
    tridiagonal(S, c, D, W, ta, tb, ct, q)
    ip0, lr0, ips, lrs = ip[:D], lr[:D], ip[D:], lr[D:]
    if not tri_factor(ta, tb, D, 0.0, 0.0, ip0, lr0):
        return -np.inf
    e = tri_solve(ip0, lr0, ct, y, h, D)
    hn = np.sqrt(dot(h, h, D))
    f2 = tri_quad(ip0, lr0, h, y, D)
    if not confocal(ta, tb, ct, D, level, e, True, h, f2, ips, lrs, y, u):
        return near_pole_d2(ta, tb, ct, level) if D == 6 else -np.inf
    un = np.sqrt(dot(u, u, D))
    for i in range(D):
        u[i] /= un
    d2 = line(ta, tb, D, level, e, h, hn, u, ip0, lr0, y)
    return d2 if np.isfinite(d2) else -np.inf
