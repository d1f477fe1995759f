"""Exact references for true circular friction cones (docs/references.md).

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

import clarabel
import numpy as np
from scipy import sparse

from ellipgrasp._validate import require_choice, require_int
from ellipgrasp.choices import BOUNDS, KERNELS, NORMS, SPACES, Bound, Kernel, Norm, Space
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods._conic import clarabel_solve
from ellipgrasp.methods._support import (
    FC_TOLERANCE,
    MAX_STARTS,
    contact_data,
    search,
    search_directions,
    search_options,
    support,
    support_data,
    support_function,
)
from ellipgrasp.methods.polyhedral import checked_sides, evaluate_polyhedral
from ellipgrasp.methods.socp_radius import exact_radius, radii
from ellipgrasp.result import Evaluation
from ellipgrasp.units import unit_free
from ellipgrasp.wrench import min_force_wrench


def _solve(q, A, b, cones):
    """Clarabel on dense data: min q.x s.t. A x + s = b, s in cones; the solution x or None."""
    n = len(q)
    outcome, x = clarabel_solve(sparse.csc_matrix((n, n)), q, sparse.csc_matrix(A), b, cones)
    return x if outcome == "solved" else None


def _tangent_step(G, n, tangents, mu, fmax, fmin, u0, norm):
    """argmin of h(u) over the tangent plane u0.u = 1 (convex: an SOCP), or None where unbounded.

    Variables [u (D), t (m), s (m)] (L1: t is one shared bound): t_i >= fmax_i sigma_i and
    t_i >= fmin_i sigma_i with sigma_i = n_i.v_i + mu_i s_i, s_i >= |tangential part of v_i|,
    v_i = G_i^T u.
    """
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


def _polish(G, n, tangents, mu, fmax, fmin, u, norm, iterations=12, tol=1e-12):
    """Tangent-plane iteration u <- argmin_{u.v = 1} h(v) / |.|: h(u / |u|) never increases, and a
    fixed point satisfies the sphere problem's optimality condition (a subgradient parallel to u)."""
    args = (G[None], n[None], mu[None], fmax[None], fmin[None])
    h = float(support(*args, u[None], norm)[0])
    for _ in range(iterations):
        v = _tangent_step(G, n, tangents, mu, fmax, fmin, u, norm)
        if v is None:
            break
        v = v / np.linalg.norm(v)
        hv = float(support(*args, v[None], norm)[0])
        if not hv < h:
            break
        done = h - hv <= tol * max(abs(h), 1e-300)
        u, h = v, hv
        if done:
            break
    return h, u


def _search(data, norm, samples, starts, rounds, seed, kernel):
    """The direction search: compiled (``methods._kernels.support``) or the numpy reference."""
    if kernel == "numpy":
        return search(data, norm, samples, starts, rounds, seed)
    from ellipgrasp.methods._kernels.support import compiled_search

    G, n, mu, fmax, fmin = support_data(data)
    return compiled_search(G, n, mu, fmax, fmin, samples, starts, rounds, seed, norm)


@unit_free(force_extras=("epsilon", "epsilon_lower", "gap", "radius"))
def evaluate_exact(
    grasp: Grasp,
    norm: Norm = "linf",
    space: Space = "wrench",
    samples: int = 8000,
    starts: int = 40,
    rounds: int = 50,
    polish: int = 2,
    bound: Bound = "axes",
    sides: int | None = None,
    seed: int = 0,
    kernel: Kernel = "auto",
) -> Evaluation:
    """Exact force closure and epsilon of true circular cones.

    Parameters
    ----------
    grasp : Grasp, batch shape (...).
    norm : ``"linf"`` (Minkowski sum, the paper's kind) or ``"l1"``.
    space : ``"wrench"`` or ``"force"``.
    samples, starts, rounds, seed : the direction search (see :func:`search_directions`).
    polish : how many of the best starts of each force-closure grasp to polish by the tangent-plane
        iteration (default 2; 0 polishes none; each step an SOCP: the minimum of the convex h over
        the plane u0.u = 1).
    bound : ``"axes"`` (the SOCP's cross-polytope inradius r / sqrt(D), free) or ``"pyramid"``
        (also the inscribed pyramid's qhull epsilon with ``sides`` edges, default 8; the larger is
        kept); ``sides`` is an error with ``bound="axes"``.
    kernel : ``"auto"`` or ``"numba"`` (the direction search compiled, grasps over the cores) or
        ``"numpy"`` (the reference it is tested against).

    Returns
    -------
    Evaluation with ``force_closure`` (SOCP, r > 1e-6 x max force), ``quality`` = epsilon (the
    search's value, an upper bound; clipped at 0 when not force closure), and extras ``epsilon``,
    ``epsilon_lower`` (certified lower bound), ``gap`` (epsilon - epsilon_lower), ``radius`` (r),
    ``direction`` (the minimising unit direction, (..., D)).
    """
    require_choice(norm, "norm", NORMS)
    require_choice(space, "space", SPACES)
    require_choice(bound, "bound", BOUNDS)
    require_choice(kernel, "kernel", KERNELS)
    samples, starts, rounds, seed = search_options(samples, starts, rounds, seed)
    polish = require_int(polish, "polish", 0, MAX_STARTS)
    if sides is not None and bound != "pyramid":
        raise ValueError(f"sides is an option of bound='pyramid'; got sides={sides!r} with bound={bound!r}.")
    if bound == "pyramid":
        sides = checked_sides(grasp, 8 if sides is None and grasp.dim == 3 else sides, norm)
    data = contact_data(grasp, space)
    radius = radii(data, norm).reshape(grasp.batch_shape)
    scale = np.max(grasp.max_force, axis=-1)
    verdict = radius > FC_TOLERANCE * scale
    values, directions = _search(data, norm, samples, starts, rounds, seed, kernel)
    order = np.argsort(values, axis=1)  # polish the best starts of the force-closure grasps (different basins)
    for b in np.flatnonzero(verdict.reshape(-1)) if polish else ():
        G, n, tangents, mu, fmax, fmin = (x[b] for x in data)
        for k in order[b, :polish]:
            values[b, k], directions[b, k] = _polish(G, n, tangents, mu, fmax, fmin, directions[b, k], norm)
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
        pyramid = evaluate_polyhedral(grasp, sides=sides if grasp.dim == 3 else None, norm=norm, space=space).quality
        lower = np.maximum(lower, pyramid)
    lower = np.minimum(lower, epsilon)
    options = {"norm": norm, "space": space, "samples": samples, "starts": starts, "rounds": rounds,
               "polish": polish, "bound": bound, "sides": sides, "seed": seed,
               "kernel": "numpy" if kernel == "numpy" else "numba"}
    extras = {"epsilon": epsilon, "epsilon_lower": lower, "gap": epsilon - lower, "radius": radius,
              "direction": direction}
    return Evaluation(np.asarray(verdict), np.asarray(epsilon), "exact", options, extras)


__all__ = ["evaluate_exact", "exact_radius", "search_directions", "support_function"]
