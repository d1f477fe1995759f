"""Exact references for true circular friction cones (GUIDE section 4).

Contact i's truncated cone ``C_i = {|f_t| <= mu f_n, min_force <= f_n <= max_force}`` has the support
function ``h_i(v) = max_force sigma`` if ``sigma > 0`` else ``min_force sigma``, with
``sigma = v.n + mu |v - (v.n) n|`` and ``v = G_i^T u``. The L-infinity GWS (Minkowski sum of the
``G_i C_i``) has support ``h(u) = sum_i h_i``, the L1 GWS (hull of their union) ``max_i h_i``.

- **Force closure** (the origin in the interior of the GWS) is decided by a second-order-cone
  program: the largest r with ``+-r e_k`` in the GWS for every axis k (the GWS is convex, so it
  holds the cross-polytope of radius r, and the origin is interior iff r > 0). Solved by Clarabel.
- **Epsilon** ``= min over unit u of h(u)`` (signed distance from the origin to the boundary) is not
  a convex problem: dense direction sampling, then a vectorised local search from the best samples.
  The value found is an upper bound of the true minimum.
- **Certified lower bounds**: ``r / sqrt(D)`` (the inradius of that cross-polytope, free with the
  verdict) and, on request, the inscribed pyramid's qhull epsilon (its GWS lies inside the cone's).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from .._validate import require_bool, require_choice, require_int, require_seed
from ..evaluation import Evaluation
from ..grasp import Grasp
from ..units import to_unit_free, unit_free
from ._conic import clarabel_solve
from ..wrench import grasp_maps, min_force_wrench

NORMS = ("linf", "l1")
BOUNDS = ("axes", "pyramid")
#: The SOCP's r (force units, relative to the largest max_force) above which a grasp is force closure.
FC_TOLERANCE = 1e-6


def _contact_data(grasp: Grasp, space: str):
    """Per flat grasp: (B, m, D, d) grasp maps, (B, m, d) normals, (B, m, d-1, d) tangents (rows),
    (B, m) friction, max and min force; computed once and shared by the SOCP and the search."""
    flat = grasp.reshape(-1)
    tangents = np.swapaxes(flat.frames, -1, -2)[:, :, :-1, :]
    return grasp_maps(flat, space), flat.normals, tangents, flat.friction, flat.max_force, flat.min_force


def _support_data(data):
    """The arguments of :func:`_support` out of :func:`_contact_data` (no tangents)."""
    G, n, _, mu, fmax, fmin = data
    return G, n, mu, fmax, fmin


def support_function(grasp: Grasp, directions: np.ndarray, norm: str = "linf", space: str = "wrench") -> np.ndarray:
    """h(u) of the exact GWS for each grasp and direction.

    Parameters
    ----------
    grasp : Grasp, batch shape (...).
    directions : (..., N, D) unit directions in wrench space (broadcast against the batch).
    norm : ``"linf"`` (sum over contacts) or ``"l1"`` (max over contacts).

    Returns
    -------
    (..., N) float, wrench units.
    """
    require_choice(norm, "norm", NORMS)
    G, n, mu, fmax, fmin = _support_data(_contact_data(grasp, space))
    U = np.broadcast_to(np.asarray(directions, dtype=np.float64), grasp.batch_shape + np.shape(directions)[-2:])
    U = U.reshape((-1,) + U.shape[-2:])
    return _support(G, n, mu, fmax, fmin, U, norm).reshape(grasp.batch_shape + (U.shape[-2],))


def _support(G, n, mu, fmax, fmin, U, norm):
    """G (B, m, D, d), n (B, m, d), mu/fmax/fmin (B, m), U (B, ..., D) -> h (B, ...)."""
    B, m, D, d = G.shape
    inner = U.shape[1:-1]
    flat = U.reshape(B, -1, D)
    v = flat @ np.swapaxes(G, 1, 2).reshape(B, D, m * d)  # (B, N, m d): v_i = G_i^T u
    vn = flat @ np.einsum("bmDd,bmd->bDm", G, n)  # (B, N, m): v_i . n_i
    vv = np.square(v).reshape(B, -1, m, d).sum(axis=-1)
    vt = np.sqrt(np.maximum(vv - vn * vn, 0.0))
    sigma = vn + mu[:, None, :] * vt
    h = np.where(sigma > 0.0, fmax[:, None, :] * sigma, fmin[:, None, :] * sigma)
    h = h.sum(axis=-1) if norm == "linf" else h.max(axis=-1)
    return h.reshape((B,) + inner)


def _sample_directions(count: int, D: int, seed: int) -> np.ndarray:
    """(count + 2D, D) unit directions: the 2D axis directions and ``count`` seeded random ones."""
    rng = np.random.default_rng(seed)
    U = rng.normal(size=(count, D))
    U /= np.linalg.norm(U, axis=-1, keepdims=True)
    return np.concatenate([np.eye(D), -np.eye(D), U])


def search_directions(grasp: Grasp, norm: str = "linf", space: str = "wrench", samples: int = 2000,
                      starts: int = 6, rounds: int = 120, seed: int = 0):
    """Local minima of h(u) over unit u, by sampling and local search (epsilon is their minimum).

    Each of the ``starts`` best sampled directions is refined by a (1+P) evolution strategy on the
    sphere (24 proposals a round, the step grown by 1.5 on success and halved otherwise, from 0.2
    down to 1e-9 rad); the search is vectorised over grasps and starts.

    Returns
    -------
    values : (..., K) float, h at each start's final direction (upper bounds of the minimum).
    directions : (..., K, D) float, those unit directions.
    """
    require_choice(norm, "norm", NORMS)
    samples, starts, rounds, seed = _search_options(samples, starts, rounds, seed)
    values, directions = _search(_contact_data(grasp, space), norm, samples, starts, rounds, seed)
    return values.reshape(grasp.batch_shape + (-1,)), directions.reshape(grasp.batch_shape + directions.shape[-2:])


#: Bounds of the direction search's options (memory and time stay bounded).
MAX_SAMPLES = 1_000_000
MAX_STARTS = 1_000
MAX_ROUNDS = 10_000


def _search_options(samples, starts, rounds, seed):
    """Validated (samples, starts, rounds, seed) of the direction search."""
    return (require_int(samples, "samples", 1, MAX_SAMPLES), require_int(starts, "starts", 1, MAX_STARTS),
            require_int(rounds, "rounds", 0, MAX_ROUNDS), require_seed(seed))


def _search(data, norm, samples, starts, rounds, seed):
    """:func:`search_directions` on :func:`_contact_data`: (B, K) values, (B, K, D) directions."""
    G, n, mu, fmax, fmin = _support_data(data)
    B, D = G.shape[0], G.shape[2]
    U0 = _sample_directions(samples, D, seed)
    K = min(starts, len(U0))
    all_u = np.empty((B, K, D))
    all_h = np.empty((B, K))
    chunk = max(1, 2_000_000 // (len(U0) * G.shape[1] * 3))
    for lo in range(0, B, chunk):
        part = slice(lo, min(B, lo + chunk))
        args = (G[part], n[part], mu[part], fmax[part], fmin[part])
        U = np.broadcast_to(U0, (G[part].shape[0],) + U0.shape)
        h0 = _support(*args, U, norm)  # (b, N)
        pick = np.argpartition(h0, K - 1, axis=1)[:, :K]
        all_h[part], all_u[part] = local_search(args, np.take_along_axis(U, pick[..., None], axis=1),
                                                np.take_along_axis(h0, pick, axis=1), norm, rounds, 0.2, 24, seed)
    return all_h, all_u


def local_search(args, u, hu, norm, rounds, step, proposals, seed):
    """(1+P) evolution strategy on the sphere that lowers h from each start.

    ``args`` are :func:`_support`'s contact arrays for b grasps, u (b, K, D) unit starts with their
    values hu (b, K). Each round tries ``proposals`` perturbations of each start (the step grown by
    1.5 on success, to at most 0.5 rad, and halved otherwise; stops once every step is below 1e-9).
    The perturbations depend on (seed, K) only, never on the batch, so a grasp gets the same answer
    alone or in any batch. Returns the final (b, K) values and (b, K, D) directions.
    """
    rng = np.random.default_rng(seed)
    K, D = u.shape[1], u.shape[2]
    step = np.full(hu.shape, float(step))
    for _ in range(rounds):
        if np.all(step < 1e-9):
            break
        noise = rng.normal(size=(K, proposals, D))
        trial = u[:, :, None, :] + step[:, :, None, None] * noise
        trial /= np.linalg.norm(trial, axis=-1, keepdims=True)
        ht = _support(*args, trial, norm)  # (b, K, P)
        j = np.argmin(ht, axis=-1)
        hj = np.take_along_axis(ht, j[..., None], axis=-1)[..., 0]
        live = step >= 1e-9  # a converged start stays put, whatever the rest of the batch does
        better = (hj < hu) & live
        u = np.where(better[..., None], np.take_along_axis(trial, j[..., None, None], axis=2)[:, :, 0], u)
        hu = np.where(better, hj, hu)
        step = np.where(better, np.minimum(step * 1.5, 0.5), np.where(live, step * 0.5, step))
    return hu, u


def _radius_rows(G, n, tangents, mu, fmax, fmin, norm):
    """The cross-polytope radius problem of one grasp as sparse rows (dicts variable -> coefficient).

    Variable 0 is r; then, per signed axis direction, the contact-frame force components (and, for
    L1, the convex weights lambda). Returns (nvar, eq rows, eq rhs, nn rows, nn rhs, cone rows)
    for ``row . x = rhs`` (eq), ``row . x <= rhs`` (nn) and, per contact and direction, the list
    of rows ``[mu f_n, f_t...]`` (negated) that must lie in the second-order cone.
    """
    m, D, d = G.shape
    L = 2 * D
    # contact-frame force components (t..., n) -> world force: columns of the frame
    frames = np.concatenate([tangents, n[:, None, :]], axis=1)  # (m, d, d): rows t1, (t2), n
    W = np.einsum("mDd,mkd->mDk", G, frames)  # (m, D, d): wrench of each frame component
    nf = m * d  # force variables per direction
    use_lambda = norm == "l1"
    per = nf + (m if use_lambda else 0)
    nvar = 1 + L * per
    cap = 10.0 * float(np.max(fmax))
    rows_eq, rows_nn, rows_soc = [], [], []
    b_eq, b_nn = [], []
    for l in range(L):
        p = np.zeros(D)
        p[l % D] = 1.0 if l < D else -1.0
        base = 1 + l * per
        # sum_i W_i f_i - r p = 0
        for r_ in range(D):
            row = {0: -p[r_]}
            for i in range(m):
                for k in range(d):
                    if W[i, r_, k] != 0.0:
                        row[base + i * d + k] = W[i, r_, k]
            rows_eq.append(row)
            b_eq.append(0.0)
        for i in range(m):
            fn = base + i * d + d - 1
            # f_n <= fmax (lambda fmax for L1): s = fmax - f_n >= 0
            row = {fn: 1.0}
            if use_lambda:
                row[base + nf + i] = -fmax[i]
                b_nn.append(0.0)
            else:
                b_nn.append(fmax[i])
            rows_nn.append(row)
            # f_n >= fmin (lambda fmin): s = f_n - fmin >= 0  ->  -f_n x <= -fmin
            row = {fn: -1.0}
            if use_lambda:
                row[base + nf + i] = fmin[i]
                b_nn.append(0.0)
            else:
                b_nn.append(-fmin[i])
            rows_nn.append(row)
            if use_lambda:
                rows_nn.append({base + nf + i: -1.0})  # lambda >= 0
                b_nn.append(0.0)
            # (mu f_n, f_t) in the second-order cone: s = -A x with A = -[mu e_n; e_t]
            soc = [{fn: -mu[i]}] + [{base + i * d + k: -1.0} for k in range(d - 1)]
            rows_soc.append(soc)
        if use_lambda:
            rows_eq.append({base + nf + i: 1.0 for i in range(m)})
            b_eq.append(1.0)
    rows_nn.append({0: 1.0})  # r <= cap
    b_nn.append(cap)
    return nvar, rows_eq, b_eq, rows_nn, b_nn, rows_soc


def _sparse(rows, nvar):
    """CSC matrix of dict rows."""
    from scipy import sparse

    indptr, cols, vals = [0], [], []
    for row in rows:
        cols.extend(row.keys())
        vals.extend(row.values())
        indptr.append(len(cols))
    return sparse.csr_matrix((vals, cols, indptr), shape=(len(rows), nvar)).tocsc()


def _socp_radius(G, n, tangents, mu, fmax, fmin, norm):
    """Largest r (clipped at 10 x max force) with +-r e_k in the exact GWS of one grasp, by Clarabel;
    0 where the problem is infeasible (the origin is not in the GWS), None where undecided."""
    import clarabel
    from scipy import sparse

    nvar, rows_eq, b_eq, rows_nn, b_nn, rows_soc = _radius_rows(G, n, tangents, mu, fmax, fmin, norm)
    d = G.shape[2]
    rows = rows_eq + rows_nn + [row for soc in rows_soc for row in soc]
    b = np.array(b_eq + b_nn + [0.0] * sum(len(s) for s in rows_soc))
    q = np.zeros(nvar)
    q[0] = -1.0
    cones = [clarabel.ZeroConeT(len(rows_eq)), clarabel.NonnegativeConeT(len(rows_nn))]
    cones += [clarabel.SecondOrderConeT(d)] * len(rows_soc)
    outcome, x = clarabel_solve(sparse.csc_matrix((nvar, nvar)), q, _sparse(rows, nvar), b, cones)
    if outcome == "solved":
        return max(0.0, float(x[0]))
    if outcome == "infeasible":  # no +-r e_k pair at all: the origin is not in the GWS
        return 0.0
    return None


def _pyramid_radius(G, n, tangents, mu, fmax, fmin, norm, sides=32):
    """The same radius for the inscribed pyramid with ``sides`` facets (an LP, HiGHS): its GWS lies
    in the exact one, so the value is a certified lower bound of the exact r (0 if infeasible)."""
    nvar, rows_eq, b_eq, rows_nn, b_nn, rows_soc = _radius_rows(G, n, tangents, mu, fmax, fmin, norm)
    d = G.shape[2]
    angles = 2.0 * np.pi * (np.arange(sides) + 0.5) / sides if d == 3 else np.array([0.0, np.pi])
    inradius = np.cos(np.pi / sides) if d == 3 else 1.0
    polygon = []
    for soc in rows_soc:  # soc[0] = {f_n: -mu}, soc[1:] = {f_t: -1}
        (fn, minus_mu), = soc[0].items()
        tangential = [next(iter(row)) for row in soc[1:]]
        for angle in angles:
            row = {fn: minus_mu * inradius}
            direction = (np.cos(angle), np.sin(angle))[: d - 1]
            for var, coefficient in zip(tangential, direction):
                if coefficient != 0.0:
                    row[var] = coefficient
            polygon.append(row)  # t . f_t - mu cos(pi / sides) f_n <= 0
    cost = np.zeros(nvar)
    cost[0] = -1.0
    result = linprog(cost, A_ub=_sparse(rows_nn + polygon, nvar), b_ub=np.array(b_nn + [0.0] * len(polygon)),
                     A_eq=_sparse(rows_eq, nvar), b_eq=np.array(b_eq), bounds=(None, None), method="highs")
    return max(0.0, float(result.x[0])) if result.status == 0 else 0.0


def _solve(q, A, b, cones):
    """Clarabel on dense data: min q.x s.t. A x + s = b, s in cones; the solution x or None."""
    from scipy import sparse

    n = len(q)
    outcome, x = clarabel_solve(sparse.csc_matrix((n, n)), q, sparse.csc_matrix(A), b, cones)
    return x if outcome == "solved" else None


def _tangent_step(G, n, tangents, mu, fmax, fmin, u0, norm):
    """argmin of h(u) over the tangent plane u0.u = 1 (convex: an SOCP), or None where unbounded.

    Variables [u (D), t (m), s (m)] (L1: t is one shared bound): t_i >= fmax_i sigma_i and
    t_i >= fmin_i sigma_i with sigma_i = n_i.v_i + mu_i s_i, s_i >= |tangential part of v_i|,
    v_i = G_i^T u.
    """
    import clarabel

    m, D, d = G.shape
    nt = 1 if norm == "l1" else m
    nvar = D + nt + m
    Gn = np.einsum("mDd,md->mD", G, n)  # n_i^T G_i^T as rows
    Gt = np.einsum("mDd,mkd->mkD", G, tangents)  # (m, d-1, D)
    eq = np.zeros((1, nvar))
    eq[0, :D] = u0
    nn_rows = []
    for i in range(m):
        ti = D + (0 if norm == "l1" else i)
        for f in (fmax[i], fmin[i]):
            # f sigma_i - t <= 0:  A x + s = 0 with s = t - f sigma_i >= 0
            row = np.zeros(nvar)
            row[:D] = f * Gn[i]
            row[D + nt + i] = f * mu[i]
            row[ti] = -1.0
            nn_rows.append(row)
    soc_rows = []
    for i in range(m):
        block = np.zeros((d, nvar))
        block[0, D + nt + i] = -1.0  # s_i
        block[1:, :D] = -Gt[i]
        soc_rows.append(block)
    A = np.vstack([eq, np.array(nn_rows)] + soc_rows)
    b = np.zeros(len(A))
    b[0] = 1.0
    q = np.zeros(nvar)
    q[D:D + nt] = 1.0
    cones = [clarabel.ZeroConeT(1), clarabel.NonnegativeConeT(len(nn_rows))] + [clarabel.SecondOrderConeT(d)] * m
    x = _solve(q, A, b, cones)
    return None if x is None else x[:D]


def _refine(G, n, tangents, mu, fmax, fmin, u, norm, iterations=12, tol=1e-12):
    """Tangent-plane iteration u <- argmin_{u.v = 1} h(v) / |.|: h(u / |u|) never increases, and a
    fixed point satisfies the sphere problem's optimality condition (a subgradient parallel to u)."""
    args = (G[None], n[None], mu[None], fmax[None], fmin[None])
    h = float(_support(*args, u[None], norm)[0])
    for _ in range(iterations):
        v = _tangent_step(G, n, tangents, mu, fmax, fmin, u, norm)
        if v is None:
            break
        v = v / np.linalg.norm(v)
        hv = float(_support(*args, v[None], norm)[0])
        if not hv < h:
            break
        done = h - hv <= tol * max(abs(h), 1e-300)
        u, h = v, hv
        if done:
            break
    return h, u


def exact_radius(grasp: Grasp, norm: str = "linf", space: str = "wrench") -> np.ndarray:
    """(...) float: the largest r with the cross-polytope of radius r inside the exact GWS (SOCP)."""
    require_choice(norm, "norm", NORMS)
    require_choice(space, "space", ("wrench", "force"))
    unit_grasp, F = to_unit_free(grasp)  # computed in normalised units, reported in the user's (units.py)
    return _radii(_contact_data(unit_grasp, space), norm).reshape(grasp.batch_shape) * F


def _radii(data, norm):
    """:func:`exact_radius` on :func:`_contact_data`, (B,); a grasp the SOCP leaves undecided after
    its retries gets the inscribed pyramid's radius (:func:`_pyramid_radius`, a certified lower
    bound: the verdict then errs towards not force closure only within 1 - cos(pi / 32) of the
    boundary)."""
    radii = []
    for b in range(len(data[0])):
        one = tuple(x[b] for x in data)
        r = _socp_radius(*one, norm)
        radii.append(_pyramid_radius(*one, norm) if r is None else r)
    return np.array(radii, dtype=np.float64)


@unit_free(force_extras=("epsilon", "epsilon_lower", "gap", "radius"))
def evaluate_exact(
    grasp: Grasp,
    norm: str = "linf",
    space: str = "wrench",
    samples: int = 8000,
    starts: int = 40,
    rounds: int = 50,
    polish: int | None = None,
    bound: str = "axes",
    sides: int | None = None,
    seed: int = 0,
    refine: bool = True,
) -> Evaluation:
    """Exact force closure and epsilon of true circular cones.

    Parameters
    ----------
    grasp : Grasp, batch shape (...).
    norm : ``"linf"`` (Minkowski sum, the paper's kind) or ``"l1"``.
    space : ``"wrench"`` or ``"force"``.
    samples, starts, rounds, seed : the direction search (see :func:`search_directions`).
    refine, polish : polish the ``polish`` (default 2, at most ``starts``) best starts of each
        force-closure grasp by the tangent-plane iteration (each step an SOCP: the minimum of the
        convex h over the plane u0.u = 1); ``polish`` is an error with ``refine=False``.
    bound : ``"axes"`` (the SOCP's cross-polytope inradius r / sqrt(D), free) or ``"pyramid"``
        (also the inscribed pyramid's qhull epsilon with ``sides`` edges, default 8; the larger is
        kept); ``sides`` is an error with ``bound="axes"``.

    Returns
    -------
    Evaluation with ``force_closure`` (SOCP, r > 1e-6 x max force), ``quality`` = epsilon (the
    search's value, an upper bound; clipped at 0 when not force closure), and extras ``epsilon``,
    ``epsilon_lower`` (certified lower bound), ``gap`` (epsilon - epsilon_lower), ``radius`` (r),
    ``direction`` (the minimising unit direction, (..., D)).
    """
    require_choice(norm, "norm", NORMS)
    require_choice(space, "space", ("wrench", "force"))
    require_choice(bound, "bound", BOUNDS)
    refine = require_bool(refine, "refine")
    samples, starts, rounds, seed = _search_options(samples, starts, rounds, seed)
    if polish is not None and not refine:
        raise ValueError("polish is an option of refine=True; got polish with refine=False.")
    polish = require_int(2 if polish is None else polish, "polish", 0, MAX_STARTS)
    if sides is not None and bound != "pyramid":
        raise ValueError(f"sides is an option of bound='pyramid'; got sides={sides!r} with bound={bound!r}.")
    if bound == "pyramid":
        from .polyhedral import checked_sides

        sides = checked_sides(grasp, 8 if sides is None and grasp.dim == 3 else sides, norm)
    data = _contact_data(grasp, space)
    radius = _radii(data, norm).reshape(grasp.batch_shape)
    scale = np.max(grasp.max_force, axis=-1)
    verdict = radius > FC_TOLERANCE * scale
    values, directions = _search(data, norm, samples, starts, rounds, seed)
    if refine:  # polish the best starts of the force-closure grasps (different starts, different basins)
        order = np.argsort(values, axis=1)
        for b in np.flatnonzero(verdict.reshape(-1)):
            one = tuple(x[b] for x in data)
            for k in order[b, :polish]:
                values[b, k], directions[b, k] = _refine(*one, directions[b, k], norm)
    best = np.argmin(values, axis=1)
    epsilon = values[np.arange(len(best)), best].reshape(grasp.batch_shape)
    direction = directions[np.arange(len(best)), best].reshape(grasp.batch_shape + directions.shape[-1:])
    epsilon = np.where(verdict, epsilon, np.minimum(epsilon, 0.0))
    D = direction.shape[-1]
    # not force closure: with min_force 0 the origin lies in the GWS (all forces 0), so epsilon is 0
    # otherwise the all-min-force wrench w0 lies in the GWS: -|w0| <= epsilon
    pushed = np.linalg.norm(min_force_wrench(data[0], data[1], data[5]), axis=-1)
    lower = np.where(verdict, radius / np.sqrt(D), -pushed.reshape(grasp.batch_shape))
    if bound == "pyramid":
        from .polyhedral import evaluate_polyhedral

        pyramid = evaluate_polyhedral(grasp, sides=sides if grasp.dim == 3 else None, norm=norm, space=space).quality
        lower = np.maximum(lower, pyramid)
    lower = np.minimum(lower, epsilon)
    options = {"norm": norm, "space": space, "samples": samples, "starts": starts, "rounds": rounds,
               "polish": polish, "bound": bound, "sides": sides, "seed": seed, "refine": bool(refine)}
    extras = {"epsilon": epsilon, "epsilon_lower": lower, "gap": epsilon - lower, "radius": radius,
              "direction": direction}
    return Evaluation(np.asarray(verdict), np.asarray(epsilon), "exact", options, extras)


__all__ = ["evaluate_exact", "exact_radius", "search_directions", "support_function"]
