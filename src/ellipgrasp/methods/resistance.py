"""Directional resistance: for a disturbance wrench of direction u, the largest t such that the grasp
can apply -t u, i.e. -t u lies in its grasp wrench space (docs/method.md#directional-resistance).

- ``method="exact"``: true circular cones (hard and soft contacts), one second-order-cone program
  per direction (Clarabel; where it stays undecided, the inscribed 32-sided pyramid's LP gives a
  certified lower bound), with the optimal contact forces;
- ``method="ellipsoid"``: the ray's exit from each combination ellipsoid of the ellipsoid model,
  in closed form (the GWS is their intersection, so the minimum over combinations);
- ``method="polyhedral"``: the pyramid model's GWS by linear programming (HiGHS).

Each is 0 where the origin is not in the model's GWS, and in every direction that leaves a flat
(rank-deficient) GWS. The minimum over all directions is the model's epsilon (d_min's exact
distance for the ellipsoids), reached in the direction opposite the nearest boundary point.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ellipgrasp._validate import as_float_array, require_choice, require_finite
from ellipgrasp.choices import CONE_NAMES, NORMS, SPACES, WEIGHTS, Norm, Space
from ellipgrasp.cones import resolve_cone
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods._pool import map_grasps
from ellipgrasp.methods._support import FC_TOLERANCE, contact_data
from ellipgrasp.methods.gws import combinations, contact_terms, weighted_ellipsoids
from ellipgrasp.methods.polyhedral import checked_sides, wrench_vertices
from ellipgrasp.methods.polyhedral_lp import lp_ray_length
from ellipgrasp.methods.socp_radius import margin_forces, ray_length
from ellipgrasp.result import Resistance
from ellipgrasp.units import to_unit_free
from ellipgrasp.wrench import wrench_dimension

RESISTANCE_METHODS = ("exact", "ellipsoid", "polyhedral")
#: Eigenvalues of a combination's shape at or below this share of its largest span no direction (a flat GWS).
FLAT_TOLERANCE = 1e-12
#: A direction (or centre) whose share outside a flat ellipsoid's span exceeds this leaves it at once.
SPAN_TOLERANCE = 1e-9


def task_wrenches(grasp: Grasp, wrenches: Any = None, force: Any = None, torque: Any = None,
                  space: Space = "wrench") -> np.ndarray:
    """The disturbance wrenches (..., N, D) in the grasp's scaled wrench units: ``wrenches`` as
    given, or ``force`` (N, 3) [N] and ``torque`` (N, 3) [N m] of spatial grasps, stacked as
    ``[force, torque_scale * torque]`` (one torque scale per grasp). ValueError for a wrong shape,
    NaN or a zero wrench."""
    D = wrench_dimension(grasp.dim, space)
    if wrenches is not None:
        if force is not None or torque is not None:
            raise ValueError("give either wrenches or force and torque, not both.")
        w = require_finite(as_float_array(wrenches, "wrenches"), "wrenches")
        if w.ndim < 1 or w.shape[-1] != D:
            raise ValueError(f"wrenches must have shape (..., N, {D}) (or ({D},)); got {w.shape}.")
        w = w.reshape((1,) + w.shape) if w.ndim == 1 else w
    else:
        if grasp.dim != 3 or space != "wrench" or force is None or torque is None:
            raise ValueError("give wrenches (..., N, D), or force and torque (N, 3) in N and N m of a spatial grasp "
                             "in wrench space.")
        f = require_finite(as_float_array(force, "force"), "force")
        tau = require_finite(as_float_array(torque, "torque"), "torque")
        f, tau = (a.reshape((1, 3)) if a.shape == (3,) else a for a in (f, tau))
        if f.shape != tau.shape or f.ndim != 2 or f.shape[-1] != 3:
            raise ValueError(f"force and torque must both have shape (N, 3); got {f.shape} and {tau.shape}.")
        w = np.concatenate([np.broadcast_to(f, grasp.batch_shape + f.shape),
                            grasp.torque_scale[..., None, None] * tau], axis=-1)
    try:
        w = np.broadcast_to(w, grasp.batch_shape + w.shape[-2:])
    except ValueError:
        raise ValueError(f"wrenches of shape {w.shape} do not broadcast against the batch {grasp.batch_shape}.") from None
    if np.any(np.linalg.norm(w, axis=-1) == 0.0):
        raise ValueError("wrenches must be non-zero (a direction); got a zero row.")
    return w


def _exact(grasp: Grasp, directions: np.ndarray, norm: Norm, space: Space) -> tuple[np.ndarray, dict]:
    """(B, N) resistance and the optimal contact-frame solutions of the exact model (normalised units)."""
    G, n, tangents, mu, fmax, fmin = contact_data(grasp, space)
    B, N = directions.shape[:2]
    m, D, d = G.shape[1:]
    frames = np.concatenate([tangents, n[:, :, None, :]], axis=2)  # (B, m, d, d) rows t..., n

    def one(item):
        b, k = item
        # a strict bound of |w| over the GWS, so that the cap never binds
        cap = 2.0 * float(np.sum(np.linalg.norm(G[b], axis=(1, 2)) * fmax[b] * np.sqrt(1.0 + mu[b] ** 2))) + 1.0
        r, x = ray_length(G[b], n[b], tangents[b], mu[b], fmax[b], fmin[b], norm, -directions[b, k], cap)
        if x is None or norm != "linf":
            return r, None
        return r, np.einsum("mk,mkd->md", x[1:1 + m * d].reshape(m, d), frames[b])

    results = map_grasps(one, [(b, k) for b in range(B) for k in range(N)])
    values = np.array([r for r, _ in results], dtype=np.float64).reshape(B, N)
    values = np.where(values > FC_TOLERANCE * fmax.max(axis=1)[:, None], values, 0.0)  # the solver's zero
    forces = np.full((B, N, m, d), np.nan)
    for index, (_, x) in enumerate(results):
        if x is not None:
            forces[index // N, index % N] = x
    return values, {"contact_forces": forces}


def _ray_exits(c: np.ndarray, S: np.ndarray, level: float, P: np.ndarray) -> np.ndarray:
    """Largest t >= 0 with t p in every ellipsoid {(w - c)^T S^-1 (w - c) <= level}: c (B, J, D), S
    (B, J, D, D) symmetric PSD, P (B, N, D) -> (B, N); 0 where the origin is not interior to one,
    and along directions that leave a flat one."""
    lam, V = np.linalg.eigh(S)  # (B, J, D), (B, J, D, D)
    flat = lam <= FLAT_TOLERANCE * np.maximum(lam[..., -1:], 1e-300)
    inv = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, lam))
    cp = np.einsum("bjDk,bjD->bjk", V, c)  # centre in the eigenbases
    pp = np.einsum("bjDk,bnD->bnjk", V, P)  # directions in the eigenbases (B, N, J, D)
    scale = np.linalg.norm(c, axis=-1, keepdims=True) + 1e-300
    centre_off = np.any(flat & (np.abs(cp) > SPAN_TOLERANCE * scale), axis=-1)  # (B, J)
    leaves = np.any(flat[:, None] & (np.abs(pp) > SPAN_TOLERANCE), axis=-1)  # (B, N, J)
    a = np.einsum("bnjk,bjk->bnj", pp * pp, inv)
    bb = np.einsum("bnjk,bjk->bnj", pp * cp[:, None], inv)
    e = np.einsum("bjk,bjk->bj", cp * cp, inv)
    inside = (e < level) & ~centre_off
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (bb + np.sqrt(np.maximum(bb * bb - a * (e - level)[:, None], 0.0))) / a
    t = np.where(inside[:, None] & ~leaves & (a > 0.0), t, 0.0)
    return t.min(axis=-1)


def _ellipsoid(grasp: Grasp, directions: np.ndarray, cone: Any, weights: str, space: Space,
               kernel: str) -> np.ndarray:
    """(B, N) resistance of the ellipsoid model (its combination ellipsoids; normalised units), by
    the compiled kernel or (``kernel="numpy"``) the numpy reference :func:`_ray_exits`."""
    model = resolve_cone(cone)
    centers, shapes = contact_terms(grasp, model, space)  # (B, m, k, D), (B, m, k, D, D)
    combos = combinations(grasp.contact_count, model.count)
    c, S, level = weighted_ellipsoids(centers, shapes, combos, weights, kernel)
    if kernel == "numpy":
        return _ray_exits(c, S, level, -directions)
    from ellipgrasp.methods._kernels.resistance import ray_exits

    return ray_exits(c, S, level, -directions, FLAT_TOLERANCE, SPAN_TOLERANCE)


def _polyhedral(grasp: Grasp, directions: np.ndarray, sides: int | None, norm: Norm, space: Space) -> np.ndarray:
    """(B, N) resistance of the pyramid model by LP (normalised units)."""
    vertices = wrench_vertices(grasp, checked_sides(grasp, sides, norm, hull=False), space)  # (B, m, V, D)
    B, N = directions.shape[:2]

    def one(item):
        b, k = item
        groups = list(vertices[b]) if norm == "linf" else [vertices[b].reshape(-1, vertices.shape[-1])]
        return lp_ray_length(groups, -directions[b, k])

    return np.array(map_grasps(one, [(b, k) for b in range(B) for k in range(N)]), dtype=np.float64).reshape(B, N)


def resistance(grasp: Grasp, wrenches: Any = None, method: str = "exact", *, force: Any = None, torque: Any = None,
               norm: Norm = "linf", space: Space = "wrench", cone: Any = "paper", weights: str = "uniform",
               sides: int | None = None, kernel: str = "numba") -> Resistance:
    """How large a disturbance of each direction the grasp resists.

    Parameters
    ----------
    grasp : Grasp, batch shape (...).
    wrenches : (..., N, D) or (D,) disturbance wrenches in scaled wrench units (``[f, torque_scale *
        tau]``; only their directions matter for the resistance, their sizes for the margin); or
        ``force`` and ``torque`` (N, 3) in N and N m (spatial grasps), converted with each grasp's
        torque scale.
    method : ``"exact"`` (cone program; options ``norm``), ``"ellipsoid"`` (closed form, compiled;
        ``cone``, ``weights``, ``kernel="numpy"`` for the numpy reference) or ``"polyhedral"`` (LP;
        ``sides``, ``norm``). ``space``: every method.

    Returns
    -------
    Resistance: ``resistance`` (..., N) (wrench units: the largest t with -t u in the GWS, u the
    unit direction), ``margin`` = resistance / |wrench| (>= 1: the grasp holds that wrench),
    ``directions`` (..., N, D); the exact method's ``contact_forces`` (..., N, m, 3) [N] and, for
    soft contacts, ``torsion_moments`` (..., N, m) [N m]: forces that apply -t u.
    """
    require_choice(method, "method", RESISTANCE_METHODS)
    require_choice(norm, "norm", NORMS)
    require_choice(space, "space", SPACES)
    require_choice(weights, "weights", WEIGHTS)
    require_choice(kernel, "kernel", ("numba", "numpy"))
    if method == "ellipsoid" and not (isinstance(cone, str) and cone in CONE_NAMES):
        raise ValueError(f"cone must be one of {', '.join(repr(c) for c in CONE_NAMES)} for the resistance; got {cone!r}.")
    w = task_wrenches(grasp, wrenches, force, torque, space)
    magnitude = np.linalg.norm(w, axis=-1)
    directions = w / magnitude[..., None]
    unit_grasp, F = to_unit_free(grasp)
    flat, U = unit_grasp.reshape(-1), directions.reshape((-1,) + directions.shape[-2:])
    extras: dict[str, np.ndarray] = {}
    options: dict[str, Any] = {"space": space}
    values: np.ndarray
    if method == "exact":
        values, found = _exact(flat, U, norm, space)
        options["norm"] = norm
        forces = found["contact_forces"] * F.reshape(-1, 1, 1, 1)
        extras["contact_forces"] = forces[..., :3].reshape(grasp.batch_shape + forces.shape[1:3] + (3,))
        if forces.shape[-1] == 4:  # soft contacts: tau_n = tau' torsion / friction (torsion in length units)
            physical = grasp.reshape(-1)
            moments = forces[..., 3] * (physical.torsion / physical.friction)[:, None, :]
            extras["torsion_moments"] = moments.reshape(grasp.batch_shape + forces.shape[1:3])
    elif method == "ellipsoid":
        values = _ellipsoid(flat, U, cone, weights, space, kernel)
        options.update(cone=cone, weights=weights, kernel=kernel)
    else:
        values = _polyhedral(flat, U, sides, norm, space)
        options.update(sides=6 if sides is None else sides, norm=norm)
    values = values.reshape(grasp.batch_shape + (U.shape[1],)) * F[..., None]
    return Resistance(values, values / magnitude, directions, method, options, extras)


def holding_solver(grasp: Grasp, space: Space = "wrench") -> Callable[[np.ndarray], tuple[float, np.ndarray]]:
    """For one grasp (batch shape ()), a function ``wrench (D,) -> (margin [N], normal forces (m,) [N])``:
    the contact forces of the exact model that hold the disturbance (apply -wrench) with the largest
    friction margin delta, ``|f_t| <= mu f_n - delta`` at every contact within its force bounds (one
    cone program, :func:`~ellipgrasp.methods.socp_radius.margin_forces`; delta >= 0 exactly when the
    grasp holds it, below 0 the least-violating forces), the contact data computed once (NaN where
    the bounds alone cannot apply -wrench)."""
    if grasp.batch_shape != ():
        raise ValueError("grasp must be one grasp (batch shape ()); index a batch first.")
    unit_grasp, F = to_unit_free(grasp)
    G, n, tangents, mu, fmax, fmin = (x[0] for x in contact_data(unit_grasp.reshape(-1), space))
    scale = float(F)

    def solve(wrench: np.ndarray) -> tuple[float, np.ndarray]:
        delta, x = margin_forces(G, n, tangents, mu, fmax, fmin, -np.asarray(wrench, dtype=np.float64) / scale)
        if delta is None:
            return float("nan"), np.full(G.shape[0], np.nan)
        return delta * scale, x[:, -1] * scale  # the last contact-frame component is the normal force

    return solve
