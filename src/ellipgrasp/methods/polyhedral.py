"""The conventional baseline: polyhedral friction cones, qhull hulls and Ferrari-Canny epsilon.

Each contact's cone is the inscribed pyramid with ``sides`` edges, truncated to
``conv{min_force e_k, max_force e_k}`` (docs/method.md#pyramids). Its wrench vertices are ``G_i v``.

- L-infinity GWS (Ferrari-Canny W_Linf, paper Eq. 2): the hull of all V^m sums of one vertex per
  contact.
- L1 GWS (W_L1, Eq. 3): the hull of the union of all contacts' vertices.
- epsilon: the signed distance from the origin to the hull's boundary, ``min over facets of
  -offset`` (positive inside; outside, minus the largest facet violation). A flat hull has no
  interior: not force closure, epsilon 0.
- Exact force closure by linear programming (HiGHS): the origin is interior to a sum of polytopes
  (or to the hull of a union) iff the set is full-dimensional and the origin is a combination of
  the vertices with strictly positive weights, which one LP decides.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ellipgrasp._validate import require_bool, require_choice, require_int
from ellipgrasp.choices import NORMS, SPACES, TESTS, Norm, Space, Test
from ellipgrasp.cones import pyramid_vertices
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods._pool import map_grasps
from ellipgrasp.methods.polyhedral_lp import l1_signed_distance, lp_force_closure
from ellipgrasp.result import Evaluation
from ellipgrasp.units import unit_free
from ellipgrasp.wrench import circular_maps

#: Interior margins below this share of the largest vertex norm count as zero.
ZERO_TOLERANCE = 1e-9
#: Most pyramid sides, and most hull input points per grasp (V^m for L-infinity, V m for L1).
MAX_SIDES = 360
MAX_HULL_POINTS = 1_000_000


def checked_sides(grasp: Grasp, sides: Any, norm: str, hull: bool = True) -> int:
    """Validated pyramid ``sides`` (None: 6) for this grasp; ValueError when ``sides`` is given for a
    planar grasp (a planar cone is exactly its two edges) or, for a ``hull`` (not the LP paths, whose
    programs have one column per pyramid vertex), when the hull would exceed :data:`MAX_HULL_POINTS`
    points."""
    if grasp.dim == 2:
        if sides is not None:
            raise ValueError(f"sides applies to spatial grasps only (a planar friction cone is exactly its two "
                             f"edges); got sides={sides!r} for a planar grasp.")
        sides, V = 6, 4
    else:
        sides = require_int(6 if sides is None else sides, "sides", 3, MAX_SIDES)
        V = 2 * sides
    if not np.any(grasp.min_force > 0.0):
        V = V // 2 + 1
    if grasp.has_soft_contacts:  # the two torsion edges (at both force bounds with a min force)
        V += 2 if not np.any(grasp.min_force > 0.0) else 4
    m = grasp.contact_count
    points = V**m if norm == "linf" else V * m
    if hull and points > MAX_HULL_POINTS:
        raise ValueError(f"sides: {m} contacts with {V} pyramid vertices each give {points:,} hull points per grasp "
                         f"(norm {norm!r}); at most {MAX_HULL_POINTS:,}: use fewer sides or contacts, norm='l1', or the "
                         f"polyhedral method's test='lp' (no hull).")
    return sides


def wrench_vertices(grasp: Grasp, sides: int = 6, space: Space = "wrench", circumscribed: bool = False) -> np.ndarray:
    """(..., m, V, D) wrench-space vertices of each contact's truncated pyramid.

    With soft contacts (spatial wrench space) the pyramid lives in the circular-cone coordinates of
    :func:`ellipgrasp.wrench.circular_maps` (f_t1, f_t2, tau', f_n): inscribed, it gets two more
    edges ``n +- friction e_tau`` (a bipyramid over the tangential polygon, inside the cone);
    circumscribed, each edge e_k becomes the two ``e_k +- friction e_tau`` (a prism over the
    circumscribed polygon, which holds the cone's tangential ball) (docs/method.md#soft-contacts).
    """
    forces = pyramid_vertices(grasp, sides, circumscribed)  # (..., m, V, d)
    G = circular_maps(grasp, space)  # (..., m, D, d) or (..., m, D, 4)
    if G.shape[-1] == 4:
        forces = np.concatenate([forces, np.zeros(forces.shape[:-1] + (1,))], axis=-1)
        lift = np.zeros(forces.shape[:-2] + (1, 4))
        lift[..., 3] = grasp.friction[..., None]
        if circumscribed:  # scale each vertex's lift by its normal force: e_k +- mu e_tau at every level
            level = np.einsum("...vd,...d->...v", forces[..., :3], grasp.normals)[..., None]
            forces = np.concatenate([forces + level * lift, forces - level * lift], axis=-2)
        else:
            normal = np.concatenate([grasp.normals, np.zeros(grasp.normals.shape[:-1] + (1,))], axis=-1)[..., None, :]
            edges = np.concatenate([normal + lift, normal - lift], axis=-2)  # (..., m, 2, 4)
            levels = [grasp.max_force] if np.all(grasp.min_force == 0.0) else [grasp.min_force, grasp.max_force]
            forces = np.concatenate([forces] + [f[..., None, None] * edges for f in levels], axis=-2)
    return np.einsum("...ij,...vj->...vi", G, forces)


def gws_points(vertices: np.ndarray, norm: Norm = "linf") -> np.ndarray:
    """Points whose hull is the GWS of one grasp.

    Parameters
    ----------
    vertices : (m, V, D) float, one grasp's contact vertices.
    norm : ``"linf"`` (all V^m sums) or ``"l1"`` (the union, m V points).

    Returns
    -------
    (P, D) float array.
    """
    m, V, D = vertices.shape
    if norm == "l1":
        return vertices.reshape(m * V, D)
    total = vertices[0]
    for i in range(1, m):  # iterated Minkowski sums: V^m points
        total = (total[:, None, :] + vertices[i][None, :, :]).reshape(-1, D)
    return total


def hull_epsilon(points: np.ndarray) -> float:
    """Signed distance from the origin to the boundary of conv(points); 0 for a flat hull.

    Parameters
    ----------
    points : (P, D) float.
    """
    scale = float(np.max(np.linalg.norm(points, axis=-1))) or 1.0
    centred = points - points.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    if singular.size < points.shape[1] or singular[-1] <= 1e-12 * max(singular[0], 1e-300):
        return 0.0
    hull = None
    for options in _QHULL_OPTIONS:  # qhull's defaults, then wide merges allowed, then joggled input
        try:
            candidate = ConvexHull(points, qhull_options=options)
        except QhullError:
            continue
        if _supports_all(candidate.equations, points, scale):
            hull = candidate
            break
        hull = hull or candidate
    if hull is None:
        return 0.0
    epsilon = float(np.min(-hull.equations[:, -1]))
    return 0.0 if abs(epsilon) <= ZERO_TOLERANCE * scale else epsilon


#: Point-facet pairs above which a hull's facets are not checked against its points (memory: 8 bytes each).
SUPPORT_CHECK_PAIRS = 50_000_000


def _supports_all(equations: np.ndarray, points: np.ndarray, scale: float) -> bool:
    """Whether every facet hyperplane has every point on its inner side (to 1e-9 x scale): a hull
    that merged facets too widely fails this. Skipped (True) above SUPPORT_CHECK_PAIRS point-facet pairs."""
    if len(equations) * len(points) > SUPPORT_CHECK_PAIRS:
        return True
    violation = points @ equations[:, :-1].T + equations[:, -1]
    return bool(np.max(violation) <= 1e-9 * scale)


#: qhull options tried in turn: the defaults ("Qbb Qc Qz Qx" in 5-D and up), then "Q12" (wide merges
#: and duplicate ridges allowed, for the Minkowski sums' many coplanar points), then joggled input.
#: A guard: an earlier note put the defaults' failures at 4 % of 3-contact grasps with min_force > 0,
#: but none failed among 3,300 random grasps in December 2026 (docs/mutation.md).
_QHULL_OPTIONS = (None, "Qx Q12", "QJ")


def polytope_distance(groups: list[np.ndarray]) -> float | None:
    """Euclidean distance from the origin to the Minkowski sum of conv(group) over groups (one group:
    the hull of its points), by a second-order-cone program; None if the solver gives no answer.

    Variables [t, w (D), lambda (n)]: minimise t with ||w|| <= t, w = sum_q lambda_q v_q, lambda >= 0
    summing to 1 in each group.
    """
    import clarabel
    from scipy import sparse

    from ellipgrasp.methods._conic import clarabel_solve

    D = groups[0].shape[1]
    points = np.concatenate(groups, axis=0)
    n = len(points)
    nvar = 1 + D + n
    eq = np.zeros((D + len(groups), nvar))
    eq[:D, 1:1 + D] = np.eye(D)
    eq[:D, 1 + D:] = -points.T
    start = 0
    for row, group in enumerate(groups):
        eq[D + row, 1 + D + start:1 + D + start + len(group)] = 1.0
        start += len(group)
    nonneg = np.zeros((n, nvar))
    nonneg[:, 1 + D:] = -np.eye(n)
    soc = np.zeros((1 + D, nvar))
    soc[:, :1 + D] = -np.eye(1 + D)
    A = sparse.csc_matrix(np.vstack([eq, nonneg, soc]))
    b = np.concatenate([np.zeros(D), np.ones(len(groups)), np.zeros(n + 1 + D)])
    q = np.zeros(nvar)
    q[0] = 1.0
    cones = [clarabel.ZeroConeT(len(eq)), clarabel.NonnegativeConeT(n), clarabel.SecondOrderConeT(1 + D)]
    outcome, x = clarabel_solve(sparse.csc_matrix((nvar, nvar)), q, A, b, cones)
    return float(np.linalg.norm(x[1:1 + D])) if outcome == "solved" else None


def _groups(vertices: np.ndarray, norm: str) -> list[np.ndarray]:
    """One grasp's (m, V, D) vertices as the LP's groups: one per contact (L-infinity) or one (L1)."""
    return list(vertices) if norm == "linf" else [vertices.reshape(-1, vertices.shape[-1])]


def _epsilon(vertices: np.ndarray, norm: Norm) -> float:
    """Signed distance of one grasp: the hull's inradius inside; outside, minus the distance from the
    origin to the GWS (the hull's largest facet violation only where the distance program fails)."""
    epsilon = hull_epsilon(gws_points(vertices, norm))
    if epsilon < 0.0:
        distance = polytope_distance(_groups(vertices, norm))
        if distance is not None:
            return -distance
    return epsilon


def _epsilons(vertices: np.ndarray, norm: Norm) -> np.ndarray:
    """(B,) signed distances (:func:`_epsilon`), the grasps spread over the cores."""
    return np.array(map_grasps(lambda v: _epsilon(v, norm), vertices), dtype=np.float64)


def _lp_verdicts(vertices: np.ndarray, norm: str) -> np.ndarray:
    return np.array(map_grasps(lambda v: lp_force_closure(_groups(v, norm)), vertices), dtype=bool)


def _l1_distances(vertices: np.ndarray, norm: str) -> np.ndarray:
    return np.array(map_grasps(lambda v: l1_signed_distance(_groups(v, norm)), vertices), dtype=np.float64)


def polyhedral_epsilon(grasp: Grasp, sides: int | None = None, norm: Norm = "linf", space: Space = "wrench",
                       circumscribed: bool = False) -> np.ndarray:
    """Ferrari-Canny epsilon of every grasp's polyhedral GWS, (...) float array (the quality of
    :func:`evaluate_polyhedral`, with its checks)."""
    return np.asarray(evaluate_polyhedral(grasp, sides, norm, space, "hull", circumscribed).quality)


def polyhedral_force_closure(grasp: Grasp, sides: int | None = None, norm: Norm = "linf", space: Space = "wrench",
                             circumscribed: bool = False) -> np.ndarray:
    """Exact force-closure verdicts of the pyramid model by linear programming, (...) bool (no hull)."""
    if not isinstance(grasp, Grasp):
        raise ValueError(f"grasp must be an ellipgrasp.Grasp; got {type(grasp).__name__}.")
    require_choice(norm, "norm", NORMS)
    require_choice(space, "space", SPACES)
    sides = checked_sides(grasp, sides, norm, hull=False)
    vertices = wrench_vertices(grasp.reshape(-1), sides, space, require_bool(circumscribed, "circumscribed"))
    return _lp_verdicts(vertices, norm).reshape(grasp.batch_shape)


@unit_free(force_extras=("epsilon", "l1_distance"))
def evaluate_polyhedral(
    grasp: Grasp,
    sides: int | None = None,
    norm: Norm = "linf",
    space: Space = "wrench",
    test: Test = "hull",
    circumscribed: bool = False,
) -> Evaluation:
    """Judge grasps by the polyhedral baseline.

    Parameters
    ----------
    grasp : Grasp, batch shape (...).
    sides : edges of each pyramid (spatial grasps, default 6, at most :data:`MAX_SIDES`; an error
        for planar grasps, whose cone is exactly its 2 edges).
    norm : ``"linf"`` (Minkowski sum, the paper's reference) or ``"l1"`` (hull of the union).
    space : ``"wrench"`` or ``"force"``.
    test : ``"hull"`` (force closure iff epsilon > 0, epsilon from the hull) or ``"lp"`` (no hull:
        the signed L1 distance to the boundary by LP, positive exactly where the origin is interior,
        between epsilon and sqrt(D) epsilon; much faster beyond 3 contacts).
    circumscribed : use the pyramid that contains the circular cone instead of the inscribed one.

    Returns
    -------
    Evaluation with ``quality`` = epsilon (signed) and extras ``epsilon`` and ``points`` (the number
    of hull input points per grasp); with ``test="lp"``, ``quality`` = the L1 distance and extras
    ``l1_distance`` and ``points``. Batches run over the cores (threads: qhull and HiGHS release the GIL).
    """
    require_choice(norm, "norm", NORMS)
    require_choice(space, "space", SPACES)
    require_choice(test, "test", TESTS)
    circumscribed = require_bool(circumscribed, "circumscribed")
    sides = checked_sides(grasp, sides, norm, hull=test == "hull")
    batch = grasp.batch_shape
    vertices = wrench_vertices(grasp.reshape(-1), sides, space, circumscribed)  # (B, m, V, D)
    options = {"sides": sides, "norm": norm, "space": space, "test": test, "circumscribed": bool(circumscribed)}
    m, V = vertices.shape[1:3]
    points = V**m if norm == "linf" else V * m
    if test == "lp":
        l1 = _l1_distances(vertices, norm).reshape(batch)  # > 0 exactly where the origin is interior
        return Evaluation(np.asarray(l1 > 0.0), np.asarray(l1), "polyhedral", options, {"l1_distance": l1, "points": points})
    epsilon = _epsilons(vertices, norm).reshape(batch)
    extras = {"epsilon": epsilon, "points": points}
    return Evaluation(np.asarray(epsilon > 0.0), np.asarray(epsilon), "polyhedral", options, extras)


__all__ = [
    "evaluate_polyhedral",
    "l1_signed_distance",
    "gws_points",
    "hull_epsilon",
    "lp_force_closure",
    "polyhedral_epsilon",
    "polyhedral_force_closure",
    "wrench_vertices",
]
