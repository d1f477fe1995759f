"""Small dense and tridiagonal linear algebra for the kernels (numba, inlined): Cholesky with reciprocal
diagonal, triangular solves, Householder tridiagonalisation and the O(D) shifted tridiagonal factorisation."""

from __future__ import annotations

import numpy as np
from numba import njit

FLAT_PIVOT = 1e-10  # pivot^2 below this share of the largest diagonal entry: leave to the reference


@njit(cache=True, inline="always", error_model="numpy")
def cholesky(S, L, D, shift, tol):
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
def forward(L, b, x, D):
    """x = L^-1 b (L from cholesky, reciprocal diagonal)."""
    for i in range(D):
        t = b[i]
        for k in range(i):
            t -= L[i, k] * x[k]
        x[i] = t * L[i, i]


@njit(cache=True, inline="always", error_model="numpy")
def back(L, y, x, D):
    """x = L^-T y (L from cholesky, reciprocal diagonal)."""
    for i in range(D - 1, -1, -1):
        t = y[i]
        for k in range(i + 1, D):
            t -= L[k, i] * x[k]
        x[i] = t * L[i, i]


@njit(cache=True, inline="always", error_model="numpy")
def dot(a, b, D):
    t = 0.0
    for i in range(D):
        t += a[i] * b[i]
    return t


@njit(cache=True, error_model="numpy")
def tridiagonal(S, c, D, W, a, b, ct, v):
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
def tri_factor(a, b, D, shift, tol, ip, lr):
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
def tri_solve(ip, lr, r, y, x, D):
    """x = (T + shift I)^-1 r from tri_factor; returns r^T x. y is scratch (x may be r)."""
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
def tri_quad(ip, lr, r, y, D):
    """r^T (T + shift I)^-1 r from tri_factor."""
    y[0] = r[0]
    quad = y[0] * y[0] * ip[0]
    for i in range(1, D):
        y[i] = r[i] - lr[i - 1] * y[i - 1]
        quad += y[i] * y[i] * ip[i]
    return quad


@njit(cache=True, error_model="numpy")
def below(a, b, D, sigma):
    """The number of eigenvalues of the tridiagonal (a, b) below sigma (Sturm count of the pivots of
    T - sigma I)."""
    count = 0
    d = a[0] - sigma
    for i in range(D):
        if i > 0:
            d = a[i] - sigma - b[i - 1] * b[i - 1] / (d if d != 0.0 else 1e-300)
        if d < 0.0:
            count += 1
    return count
