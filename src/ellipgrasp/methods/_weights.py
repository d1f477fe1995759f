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


#: The weights' Newton iterations at most, the predicted gain (relative to phi) below which a full
#: Newton step is taken unchecked (the quadratic region, where a checked step would be decided by
#: rounding), the gain at which the iteration stops, and each weight's floor (a share of the total).
NEWTON_ITERATIONS = 50
FULL_STEP_GAIN = 1e-9
CONVERGED_GAIN = 1e-14
FLOOR = 1e-4
#: Newton iterations at most inside the scaling searches: the ellipsoid method's objective
#: (``ellipsoid.best_scalings``) and the sound method's certificate objective.
SEARCH_ITERATIONS = 40
CERTIFICATE_ITERATIONS = 30
#: Largest change of a weight in one step (the simplex has diameter 1; where phi is nearly linear in
#: some weights, Newton's step along them is huge and the halving would land on rounding).
MAX_STEP = 0.5


def optimal_weights(shapes: np.ndarray, c: np.ndarray, iterations: int = NEWTON_ITERATIONS):
    """Weights beta on the simplex that make the outer ellipsoid of a Minkowski sum tight at the origin.

    For ellipsoids ``{c_i + x : x^T M_i^+ x <= 1}`` every ``{(w - c)^T (sum_i M_i / beta_i)^-1 (w - c)
    <= 1}`` contains their sum, and ``phi = max_beta c^T (sum_i M_i / beta_i)^-1 c`` is at most 1
    exactly when the origin lies in the sum (docs/method.md#optimal-weights). phi is concave in
    beta; it is maximised by Newton's method on the simplex with each beta_i >= ``FLOOR / m`` (a
    weight at its floor stays there while its gradient is below the others'; flat contact
    ellipsoids often put the maximum there) from :func:`start_weights`: a checked step, halved
    until phi rises, and a full step once the predicted gain is below ``FULL_STEP_GAIN`` phi. So phi
    converges to rounding, and beta too except along weights in which phi is flat (there any two
    implementations agree on beta to about 1e-8 only; docs/method.md#optimal-weights).

    Parameters
    ----------
    shapes : (..., m, D, D) per-contact shapes M_i; c : (..., D) the summed centre.
    iterations : Newton steps at most (a grasp stops once its predicted gain is below
        ``CONVERGED_GAIN`` phi).

    Returns
    -------
    beta : (..., m); phi : (...); inverse_shape : (..., D, D) = sum_i M_i / beta_i.
    """
    lead, (m, D) = shapes.shape[:-3], shapes.shape[-3:-1]
    M, cc = shapes.reshape((-1, m, D, D)), c.reshape((-1, D))
    beta = start_weights(M)
    phi, x, S = _phi(M, cc, beta)
    live = np.isfinite(phi)
    floor = FLOOR / m
    for _ in range(iterations):
        rows = np.flatnonzero(live)
        if rows.size == 0:
            break
        b0, p0 = beta[rows], phi[rows]
        d, gain = _active_direction(M[rows], b0, x[rows], S[rows], floor)
        limit = np.where(d < 0.0, (b0 - floor) / np.where(d < 0.0, -d, 1.0), np.inf)
        alpha = np.minimum(1.0, limit.min(axis=1))
        full = (gain <= FULL_STEP_GAIN * np.abs(p0)) & (alpha == 1.0)
        new_beta = _stepped(b0, d, alpha, limit, floor)
        new = list(_phi(M[rows], cc[rows], new_beta))
        accepted = full | (new[0] > p0)
        for _ in range(40):  # halve the checked steps until phi rises
            retry = np.flatnonzero(~accepted)
            if retry.size == 0:
                break
            alpha[retry] *= 0.5
            trial = _stepped(b0[retry], d[retry], alpha[retry], limit[retry], floor)
            p, xt, St = _phi(M[rows[retry]], cc[rows[retry]], trial)
            new_beta[retry], new[0][retry], new[1][retry], new[2][retry] = trial, p, xt, St
            accepted[retry] = p > p0[retry]
        keep = rows[accepted]
        beta[keep], phi[keep], x[keep], S[keep] = new_beta[accepted], new[0][accepted], new[1][accepted], new[2][accepted]
        live[rows] = accepted & ~(gain <= CONVERGED_GAIN * np.abs(p0)) & np.isfinite(phi[rows])
    return beta.reshape(lead + (m,)), phi.reshape(lead), S.reshape(lead + (D, D))


def start_weights(M: np.ndarray) -> np.ndarray:
    """The iteration's start (B, m): beta_i ~ sqrt(trace M_i), the optimum for balls (whose sum is the
    ball of the summed radii), floored; scale-covariant, so contacts scaled down by a search start
    where their weights will be (the paper's 1/m is far from there and Newton stalls on the floor)."""
    m = M.shape[1]
    size = np.sqrt(np.maximum(np.einsum("bmDD->bm", M), 0.0))
    total = size.sum(axis=1, keepdims=True)
    beta = np.where(total > 0.0, size / np.where(total > 0.0, total, 1.0), 1.0 / m)
    beta = np.maximum(beta, FLOOR / m)
    return beta / beta.sum(axis=1, keepdims=True)


def _stepped(beta: np.ndarray, d: np.ndarray, alpha: np.ndarray, limit: np.ndarray, floor: float) -> np.ndarray:
    """beta + alpha d (B, m), a weight whose limit the step reaches put exactly on the floor."""
    out = beta + alpha[:, None] * d
    return np.where(limit <= alpha[:, None], floor, np.maximum(out, floor))


def _phi(M: np.ndarray, c: np.ndarray, beta: np.ndarray):
    """phi = c^T S^-1 c, x = S^-1 c and S = sum_i M_i / beta_i for (B, m, D, D) M, (B, D) c, (B, m) beta."""
    S = np.einsum("bmDE,bm->bDE", M, 1.0 / beta)
    x = solve_symmetric(S, c)
    return np.einsum("bD,bD->b", c, x), x, S


def _active_direction(M, beta, x, S, floor):
    """The Newton direction d (B, m) of phi on the simplex with the floor, and its predicted gain
    g.d (B,): the ascent of the quadratic model over d with sum d = 0 and d_i >= 0 for the weights
    at the floor (:func:`qp_direction`); where that fails (a singular system, no ascent) the
    fixed-point step ``beta* - beta`` with ``beta*_i ~ sqrt(x^T M_i x)`` (each at least 1e-6 of the
    total, summing to 1) and its gain."""
    g, H, q = derivatives(M, beta, x, S)
    d = qp_direction(g, H, beta <= floor)
    d = d / np.maximum(1.0, np.max(np.abs(d), axis=1, keepdims=True) / MAX_STEP)  # a trust region on the simplex
    gain = np.einsum("bm,bm->b", g, d)
    size = np.sqrt(np.maximum(q, 0.0))
    total = size.sum(axis=1, keepdims=True)
    target = np.maximum(size, 1e-6 * total)  # renormalised: the step stays on the simplex (sum d = 0)
    target = np.where(total > 0.0, target / np.where(total > 0.0, target.sum(axis=1, keepdims=True), 1.0), beta)
    bad = ~(np.all(np.isfinite(d), axis=1) & (gain > 0.0))
    d = np.where(bad[:, None], target - beta, d)
    return d, np.where(bad, np.einsum("bm,bm->b", g, d), gain)


def derivatives(M: np.ndarray, beta: np.ndarray, x: np.ndarray, S: np.ndarray):
    """phi's gradient g (B, m), Hessian H (B, m, m) and q_i = x^T M_i x (B, m) at beta.

    With y_i = M_i x: g_i = q_i / beta_i^2 and H_ij = 2 y_i^T S^-1 y_j / (beta_i^2 beta_j^2) for
    i != j; the diagonal from H beta = 0 (phi is 1-homogeneous; the formula
    ``... - 2 g_i / beta_i`` cancels where a weight is small).
    """
    B, m = beta.shape
    y = np.einsum("bmDE,bE->bmD", M, x)
    q = np.maximum(np.einsum("bmD,bD->bm", y, x), 0.0)  # >= 0 (a shape's rounding-sized negative part)
    z = solve_symmetric(np.repeat(S, m, axis=0), y.reshape(B * m, -1)).reshape(y.shape)
    H = 2.0 * np.einsum("biD,bjD->bij", y, z) / (beta[:, :, None] ** 2 * beta[:, None, :] ** 2)
    diagonal = np.arange(m)
    H[:, diagonal, diagonal] = 0.0
    H[:, diagonal, diagonal] = -np.einsum("bij,bj->bi", H, beta) / beta
    return q / beta**2, H, q


def face_solution(g: np.ndarray, H: np.ndarray, held: np.ndarray):
    """The stationary point d (B, m) of g.d + d^T H d / 2 with sum d = 0 and d_i = 0 where ``held``,
    and its multiplier lambda (B,): [[H, s 1], [s 1^T, 0]] [d, lambda / s] = [-g, 0] over the free
    weights (NaN where that system is singular). s, H's largest entry, keeps the system as well
    conditioned as H whatever phi's scale (H grows like phi: with 1 for s, centres 1e5 times as long
    cost the direction half its digits)."""
    B, m = g.shape
    free = ~held
    s = np.max(np.abs(H), axis=(1, 2))
    s = np.where(s > 0.0, s, 1.0)[:, None]  # (B, 1)
    K = np.zeros((B, m + 1, m + 1))
    K[:, :m, :m] = np.where(free[:, :, None] & free[:, None, :], H, 0.0)
    diagonal = np.arange(m)
    K[:, diagonal, diagonal] = np.where(free, K[:, diagonal, diagonal], s)
    K[:, :m, m], K[:, m, :m] = free * s, free * s
    rhs = np.concatenate([np.where(free, -g, 0.0), np.zeros((B, 1))], axis=1)
    sol = _solve_each(K, rhs)  # np.linalg sets its own floating-point error state
    return sol[:, :m], sol[:, m] * s[:, 0]


def qp_direction(g: np.ndarray, H: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Primal active-set solution d (B, m) of max g.d + d^T H d / 2 with sum d = 0 and d_i >= 0
    where ``at`` (the weights at the floor), from d = 0 with every such weight held: a face's
    solution that would lower a released weight stops where the first reaches 0 and holds it; at a
    face's solution the held weight whose multiplier is most negative (its gradient
    ``g_i + (H d)_i + lambda > 0``: raising it helps) is released. At most 2 m + 1 faces; NaN rows
    where a face's system is singular."""
    B, m = g.shape
    d, held = np.zeros((B, m)), at.copy()
    todo = np.ones(B, dtype=bool)
    for _ in range(2 * m + 1):
        rows = np.flatnonzero(todo)
        if rows.size == 0:
            break
        new, lam = face_solution(g[rows], H[rows], held[rows])
        failed = ~np.all(np.isfinite(new), axis=1)
        cur = d[rows]
        blocking = at[rows] & ~held[rows] & (new < 0.0)
        ratio = np.where(blocking, cur / np.where(blocking, cur - new, 1.0), np.inf)
        first = np.argmin(ratio, axis=1)
        blocked = blocking.any(axis=1) & ~failed
        part = np.clip(ratio[np.arange(len(rows)), first], 0.0, 1.0)[:, None]
        step = np.where(blocked[:, None], cur + part * (new - cur), new)
        step[blocked, first[blocked]] = 0.0
        mu = np.where(held[rows] & at[rows], g[rows] + np.einsum("bij,bj->bi", H[rows], new) + lam[:, None], -np.inf)
        worst = np.argmax(mu, axis=1)
        release = ~blocked & ~failed & (mu[np.arange(len(rows)), worst] > 0.0)
        d[rows] = np.where(failed[:, None], np.nan, step)
        held[rows[blocked], first[blocked]] = True
        held[rows[release], worst[release]] = False
        todo[rows] = blocked | release
    return d


def _solve_each(K: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """K^-1 rhs for (B, n, n) K and (B, n) rhs; NaN rows where a K is singular."""
    try:
        return np.linalg.solve(K, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(rhs.shape, np.nan)
        for i in range(len(K)):
            try:
                out[i] = np.linalg.solve(K[i], rhs[i])
            except np.linalg.LinAlgError:
                pass
        return out
