"""The support function of the exact GWS of true circular cones, and the search for its minimum over
unit directions (epsilon = min over unit u of h(u)): dense seeded sampling, then a vectorised (1+P)
evolution strategy on the sphere. Contact i's truncated cone has support ``h_i(v) = max_force sigma``
if ``sigma > 0`` else ``min_force sigma``, ``sigma = v.n + mu |v - (v.n) n|``, ``v = G_i^T u``; the
L-infinity GWS sums them, the L1 GWS takes their maximum (docs/references.md). Imports no sibling.
"""

from __future__ import annotations

import numpy as np

from ellipgrasp._validate import require_choice, require_int, require_seed
from ellipgrasp.choices import NORMS, Norm, Space
from ellipgrasp.grasp import Grasp
from ellipgrasp.wrench import circular_frames, circular_maps

#: Proposals per round and first step (rad) of the exact method's local search.
PROPOSALS = 24
FIRST_STEP = 0.2
#: The SOCP's r (force units, relative to the largest max_force) above which a grasp is force closure.
FC_TOLERANCE = 1e-6
#: Start directions are ranked by h in steps of this share of the grasp's summed max force: values
#: equal in exact arithmetic (symmetric directions of a symmetric grasp) tie and go by their index,
#: instead of by rounding, which differs between the kernels and numpy.
RANK_QUANTUM = 1e-12


def lowest_first(h: np.ndarray, fmax: np.ndarray) -> np.ndarray:
    """Indices (B, N) of h (B, N) from the lowest, by h rounded to :data:`RANK_QUANTUM` x the summed
    max force fmax (B, m), ties by index."""
    quantum = RANK_QUANTUM * fmax.sum(axis=1, keepdims=True)
    return np.argsort(np.floor(h / quantum + 0.5), axis=1, kind="stable")


def contact_data(grasp: Grasp, space: Space):
    """Per flat grasp: (B, m, D, d) grasp maps, (B, m, d) normals, (B, m, d-1, d) tangents (rows),
    (B, m) friction, max and min force; computed once and shared by the SOCP and the search. With
    soft contacts d = 4, in the circular-cone coordinates of :func:`ellipgrasp.wrench.circular_maps`
    (the torsion is a third tangential component), so every formula below holds unchanged."""
    flat = grasp.reshape(-1)
    normals, tangents = circular_frames(flat, space)
    return circular_maps(flat, space), normals, tangents, flat.friction, flat.max_force, flat.min_force


def support_data(data):
    """The arguments of :func:`support` out of :func:`contact_data` (no tangents)."""
    G, n, _, mu, fmax, fmin = data
    return G, n, mu, fmax, fmin


def support_function(grasp: Grasp, directions: np.ndarray, norm: Norm = "linf", space: Space = "wrench") -> np.ndarray:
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
    G, n, mu, fmax, fmin = support_data(contact_data(grasp, space))
    U = np.broadcast_to(np.asarray(directions, dtype=np.float64), grasp.batch_shape + np.shape(directions)[-2:])
    U = U.reshape((-1,) + U.shape[-2:])
    return support(G, n, mu, fmax, fmin, U, norm).reshape(grasp.batch_shape + (U.shape[-2],))


def support(G, n, mu, fmax, fmin, U, norm):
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


def sample_directions(count: int, D: int, seed: int) -> np.ndarray:
    """(count + 2D, D) unit directions: the 2D axis directions and ``count`` seeded random ones."""
    rng = np.random.default_rng(seed)
    U = rng.normal(size=(count, D))
    U /= np.linalg.norm(U, axis=-1, keepdims=True)
    return np.concatenate([np.eye(D), -np.eye(D), U])


def search_directions(grasp: Grasp, norm: Norm = "linf", space: Space = "wrench", samples: int = 2000,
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
    samples, starts, rounds, seed = search_options(samples, starts, rounds, seed)
    values, directions = search(contact_data(grasp, space), norm, samples, starts, rounds, seed)
    return values.reshape(grasp.batch_shape + (-1,)), directions.reshape(grasp.batch_shape + directions.shape[-2:])


#: Bounds of the direction search's options (memory and time stay bounded).
MAX_SAMPLES = 1_000_000
MAX_STARTS = 1_000
MAX_ROUNDS = 10_000


def search_options(samples, starts, rounds, seed):
    """Validated (samples, starts, rounds, seed) of the direction search."""
    return (require_int(samples, "samples", 1, MAX_SAMPLES), require_int(starts, "starts", 1, MAX_STARTS),
            require_int(rounds, "rounds", 0, MAX_ROUNDS), require_seed(seed))


def search(data, norm, samples, starts, rounds, seed):
    """:func:`search_directions` on :func:`contact_data`: (B, K) values, (B, K, D) directions."""
    G, n, mu, fmax, fmin = support_data(data)
    B, D = G.shape[0], G.shape[2]
    U0 = sample_directions(samples, D, seed)
    K = min(starts, len(U0))
    all_u = np.empty((B, K, D))
    all_h = np.empty((B, K))
    chunk = max(1, 2_000_000 // (len(U0) * G.shape[1] * 3))
    for lo in range(0, B, chunk):
        part = slice(lo, min(B, lo + chunk))
        args = (G[part], n[part], mu[part], fmax[part], fmin[part])
        U = np.broadcast_to(U0, (G[part].shape[0],) + U0.shape)
        h0 = support(*args, U, norm)  # (b, N)
        pick = lowest_first(h0, fmax[part])[:, :K]  # the K lowest, in an order the kernels share
        all_h[part], all_u[part] = local_search(args, np.take_along_axis(U, pick[..., None], axis=1),
                                                np.take_along_axis(h0, pick, axis=1), norm, rounds, FIRST_STEP, PROPOSALS,
                                                seed)
    return all_h, all_u


def local_search(args, u, hu, norm, rounds, step, proposals, seed):
    """(1+P) evolution strategy on the sphere that lowers h from each start.

    ``args`` are :func:`support`'s contact arrays for b grasps, u (b, K, D) unit starts with their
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
        ht = support(*args, trial, norm)  # type: ignore[call-arg]  # (b, K, P); args: support's 5 arrays
        j = np.argmin(ht, axis=-1)
        hj = np.take_along_axis(ht, j[..., None], axis=-1)[..., 0]
        live = step >= 1e-9  # a converged start stays put, whatever the rest of the batch does
        better = (hj < hu) & live
        u = np.where(better[..., None], np.take_along_axis(trial, j[..., None, None], axis=2)[:, :, 0], u)
        hu = np.where(better, hj, hu)
        step = np.where(better, np.minimum(step * 1.5, 0.5), np.where(live, step * 0.5, step))
    return hu, u
