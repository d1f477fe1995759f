"""The two root searches of the kernels (numba, inlined), on the tridiagonal form: d2's confocal root
(one-pole model, third order) and the exact distance's Lagrange multiplier (double-pole model); and the
distance along a line (Eq. 27). Formulas: docs/method.md."""

from __future__ import annotations

import numpy as np
from numba import njit

from ellipgrasp.methods._kernels.linalg import below, dot, tri_factor, tri_quad, tri_solve
from ellipgrasp.methods._measures import TANGENT

MAX_ITERATIONS = 100


#: Confocal roots closer to the pole than this share of the mean eigenvalue go to the reference.
POLE_GAP = 1e-10


@njit(cache=True, error_model="numpy")
def _on_branch(a, b, D, t, value):
    """value where the multiplier t is on the valid branch (S + t I positive definite: no eigenvalue of
    T below -t), else -1.0: with no centre component along the smallest axes (symmetric grasps) F has
    no pole at -mu_min and its root can lie beyond it, where the nearest point is at the pole."""
    return value if t >= 0.0 or below(a, b, D, -t) == 0 else -1.0


@njit(cache=True, error_model="numpy")
def distance(a, b, c, D, level, e, hh, f2, ip, lr, y, z, q):
    """Exact distance from the origin to the boundary (unsigned), on the tridiagonal form; -1.0 when it
    did not settle. Needs e, hh = |A c|^2 and f2 = c^T A^3 c (F, F' and F'' at t = 0).

    Length: one safeguarded iteration whose state (t, its bracket, F and its derivatives, the last
    step) changes together at every step; split up, each part would pass all of it back and forth.
    """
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
    for it in range(MAX_ITERATIONS):
        if it > 0:
            if not tri_factor(a, b, D, t, 0.0, ip, lr):
                lo = t
                t = 0.5 * (lo + hi)
                step = np.inf
                continue
            cz = tri_solve(ip, lr, c, y, z, D)  # z = (S + tI)^-1 c
            zz = dot(z, z, D)
            F = cz - t * zz  # z^T S z
            zq = tri_solve(ip, lr, z, y, q, D)  # q = (S + tI)^-1 z
            dF = -2.0 * (zz - t * zq)
            d2F = 6.0 * (zq - t * dot(q, q, D))
        if F <= 0.0 or dF >= 0.0:
            return -1.0
        pole = -2.0 * F / dF  # x = mu_min + t, the distance to the nearest pole, estimated
        x = -3.0 * dF / d2F if d2F > 0.0 else -1.0  # the model's pole distance
        if step <= 1e-6 * x:
            # t came by a model step of at most 1e-6 of the model's pole distance: its third-order
            # error puts t within about 1e-18 of that of the root, below rounding
            if pole < 1e-6 * (abs(t) + scale):
                return -1.0
            return _on_branch(a, b, D, t, abs(t) * np.sqrt(zz))
        rF = 1.0 / np.sqrt(F)
        phi = rF - target
        if phi < 0.0:
            lo = t
        elif phi > 0.0:
            hi = t
        else:
            return _on_branch(a, b, D, t, abs(t) * np.sqrt(zz))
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
            # the reference; a bracket that closed on a pole without a root (phi far from 0: no centre
            # component along the smallest axis) is no answer either
            if pole < 1e-6 * (abs(t) + scale) or abs(phi) > 1e-8 * target:
                return -1.0
            return _on_branch(a, b, D, new, abs(new) * np.sqrt(zz))
        t = new
    return -1.0


@njit(cache=True, inline="always", error_model="numpy")
def _off_pole(f, f1, f2, x, scale):
    """Whether the confocal root x is at least POLE_GAP x (|x| + scale) from the pole, estimated by the
    smaller of f / f' and f' / (f''/2): the first alone overestimates the distance where the pole's
    share of f is small (a centre component of 1e-7 along the shortest axis: f' / (f''/2) is then the
    gap, f / f' hundreds of times more)."""
    return min(f / f1, f1 / f2) >= POLE_GAP * (abs(x) + scale)


@njit(cache=True, error_model="numpy")
def confocal(a, b, c, D, level, e, inside, h, f2, ip, lr, y, u):
    """Confocal root of Eq. 30 on the tridiagonal form; leaves u = (S - sI)^-1 c (the normal A2 c,
    unnormalised). Needs e, h = A c and f2 = h^T A h at s = 0. False if unsettled.

    Length: one safeguarded iteration (as :func:`distance`), its state changing together at every step.
    """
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
    f1 = dot(h, h, D)
    for i in range(D):
        u[i] = h[i]
    settled = False
    for _ in range(MAX_ITERATIONS):
        delta = f1 / f2  # distance to the model's pole
        den = level - f + f1 * delta
        new = x + delta - f1 * delta * delta / den if den > 0.0 else np.nan
        if abs(new - x) <= 1e-15 * (abs(x) + scale):
            # the model's root is x to rounding (it may fall just outside the bracket, which would
            # otherwise start a run of bisections towards x): settled
            settled = _off_pole(f, f1, f2, x, scale)
            break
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
            settled = _off_pole(f, f1, f2, x, scale)
            break
        if not tri_factor(a, b, D, -new, 0.0, ip, lr):
            hi = new
            continue
        step = abs(new - x) if model else np.inf
        x = new
        f = tri_solve(ip, lr, c, y, u, D)  # u = (S - xI)^-1 c, the normal A2 c
        f1 = dot(u, u, D)
        f2 = tri_quad(ip, lr, u, y, D)
        if step <= 1e-6 * (f1 / f2):
            # a model step of at most 1e-6 of the model's pole distance (f' / (f''/2)): x is within
            # about 1e-18 of that of the root (third order), below rounding
            settled = _off_pole(f, f1, f2, x, scale)
            break
        if f < level:
            lo = x
        elif f > level:
            hi = x
        else:
            settled = _off_pole(f, f1, f2, x, scale)
            break
    # An iteration that ends away from f = level found no root on the branch (c has no component
    # along the shortest axis): the reference takes that axis as the direction; leave it to it.
    if settled and not abs(f - level) <= 1e-6 * level:
        settled = False
    return settled


@njit(cache=True, inline="always", error_model="numpy")
def line(a, b, D, level, e, h, hn, g, ip, lr, y):
    """Signed distance along the unit direction g from the origin to the boundary (Eq. 27 with a =
    g^T A g, b = h.g); np.nan where the line misses (the caller puts minus the distance there), a line
    within TANGENT of touching counting as touching."""
    aa = tri_quad(ip, lr, g, y, D)
    bb = dot(h, g, D)
    disc = bb * bb + aa * (level - e)
    if abs(disc) <= TANGENT * bb * bb:  # tangent up to rounding (the root is ill-conditioned there)
        return -bb / aa
    return (np.sqrt(disc) - bb) / aa if disc >= 0.0 else np.nan
