"""Spatial grasps over lanes (numba): ``V`` grasps side by side, every step of a combination (terms,
assembly, the 6x6 LDL^T factor, the solves) a loop over the lanes on a work array indexed
``W[slot, lane]`` (structure of arrays), which the compiler turns into SIMD instructions. The lane
count is read from the array at run time: a loop with a constant trip count is unrolled instead of
vectorised. Symmetric matrices are packed lower triangles: entry ``r (r + 1) / 2 + c`` holds row r,
column c <= r.

The factor is S = L D L^T with unit lower L (no square roots); the slots hold L's strict lower part
and the reciprocal pivots 1 / D_jj. Then e = c^T A c = sum_i y_i^2 / D_ii with y = L^-1 c.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ellipgrasp.methods._kernels.linalg import FLAT_PIVOT

#: Grasps per lane group. Of 16, 32, 64 and 128, 64 ran the 4-contact planner workloads fastest (2-core AMD
#: EPYC, AVX2, 2026-12-17: 5-20 % above 32, whose per-group steps cost more per grasp; 128 and 16 were slower).
V = 64
#: Packed entries of a symmetric 6x6 matrix, and each entry's row and column.
PACKED = 21
ROWS = np.array([r for r in range(6) for _ in range(r + 1)], dtype=np.int64)
COLS = np.array([c for r in range(6) for c in range(r + 1)], dtype=np.int64)

# Work array slots (rows of W): the combination's matrix, its factor (L's strict lower part, the pivots
# and their reciprocals), vectors, L^-1, per-lane scalars, and one contact's raw values and terms.
S_, L_, DD, RD, C_, Y, H, Z, X_, LI = 0, 21, 42, 48, 54, 60, 66, 72, 78, 84
BIG, T1, T2, OK, ALIVE, E, BEST, HH, ZZ, TR, D1, LB = 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116
GG, GN, PX, NX, GAMMA, MU, FMAX, FMIN, TORSION, OFF, A2, WT, S2 = (117, 138, 144, 147, 150, 151, 152, 153, 154, 155,
                                                                    156, 157, 158)
SLOTS = 159


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def gather_contact(x, idx, W, i):
    """Contact i of the lanes' grasps (idx) into W: position relative to the centre, normal, torque
    scale, friction, force bounds, torsion. x: the driver's Inputs."""
    for v in range(W.shape[1]):
        b = idx[v]
        for d in range(3):
            W[PX + d, v] = x.points[b, i, d] - x.center[b, d]
            W[NX + d, v] = x.normals[b, i, d]
        W[GAMMA, v] = x.gamma[b]
        W[MU, v] = x.mu[b, i]
        W[FMAX, v] = x.fmax[b, i]
        W[FMIN, v] = x.fmin[b, i]
        W[TORSION, v] = x.torsion[b, i]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def contact_geometry(W):
    """W[GG] = packed G G^T and W[GN] = G n for G = [I; g [p]x] (the contact's wrench map)."""
    nv = W.shape[1]
    for v in range(nv):
        g, px, py, pz = W[GAMMA, v], W[PX, v], W[PX + 1, v], W[PX + 2, v]
        nx, ny, nz = W[NX, v], W[NX + 1, v], W[NX + 2, v]
        g2 = g * g
        W[GG, v], W[GG + 1, v], W[GG + 2, v], W[GG + 3, v], W[GG + 4, v], W[GG + 5, v] = 1.0, 0.0, 1.0, 0.0, 0.0, 1.0
        W[GG + 6, v], W[GG + 7, v], W[GG + 8, v] = 0.0, -g * pz, g * py
        W[GG + 9, v] = g2 * (py * py + pz * pz)
        W[GG + 10, v], W[GG + 11, v], W[GG + 12, v] = g * pz, 0.0, -g * px
        W[GG + 13, v], W[GG + 14, v] = -g2 * py * px, g2 * (px * px + pz * pz)
        W[GG + 15, v], W[GG + 16, v], W[GG + 17, v] = -g * py, g * px, 0.0
        W[GG + 18, v], W[GG + 19, v], W[GG + 20, v] = -g2 * pz * px, -g2 * pz * py, g2 * (px * px + py * py)
        W[GN, v], W[GN + 1, v], W[GN + 2, v] = nx, ny, nz
        W[GN + 3, v] = g * (py * nz - pz * ny)
        W[GN + 4, v] = g * (pz * nx - px * nz)
        W[GN + 5, v] = g * (px * ny - py * nx)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def cone_ellipsoid(W, model, triples, kk):
    """W[OFF], W[A2], W[WT], W[S2]: offset o, a^2, c^2 - a^2 and the soft term's (a torsion / mu)^2 g^2
    of ellipsoid kk (cones.EllipsoidCone: model 0 paper Eqs. 15-16, 1 single inscribed, 2 custom)."""
    nv = W.shape[1]
    r2 = np.sqrt(0.5)
    for v in range(nv):
        fmax, mu = W[FMAX, v], W[MU, v]
        if model == 0:
            o = fmax if kk == 0 else 0.5 * fmax
            ta = mu * fmax * r2 if kk == 0 else fmax
            no = fmax * r2 if kk == 0 else 0.5 * fmax
        elif model == 1:
            no = min(0.25 * fmax, 0.5 * (fmax - W[FMIN, v]))
            o = fmax - no
            ta = mu * np.sqrt(max(o * o - no * no, 0.0))
        else:
            o, ta, no = triples[kk, 0], triples[kk, 1], triples[kk, 2]
        W[OFF, v] = o
        W[A2, v] = ta * ta
        W[WT, v] = no * no - ta * ta
        W[S2, v] = (ta * W[TORSION, v] / mu) ** 2 * (W[GAMMA, v] * W[GAMMA, v])  # 0 for a hard contact


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def store_terms(W, C, M, i, kk):
    """C[i, kk] = o G n and packed M[i, kk] = a^2 G G^T + (c^2 - a^2) G n (G n)^T (+ a soft contact's
    s2 [0, n][0, n]^T in the torque block) from the slots of cone_ellipsoid and contact_geometry."""
    nv = W.shape[1]
    for r in range(6):
        for v in range(nv):
            C[i, kk, r, v] = W[OFF, v] * W[GN + r, v]
    for p in range(PACKED):
        r, col = ROWS[p], COLS[p]
        for v in range(nv):
            M[i, kk, p, v] = W[A2, v] * W[GG + p, v] + W[WT, v] * W[GN + r, v] * W[GN + col, v]
    for r in range(3):
        for col in range(r + 1):
            p = (r + 3) * (r + 4) // 2 + col + 3
            for v in range(nv):
                M[i, kk, p, v] += W[S2, v] * W[NX + r, v] * W[NX + col, v]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def lane_terms(x, idx, W, C, M, k_from, k_to):
    """Every contact's ellipsoids k_from..k_to-1 for the lanes' grasps into C (m, k, 6, V) and
    M (m, k, 21, V)."""
    for i in range(x.points.shape[1]):
        gather_contact(x, idx, W, i)
        contact_geometry(W)
        for kk in range(k_from, k_to):
            cone_ellipsoid(W, x.model, x.triples, kk)
            store_terms(W, C, M, i, kk)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def factor_combination(W, C, M, combos, j):
    """Combination j: W[S_] = the packed sum of its shapes, W[C_] the sum of its centres, its LDL^T
    factor (W[OK] drops to 0 in lanes with a pivot below FLAT_PIVOT x the largest diagonal entry),
    W[Y] = L^-1 c and W[E] = e = c^T A c."""
    nv = W.shape[1]
    k0 = combos[j, 0]
    for p in range(PACKED):
        for v in range(nv):
            W[S_ + p, v] = M[0, k0, p, v]
    for r in range(6):
        for v in range(nv):
            W[C_ + r, v] = C[0, k0, r, v]
    for i in range(1, combos.shape[1]):
        ki = combos[j, i]
        for p in range(PACKED):
            for v in range(nv):
                W[S_ + p, v] += M[i, ki, p, v]
        for r in range(6):
            for v in range(nv):
                W[C_ + r, v] += C[i, ki, r, v]
    ldl(W)
    forward_quad(W, C_, Y, E)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def forward_quad(W, r, x, quad):
    """W[x] = L^-1 W[r] (unit lower L) and W[quad] = r^T S^-1 r = sum_i x_i^2 / D_ii, per lane."""
    nv = W.shape[1]
    for v in range(nv):
        W[quad, v] = 0.0
    for i in range(6):
        ir = i * (i + 1) // 2
        for v in range(nv):
            W[x + i, v] = W[r + i, v]
        for k in range(i):
            for v in range(nv):
                W[x + i, v] -= W[L_ + ir + k, v] * W[x + k, v]
        for v in range(nv):
            W[quad, v] += W[x + i, v] * W[x + i, v] * W[RD + i, v]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def ldl(W):
    """W[S_] = L D L^T: L's strict lower part into W[L_], D_jj into W[DD + j], 1 / D_jj into W[RD + j].
    W[X_] is scratch for the row of L D."""
    nv = W.shape[1]
    for v in range(nv):
        W[BIG, v] = max(max(max(W[S_, v], W[S_ + 2, v]), max(W[S_ + 5, v], W[S_ + 9, v])),
                        max(W[S_ + 14, v], W[S_ + 20, v]))
    for j in range(6):
        jr = j * (j + 1) // 2
        for k in range(j):  # u_k = L_jk D_kk
            for v in range(nv):
                W[X_ + k, v] = W[L_ + jr + k, v] * W[DD + k, v]
        for v in range(nv):
            W[T1, v] = W[S_ + jr + j, v]
        for k in range(j):
            for v in range(nv):
                W[T1, v] -= W[L_ + jr + k, v] * W[X_ + k, v]
        for v in range(nv):
            d = W[T1, v]
            good = d > FLAT_PIVOT * W[BIG, v]
            W[OK, v] = W[OK, v] if good else 0.0
            W[DD + j, v] = d if good else 1.0
            W[RD + j, v] = 1.0 / d if good else 1.0
        for i in range(j + 1, 6):
            ir = i * (i + 1) // 2
            for v in range(nv):
                W[T2, v] = W[S_ + ir + j, v]
            for k in range(j):
                for v in range(nv):
                    W[T2, v] -= W[L_ + ir + k, v] * W[X_ + k, v]
            for v in range(nv):
                W[L_ + ir + j, v] = W[T2, v] * W[RD + j, v]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def summary_terms(W, level):
    """d_min's parts of the factored combination, per lane: h = A c (W[H]), |h|^2 (W[HH]), d1 along h
    (Eq. 27 with a = h^T A h / |h|^2, W[D1]) and the exact distance's lower bound
    ``(sqrt(|h|^2 + T (m - e)) - |h|) / T`` with T = trace(A) (W[LB]); see combination.grasp_summary."""
    nv = W.shape[1]
    for i in range(5, -1, -1):  # L^T h = D^-1 y
        for v in range(nv):
            W[H + i, v] = W[Y + i, v] * W[RD + i, v]
        for k in range(i + 1, 6):
            for v in range(nv):
                W[H + i, v] -= W[L_ + k * (k + 1) // 2 + i, v] * W[H + k, v]
    forward_quad(W, H, Z, ZZ)  # h^T A h
    for v in range(nv):
        W[HH, v] = 0.0
        W[TR, v] = W[RD, v]
    for i in range(6):
        for v in range(nv):
            W[HH, v] += W[H + i, v] * W[H + i, v]
    for i in range(1, 6):  # trace(A) = sum_i (1 / D_ii) |row i of L^-1|^2
        ir = i * (i + 1) // 2
        for col in range(i):
            for v in range(nv):
                W[LI + ir + col, v] = -W[L_ + ir + col, v]
            for k in range(col + 1, i):
                for v in range(nv):
                    W[LI + ir + col, v] -= W[L_ + ir + k, v] * W[LI + k * (k + 1) // 2 + col, v]
        for v in range(nv):
            W[T1, v] = 1.0
        for col in range(i):
            for v in range(nv):
                W[T1, v] += W[LI + ir + col, v] * W[LI + ir + col, v]
        for v in range(nv):
            W[TR, v] += W[T1, v] * W[RD + i, v]
    for v in range(nv):
        hh, gap = W[HH, v], level - W[E, v]
        norm = np.sqrt(hh)
        a = W[ZZ, v] / hh
        W[D1, v] = (np.sqrt(hh + a * gap) - norm) / a
        W[LB, v] = (np.sqrt(hh + W[TR, v] * gap) - norm) / W[TR, v]
