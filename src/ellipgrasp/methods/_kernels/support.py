"""Compiled direction search of the exact method: the support function h(u) of the true circular
cones' GWS, its values on the sampled directions, and the (1+P) evolution strategy on the sphere from
the best of them (the numpy reference: ``methods._support.search``; formulas: docs/references.md).
One grasp at a time, grasps over threads (the kernels release the GIL)."""

from __future__ import annotations

import functools

import numpy as np
from numba import njit

from ellipgrasp.methods._kernels.driver import _readonly, over_grasps
from ellipgrasp.methods._support import FIRST_STEP, PROPOSALS, RANK_QUANTUM, sample_directions

#: Noise drawn per block of rounds (doubles): memory stays bounded for any rounds and starts.
NOISE_BLOCK = 2_000_000


@njit(cache=True, nogil=True, error_model="numpy")
def support_values(Gt, gn, mu, fmax, fmin, T, l1, out, s, vv, vn):
    """h of one grasp in P directions side by side: Gt (m, d, D) the maps G_i^T, gn (m, D) = G_i n_i,
    mu/fmax/fmin (m,), T (D, P) the directions as columns; out, s, vv, vn (P,) (out: the values)."""
    m, d, D = Gt.shape
    P = T.shape[1]
    for p in range(P):
        out[p] = -np.inf if l1 else 0.0
    for i in range(m):
        for p in range(P):
            vv[p] = 0.0
            vn[p] = 0.0
        for k in range(d):
            for p in range(P):
                s[p] = 0.0
            for j in range(D):
                g = Gt[i, k, j]
                for p in range(P):
                    s[p] += g * T[j, p]
            for p in range(P):
                vv[p] += s[p] * s[p]
        for j in range(D):
            g = gn[i, j]
            for p in range(P):
                vn[p] += g * T[j, p]
        a, top, bottom = mu[i], fmax[i], fmin[i]
        for p in range(P):
            sigma = vn[p] + a * np.sqrt(max(vv[p] - vn[p] * vn[p], 0.0))
            h = top * sigma if sigma > 0.0 else bottom * sigma
            out[p] = max(out[p], h) if l1 else out[p] + h


@njit(cache=True, nogil=True, error_model="numpy")
def _starts_range(b0, b1, Gt, gn, mu, fmax, fmin, U0T, l1, u, hu):
    """For grasps b0..b1-1: h on every sampled direction (U0T (D, N), columns), the K = u.shape[1]
    lowest (in the order of a stable sort) into u (B, K, D) and hu (B, K)."""
    N = U0T.shape[1]
    h0, s, vv, vn = np.empty(N), np.empty(N), np.empty(N), np.empty(N)
    for b in range(b0, b1):
        support_values(Gt[b], gn[b], mu[b], fmax[b], fmin[b], U0T, l1, h0, s, vv, vn)
        _lowest(h0, U0T, b, u, hu, RANK_QUANTUM * np.sum(fmax[b]))
    return 0


@njit(cache=True, nogil=True, error_model="numpy")
def _lowest(h0, T, b, u, hu, quantum):
    """The K = u.shape[1] columns of T with the lowest h0 into u[b] and hu[b], ranked as the
    reference's ``_support.lowest_first`` (h0 rounded to ``quantum``, ties by index)."""
    order = np.argsort(np.floor(h0 / quantum + 0.5), kind="mergesort")
    for k in range(u.shape[1]):
        for i in range(T.shape[0]):
            u[b, k, i] = T[i, order[k]]
        hu[b, k] = h0[order[k]]


@njit(cache=True, nogil=True, error_model="numpy")
def _rounds_range(b0, b1, Gt, gn, mu, fmax, fmin, noise, l1, u, hu, step):
    """A block of rounds of the local search for grasps b0..b1-1: noise (R, K, D, P) (each round's
    proposals as columns); u, hu and step (B, K) are updated in place. A start whose step fell below
    1e-9 stays put."""
    R, K, D, P = noise.shape
    T = np.empty((D, P))
    h, s, vv, vn, norm = np.empty(P), np.empty(P), np.empty(P), np.empty(P), np.empty(P)
    for b in range(b0, b1):
        for k in range(K):
            for r in range(R):
                size = step[b, k]
                if size < 1e-9:
                    break
                for p in range(P):
                    norm[p] = 0.0
                for i in range(D):
                    x = u[b, k, i]
                    for p in range(P):
                        T[i, p] = x + size * noise[r, k, i, p]
                        norm[p] += T[i, p] * T[i, p]
                for p in range(P):
                    norm[p] = np.sqrt(norm[p])
                for i in range(D):
                    for p in range(P):
                        T[i, p] /= norm[p]
                support_values(Gt[b], gn[b], mu[b], fmax[b], fmin[b], T, l1, h, s, vv, vn)
                j = 0
                for p in range(1, P):
                    if h[p] < h[j]:
                        j = p
                if h[j] < hu[b, k]:
                    for i in range(D):
                        u[b, k, i] = T[i, j]
                    hu[b, k] = h[j]
                    step[b, k] = min(size * 1.5, 0.5)
                else:
                    step[b, k] = size * 0.5
    return 0


@njit(cache=True, nogil=True, error_model="numpy")
def _given_starts_range(b0, b1, Gt, gn, mu, fmax, fmin, given, fixedT, l1, u, hu):
    """For grasps b0..b1-1: h on each grasp's own candidates given (B, J, D) followed by the shared
    fixedT (D, N) columns, the K = u.shape[1] lowest (stable order) into u (B, K, D) and hu (B, K)."""
    J, D = given.shape[1], given.shape[2]
    N = fixedT.shape[1]
    T = np.empty((D, J + N))
    for i in range(D):
        for p in range(N):
            T[i, J + p] = fixedT[i, p]
    h0, s, vv, vn = np.empty(J + N), np.empty(J + N), np.empty(J + N), np.empty(J + N)
    for b in range(b0, b1):
        for j in range(J):
            for i in range(D):
                T[i, j] = given[b, j, i]
        support_values(Gt[b], gn[b], mu[b], fmax[b], fmin[b], T, l1, h0, s, vv, vn)
        _lowest(h0, T, b, u, hu, RANK_QUANTUM * np.sum(fmax[b]))
    return 0


@functools.lru_cache(maxsize=8)
def _noise(seed: int, rounds: int, K: int, D: int, proposals: int = PROPOSALS) -> tuple[np.ndarray, ...]:
    """The local search's proposals, (R, K, D, P) blocks of rounds, drawn from the seeded stream in
    the reference's order (one (K, P, D) draw a round); the same for every grasp, so kept."""
    rng = np.random.default_rng(seed)
    block = max(1, NOISE_BLOCK // (K * proposals * D))
    blocks = []
    for first in range(0, rounds, block):
        noise = rng.normal(size=(min(block, rounds - first), K, proposals, D))
        blocks.append(_readonly(np.ascontiguousarray(np.swapaxes(noise, -1, -2))))
    return tuple(blocks)


@functools.lru_cache(maxsize=8)
def _sampled(samples: int, D: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The reference's sampled directions (N, D) and their columns (D, N), kept per (samples, D, seed)."""
    U0 = _readonly(sample_directions(samples, D, seed))
    return U0, _readonly(np.ascontiguousarray(U0.T))


def _contact_columns(G, n, mu, fmax, fmin):
    """The kernels' contact arrays: G_i^T (B, m, d, D), G_i n_i (B, m, D), mu / fmax / fmin (B, m)."""
    Gt = np.ascontiguousarray(np.swapaxes(G, -1, -2))
    gn = np.ascontiguousarray(np.einsum("bmDd,bmd->bmD", G, n))
    return (Gt, gn, *(np.ascontiguousarray(x, dtype=np.float64) for x in (mu, fmax, fmin)))


def _descend(contacts, u, hu, first_step: float, rounds: int, proposals: int, seed: int, l1: bool):
    """The reference's local search (``_support.local_search``) from u (B, K, D), hu (B, K), in place."""
    B, K, D = u.shape
    step = np.full((B, K), float(first_step))
    for noise in _noise(seed, rounds, K, D, proposals):
        if np.all(step < 1e-9):
            break
        over_grasps(_rounds_range, B, (*contacts, noise, l1, u, hu, step))


def compiled_refine(G, n, mu, fmax, fmin, given, samples: int, starts: int, rounds: int, proposals: int,
                    step: float, seed: int):
    """``support_refine.refine_on_cones``'s search compiled: the candidates given (B, J, D) and the
    seeded sampled directions, the ``starts`` lowest, then the local search (L-infinity GWS);
    returns (B, K) values and (B, K, D) directions."""
    contacts = _contact_columns(G, n, mu, fmax, fmin)
    B, D = given.shape[0], given.shape[2]
    fixed = _sampled(samples, D, seed)[1] if samples else np.zeros((D, 0))
    K = min(starts, given.shape[1] + fixed.shape[1])
    u, hu = np.empty((B, K, D)), np.empty((B, K))
    over_grasps(_given_starts_range, B, (*contacts, np.ascontiguousarray(given, dtype=np.float64), fixed, False, u,
                                         hu))
    _descend(contacts, u, hu, step, rounds, proposals, seed, False)
    return hu, u


def compiled_search(G, n, mu, fmax, fmin, samples: int, starts: int, rounds: int, seed: int, norm: str):
    """The reference's search (``methods._support.search``) compiled: G (B, m, D, d), n (B, m, d),
    mu/fmax/fmin (B, m); returns (B, K) values and (B, K, D) directions. The sampled directions and
    the noise come from the same seeded streams."""
    contacts = _contact_columns(G, n, mu, fmax, fmin)
    B, D = G.shape[0], G.shape[2]
    U0, columns = _sampled(samples, D, seed)
    K = min(starts, len(U0))
    l1 = norm == "l1"
    u, hu = np.empty((B, K, D)), np.empty((B, K))
    over_grasps(_starts_range, B, (*contacts, columns, l1, u, hu))
    _descend(contacts, u, hu, FIRST_STEP, rounds, PROPOSALS, seed, l1)
    return hu, u
