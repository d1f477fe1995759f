"""Force closure of true circular cones by a second-order-cone program: the largest r with +-r e_k in the
exact GWS for every axis k (the GWS is convex, so it holds the cross-polytope of radius r; the origin is
interior iff r > 0). Clarabel solves it; where it stays undecided, the inscribed pyramid's LP (HiGHS)
gives a certified lower bound. See docs/references.md.
"""

from __future__ import annotations

import clarabel
import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from ellipgrasp._validate import require_choice
from ellipgrasp.choices import NORMS, SPACES, Norm, Space
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods._conic import clarabel_solve
from ellipgrasp.methods._support import contact_data
from ellipgrasp.units import to_unit_free


def _radius_rows(G, n, tangents, mu, fmax, fmin, norm, directions=None, cap=None):
    """The cross-polytope radius problem of one grasp as sparse rows (dicts variable -> coefficient).

    Variable 0 is r; then, per direction p (``directions`` (L, D); default the 2 D signed axes),
    the contact-frame force components (and, for L1, the convex weights lambda), with
    ``sum_i W_i f_i = r p``. Returns (nvar, eq rows, eq rhs, nn rows, nn rhs, cone rows) for
    ``row . x = rhs`` (eq), ``row . x <= rhs`` (nn) and, per contact and direction, the list of
    rows ``[mu f_n, f_t...]`` (negated) that must lie in the second-order cone; r <= ``cap``
    (default 10 x the largest max force).
    """
    m, D, d = G.shape
    if directions is None:
        directions = np.concatenate([np.eye(D), -np.eye(D)])
    L = len(directions)
    # contact-frame force components (t..., n) -> world force: columns of the frame
    frames = np.concatenate([tangents, n[:, None, :]], axis=1)  # (m, d, d): rows t1, (t2), n
    W = np.einsum("mDd,mkd->mDk", G, frames)  # (m, D, d): wrench of each frame component
    nf = m * d  # force variables per direction
    use_lambda = norm == "l1"
    per = nf + (m if use_lambda else 0)
    nvar = 1 + L * per
    cap = 10.0 * float(np.max(fmax)) if cap is None else cap
    rows_eq, rows_nn, rows_soc = [], [], []
    b_eq, b_nn = [], []
    for l in range(L):
        p = directions[l]
        base = 1 + l * per
        # sum_i W_i f_i - r p = 0
        for r_ in range(D):
            row = {0: -p[r_]} if p[r_] != 0.0 else {}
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
    indptr, cols, vals = [0], [], []
    for row in rows:
        cols.extend(row.keys())
        vals.extend(row.values())
        indptr.append(len(cols))
    return sparse.csr_matrix((vals, cols, indptr), shape=(len(rows), nvar)).tocsc()


def _socp_radius(G, n, tangents, mu, fmax, fmin, norm, directions=None, cap=None, forces=False):
    """Largest r (clipped at ``cap``, 10 x max force by default) with r p in the exact GWS of one
    grasp for every p of ``directions`` (default +-e_k), by Clarabel; 0 where the problem is
    infeasible (not even r = 0: the origin is not in the GWS), None where undecided. With
    ``forces``: (r, x), x the solution's variables (None unless solved)."""
    nvar, rows_eq, b_eq, rows_nn, b_nn, rows_soc = _radius_rows(G, n, tangents, mu, fmax, fmin, norm, directions, cap)
    d = G.shape[2]
    rows = rows_eq + rows_nn + [row for soc in rows_soc for row in soc]
    b = np.array(b_eq + b_nn + [0.0] * sum(len(s) for s in rows_soc))
    q = np.zeros(nvar)
    q[0] = -1.0
    cones = [clarabel.ZeroConeT(len(rows_eq)), clarabel.NonnegativeConeT(len(rows_nn))]
    cones += [clarabel.SecondOrderConeT(d)] * len(rows_soc)
    outcome, x = clarabel_solve(sparse.csc_matrix((nvar, nvar)), q, _sparse(rows, nvar), b, cones)
    r = max(0.0, float(x[0])) if outcome == "solved" else (0.0 if outcome == "infeasible" else None)
    # infeasible: not even r = 0 (the origin is not in the GWS)
    return (r, x if outcome == "solved" else None) if forces else r


def _pyramid_radius(G, n, tangents, mu, fmax, fmin, norm, sides=32, directions=None, cap=None):
    """The same radius for the inscribed pyramid with ``sides`` facets (an LP, HiGHS): its GWS lies
    in the exact one, so the value is a certified lower bound of the exact r (0 if infeasible)."""
    nvar, rows_eq, b_eq, rows_nn, b_nn, rows_soc = _radius_rows(G, n, tangents, mu, fmax, fmin, norm, directions, cap)
    d = G.shape[2]
    if d == 3:  # a polygon of ``sides`` facets about the tangential disc
        angles = 2.0 * np.pi * (np.arange(sides) + 0.5) / sides
        facets, inradius = np.stack([np.cos(angles), np.sin(angles)], axis=-1), np.cos(np.pi / sides)
    elif d == 4:  # soft contacts: the cube inscribed in the tangential ball (f_t1, f_t2, tau')
        facets, inradius = np.concatenate([np.eye(3), -np.eye(3)]), 1.0 / np.sqrt(3.0)
    else:  # planar: the cone is exactly its two edges
        facets, inradius = np.array([[1.0], [-1.0]]), 1.0
    polygon = []
    for soc in rows_soc:  # soc[0] = {f_n: -mu}, soc[1:] = {f_t: -1}
        (fn, minus_mu), = soc[0].items()
        tangential = [next(iter(row)) for row in soc[1:]]
        for direction in facets:
            row = {fn: minus_mu * inradius}
            for var, coefficient in zip(tangential, direction):
                if coefficient != 0.0:
                    row[var] = coefficient
            polygon.append(row)  # t . f_t - mu inradius f_n <= 0
    cost = np.zeros(nvar)
    cost[0] = -1.0
    result = linprog(cost, A_ub=_sparse(rows_nn + polygon, nvar), b_ub=np.array(b_nn + [0.0] * len(polygon)),
                     A_eq=_sparse(rows_eq, nvar), b_eq=np.array(b_eq), bounds=(None, None), method="highs")
    return max(0.0, float(result.x[0])) if result.status == 0 else 0.0


def exact_radius(grasp: Grasp, norm: Norm = "linf", space: Space = "wrench") -> np.ndarray:
    """(...) float: the largest r with the cross-polytope of radius r inside the exact GWS (SOCP)."""
    require_choice(norm, "norm", NORMS)
    require_choice(space, "space", SPACES)
    unit_grasp, F = to_unit_free(grasp)  # computed in normalised units, reported in the user's (units.py)
    return radii(contact_data(unit_grasp, space), norm).reshape(grasp.batch_shape) * F


def radii(data, norm):
    """:func:`exact_radius` on :func:`contact_data`, (B,); a grasp the SOCP leaves undecided after
    its retries gets the inscribed pyramid's radius (:func:`_pyramid_radius`, a certified lower
    bound: the verdict then errs towards not force closure only within 1 - cos(pi / 32) of the
    boundary)."""
    radii = []
    for b in range(len(data[0])):
        G, n, tangents, mu, fmax, fmin = (x[b] for x in data)
        r = _socp_radius(G, n, tangents, mu, fmax, fmin, norm)
        radii.append(_pyramid_radius(G, n, tangents, mu, fmax, fmin, norm) if r is None else r)
    return np.array(radii, dtype=np.float64)


def ray_length(G, n, tangents, mu, fmax, fmin, norm, direction, cap):
    """The largest t <= ``cap`` with ``t direction`` (D,) in the exact GWS of one grasp (0 where the
    origin is not in it), and the solution's contact-frame variables (None unless the SOCP solved
    it): the SOCP of :func:`_radius_rows` with one direction; undecided, the inscribed pyramid's
    certified lower bound."""
    p = np.asarray(direction, dtype=np.float64)[None, :]
    r, x = _socp_radius(G, n, tangents, mu, fmax, fmin, norm, p, cap, forces=True)
    if r is None:
        return _pyramid_radius(G, n, tangents, mu, fmax, fmin, norm, 32, p, cap), None
    return r, x


def margin_forces(G, n, tangents, mu, fmax, fmin, wrench):
    """Contact forces of one grasp that apply ``wrench`` (D,) with the largest friction margin: the
    largest delta (capped at max(mu fmax)) with ``sum_i W_i x_i = wrench``, ``|x_t,i| <= mu_i x_n,i -
    delta`` and ``fmin_i <= x_n,i <= fmax_i`` (Clarabel). Returns (delta, x (m, d) in contact-frame
    components t..., n), or (None, None) where no forces apply it (or the solver is undecided)."""
    m, D, d = G.shape
    frames = np.concatenate([tangents, n[:, None, :]], axis=1)  # (m, d, d): rows t1, (t2), n
    W = np.einsum("mDd,mkd->mDk", G, frames)
    nvar = 1 + m * d
    rows_eq = [{1 + i * d + k: W[i, r, k] for i in range(m) for k in range(d) if W[i, r, k] != 0.0} for r in range(D)]
    rows_nn, b_nn = [{0: 1.0}], [float(np.max(mu * fmax))]
    for i in range(m):
        fn = 1 + i * d + d - 1
        rows_nn += [{fn: 1.0}, {fn: -1.0}]
        b_nn += [float(fmax[i]), -float(fmin[i])]
    rows_soc = []
    for i in range(m):  # (mu x_n - delta, x_t) in the second-order cone: s = b - A x
        rows_soc.append({1 + i * d + d - 1: -mu[i], 0: 1.0})
        rows_soc += [{1 + i * d + k: -1.0} for k in range(d - 1)]
    b = np.concatenate([np.asarray(wrench, dtype=np.float64), b_nn, np.zeros(len(rows_soc))])
    cones = [clarabel.ZeroConeT(D), clarabel.NonnegativeConeT(len(rows_nn))] + [clarabel.SecondOrderConeT(d)] * m
    q = np.zeros(nvar)
    q[0] = -1.0
    outcome, x = clarabel_solve(sparse.csc_matrix((nvar, nvar)), q, _sparse(rows_eq + rows_nn + rows_soc, nvar), b,
                                cones)
    if outcome != "solved":
        return None, None
    return float(x[0]), x[1:].reshape(m, d)
