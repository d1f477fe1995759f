"""Friction-cone models: lists of ellipsoids (the paper's method) and pyramids (the baseline).

An ellipsoid of a cone model is a triple (offset o, tangential semi-axis a, normal semi-axis c) in
force units: centre ``o n``, shape ``Q = U diag(a^2, a^2, c^2) U^T`` and set
``{f : (f - o n)^T Q^-1 (f - o n) <= 1}`` (paper Eq. 4 with S = Q^-1 in the contact frame).
The common set of a model's ellipsoids approximates the truncated cone
``|f_t| <= friction f_n, min_force <= f_n <= max_force``.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from ellipgrasp._validate import as_float_array
from ellipgrasp.choices import CONE_NAMES
from ellipgrasp.grasp import Grasp

#: Most ellipsoids a custom cone model may list (each multiplies the k^m combinations).
MAX_CUSTOM_ELLIPSOIDS = 16


#: The ``"tight"`` model in units (max_force, friction x max_force, max_force): a side ellipsoid
#: tangent to the cone along a circle (a^2 = mu^2 (o^2 - c^2)), reaching down to f_n = 0.377, and a
#: flat ellipsoid whose top is the plane f_n = max_force. The parameters maximise the common set's
#: volume (share 0.766 of the truncated cone, against 0.50 single and 0.61 paper at friction 1)
#: under the size bounds c <= max_force, a <= 1.5 friction max_force (larger ellipsoids make the
#: Minkowski sums of the method loose); derived with scipy's Nelder-Mead on the radius profile.
TIGHT_TRIPLES = ((1.3768, 0.9463, 1.0), (0.6984, 1.5, 0.3016))
_CONE_EXPECTED = "cone must be one of 'paper' | 'single' | 'tight' | a list of (offset, tangential, normal) triples; got"


@dataclass(frozen=True)
class EllipsoidCone:
    """A list of ellipsoids per contact; their common set models the friction cone.

    Parameters
    ----------
    name : ``"paper"`` (Eqs. 15-16, two ellipsoids), ``"single"`` (Eq. 4, one ellipsoid),
        ``"tight"`` (two ellipsoids fitted to the cone's volume, :data:`TIGHT_TRIPLES`), or
        ``"custom"`` (the fixed ``ellipsoids`` below, the same for every contact).
    ellipsoids : (offset, tangential, normal) triples in force units, for ``"custom"`` only (at most
        :data:`MAX_CUSTOM_ELLIPSOIDS`, semi-axes > 0); kept as a tuple of float triples.
    """

    name: str = "paper"
    ellipsoids: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        if self.name not in CONE_NAMES + ("custom",):
            raise ValueError(f"{_CONE_EXPECTED} {self.name!r}.")
        if self.name != "custom":
            if len(self.ellipsoids):
                raise ValueError(f"cone {self.name!r} takes no ellipsoids; name a list of triples 'custom'.")
            return
        triples = as_float_array(self.ellipsoids, "cone")
        if triples.ndim != 2 or triples.shape[1] != 3 or len(triples) == 0:
            raise ValueError("cone must be a non-empty list of (offset, tangential, normal) triples; "
                             f"got shape {triples.shape}.")
        if len(triples) > MAX_CUSTOM_ELLIPSOIDS:
            raise ValueError(f"cone must list at most {MAX_CUSTOM_ELLIPSOIDS} ellipsoids; got {len(triples)}.")
        if not np.all(np.isfinite(triples)):
            raise ValueError("cone must hold finite (offset, tangential, normal) values; got NaN or inf.")
        if np.any(triples[:, 1:] <= 0.0):
            raise ValueError("cone semi-axes (tangential, normal) must be > 0; got a value <= 0.")
        object.__setattr__(self, "ellipsoids", tuple((float(o), float(a), float(c)) for o, a, c in triples))

    @property
    def count(self) -> int:
        """k, the number of ellipsoids per contact."""
        return {"paper": 2, "single": 1, "tight": len(TIGHT_TRIPLES)}.get(self.name, len(self.ellipsoids))

    def parameters(self, friction: np.ndarray, max_force: np.ndarray, min_force: np.ndarray, dim: int = 3):
        """Offsets and semi-axes of every contact's ellipsoids.

        Parameters
        ----------
        friction, max_force, min_force : (..., m) float arrays.
        dim : 3 for spatial contacts, 2 for planar ones (changes only the ``"single"`` model).

        Returns
        -------
        offset, tangential, normal : three (..., m, k) float arrays (force units).
        """
        mu, fmax, fmin = np.broadcast_arrays(friction, max_force, min_force)
        if self.name == "paper":
            # S1: centre fmax, tangent to the cone's side at f_n = fmax/2 (Eq. 15).
            # S2: centre fmax/2, tangent to the planes f_n = 0 and f_n = fmax (Eq. 16).
            offset = np.stack([fmax, fmax / 2], axis=-1)
            tangential = np.stack([mu * fmax / np.sqrt(2.0), fmax], axis=-1)
            normal = np.stack([fmax / np.sqrt(2.0), fmax / 2], axis=-1)
        elif self.name == "single":
            offset, tangential, normal = inscribed_ellipsoid(mu, fmax, fmin, dim)
            offset, tangential, normal = offset[..., None], tangential[..., None], normal[..., None]
        elif self.name == "tight":
            bottom = TIGHT_TRIPLES[0][0] - TIGHT_TRIPLES[0][2]
            if np.any(fmin > bottom * fmax):
                raise ValueError(f"cone 'tight' needs min_force <= {bottom:.3f} x max_force; use cone='single'.")
            T = np.asarray(TIGHT_TRIPLES)
            offset = fmax[..., None] * T[:, 0]
            tangential = (mu * fmax)[..., None] * T[:, 1]
            normal = fmax[..., None] * T[:, 2]
        else:
            triples = np.asarray(self.ellipsoids, dtype=np.float64)
            shape = mu.shape + (len(triples),)
            offset, tangential, normal = (np.broadcast_to(triples[:, q], shape) for q in range(3))
        return offset, tangential, normal


def inscribed_ellipsoid(friction: np.ndarray, max_force: np.ndarray, min_force: np.ndarray, dim: int = 3):
    """The largest ellipsoid of revolution inside the truncated cone (the ``"single"`` model).

    It touches the top plane ``f_n = max_force`` and the cone's side (``a^2 + mu^2 c^2 = mu^2 o^2``).
    Its volume ``a^(d-1) c`` is largest at ``c = max_force / 4`` in space (``/ 3`` in the plane),
    which gives ``o = 3/4 max_force, a = mu max_force / sqrt 2`` for ``min_force = 0``; a larger
    ``min_force`` caps c at ``(max_force - min_force) / 2``.

    Returns
    -------
    offset, tangential, normal : (..., m) float arrays.
    """
    c = np.minimum(max_force / (4.0 if dim == 3 else 3.0), (max_force - min_force) / 2.0)
    o = max_force - c
    a = friction * np.sqrt(np.maximum(o * o - c * c, 0.0))
    return o, a, c


@functools.cache
def _named_cone(name: str) -> EllipsoidCone:
    return EllipsoidCone(name)


def resolve_cone(cone: Any) -> EllipsoidCone:
    """Accept ``"paper"``, ``"single"``, an :class:`EllipsoidCone`, or a list of triples."""
    if isinstance(cone, EllipsoidCone):
        return cone
    if isinstance(cone, str):
        if cone not in CONE_NAMES:
            raise ValueError(f"{_CONE_EXPECTED} {cone!r}.")
        return _named_cone(cone)
    if isinstance(cone, Sequence) or isinstance(cone, np.ndarray):
        return EllipsoidCone("custom", cast(Any, cone))  # checked there, kept as float triples
    raise ValueError(f"{_CONE_EXPECTED} {type(cone).__name__}.")


def model_fit(cone: Any, friction: float = 0.5, max_force: float = 1.0, samples: int = 20001) -> dict:
    """How closely a cone model's common set fills the truncated cone (min_force 0).

    Every ellipsoid is one of revolution about the normal, so the common set's section at normal
    force h is a disc of radius ``min_k a_k sqrt(1 - ((h - o_k) / c_k)^2)``; integrated over h in
    [0, max_force] against the cone's ``friction h``.

    Returns
    -------
    dict: ``volume_share`` (common set inside the cone / cone), ``outside_share`` (common set outside
    the cone / cone; 0 for a model inside it), ``largest_gap`` (largest distance from a point of the
    cone's section outline, side and top, to the common set's section, / max_force),
    ``lowest_force`` (smallest normal force in the set / max_force).
    """
    cone = resolve_cone(cone)
    mu = np.array([float(friction)])
    offset, tangential, normal = cone.parameters(mu, np.array([float(max_force)]), np.zeros(1))
    h = np.linspace(0.0, max_force, samples)
    z = 1.0 - ((h[:, None] - offset[0]) / normal[0]) ** 2
    radius = np.where(z >= 0.0, tangential[0] * np.sqrt(np.maximum(z, 0.0)), -np.inf).min(axis=1)
    present = radius >= 0.0
    radius = np.maximum(radius, 0.0)
    side = mu[0] * h
    area_in = np.minimum(radius, side) ** 2
    area_out = np.maximum(radius ** 2 - side ** 2, 0.0)
    cone_volume = np.trapezoid(side ** 2, h)
    # largest gap: the farthest point of the cone's section (side, top) from the common set's section
    step = max(1, samples // 400)
    profile = np.stack([h[present][::step], radius[present][::step]], axis=1)
    edge = np.linspace(0.0, 1.0, 401)[:, None]
    outline = np.concatenate([edge * [max_force, mu[0] * max_force], [max_force, 0.0] + edge * [0.0, mu[0] * max_force]])
    inside = outline[:, 1] <= np.interp(outline[:, 0], h, np.where(present, radius, -1.0)) + 1e-12
    gaps = (np.min(np.linalg.norm(outline[:, None, :] - profile[None], axis=-1), axis=1) if present.any()
            else np.full(len(outline), max_force))  # no section at all: the whole cone is a gap
    return {
        "ellipsoids": cone.count,
        "volume_share": float(np.trapezoid(area_in, h) / cone_volume),
        "outside_share": float(np.trapezoid(area_out, h) / cone_volume),
        "largest_gap": float(np.max(np.where(inside, 0.0, gaps)) / max_force),
        "lowest_force": float(h[np.argmax(present)] / max_force) if present.any() else None,
    }


def contact_ellipsoids(grasp: Grasp, cone: EllipsoidCone):
    """Every contact's ellipsoids in world coordinates.

    Returns
    -------
    centers : (..., m, k, d) float, ``o n``.
    shapes : (..., m, k, d, d) float, ``Q = U diag(a^2, .., c^2) U^T`` (force units squared).
    """
    offset, tangential, normal = cone.parameters(grasp.friction, grasp.max_force, grasp.min_force, grasp.dim)
    U = grasp.frames  # (..., m, d, d), columns [t.., n]
    d = grasp.dim
    axes2 = np.stack([tangential**2] * (d - 1) + [normal**2], axis=-1)  # (..., m, k, d)
    shapes = np.einsum("...ij,...kj,...lj->...kil", U, axes2, U)
    centers = offset[..., None] * grasp.normals[..., None, :]
    return centers, shapes


def ellipsoid_support(centers: np.ndarray, shapes: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Support function ``h(u) = u.c + sqrt(u^T Q u)`` of ellipsoids (..., d) / (..., d, d)."""
    quad = np.einsum("...i,...ij,...j->...", directions, shapes, directions)
    return np.sum(directions * centers, axis=-1) + np.sqrt(np.maximum(quad, 0.0))


# ---------------------------------------------------------------------- pyramids (docs/method.md#pyramids)
def pyramid_edges(grasp: Grasp, sides: int = 6, circumscribed: bool = False) -> np.ndarray:
    """Edge directions of each contact's friction pyramid, with normal component 1.

    ``e_k = n + mu (cos th_k t1 + sin th_k t2)``, ``th_k = 2 pi k / sides``. The inscribed pyramid
    (default) lies inside the circular cone; ``circumscribed=True`` scales mu by
    ``1 / cos(pi / sides)`` so that the cone lies inside. A planar cone is exactly its two edges
    ``n +- mu t``; ``sides`` is then ignored.

    Returns
    -------
    (..., m, sides, d) float array (sides = 2 for planar grasps).
    """
    mu = grasp.friction[..., None, None]  # (..., m, 1, 1)
    n = grasp.normals[..., None, :]
    if grasp.dim == 2:
        t = grasp.tangents[..., None, :]
        sign = np.array([1.0, -1.0])[:, None]
        return n + mu * sign * t
    if circumscribed:
        mu = mu / np.cos(np.pi / sides)
    theta = 2.0 * np.pi * np.arange(sides) / sides
    U = grasp.frames
    t1, t2 = U[..., :, 0][..., None, :], U[..., :, 1][..., None, :]
    return n + mu * (np.cos(theta)[:, None] * t1 + np.sin(theta)[:, None] * t2)


def pyramid_vertices(grasp: Grasp, sides: int = 6, circumscribed: bool = False) -> np.ndarray:
    """Vertices of each contact's truncated pyramid ``conv{min_force e_k, max_force e_k}``.

    With every ``min_force == 0`` the bottom collapses to the apex, the zero force, listed once
    first; otherwise each edge contributes its two ends.

    Returns
    -------
    (..., m, V, d) float array, V = sides + 1 or 2 sides.
    """
    edges = pyramid_edges(grasp, sides, circumscribed)
    top = grasp.max_force[..., None, None] * edges
    if np.all(grasp.min_force == 0.0):
        apex = np.zeros(edges.shape[:-2] + (1, edges.shape[-1]))
        return np.concatenate([apex, top], axis=-2)
    return np.concatenate([grasp.min_force[..., None, None] * edges, top], axis=-2)
