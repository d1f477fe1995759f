"""Per-contact terms built inside the kernels from the raw contacts (spatial wrench space, numba,
inlined): the cone ellipsoids' parameters and their wrench-space centres and shapes."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always", error_model="numpy")
def cone_parameters(model, triples, mu, fmax, fmin, kk):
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
def spatial_terms(x, b, w, k_from, k_to):
    """centers (m, k, 6) = o G n and the lower triangles of shapes (m, k, 6, 6) =
    a^2 G G^T + (c^2 - a^2) (G n)(G n)^T (+ the soft contacts' torsion term), for the ellipsoids
    k_from..k_to-1 of grasp b (x: the
    driver's Inputs; written into the work arrays w.centers and w.shapes)."""
    P, N, center, gamma, mu, fmax, fmin = x.points, x.normals, x.center, x.gamma, x.mu, x.fmax, x.fmin
    torsion = x.torsion
    model, triples = x.model, x.triples
    centers, shapes, GG, gn, pv = w.centers, w.shapes, w.GG, w.gn, w.pv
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
            o, ta, no = cone_parameters(model, triples, mu[b, i], fmax[b, i], fmin[b, i], kk)
            a2 = ta * ta
            w = no * no - a2
            for r in range(6):
                centers[i, kk, r] = o * gn[r]
                for col in range(r + 1):
                    shapes[i, kk, r, col] = a2 * GG[r, col] + w * gn[r] * gn[col]
            if torsion[b, i] > 0.0:  # soft: (a torsion / mu)^2 w w^T, w = [0, g n] (docs/method.md#soft-contacts)
                s2 = (ta * torsion[b, i] / mu[b, i]) ** 2 * g * g
                for r in range(3):
                    for col in range(r + 1):
                        shapes[i, kk, 3 + r, 3 + col] += s2 * N[b, i, r] * N[b, i, col]
