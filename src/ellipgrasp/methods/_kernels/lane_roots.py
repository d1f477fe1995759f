"""d2 over lanes (numba): the confocal measure (Eqs. 28-31) of queued (grasp, combination) pairs side by
side, the scalar kernels' algorithm (combination.d2_of: Householder tridiagonal form, one-pole model root
of the confocal equation with bracketing, then the distance along the normal) with every branch turned
into a per-lane select. The pairs' tridiagonal forms are made V at a time (prepare_pairs: the caller
fills the full symmetric matrix, slots M_, and the centre, CT); the root iteration then runs in every
lane at once, a lane whose root has settled taking the next queued pair (iterate_pairs). Work array
``R[slot, lane]``."""

from __future__ import annotations

import numpy as np
from numba import njit

from ellipgrasp.methods._kernels.pole import near_pole_d2
from ellipgrasp.methods._kernels.roots import MAX_ITERATIONS, POLE_GAP

# Slots: full 6x6 matrix (row-major), centre (then Q^T c), tridiagonal (diagonal, off-diagonal),
# Householder vector, p = W v, unshifted and shifted factors (reciprocal pivots, multipliers),
# scratch, the normal u and its update, h = A c, then per-lane scalars.
M_, CT, TA, TB, HV, P, IP0, LR0, IPS, LRS, Y, U, UN, HT = 0, 36, 42, 48, 53, 59, 65, 71, 76, 82, 87, 93, 99, 105
(E, F2H, X, LO, HI, F, F1, F2, DONE, SET, NEW, MODEL, OKF, OK0, SCALE, T1, T2, VP, Q1, Q2, FN, ITER,
 HOLD) = range(111, 134)
SLOTS = 134
#: The slots a queued pair keeps (prepare_pairs) and a lane reloads (_load): tridiagonal form, Q^T c,
#: h, e, h^T A h, the unshifted factor.
_QUEUED = np.array(list(range(TA, TA + 6)) + list(range(TB, TB + 5)) + list(range(CT, CT + 6)) +
                   list(range(HT, HT + 6)) + [E, F2H] + list(range(IP0, IP0 + 6)) + list(range(LR0, LR0 + 5)) + [OK0],
                   dtype=np.int64)
QSLOTS = len(_QUEUED)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def tridiagonal(R):
    """Householder reduction of R[M_] to tridiagonal form (R[TA], R[TB]) and R[CT] <- Q^T c, per lane
    (linalg.tridiagonal; a column already tridiagonal takes a zero reflector)."""
    nv = R.shape[1]
    for k in range(4):
        for v in range(nv):
            R[T1, v] = 0.0
        for i in range(k + 2, 6):
            for v in range(nv):
                R[T1, v] += R[M_ + 6 * i + k, v] * R[M_ + 6 * i + k, v]
        for v in range(nv):
            tail2, x0 = R[T1, v], R[M_ + 6 * (k + 1) + k, v]
            R[TA + k, v] = R[M_ + 7 * k, v]
            norm = np.sqrt(x0 * x0 + tail2)
            alpha = -norm if x0 >= 0.0 else norm
            zero = tail2 == 0.0
            R[TB + k, v] = x0 if zero else alpha
            scale = 0.0 if zero else 1.0 / np.sqrt(tail2 + (x0 - alpha) * (x0 - alpha))
            R[HV + k + 1, v] = (x0 - alpha) * scale
            R[T2, v] = scale
        for i in range(k + 2, 6):
            for v in range(nv):
                R[HV + i, v] = R[M_ + 6 * i + k, v] * R[T2, v]
        _reflect(R, k)
    for v in range(nv):
        R[TA + 4, v] = R[M_ + 28, v]
        R[TB + 4, v] = R[M_ + 34, v]
        R[TA + 5, v] = R[M_ + 35, v]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _reflect(R, k):
    """W <- H W H on the trailing block (rows and columns > k) and c <- H c, H = I - 2 v v^T:
    W -= 2 (v p'^T + p' v^T) with p = W v, p' = p - (v.p) v."""
    nv = R.shape[1]
    for v in range(nv):
        R[VP, v] = 0.0
    for i in range(k + 1, 6):
        for v in range(nv):
            R[P + i, v] = 0.0
        for j in range(k + 1, 6):
            for v in range(nv):
                R[P + i, v] += R[M_ + 6 * i + j, v] * R[HV + j, v]
        for v in range(nv):
            R[VP, v] += R[HV + i, v] * R[P + i, v]
    for i in range(k + 1, 6):
        for v in range(nv):
            R[P + i, v] -= R[VP, v] * R[HV + i, v]
    for i in range(k + 1, 6):
        for j in range(k + 1, i + 1):
            for v in range(nv):
                value = R[M_ + 6 * i + j, v] - 2.0 * (R[HV + i, v] * R[P + j, v] + R[P + i, v] * R[HV + j, v])
                R[M_ + 6 * i + j, v] = value
                R[M_ + 6 * j + i, v] = value
    for v in range(nv):
        R[T1, v] = 0.0
    for i in range(k + 1, 6):
        for v in range(nv):
            R[T1, v] += R[HV + i, v] * R[CT + i, v]
    for i in range(k + 1, 6):
        for v in range(nv):
            R[CT + i, v] -= 2.0 * R[T1, v] * R[HV + i, v]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def tri_factor(R, shift, ip, lr, ok):
    """T - R[shift] I = L diag(p) L^T per lane (shift < 0: none): reciprocal pivots into R[ip],
    multipliers into R[lr], R[ok] = 1 where positive definite, else 0 (leading minors, linalg.tri_factor)."""
    nv = R.shape[1]
    for v in range(nv):
        s = -R[shift, v] if shift >= 0 else 0.0
        q1 = R[TA, v] + s
        R[ok, v] = 1.0 if q1 > 0.0 else 0.0
        R[ip, v] = 1.0 / q1
        R[Q1, v] = q1
        R[Q2, v] = 1.0
    for i in range(1, 6):
        for v in range(nv):
            s = -R[shift, v] if shift >= 0 else 0.0
            q1 = R[Q1, v]
            q = (R[TA + i, v] + s) * q1 - R[TB + i - 1, v] * R[TB + i - 1, v] * R[Q2, v]
            R[ok, v] = R[ok, v] if q > 0.0 else 0.0
            R[ip + i, v] = q1 / q
            R[Q2, v] = q1
            R[Q1, v] = q
    for i in range(5):
        for v in range(nv):
            R[lr + i, v] = R[TB + i, v] * R[ip + i, v]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def tri_solve(R, ip, lr, r, x, quad):
    """R[x] = (T - shift I)^-1 R[r] from tri_factor, R[quad] = r^T x (R[Y] is scratch)."""
    nv = R.shape[1]
    tri_quad(R, ip, lr, r, quad)  # leaves R[Y] = L^-1 r
    for v in range(nv):
        R[x + 5, v] = R[Y + 5, v] * R[ip + 5, v]
    for i in range(4, -1, -1):
        for v in range(nv):
            R[x + i, v] = R[Y + i, v] * R[ip + i, v] - R[lr + i, v] * R[x + i + 1, v]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def tri_quad(R, ip, lr, r, quad):
    """R[quad] = r^T (T - shift I)^-1 r from tri_factor (R[Y] is scratch)."""
    nv = R.shape[1]
    for v in range(nv):
        R[Y, v] = R[r, v]
        R[quad, v] = R[Y, v] * R[Y, v] * R[ip, v]
    for i in range(1, 6):
        for v in range(nv):
            R[Y + i, v] = R[r + i, v] - R[lr + i - 1, v] * R[Y + i - 1, v]
            R[quad, v] += R[Y + i, v] * R[Y + i, v] * R[ip + i, v]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def prepare_pairs(R, Q, first, count):
    """Tridiagonal form, unshifted factor, h = A c, e and h^T A h of the pairs in R's lanes 0..count-1
    (matrix in R[M_], centre in R[CT]), stored as pairs first..first+count-1 of the queue Q (QSLOTS, n)."""
    tridiagonal(R)
    tri_factor(R, -1, IP0, LR0, OK0)
    tri_solve(R, IP0, LR0, CT, HT, E)  # h = A c on the tridiagonal form, e = c^T A c
    tri_quad(R, IP0, LR0, HT, F2H)
    for q in range(count):
        for s in range(QSLOTS):
            Q[s, first + q] = R[_QUEUED[s], q]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def iterate_pairs(R, Q, count, level, out):
    """out[q] = d2 of queued pair q (-inf: leave its grasp to the reference), for q < count: the
    confocal root (roots.confocal with the origin inside) in every lane at once, a lane taking the
    next queued pair as soon as its root has settled, then the distance along the normal."""
    nv = R.shape[1]
    taken = 0
    for v in range(nv):
        R[HOLD, v] = -1.0
        R[DONE, v] = 1.0
        if taken < count:
            _load(R, Q, taken, v)
            taken += 1
    while True:
        _propose(R, level)
        tri_factor(R, NEW, IPS, LRS, OKF)
        tri_solve(R, IPS, LRS, CT, UN, FN)
        tri_quad(R, IPS, LRS, UN, T2)
        _accept(R, level)
        busy = 0
        for v in range(nv):
            if R[DONE, v] == 1.0 and R[HOLD, v] >= 0.0:
                out[int(R[HOLD, v])] = _finish(R, v, level)
                R[HOLD, v] = -1.0
                if taken < count:
                    _load(R, Q, taken, v)
                    taken += 1
            busy += 1 if R[HOLD, v] >= 0.0 else 0
        if busy == 0:
            return


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _load(R, Q, q, v):
    """Queued pair q into lane v, its root search started at s = 0 (f = e, f' = |h|^2, f''/2 = h^T A h)."""
    for s in range(QSLOTS):
        R[_QUEUED[s], v] = Q[s, q]
    scale = 0.0
    hi = R[TA, v]
    f1 = 0.0
    for i in range(6):
        scale += R[TA + i, v] / 6.0
        hi = min(hi, R[TA + i, v])  # the root lies below min eig(T) <= min diag(T)
        R[U + i, v] = R[HT + i, v]
        f1 += R[HT + i, v] * R[HT + i, v]
    R[SCALE, v], R[X, v], R[LO, v], R[HI, v] = scale, 0.0, 0.0, hi
    R[F, v], R[F1, v], R[F2, v] = R[E, v], f1, R[F2H, v]
    R[DONE, v] = 0.0 if R[OK0, v] == 1.0 else 1.0
    R[SET, v] = 0.0
    R[ITER, v] = 0.0
    R[HOLD, v] = float(q)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _finish(R, v, level):
    """Lane v's d2 (Eq. 27 along the unit normal u / |u|); where its root did not settle on f = m
    (at the pole), by deflation (pole.near_pole_d2); -inf: leave it to the reference."""
    if R[OK0, v] != 1.0:
        return -np.inf
    if not (R[SET, v] == 1.0 and abs(R[F, v] - level) <= 1e-6 * level):
        a, b, ct = np.empty(6), np.empty(5), np.empty(6)
        for i in range(6):
            a[i], ct[i] = R[TA + i, v], R[CT + i, v]
            if i < 5:
                b[i] = R[TB + i, v]
        return near_pole_d2(a, b, ct, level)
    un = 0.0
    for i in range(6):
        un += R[U + i, v] * R[U + i, v]
    un = np.sqrt(un)
    y = R[U, v] / un
    aa = y * y * R[IP0, v]
    bb = R[HT, v] * y
    for i in range(1, 6):
        y = R[U + i, v] / un - R[LR0 + i - 1, v] * y
        aa += y * y * R[IP0 + i, v]
        bb += R[HT + i, v] * R[U + i, v] / un
    disc = bb * bb + aa * (level - R[E, v])
    d2 = (np.sqrt(disc) - bb) / aa if disc >= 0.0 else np.nan
    return d2 if np.isfinite(d2) else -np.inf


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _propose(R, level):
    """The next point per lane (R[NEW]): the one-pole model's root where it lies in the bracket, else
    a bisection or an expansion; lanes whose step is below rounding are done. Returns the lanes left."""
    nv = R.shape[1]
    left = 0
    for v in range(nv):
        x, lo, hi, f, f1, scale = R[X, v], R[LO, v], R[HI, v], R[F, v], R[F1, v], R[SCALE, v]
        delta = f1 / R[F2, v]
        den = level - f + f1 * delta
        new = x + delta - f1 * delta * delta / den if den > 0.0 else np.nan
        converged = abs(new - x) <= 1e-15 * (abs(x) + scale)  # the model's root is x (roots.confocal)
        model = new > lo and new < hi
        both = np.isfinite(lo) and np.isfinite(hi)
        other = 0.5 * (lo + hi) if both else (lo + 2.0 * (abs(lo) + scale) if np.isfinite(lo)
                                                else hi - 2.0 * (abs(hi) + scale))
        new = new if model else other
        active = R[DONE, v] == 0.0
        stop = active and (converged or abs(new - x) <= 1e-15 * (abs(x) + scale))
        R[SET, v] = (1.0 if min(f / f1, delta) >= POLE_GAP * (abs(x) + scale) else 0.0) if stop else R[SET, v]
        R[DONE, v] = 1.0 if stop or not active else 0.0
        R[NEW, v] = new if R[DONE, v] == 0.0 else x  # a finished lane is factored at its own point
        R[MODEL, v] = 1.0 if model else 0.0
        left += 1 if R[DONE, v] == 0.0 else 0
    return left


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _accept(R, level):
    """Take the factored point where the factorisation succeeded (else it bounds the root from
    above); settle lanes whose model step is below 1e-6 of the pole distance; update the bracket.
    Returns the lanes left."""
    nv = R.shape[1]
    left = 0
    for v in range(nv):
        active = R[DONE, v] == 0.0
        failed = active and R[OKF, v] == 0.0
        take = active and R[OKF, v] == 1.0
        new = R[NEW, v]
        R[HI, v] = new if failed else R[HI, v]
        step = abs(new - R[X, v]) if R[MODEL, v] == 1.0 else np.inf
        x = new if take else R[X, v]
        f = R[FN, v] if take else R[F, v]
        f1 = 0.0
        for i in range(6):
            f1 += R[UN + i, v] * R[UN + i, v]
        f1 = f1 if take else R[F1, v]
        f2 = R[T2, v] if take else R[F2, v]
        R[X, v], R[F, v], R[F1, v], R[F2, v] = x, f, f1, f2
        for i in range(6):
            R[U + i, v] = R[UN + i, v] if take else R[U + i, v]
        settle = take and (step <= 1e-6 * (f1 / f2) or f == level)
        R[SET, v] = (1.0 if min(f / f1, f1 / f2) >= POLE_GAP * (abs(x) + R[SCALE, v]) else 0.0) if settle else R[SET, v]
        R[LO, v] = x if take and not settle and f < level else R[LO, v]
        R[HI, v] = x if take and not settle and f > level else R[HI, v]
        R[ITER, v] += 1.0
        R[DONE, v] = 1.0 if settle or not active or R[ITER, v] >= MAX_ITERATIONS else 0.0
        left += 1 if R[DONE, v] == 0.0 else 0
    return left
