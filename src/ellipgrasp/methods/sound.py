"""A sound (never optimistic) ellipsoidal test: inner approximations of the exact GWS.

Claim: if ``evaluate_sound`` says force closure, the exact L-infinity GWS of the circular cones
contains the origin in its interior; and its quality is at most the exact (signed) epsilon.

Proof. (1) Each contact uses one ellipsoid E_i, the largest ellipsoid of revolution inside its
truncated cone (``cones.inscribed_ellipsoid``: tangent to the plane f_n = max_force and to the
cone's side, its normal extent capped so that f_n >= min_force), so ``G_i E_i`` lies in
``G_i C_i`` and ``sum_i G_i E_i`` lies in the exact GWS ``W = sum_i G_i C_i``.
(2) With ``G_i E_i = {c_i + x : x in M_i^(1/2) B}`` (M_i = G_i Q_i G_i^T, B the unit ball), two
ellipsoids lie inside ``sum_i G_i E_i``:

- *threshold 1*: ``{c + x : x^T (sum_i M_i)^-1 x <= 1}`` (the paper's Eq. 13 with level 1 instead
  of m). Write ``x = (sum_i M_i) y`` with ``y^T (sum_i M_i) y <= 1`` and ``x_i = M_i y``: then
  ``x_i^T M_i^+ x_i = y^T M_i y <= sum_j y^T M_j y <= 1``, so ``x_i`` lies in ``M_i^(1/2) B``.
- *square-root sum*: ``{c + R y : |y| <= 1}`` with ``R = sum_i M_i^(1/2)``: ``R y = sum_i M_i^(1/2) y``
  and each term lies in ``M_i^(1/2) B``.

Both hold as well for scaled ellipsoids ``t_i E_i`` (centre t_i c_i, shape t_i^2 M_i) with
``lowest_i <= t_i <= 1``: the infinite cone is invariant under scaling, the top of ``t_i E_i`` is
below max_force for t_i <= 1, and its bottom ``t_i (o_i - c_i)`` stays above min_force for
``t_i >= lowest_i = min_force_i / (o_i - c_i)`` (o_i, c_i: E_i's offset and normal semi-axis), so
``t_i E_i`` lies in the truncated cone too.
(3) So their union U lies in W. If the origin is interior to U it is interior to W (force
closure). The signed distance from the origin to the boundary (positive inside) can only grow from
U to W: inside, a ball about the origin in U lies in W; outside, every point of U is a point of W,
so W is at least as near. Hence quality = the larger signed distance of the two <= epsilon.

(4) Rounding. The computed value is the signed distance to a computed ellipsoid, not to the exact
inner one. The signed distance from the origin to the boundary of a compact convex set K (positive
inside) is ``min over unit u of h_K(u)``, so for two ellipsoids with centres c, c' and shapes S, S'
it changes by at most ``sup_u |h - h'| <= |c - c'| + sqrt(||S - S'||)`` (because
``|sqrt(a) - sqrt(b)| <= sqrt(|a - b|)``). Let ``R_W = sum_i max_force_i sqrt(1 + mu_i^2) ||G_i||``,
the radius of a ball about the origin that holds the GWS and every ``G_i E_i``. Sums and products
of m terms of size at most R_W (resp. R_W^2) carry errors of at most ``(m + 3 D) eps R_W`` (resp.
``R_W^2``), and LAPACK's symmetric eigensolver is backward stable: its eigenpairs (used for the
square roots R_i, for the distance and for the certificate's ball) are exact for a matrix within
``p(D) eps ||S||`` of S, with p(D) <= D^2 for these sizes (eps = 2.2e-16). So each contact's term
moves the support function by at most ``sqrt((D^2 + 3 D + m) eps) R_W``, and the whole computed
distance by at most ``m sqrt((D^2 + 3 D + m) eps) R_W + m eps R_W``, below ``2.4e-7 m R_W`` for
D <= 6 and m <= 20. The reported quality is the computed distance minus the rounding margin
:data:`ROUNDING_MARGIN` ``x m x R_W`` (1e-6 m R_W, four times that bound), so it is a lower bound
of the exact epsilon, and force closure is reported only where it is positive. A rank-deficient
GWS (two hard contacts, collinear contacts) has zero thickness in some direction, so its computed
inner distance is at most the rounding error and its quality is negative: never force closure.
Where no inner set holds the origin, the quality is at least ``-|w0|``, ``w0 = sum_i min_force_i
G_i n_i``: w0 lies in W, so the distance from the origin to W is at most |w0| (a finite floor).

(The inner family ``(sum_i beta_i M_i)^-1`` on the simplex is contained in threshold 1:
the argument above needs only beta_i <= 1, and beta = 1 is the largest such choice.)
"""

from __future__ import annotations

import numpy as np

from ellipgrasp._validate import require_choice, require_int
from ellipgrasp.choices import INNER, KERNELS, SPACES, Inner, Kernel, Space
from ellipgrasp.cones import inscribed_ellipsoid, resolve_cone
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods._measures import signed_distance
from ellipgrasp.methods._scaling import search_scalings
from ellipgrasp.methods._weights import CERTIFICATE_ITERATIONS, optimal_weights, solve_symmetric
from ellipgrasp.methods.gws import contact_terms
from ellipgrasp.result import Evaluation
from ellipgrasp.units import unit_free
from ellipgrasp.wrench import circular_frames, circular_maps, min_force_wrench, rank_deficient

#: The sound verdict's margin per contact, relative to R_W (module docstring, step 4;
#: docs/references.md#step-5-rounding-margin).
ROUNDING_MARGIN = 1e-6


def wrench_radius(grasp: Grasp, space: Space = "wrench", maps: np.ndarray | None = None) -> np.ndarray:
    """R_W (...): ``sum_i max_force_i sqrt(1 + mu_i^2) ||G_i||_2``, a ball about the origin that holds
    the exact GWS (wrench units); G_i in circular-cone coordinates (:func:`ellipgrasp.wrench.circular_maps`:
    a soft contact's |(f, tau')| is at most max_force sqrt(1 + mu^2) too); ``maps``: those maps where
    already computed."""
    G = circular_maps(grasp, space) if maps is None else maps
    norms = np.linalg.norm(G, ord=2, axis=(-2, -1))  # (..., m)
    return np.sum(grasp.max_force * np.sqrt(1.0 + grasp.friction**2) * norms, axis=-1)


def _psd_sqrt(M: np.ndarray) -> np.ndarray:
    """Symmetric square roots of (..., D, D) positive semi-definite matrices."""
    w, V = np.linalg.eigh(M)
    return (V * np.sqrt(np.maximum(w, 0.0))[..., None, :]) @ np.swapaxes(V, -1, -2)


def _scaled(t, c_i, M_i):
    """Centre sum_i t_i c_i (B, D) and shapes t_i^2 M_i (B, m, D, D) of the scaled contacts."""
    return np.einsum("bm,bmD->bD", t, c_i), M_i * (t * t)[:, :, None, None]


def _inner_ellipsoid(t, c_i, M_i, R_i, kind):
    """Centre (B, D) and A^-1 (B, D, D) of the inner ellipsoid {(w - c)^T A (w - c) <= 1} for the
    contact scalings t (B, m): threshold ``sum t_i^2 M_i``, sqrt ``(sum t_i R_i)^2``."""
    c, M = _scaled(t, c_i, M_i)
    if kind == "threshold":
        return c, M.sum(axis=1)
    R = np.einsum("bm,bmDE->bDE", t, R_i)
    return c, R @ R


def _inner_value(t, c_i, M_i, R_i, kind):
    """The inner test's value for scalings t (B, m): < 1 means the origin is interior (degree 0 in t).

    threshold: c(t)^T (sum t_i^2 M_i)^-1 c(t); sqrt: |(sum t_i R_i)^-1 c(t)|^2, c(t) = sum t_i c_i.
    """
    c, S = _inner_ellipsoid(t, c_i, M_i, R_i, kind)
    with np.errstate(all="ignore"):
        value = np.einsum("bD,bD->b", c, solve_symmetric(S, c))
    return np.where(np.isfinite(value), value, np.inf)


def _certificate(t, c_i, M_i, R_i, kernel="numpy"):
    """Certified inscribed radius of the origin in sum_i t_i E_i (<= 0 where not certified).

    With beta from :func:`optimal_weights` and x = (sum_i M_i / beta_i)^-1 c, the points
    ``x_i = -(M_i / beta_i) x`` sum to -c, and ``x_i^T M_i^+ x_i = x^T M_i x / beta_i^2``: so
    ``-c`` lies in ``rho K``, ``K = sum_i E(M_i)``, with ``rho = max_i sqrt(x^T M_i x) / beta_i``.
    For rho < 1, convexity gives ``c + K`` (the scaled sum) ``>= (1 - rho) K``, and K contains the
    ball of radius ``r = max(sqrt(min eig sum_i M_i), min singular value of sum_i R_i)`` (the two
    inner ellipsoids): the radius ``(1 - rho) r - |residual|`` is certified.
    """
    c, M = _scaled(t, c_i, M_i)
    if kernel == "numpy":
        beta, _, S = optimal_weights(M, c)
    else:
        from ellipgrasp.methods._kernels.scalings import compiled_weights

        beta, _, S = compiled_weights(M, c)
    x = solve_symmetric(S, c)
    residual = np.linalg.norm(np.einsum("bDE,bE->bD", S, x) - c, axis=-1)
    rho = (np.sqrt(np.maximum(np.einsum("bD,bmDE,bE->bm", x, M, x), 0.0)) / beta).max(axis=-1)
    ball = np.sqrt(np.maximum(np.linalg.eigvalsh(M.sum(axis=1))[..., 0], 0.0))
    ball = np.maximum(ball, np.linalg.svd(np.einsum("bm,bmDE->bDE", t, R_i), compute_uv=False)[..., -1])
    return np.where(np.isfinite(rho) & (rho < 1.0), (1.0 - rho) * ball - residual, -np.inf)


def _scalings(kind, c_i, M_i, R_i, lowest, skip, rounds, kernel):
    """(B, m) scalings t of each grasp for one inner kind, compiled or by the numpy reference (which
    searches every grasp and then puts t = 1 where ``skip``)."""
    B, m = c_i.shape[:2]
    if not rounds:
        return np.ones((B, m))
    if kernel != "numpy":
        from ellipgrasp.methods._kernels import scalings

        code = {"threshold": scalings.THRESHOLD, "sqrt": scalings.SQRT, "certificate": scalings.CERTIFICATE}[kind]
        return scalings.compiled_scalings(code, c_i, M_i, R_i, lowest, skip, rounds)
    if kind == "certificate":
        def objective(t):
            centers, shapes = _scaled(t, c_i, M_i)
            return optimal_weights(shapes, centers, iterations=CERTIFICATE_ITERATIONS)[1]
    else:
        def objective(t):
            return _inner_value(t, c_i, M_i, R_i, kind)
    t = search_scalings(objective, B, m, rounds, lowest)
    t[skip] = 1.0
    return t


@unit_free(force_extras=("threshold_distance", "sqrt_distance", "certificate_radius", "rounding_margin"))
def evaluate_sound(grasp: Grasp, space: Space = "wrench", inner: Inner = "all", scaling_rounds: int = 8,
                   kernel: Kernel = "auto") -> Evaluation:
    """Force closure and quality that are never optimistic against the exact circular cones.

    Parameters
    ----------
    grasp : Grasp, batch shape (...).
    space : ``"wrench"`` or ``"force"``.
    inner : ``"all"`` (default: the best of the three), ``"threshold"``, ``"sqrt"`` (the two inner
        ellipsoids, module docstring) or ``"certificate"`` (an explicit decomposition of the origin
        into points of the scaled contacts' ellipsoids, :func:`_certificate`).
    scaling_rounds : rounds of the search for per-contact scalings t_i in (0, 1] of the ellipsoids
        (``t_i E_i`` still lies in the cone; 0: no scaling, t = 1).
    kernel : ``"auto"`` or ``"numba"`` (the scaling searches compiled, grasps over the cores) or
        ``"numpy"`` (the reference). Any scalings keep the guarantee: the distances are computed
        from them afterwards, by the same code for both.

    Returns
    -------
    Evaluation with ``force_closure`` (a guarantee: the exact GWS holds the origin in its
    interior) and ``quality`` (a lower bound of the exact L-infinity epsilon, wrench units), and
    extras ``threshold_distance`` and ``sqrt_distance`` (the signed distance to each inner ellipsoid)
    and ``threshold_scalings``, ``sqrt_scalings`` ((..., m), the t used), ``certificate_radius`` and
    ``certificate_scalings``.
    """
    require_choice(space, "space", SPACES)
    require_choice(inner, "inner", INNER)
    scaling_rounds = require_int(scaling_rounds, "scaling_rounds", 0, 1000)
    require_choice(kernel, "kernel", KERNELS)
    flat = grasp.reshape(-1)
    centers, shapes = contact_terms(flat, resolve_cone("single"), space)  # (B, m, 1, D), (B, m, 1, D, D)
    c_i, M_i = centers[:, :, 0], shapes[:, :, 0]
    R_i = _psd_sqrt(M_i)
    offset, _, normal = inscribed_ellipsoid(flat.friction, flat.max_force, flat.min_force, flat.dim)
    lowest = np.minimum(1.0, flat.min_force / (offset - normal))  # t_i E_i stays above min_force (step 2)
    batch = grasp.batch_shape
    extras = {}
    best = np.full(flat.size, -np.inf)
    # a flat GWS is never force closure: no scaling search there (on rounding-level values it would
    # wander), so its quality is the unscaled inner distance, a deterministic lower bound
    no_search = rank_deficient(flat, space)
    for kind in ("threshold", "sqrt"):
        if inner not in ("all", kind):
            continue
        t = _scalings(kind, c_i, M_i, R_i, lowest, no_search, scaling_rounds, kernel)
        c, A_inv = _inner_ellipsoid(t, c_i, M_i, R_i, kind)
        d = signed_distance(A_inv, c)
        extras[f"{kind}_distance"] = d.reshape(batch)
        extras[f"{kind}_scalings"] = t.reshape(batch + t.shape[-1:])
        best = np.maximum(best, d)
    if inner in ("all", "certificate"):
        m = c_i.shape[1]
        t = _scalings("certificate", c_i, M_i, R_i, lowest, no_search, scaling_rounds, kernel)
        d = _certificate(t, c_i, M_i, R_i, kernel)
        extras["certificate_radius"] = d.reshape(batch)
        extras["certificate_scalings"] = t.reshape(batch + (m,))
        best = np.maximum(best, d)
    # the all-min-force wrench w0 lies in the exact GWS, so -|w0| <= epsilon too: a finite floor where no
    # inner ellipsoid holds the origin (the certificate alone gives -inf there)
    G = circular_maps(flat, space)
    pushed = np.linalg.norm(min_force_wrench(G, circular_frames(flat, space)[0], flat.min_force), axis=-1)
    best = np.maximum(best, -pushed)
    margin = ROUNDING_MARGIN * flat.contact_count * wrench_radius(flat, space, G)
    extras["rounding_margin"] = margin.reshape(batch)
    quality = (best - margin).reshape(batch)
    options = {"space": space, "inner": inner, "scaling_rounds": scaling_rounds,
               "kernel": "numpy" if kernel == "numpy" else "numba"}
    return Evaluation(np.asarray(quality > 0.0), np.asarray(quality), "sound", options, extras)


__all__ = ["evaluate_sound"]
