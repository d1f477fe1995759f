"""Beyond the paper: the ellipsoid method's quality measured on the true cones.

Every ellipsoid quality (d1, d2, d_min, the exact distance) is a distance to the boundary of an
*approximate* GWS, whose shape relative to the true one changes from grasp to grasp; so it ranks
grasps only roughly like the exact epsilon (``epsilon = min over unit u of h(u)``, h the support
function of the true truncated cones; docs/references.md#exact-epsilon). Finding that minimum is
a non-convex search (``method="exact"`` spends milliseconds on it). The ellipsoids tell where to
look: the direction in which the approximate GWS is weakest is the outward normal at the boundary
point nearest the origin, one per combination (with a few fixed directions besides). Starting
from the ``starts`` of those directions where the true h is lowest, a short local search on the
sphere lowers h further. The value is h at a unit direction, so it is an upper bound of the exact
epsilon and equals it when the search reaches the minimum; a direction with ``h(u) <= 0``
certifies that the origin is not interior to the true GWS.
"""

from __future__ import annotations

import numpy as np

from ellipgrasp.choices import Kernel, Space
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods._measures import eigen_terms, nearest_point
from ellipgrasp.methods._support import (
    FC_TOLERANCE,
    contact_data,
    local_search,
    lowest_first,
    sample_directions,
    support,
    support_data,
)

#: Defaults of the local search (measured on bunny grasps, see ``evaluate_ellipsoid(refine=True)``).
STARTS = 4
ROUNDS = 40
PROPOSALS = 12
STEP = 0.1
#: Seeded random directions (with the 2D axes) added to the ellipsoids' candidates: a start in a
#: basin the ellipsoids miss (on 111 bunny grasps the Pearson r with epsilon rose from 0.93 to 0.99).
SAMPLES = 60


def weakest_directions(A_inv: np.ndarray, c: np.ndarray, level: float) -> np.ndarray:
    """Unit directions u minimising the support function of each ellipsoid.

    The ellipsoid is ``(w - c)^T A (w - c) <= level`` with ``A^-1 = A_inv``. u is the outward
    normal at the boundary point nearest the origin: that point's direction when the origin is
    inside, the opposite one when it is outside, ``-A c`` when it is on the boundary. A flat
    ellipsoid (singular A_inv) gives its null direction, signed so that ``u.c <= 0``.

    Parameters
    ----------
    A_inv : (..., D, D) float, symmetric positive semi-definite.
    c : (..., D) float.
    level : float.

    Returns
    -------
    (..., D) float, unit vectors.
    """
    mu, lam, g, flat, _, V = eigen_terms(A_inv, c)
    inside = np.sum(lam * g * g, axis=-1) < level
    p = nearest_point(np.where(mu[..., -1:] > 0.0, lam, 1.0), g, level)
    p = np.where(inside[..., None], p, -p)
    # the origin on the boundary (its nearest point, p = 0): the outward normal there, -A c
    p = np.where(np.all(p == 0.0, axis=-1, keepdims=True), -lam * g, p)
    # flat, or c = 0 at level 0: the null direction (the lowest eigenvalue's), pointing against c
    null = np.where(np.arange(mu.shape[-1]) == 0, 1.0, 0.0) * np.where(g[..., :1] > 0.0, -1.0, 1.0)
    p = np.where(flat[..., None], null, p)
    p = np.where(np.all(p == 0.0, axis=-1, keepdims=True), null, p)
    u = np.einsum("...ki,...i->...k", V, p)
    return u / np.linalg.norm(u, axis=-1, keepdims=True)


def refine_on_cones(grasp: Grasp, directions: np.ndarray, space: Space = "wrench", starts: int = STARTS,
                    rounds: int = ROUNDS, proposals: int = PROPOSALS, step: float = STEP, samples: int = SAMPLES,
                    seed: int = 0, kernel: Kernel = "auto"):
    """Lowest true-cone support value reachable from candidate directions.

    Parameters
    ----------
    grasp : Grasp, flat batch (B,), its true cones (friction, max and min force).
    directions : (B, J, D) float, unit candidates (for example :func:`weakest_directions`).
    samples : seeded random directions (and the 2D axis directions) added to the candidates.
    starts, rounds, proposals, step, seed : the local search (:func:`exact.local_search`) from the
        ``starts`` candidates with the lowest h.
    kernel : ``"auto"`` / ``"numba"`` (the compiled search, ``_kernels.support``) or ``"numpy"``
        (the reference); the same candidates, proposals and decisions.

    Returns
    -------
    value : (B,) float, wrench units: h at the best direction found (an upper bound of epsilon).
    direction : (B, D) float, that unit direction.
    force_closure_possible : (B,) bool, False where ``value <= 1e-6 x max force`` (the true GWS
        then lies in a half-space through the origin, up to the exact method's tolerance).
    """
    args = support_data(contact_data(grasp, space))
    if kernel != "numpy":
        from ellipgrasp.methods._kernels.support import compiled_refine

        G, n, mu, fmax, fmin = args
        values, found = compiled_refine(G, n, mu, fmax, fmin, directions, int(samples), int(starts), int(rounds),
                                        int(proposals), float(step), int(seed))
        return _best(grasp, values, found)
    if samples:
        fixed = sample_directions(int(samples), directions.shape[-1], seed)
        directions = np.concatenate([directions, np.broadcast_to(fixed, directions.shape[:1] + fixed.shape)], axis=1)
    h = support(*args, directions, "linf")  # type: ignore[call-arg]  # (B, J); args: support's 5 arrays
    K = min(int(starts), h.shape[1])
    pick = lowest_first(h, grasp.max_force.reshape(len(h), -1))[:, :K]
    u = np.take_along_axis(directions, pick[..., None], axis=1)
    values, found = local_search(args, u, np.take_along_axis(h, pick, axis=1), "linf", rounds, step, proposals, seed)
    return _best(grasp, values, found)


def _best(grasp: Grasp, values: np.ndarray, found: np.ndarray):
    """The lowest of each grasp's (B, K) values, its direction, and whether it is above the tolerance."""
    best = np.argmin(values, axis=1)
    rows = np.arange(len(best))
    value = values[rows, best]
    scale = np.max(grasp.max_force, axis=-1)
    return value, found[rows, best], value > FC_TOLERANCE * scale


__all__ = ["refine_on_cones", "weakest_directions"]
